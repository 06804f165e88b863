import importlib
import sys

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")  # the [gym] extra; in the test extra

from gymnasium.utils.env_checker import check_env  # noqa: E402

from sea_mujoco import gym as sea_gym  # noqa: E402
from sea_mujoco.experiments.filter import goal_policy  # noqa: E402


def test_passes_the_gymnasium_checker():
    env = sea_gym.make("unicycle", "crossing", filter="sea", render_mode="rgb_array", seed=0)
    check_env(env, skip_render_check=False)
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    env.close()


def _rollout(env, steps):
    obs, _ = env.reset(seed=7)
    out = [obs["human_range_bearing"].copy()]
    for _ in range(steps):
        action = goal_policy(obs, env.cfg) / env.cfg.u_max
        obs, reward, terminated, truncated, info = env.step(action)
        out.append(obs["human_range_bearing"].copy())
        if terminated or truncated:
            break
    return np.array(out), info


def test_a_seeded_rollout_repeats_and_reports_the_filter():
    a, info = _rollout(sea_gym.make("unicycle", "crossing", filter="sea"), 40)
    b, _ = _rollout(sea_gym.make("unicycle", "crossing", filter="sea"), 40)
    np.testing.assert_array_equal(a, b)  # same seed, same noisy readings
    assert info["qp_status"] in ("solved", "infeasible")
    assert info["margin"].shape == (1,) and info["x_pred"].shape == (1, 4)
    assert "controller_us" not in info  # a wall time: not deterministic


def test_cost_marks_steps_inside_d_min_and_a_collision_terminates():
    env = sea_gym.make("unicycle", "head_on", filter="none", seed=3)
    obs, info = env.reset()
    assert info["cost"] == 0.0
    costs, distances = [], []
    for _ in range(400):
        obs, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0], np.float32))
        costs.append(info["cost"])
        distances.append(info["distance"])
        if terminated or truncated:
            break
    assert terminated and not truncated and info["collision"]  # unfiltered, head on
    expected = (np.array(distances) < env.cfg.d_min).astype(float)
    np.testing.assert_array_equal(costs, expected)
    assert 0 < sum(costs) < len(costs)


def test_registered_ids_pass_keywords_through():
    env = gymnasium.make("sea_mujoco/DiffDrive-HeadOn-v0", filter="ssa")
    obs, _ = env.reset(seed=0)
    assert env.unwrapped.filter == "ssa" and env.unwrapped.domain == "diff_drive"
    assert obs["robot_state"].shape == (4,)
    assert env.action_space.shape == (2,)
    env.close()


def test_without_gymnasium_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "gymnasium", None)  # import gymnasium now fails
    monkeypatch.delitem(sys.modules, "sea_mujoco.gym")
    with pytest.raises(ImportError, match=r'pip install "sea_mujoco\[gym\]"'):
        importlib.import_module("sea_mujoco.gym")
