"""Whether a safe control exists at all (control.synthesis.escapable) and the batched
rollout it runs on (control.evasion.clearances).

The certificate asks the index for phi_dot <= -eta wherever phi >= 0. Where no
manoeuvre of the box keeps the human off over the horizon, no index can: these
tests check the rollout against closed forms, the verdicts on clear cases, and how
many escapes the finite family misses against a denser random search.
"""

import numpy as np
import pytest

from sea_mujoco.config import Config
from sea_mujoco.control.evasion import clearance, clearances, manoeuvres
from sea_mujoco.control.synthesis import (
    Envelope,
    States,
    can_escape,
    certify,
    escapable,
    sample_states,
)
from sea_mujoco.robots.defaults import robot_config
from sea_mujoco.world.scene import World


class PointMass:
    """x = [px, py, vx, vy], u = acceleration in a box: the midpoint rule is exact."""

    u_min, u_max = np.array([-1.0, -1.0]), np.array([1.0, 1.0])

    @staticmethod
    def f(x):
        return np.column_stack([x[:, 2], x[:, 3], np.zeros(len(x)), np.zeros(len(x))])

    @staticmethod
    def g(x):
        return np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])

    @staticmethod
    def reference(x, lookahead):
        return (x[:, :2], x[:, 2:])

    def limit_box(self, x, ts):
        return np.tile(self.u_min, (len(x), 1)), np.tile(self.u_max, (len(x), 1))


@pytest.fixture(scope="module")
def robots():
    return {name: World(name, 1, robot_config(name)).robot for name in ("unicycle", "car")}


@pytest.mark.parametrize("name", ["unicycle", "car"])
def test_a_batch_of_states_rolls_out_as_each_state_alone(robots, name):
    robot, rng = robots[name], np.random.default_rng(3)
    x = robot.planar_states(rng.uniform(-2, 2, 12), rng.uniform(-3, 3, 12), rng)
    x[:, :2] = rng.uniform(-3, 3, (12, 2))
    humans = np.concatenate([rng.uniform(-8, 8, (12, 3, 2)), rng.uniform(-3, 3, (12, 3, 2))], 2)
    U = manoeuvres(robot.u_min, robot.u_max)  # noqa: N806
    batch = clearances(robot, x, U, humans, 5.0, 0.1, 0.2)
    assert batch.shape == (12, 9, 3)
    for b in range(12):  # bit for bit: the controller's evasion runs the one state
        assert np.array_equal(
            batch[b].min(axis=1), clearance(robot, x[b], U, humans[b], 5, 0.1, 0.2)
        )
    held = clearances(robot, x, np.repeat(U[:, None], 5, axis=1), humans, 5.0, 0.1, 0.2)
    assert np.array_equal(held, batch)  # a sequence of one input is that input held


def test_a_sequence_switches_its_input_at_equal_parts_of_the_window():
    """A point mass accelerates +x for the first half of 4 s, then -x: positions are
    exact under the midpoint rule, so the least distance to a standing human is the
    closed form's over t = 0.1, ..., 4 s."""
    U = np.array([[[1.0, 0.0], [-1.0, 0.0]]])  # noqa: N806
    human = np.array([[[3.0, 1.0, 0.0, 0.0]]])
    got = clearances(PointMass(), np.zeros((1, 4)), U, human, 4.0, 0.1, 0.0)[0, 0, 0]
    t = np.arange(1, 41) * 0.1
    px = np.where(t <= 2.0, 0.5 * t**2, 2.0 + 2.0 * (t - 2.0) - 0.5 * (t - 2.0) ** 2)
    assert got == pytest.approx(np.hypot(px - 3.0, 1.0).min(), abs=1e-12)


def _one(x_r, x_h, margin=0.3):
    x_h = np.atleast_2d(np.asarray(x_h, dtype=float))
    n = len(x_h)
    return States(np.repeat(np.atleast_2d(x_r), n, 0), x_h, np.zeros((n, 4)), np.full(n, margin))


