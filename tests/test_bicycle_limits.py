"""A car's lateral-acceleration limit (`Bicycle.limit_rows`, `lateral_accel_max`).

The shipped car has none (models/car/README.md says why); these tests describe it
with one, A = 1 m/s^2, in a copy of its folder.
"""

import math
import shutil

import numpy as np
import pytest

from sea_mujoco.config import Config
from sea_mujoco.robots.base import MODELS_DIR
from sea_mujoco.world.scene import World

TS = 0.1


@pytest.fixture(scope="module")
def car_xml(tmp_path_factory):
    """models/car with `lateral_accel_max = 1.0` in its [limits] (its safety index too)."""
    folder = tmp_path_factory.mktemp("car_lateral")
    for name in ("car.xml", "safety_index.json"):
        shutil.copy(MODELS_DIR / "car" / name, folder / name)
    toml = (MODELS_DIR / "car" / "car.toml").read_text()
    assert "lateral_accel_max" not in toml
    (folder / "car.toml").write_text(toml.replace("[limits]", "[limits]\nlateral_accel_max = 1.0"))
    return str(folder / "car.xml")


@pytest.fixture(scope="module")
def car(car_xml):
    return World(car_xml, 1, Config()).robot


def _lateral(robot, x):
    """v^2 tan|delta| / L (m/s^2) of states x (N, 5)."""
    return x[:, 2] ** 2 * np.abs(np.tan(x[:, 4])) / robot.wheelbase


def test_a_car_carries_at_most_its_lateral_acceleration(car):
    assert (
        car.lateral_accel_max == 1.0
        and World("car", 1, Config()).robot.lateral_accel_max == math.inf
    )
    rng = np.random.default_rng(0)
    n = 20_000
    x = car.planar_states(rng.uniform(-car.v_max, car.v_max, n), rng.uniform(-3, 3, n), rng)
    assert _lateral(car, x).max() <= car.lateral_accel_max + 1e-9  # sampled inside the set
    assert np.abs(x[:, 4]).max() > 0.45  # slow states still steer to (near) full lock
    lo, hi = car.limit_box(x, TS)
    assert (lo <= hi + 1e-12).all()
    S = car.limit_rows(x, TS)[1]  # noqa: N806
    for i in range(0, n, 997):  # the controller's one-state path: the same rows
        assert np.allclose(car.limit_rows(x[i], TS)[1], S[i], rtol=0, atol=1e-12)
    u = lo + (hi - lo) * rng.uniform(0, 1, lo.shape)  # any input its rows allow
    u[::3] = np.where(rng.uniform(0, 1, (len(u[::3]), 2)) < 0.5, lo[::3], hi[::3])  # corners
    after = x + (car.f(x) + u @ car.g(x).T) * TS  # v and delta are integrators: exact
    assert np.abs(after[:, 2]).max() <= car.v_max + 1e-9
    assert np.abs(after[:, 4]).max() <= car.steer_max + 1e-9
    assert _lateral(car, after).max() <= car.lateral_accel_max + 1e-9  # the set is invariant


def test_the_rows_at_full_lock_and_top_speed(car):
    """Straight at 2 m/s the car may steer to atan(A L / (v + a_max T_s)^2) = 0.0905 rad;
    at full lock (0.5 rad) it may go no faster than sqrt(A L / tan(0.5 - 0.2)) = 1.137
    m/s; past both limits (pushed there) each row asks to come back at full rate."""
    L, S = car.limit_rows(np.array([0.0, 0.0, 2.0, 0.0, 0.0]), TS)  # noqa: N806
    assert np.allclose(L, [[1, 0], [-1, 0], [0, 1], [0, -1]])
    assert S[2] * TS == pytest.approx(math.atan(0.4 / 2.1**2), abs=1e-12)
    assert S[0] == pytest.approx(0.0, abs=1e-12)
    S = car.limit_rows(np.array([0.0, 0.0, 1.0, 0.0, 0.5]), TS)[1]  # noqa: N806
    assert (1.0 + S[0] * TS) == pytest.approx(math.sqrt(0.4 / math.tan(0.3)), abs=1e-12)
    lo, hi = car.limit_box(np.array([0.0, 0.0, 2.0, 0.0, 0.5]), TS)
    assert hi[0, 0] == -car.a_max and hi[0, 1] == -car.steer_rate_max  # brake, unsteer


def test_without_a_lateral_limit_the_rows_are_speed_and_steering(car, monkeypatch):
    monkeypatch.setattr(car, "lateral_accel_max", math.inf)
    x = np.array([[0.0, 0.0, 1.7, 0.3, 0.45], [0.0, 0.0, -0.4, 1.0, -0.2]])
    v, d = x[:, 2], x[:, 4]
    m, s = car.v_max, car.steer_max
    expected = np.stack([(m - v) / TS, (m + v) / TS, (s - d) / TS, (s + d) / TS], axis=-1)
    assert np.allclose(car.limit_rows(x, TS)[1], expected)


def test_in_closed_loop_the_car_keeps_its_lateral_acceleration(car, car_xml):
    """The random policy turns the car at full lock whenever it can (SEA, crossing, seed
    0: 1.98 m/s at most): measured, v^2 tan|delta| / L reaches 0.83 m/s^2 (A = 1)."""
    from sea_mujoco import suite
    from sea_mujoco.experiments.episode import metrics, run_episode
    from sea_mujoco.experiments.filter import SafetyFilter, make_policy

    env = SafetyFilter(suite.load(car_xml, "crossing", task_kwargs={"random": 0}), "sea")
    log = run_episode(env, make_policy("random", env.cfg, 0, env))
    lateral = _lateral(car, log.robot)
    assert np.abs(log.robot[:, 2]).max() > 1.5  # it drove fast
    assert lateral.max() <= 1.0
    assert metrics(log, env.cfg)["collision_events"] == 0
