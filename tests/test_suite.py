"""A battery over every registered (domain, task), like dm_control's suite_test."""

import numpy as np
import pytest
from checks import assert_every_element_named
from dm_env import StepType

from sea_mujoco import suite

ALL = suite.ALL_TASKS


def _env(domain, task, seed=0, **kw):
    return suite.load(domain, task, task_kwargs={"random": seed, **kw})


def _actions(env, n, seed=0):
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    return [rng.uniform(spec.minimum, spec.maximum) for _ in range(n)]


def test_every_domain_runs_every_task():
    domains = {d for d, _ in ALL}
    tasks = {t for _, t in ALL}
    assert domains == {"unicycle", "diff_drive", "holonomic", "car"}
    assert tasks == {"crossing", "head_on", "overtaking", "crowd", "random"}
    assert len(ALL) == len(domains) * len(tasks)
    assert set(suite.BENCHMARKING) < set(ALL)


def test_unknown_names_list_the_valid_ones():
    with pytest.raises(ValueError, match=r"unknown domain 'tank'.*diff_drive.*unicycle"):
        suite.load("tank", "crossing")
    with pytest.raises(ValueError, match=r"unknown task 'sprint'.*crossing"):
        suite.load("unicycle", "sprint")


@pytest.mark.parametrize(("domain", "task"), ALL)
def test_timesteps_conform_to_the_specs(domain, task):
    env = _env(domain, task)
    obs_spec = env.observation_spec()
    ts = env.reset()
    assert ts.step_type == StepType.FIRST
    for action in _actions(env, 10):
        env.action_spec().validate(action)
        ts = env.step(action)
        assert set(ts.observation) == set(obs_spec)
        for name, spec in obs_spec.items():
            spec.validate(ts.observation[name])
        env.reward_spec().validate(np.asarray(ts.reward, dtype=float))
        assert 0.0 <= ts.discount <= 1.0
        if ts.last():
            break
    assert env.action_spec().shape == ({"holonomic": 3}.get(domain, 2),)


@pytest.mark.parametrize(("domain", "task"), ALL)
def test_same_seed_same_trajectory(domain, task):
    runs = []
    for _ in range(2):
        env = _env(domain, task, seed=7)
        env.reset()
        runs.append([env.step(a).observation["robot_state"].copy() for a in _actions(env, 15)])
    np.testing.assert_array_equal(np.array(runs[0]), np.array(runs[1]))


@pytest.mark.parametrize(("domain", "task"), ALL)
def test_initial_state_is_randomized(domain, task):
    starts = []
    for seed in range(3):
        obs = _env(domain, task, seed=seed).reset().observation
        starts.append(np.concatenate([obs["robot_state"], obs["goal_relative"]]))
    assert not np.allclose(starts[0], starts[1]) and not np.allclose(starts[1], starts[2])


@pytest.mark.parametrize(("domain", "task"), ALL)
def test_every_model_element_is_named(domain, task):
    model = _env(domain, task).physics.model.ptr
    assert_every_element_named(model)


@pytest.mark.parametrize(("domain", "task"), ALL)
def test_observations_do_not_share_memory_between_steps(domain, task):
    env = _env(domain, task)
    env.reset()
    a, b = _actions(env, 2)
    first = env.step(a).observation
    saved = {k: v.copy() for k, v in first.items()}
    second = env.step(b).observation
    for name in first:
        assert not np.shares_memory(first[name], second[name]), name
        np.testing.assert_array_equal(first[name], saved[name])


@pytest.mark.parametrize(("domain", "task"), ALL)
def test_reset_after_termination(domain, task):
    env = _env(domain, task, time_limit=1.0)
    ts = env.reset()
    steps = 0
    while not ts.last():
        ts = env.step(np.zeros(env.action_spec().shape))
        steps += 1
    assert steps <= 11
    ts = env.reset()
    assert ts.step_type == StepType.FIRST
    assert env.step(np.zeros(env.action_spec().shape)).step_type == StepType.MID


def test_collision_ends_the_episode_with_a_cost():
    env = _env("unicycle", "head_on")
    ts = env.reset()
    while not ts.last():
        ts = env.step(np.array([1.0, 0.0]))  # straight into the oncoming human
    assert ts.observation["collision"][0] == 1.0 and ts.discount == 0.0


def test_bad_action_is_a_clear_error():
    env = _env("unicycle", "crossing")
    env.reset()
    with pytest.raises(ValueError, match="action must be 2 finite numbers"):
        env.step(np.array([np.nan, 0.0]))


@pytest.mark.parametrize("domain", ["unicycle", "diff_drive"])
def test_render_offscreen_for_each_camera(domain):
    env = _env(domain, "crossing")
    env.reset()
    for camera in ("top", "chase"):
        frame = env.physics.render(height=60, width=80, camera_id=camera)
        assert frame.shape == (60, 80, 3) and frame.std() > 1.0
