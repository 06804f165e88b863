"""Per-episode safety and feasibility metrics, shared by every loop.

The definitions (units: m, s, m/s):

- `active_steps`: control steps on which at least one safety row was active
  (phi >= 0 for a known human).
- `feasible_fraction`: of those, the fraction whose QP was feasible, i.e. the
  answer satisfied every row (the filter was a projection, not the
  least-violation fallback); 1.0 when no step was active.
- `collision_events`: contacts counted as events: a maximal run of consecutive
  steps in contact with any human is one event.
- `at_fault_collision_events`: events at whose first step the robot moved
  toward the human it touched faster than `AT_FAULT_SPEED`: its velocity
  projected on the unit vector from the robot to that human. A robot standing
  still, backing off or moving sideways when hit is not at fault.
- `reached_goal`: the robot came within `GOAL_TOLERANCE` of its goal;
  `time_to_goal`: the first time it did (s), None when it did not.
- `min_distance`: the smallest true robot-human distance (m).

JSON written by the package holds null, never NaN (`json_safe`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

#: Distance (m) to the goal at which the robot has reached it.
GOAL_TOLERANCE = 0.3
#: Robot speed toward the human (m/s) above which a collision is the robot's fault.
AT_FAULT_SPEED = 0.1


def toward_speed(x_r: np.ndarray, human_xy: np.ndarray) -> float:
    """The speed (m/s) at which a robot [x, y, v, theta] moves toward a human at human_xy."""
    dx, dy = human_xy[0] - x_r[0], human_xy[1] - x_r[1]
    d = math.hypot(dx, dy)
    if d == 0.0:
        return abs(float(x_r[2]))
    return float(x_r[2] * (math.cos(x_r[3]) * dx + math.sin(x_r[3]) * dy) / d)


def collision_events(contact: np.ndarray, robot: np.ndarray, humans: np.ndarray) -> tuple[int, int]:
    """(collision_events, at_fault_collision_events) of one episode.

    Args:
        contact: (T, K) bool, robot in contact with human j during step k.
        robot: (T, 4) robot states [x, y, v, theta] at the steps.
        humans: (T, K, >=2) human positions at the steps.
    """
    contact = np.asarray(contact, dtype=bool).reshape(len(robot), -1)
    any_contact = contact.any(axis=1)
    onsets = np.nonzero(any_contact & ~np.r_[False, any_contact[:-1]])[0]
    at_fault = 0
    for k in onsets:
        speeds = [toward_speed(robot[k], humans[k, j, :2]) for j in np.nonzero(contact[k])[0]]
        at_fault += int(max(speeds) > AT_FAULT_SPEED)
    return int(onsets.size), at_fault


def feasibility(active: np.ndarray, feasible: np.ndarray) -> tuple[int, float]:
    """(active_steps, feasible_fraction) from per-step flags (see the module docstring)."""
    active = np.asarray(active, dtype=bool)
    if active.ndim > 1:
        active = active.any(axis=1)
    n = int(active.sum())
    return n, float(np.asarray(feasible, dtype=bool)[active].mean()) if n else 1.0


def pooled_feasible_fraction(episodes: Iterable[Mapping[str, Any]]) -> float:
    """Feasible active steps / active steps over episodes' metrics (1.0 when none is active)."""
    episodes = list(episodes)
    active = sum(e["active_steps"] for e in episodes)
    feasible = sum(e["feasible_fraction"] * e["active_steps"] for e in episodes)
    return feasible / active if active else 1.0


def goal_reached(robot_xy: np.ndarray, goal: np.ndarray, ts: float) -> tuple[bool, float | None]:
    """(reached_goal, time_to_goal in s or None) from the robot positions at each step."""
    dist = np.linalg.norm(np.asarray(robot_xy)[:, :2] - np.asarray(goal)[:2], axis=1)
    hits = np.nonzero(dist < GOAL_TOLERANCE)[0]
    return (True, float(hits[0] * ts)) if hits.size else (False, None)


def json_safe(value: Any) -> Any:
    """`value` with NaN and infinities replaced by None and numpy scalars by Python ones."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