def test_clear_cases(robots):
    cfg, robot = robot_config("unicycle"), robots["unicycle"]
    rest = np.zeros(4)
    states = _one(rest, [[3.5, 0.0, -3.0, 0.0], [10.0, 4.0, 1.0, 0.0], [14.0, 0.0, -3.0, 0.0]])
    # 3.5 m ahead closing at 3 m/s: within d_min + m = 3.3 m in 0.07 s, whatever the robot
    # does; 10 m off walking away: standing still is an escape; 14 m ahead closing at
    # 3 m/s: turning off the line at 2 rad/s and driving clear is one
    assert escapable(cfg, states, robot).tolist() == [False, True, True]
    assert can_escape(cfg, robot, rest, states.x_h[1:], states.margin[1:])
    assert not can_escape(cfg, robot, rest, states.x_h[:2], states.margin[:2])  # one is enough
    assert can_escape(cfg, robot, rest, np.empty((0, 4)), np.empty(0))
    # a human inside d_min but walking away: keeping no closer than now is an escape
    assert escapable(cfg, _one(rest, [2.0, 0.0, 1.0, 0.0]), robot).tolist() == [True]


def test_the_family_misses_few_escapes_that_a_denser_search_finds(robots):
    """Of the car's active states the family calls inescapable, a random search of
    2,100 more switching sequences (3 to 50 parts, seeded) finds an escape for few.
    Measured: 4 of 400 on the synthesis's states (seed 0), and here the count below."""
    cfg, robot = robot_config("car"), robots["car"]
    states = sample_states(cfg, Envelope(a_h_max=cfg.human_accel_max), 3000, 5, robot)
    active, _ = certify(cfg, states, robot)
    esc = escapable(cfg, states, robot)
    idx = np.flatnonzero(active & ~esc)[:150]
    assert idx.size == 150
    x_h = states.x_h[idx, None]
    now = np.linalg.norm(states.x_r[idx, :2] - x_h[:, 0, :2], axis=-1)
    need = np.minimum(cfg.d_min + states.margin[idx], now) - 1e-9
    rng, base = np.random.default_rng(11), manoeuvres(robot.u_min, robot.u_max)
    found = np.zeros(idx.size, dtype=bool)
    for parts in (3, 4, 6, 8, 12, 25, 50):
        U = base[rng.integers(0, len(base), (300, parts))]  # noqa: N806
        least = clearances(robot, states.x_r[idx], U, x_h, cfg.horizon, cfg.ts, 0.0)[:, :, 0]
        found |= (least >= need[:, None]).any(axis=1)
    print(f"denser search: {found.sum()} of {idx.size}")
    assert found.sum() <= 3


def test_the_indexs_failures_lie_mostly_where_no_escape_exists(robots):
    """The certificate split by `escapable` (5,000 sampled states of each robot)."""
    split = {}
    for name, robot in robots.items():
        cfg = robot_config(name)
        states = sample_states(cfg, Envelope(a_h_max=cfg.human_accel_max), 5000, 0, robot)
        active, feasible = certify(cfg, states, robot)
        esc = escapable(cfg, states, robot)
        split[name] = [feasible[active & m].mean() for m in (np.ones_like(esc), esc, ~esc)]
    print(split)
    assert split["car"][1] > split["car"][0] > split["car"][2]


def test_bad_input_is_refused_with_its_shape():
    cfg, robot = Config(), PointMass()
    with pytest.raises(ValueError, match=r"humans \(K, 4\).*\(2, 3\)"):
        can_escape(cfg, robot, np.zeros(4), np.zeros((2, 3)), np.zeros(2))
    with pytest.raises(ValueError, match=r"margin \(K,\).*\(3,\)"):
        can_escape(cfg, robot, np.zeros(4), np.zeros((2, 4)), np.zeros(3))
    with pytest.raises(ValueError, match="non-finite"):
        can_escape(cfg, robot, np.zeros(4), np.array([[1.0, np.nan, 0.0, 0.0]]), np.zeros(1))
