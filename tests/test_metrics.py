"""The per-episode safety metrics: events, fault, feasibility, goals and valid JSON."""

import json

import numpy as np

from sea_mujoco.experiments.metrics import (
    collision_events,
    feasibility,
    goal_reached,
    json_safe,
    pooled_feasible_fraction,
    toward_speed,
)


def _episode(contact_steps, robot_v, T=10):
    contact = np.zeros((T, 1), dtype=bool)
    contact[list(contact_steps), 0] = True
    robot = np.zeros((T, 4))
    robot[:, 2] = robot_v  # heading +x
    humans = np.tile([[1.0, 0.0]], (T, 1, 1))  # straight ahead
    return contact, robot, humans


def test_a_run_of_contact_steps_is_one_event():
    assert collision_events(*_episode([2, 3, 4], 1.0))[0] == 1
    assert collision_events(*_episode([2, 3, 6, 7, 9], 1.0))[0] == 3
    assert collision_events(*_episode([], 1.0)) == (0, 0)


def test_at_fault_means_moving_toward_the_human():
    assert collision_events(*_episode([3], 0.5)) == (1, 1)  # driving into it
    assert collision_events(*_episode([3], 0.0)) == (1, 0)  # standing still, hit
    assert collision_events(*_episode([3], -0.5)) == (1, 0)  # backing away
    assert collision_events(*_episode([3], 0.05)) == (1, 0)  # creeping below 0.1 m/s
    side = toward_speed(np.array([0.0, 0.0, 1.0, 0.0]), np.array([0.0, 1.0]))
    assert abs(side) < 1e-12  # moving past, not toward


def test_feasible_fraction_counts_active_steps_only():
    active = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [0, 0]], dtype=bool)
    feasible = np.array([False, True, False, True, False])
    assert feasibility(active, feasible) == (3, 2 / 3)
    assert feasibility(np.zeros((4, 2), bool), np.zeros(4, bool)) == (0, 1.0)
    episodes = [
        {"active_steps": 3, "feasible_fraction": 2 / 3},
        {"active_steps": 1, "feasible_fraction": 1.0},
    ]
    assert pooled_feasible_fraction(episodes) == 0.75
    assert pooled_feasible_fraction([{"active_steps": 0, "feasible_fraction": 1.0}]) == 1.0


def test_goal_and_valid_json():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [1.9, 0.0], [2.0, 0.0]])
    assert goal_reached(xy, np.array([2.0, 0.0]), 0.1) == (True, 0.2)
    assert goal_reached(xy, np.array([9.0, 0.0]), 0.1) == (False, None)
    text = json.dumps(
        json_safe({"a": float("nan"), "b": [np.float64(1.5), np.inf], "c": np.bool_(True)})
    )
    assert json.loads(text) == {"a": None, "b": [1.5, None], "c": True}
