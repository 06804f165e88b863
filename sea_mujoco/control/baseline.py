"""The baseline control law (43-44): drives the vehicle to its goal, ignoring humans.

Choice (DESIGN.md leaves it open): the paper's arctan((R_y - G_y)/(R_x - G_x)) is
the bearing of the goal only modulo pi, so a vehicle on the wrong side would
point away from the goal and reverse. We use atan2(G_y - R_y, G_x - R_x), the
bearing of the goal, and wrap the heading error to (-pi, pi]. The speed law (43)
is unchanged, so the Lyapunov function V = |R - G|^2 + v^2 still has
V_dot = -2 k_v v^2 <= 0 before saturation (footnote 4). Within `goal_radius`
of the goal the heading is held (theta_dot = 0): there the bearing of the goal
is dominated by noise and turning to it would spin the vehicle in place.
"""

from __future__ import annotations

import numpy as np


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Wrap an angle (rad) to (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def baseline_control(
    x_r: np.ndarray, goal: np.ndarray, k_v: float, k_theta: float, goal_radius: float = 0.25
) -> np.ndarray:
    """u_ref = [v_dot, theta_dot] of (43-44) for robot state [x, y, v, theta] and goal [G_x, G_y].

    Returns:
        [m/s^2, rad/s], not saturated (the QP applies the bounds).
    """
    dx, dy = x_r[0] - goal[0], x_r[1] - goal[1]
    c, s = np.cos(x_r[3]), np.sin(x_r[3])
    v_dot = -(dx * c + dy * s) - k_v * x_r[2]  # (43)
    if np.hypot(dx, dy) < goal_radius:
        return np.array([v_dot, 0.0])
    bearing = np.arctan2(-dy, -dx)
    theta_dot = k_theta * wrap_angle(bearing - x_r[3])  # (44), with atan2
    return np.array([v_dot, theta_dot])
