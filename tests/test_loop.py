"""The one episode loop: rates, the apply contract, and every command going through it."""

import dataclasses
import json

import numpy as np
import pytest

from sea_mujoco import suite
from sea_mujoco.cli import main
from sea_mujoco.config import Config
from sea_mujoco.experiments.episode import metrics, run_episode
from sea_mujoco.experiments.experiment import Experiment
from sea_mujoco.experiments.filter import SafetyFilter, make_policy


def _paper(robot: str, rate: str, seconds: float = 3.0) -> Experiment:
    return Experiment(robot=robot, scenario="paper", duration=seconds, config={"qp_rate": rate})


@pytest.mark.parametrize(("rate", "solves"), [("physics", 25), ("control", 1)])
def test_the_qp_runs_every_physics_step_or_once_per_period(rate, solves):
    """Diff drive: 25 physics steps of 4 ms per T_s = 0.1 s; the belief learns once per T_s."""
    env, log = _paper("diff_drive", rate).run("sea", 0)
    assert env.physics.model.opt.timestep == pytest.approx(0.004)
    assert np.all(log.qp_solves == solves) and log.steps == 30
    assert log.meta["physics_steps"] == 30 * 25
    # the belief updates at T_s: one a-priori error per period, as many as periods
    assert log.error.shape == (30, 1, 4)


def test_humans_move_every_physics_step_and_apply_has_one_contract(monkeypatch):
    """Every physics step the mocap human is the source's state at the end of that step,
    and `apply` gets the period's start state, u held from there, and T_s."""
    exp = _paper("diff_drive", "control", 0.5)
    env = exp.environment("sea", 0)
    task = env.task
    calls, mocap = [], []
    env.reset()
    robot = task.robot
    real_apply = robot.apply

    def apply(data, x_r, u, ts):
        calls.append((float(data.time), np.array(x_r), np.array(u), ts))
        mocap.append((float(data.time), data.mocap_pos[0, :2].copy()))
        real_apply(data, x_r, u, ts)

    monkeypatch.setattr(robot, "apply", apply)
    log = run_episode(env, make_policy("goal", env.cfg, 0))
    assert len(calls) == 5 * 25
    human = task.scenario.humans[0]
    dt = env.physics.model.opt.timestep
    for t, xy in mocap:
        np.testing.assert_allclose(xy, human.state(t + dt)[:2], atol=1e-12)
    for k in range(5):
        period = calls[25 * k : 25 * (k + 1)]
        for _, x_r, u, ts in period:  # u held (qp_rate control), from the period's start
            np.testing.assert_allclose(x_r, period[0][1])
            np.testing.assert_allclose(u, log.u[k], atol=1e-12)
            assert ts == pytest.approx(0.1)
        np.testing.assert_allclose(period[0][1][:2], log.robot[k, :2], atol=1e-12)


def test_replanned_v_dot_is_held_from_now_on_within_the_period(monkeypatch):
    """With a replan, the v_dot given to apply is (applied so far + latest for the rest) / T_s:
    a robot whose QP halves u at the middle of the period gets the average."""
    env = _paper("diff_drive", "physics", 0.2).environment("none", 0)
    env.reset()
    task = env.task
    seen = []
    real_apply = task.robot.apply

    def apply(data, x_r, u, ts):
        seen.append(u.copy())
        real_apply(data, x_r, u, ts)

    monkeypatch.setattr(task.robot, "apply", apply)
    task.replan = lambda x_r, elapsed: np.array([1.0 if elapsed < 0.05 else 0.5, 0.3])
    env.env.step(np.array([1.0, 0.3]))
    dt = 0.004
    for i, u in enumerate(seen):
        applied = sum(1.0 if j * dt < 0.05 - 1e-12 else 0.5 for j in range(i))
        latest = 1.0 if i * dt < 0.05 - 1e-12 else 0.5
        assert u[0] == pytest.approx((applied * dt + latest * (0.1 - i * dt)) / 0.1)
        assert u[1] == pytest.approx(0.3)


def test_same_seed_same_episode_and_a_new_seed_new_noise():
    exp = _paper("unicycle", "physics", 2.0)
    a, b, c = (exp.run("sea", s)[1] for s in (5, 5, 6))
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.measured, b.measured)
    assert not np.array_equal(a.measured, c.measured)


def test_suite_rows_come_from_the_loop_and_are_valid_json():
    from sea_mujoco.experiments.filter import episode_summary, run_filtered_episode

    row = run_filtered_episode("unicycle", "head_on", "none", "goal", 1)
    assert row["collisions"] == 1 and row["collision_events"] == 1  # ends at the contact
    assert row["min_distance"] < 0.6  # over every physics step, the contact's included
    env = SafetyFilter(suite.load("unicycle", "head_on", task_kwargs={"random": 1}), "none")
    log = run_episode(env, make_policy("goal", env.cfg, 1))
    again = episode_summary(log, env.cfg)
    assert {k: v for k, v in again.items() if "qp_us" not in k} == {
        k: v for k, v in row.items() if "qp_us" not in k
    }
    json.dumps(row, allow_nan=False)


def test_every_command_goes_through_the_one_loop(tmp_path, monkeypatch, capsys):
    """run, compare, reproduce, suite run and video each step episodes through
    SafetyFilter.step (the loop's filter), and nothing else steps a world."""
    counts = {"filter": 0}
    real = SafetyFilter.step

    def counting(self, action):
        counts["filter"] += 1
        return real(self, action)

    monkeypatch.setattr(SafetyFilter, "step", counting)
    commands = [
        ["run", "--duration", "0.5", "--out", str(tmp_path / "r")],
        ["compare", "--duration", "0.5"],
        ["suite", "run", "--task", "head_on", "--episodes", "1"],
        ["video", "--duration", "0.3", "--width", "64", "--height", "48"],
    ]
    commands[-1] += ["--out", str(tmp_path / "v.mp4")]
    expected = [5, 15, None, 3]
    for argv, n in zip(commands, expected, strict=True):
        counts["filter"] = 0
        assert main(argv) == 0, argv
        assert counts["filter"] > 0 and (n is None or counts["filter"] == n), argv
    capsys.readouterr()


def test_control_rate_reproduces_the_held_u_of_one_qp_per_period():
    """qp_rate "control" on the unicycle (1 physics step per T_s) and "physics" are the
    same loop: identical episodes."""
    cfg = Config()
    a = _paper("unicycle", "control").run("sea", 2)[1]
    b = _paper("unicycle", "physics").run("sea", 2)[1]
    np.testing.assert_array_equal(a.u, b.u)
    m = metrics(a, dataclasses.replace(cfg, qp_rate="control"))
    assert m["steps"] == 30
