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


def holonomic_baseline(x_r: np.ndarray, goal: np.ndarray, k_v: float, k_theta: float) -> np.ndarray:
    """u_ref = [ax, ay, psi_dot] for x = [x, y, vx, vy, psi]: (43) per planar axis.

    a = -(p - G) - k_v v (43 on each axis: V = |p - G|^2 + |v|^2 has V_dot =
    -2 k_v |v|^2 <= 0); the yaw turns to face the goal by (44) and is held within
    0.25 m of it.
    """
    dp = x_r[:2] - goal
    a = -dp - k_v * x_r[2:4]
    if np.hypot(*dp) < 0.25:
        return np.array([a[0], a[1], 0.0])
    bearing = np.arctan2(-dp[1], -dp[0])
    return np.array([a[0], a[1], k_theta * wrap_angle(bearing - x_r[4])])


def bicycle_baseline(
    x_r: np.ndarray,
    goal: np.ndarray,
    k_v: float,
    k_theta: float,
    wheelbase: float,
    steer_max: float,
) -> np.ndarray:
    """u_ref = [v_dot, delta_dot] for x = [x, y, v, theta, delta].

    v_dot is (43). The heading rate (44) becomes a steering angle
    delta* = atan(theta_dot* L / |v|) (sign of v; full lock when nearly at rest),
    clipped to steer_max, which the steering reaches at rate k_theta (delta* - delta).
    """
    u = baseline_control(x_r[:4], goal, k_v, k_theta)
    v = x_r[2]
    speed = max(abs(v), 0.1)
    target = np.arctan(u[1] * wheelbase / speed) * (1.0 if v >= 0 else -1.0)
    target = float(np.clip(target, -steer_max, steer_max))
    return np.array([u[0], 2.0 * k_theta * (target - x_r[4])])


def generic_baseline(robot, x_r: np.ndarray, goal: np.ndarray, k_v: float, k_theta: float):
    """u_ref for a generic robot (x = [x, y, vx, vy, psi]): the least-squares u whose
    f + g u is closest to (43) per planar axis and (44) on the yaw.

    Returns the robot's u, not saturated.
    """
    dp = x_r[:2] - goal
    accel = -dp - k_v * x_r[2:4]
    bearing = np.arctan2(-dp[1], -dp[0])
    yaw_rate = 0.0 if np.hypot(*dp) < 0.25 else k_theta * wrap_angle(bearing - x_r[4])
    f, g = robot.f(x_r), robot.g(x_r)
    target = np.array([accel[0] - f[2], accel[1] - f[3], yaw_rate - f[4]])
    return np.linalg.lstsq(g[2:5], target, rcond=None)[0]


def robot_baseline(robot, x_r: np.ndarray, goal: np.ndarray, k_v: float, k_theta: float):
    """The baseline of the robot's kinematic class (`robot.kind`; the paper's law for
    unicycle and diff_drive, and for a robot that names no kind)."""
    kind = getattr(robot, "kind", "unicycle")
    goal = np.asarray(goal, dtype=float)
    if kind == "holonomic":
        return holonomic_baseline(x_r, goal, k_v, k_theta)
    if kind == "bicycle":
        return bicycle_baseline(x_r, goal, k_v, k_theta, robot.wheelbase, robot.steer_max)
    if kind == "generic":
        return generic_baseline(robot, x_r, goal, k_v, k_theta)
    return baseline_control(x_r, goal, k_v, k_theta)
