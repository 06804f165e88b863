import numpy as np
import pytest

from sea_mujoco.control.baseline import baseline_control, wrap_angle
from sea_mujoco.robots.dynamics import unicycle_f, unicycle_g, unicycle_step


@pytest.mark.parametrize("seed", range(3))
def test_lyapunov_derivative_is_minus_2_kv_v_squared(seed):
    """Footnote 4: V = |R - G|^2 + v^2 has V_dot = -2 k_v v^2 under (43), for any heading."""
    rng = np.random.default_rng(seed)
    goal = rng.uniform(-5, 5, 2)
    for _ in range(50):
        x = np.array([*rng.uniform(-5, 5, 2), rng.uniform(-2, 2), rng.uniform(-4, 4)])
        u = baseline_control(x, goal, k_v=1.7, k_theta=2.0)
        x_dot = unicycle_f(x) + unicycle_g(x) @ u
        grad_V = np.array([2 * (x[0] - goal[0]), 2 * (x[1] - goal[1]), 2 * x[2], 0.0])
        assert grad_V @ x_dot == pytest.approx(-2 * 1.7 * x[2] ** 2, abs=1e-9)


@pytest.mark.parametrize(
    "start", [(-5, -5, 0, 0), (3, 4, 0, np.pi), (0, 0, 0, -2.5), (4, -3, 0, 1.0)]
)
def test_converges_to_the_goal_from_any_side(start):
    goal = np.array([0.0, 5.0])
    x = np.array(start, dtype=float)
    for _ in range(2000):
        u = np.clip(baseline_control(x, goal, 1.5, 2.0), [-2, -2], [2, 2])
        x = unicycle_step(x, u, 0.05)
    assert np.linalg.norm(x[:2] - goal) < 0.3 and abs(x[2]) < 0.1


def test_heading_command_turns_toward_the_goal_the_short_way():
    # goal straight behind-left: atan2 picks the goal's bearing, not its opposite
    u = baseline_control(np.array([0.0, 0.0, 0.0, 0.0]), np.array([-1.0, 0.1]), 1.0, 1.0)
    assert u[1] == pytest.approx(wrap_angle(np.arctan2(0.1, -1.0)))
    assert u[1] > 0
    assert wrap_angle(3 * np.pi) == pytest.approx(np.pi)
    assert wrap_angle(-np.pi / 2) == pytest.approx(-np.pi / 2)


def _rk4(f, x, dt):
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@pytest.mark.parametrize("seed", range(3))
def test_holonomic_baseline_is_eq43_per_axis(seed):
    """V = |p - G|^2 + |v|^2 has V_dot = -2 k_v |v|^2 under the holonomic baseline."""
    from sea_mujoco.control.baseline import holonomic_baseline
    from sea_mujoco.robots.dynamics import holonomic_f, holonomic_g

    rng = np.random.default_rng(seed)
    goal = rng.uniform(-5, 5, 2)
    for _ in range(50):
        x = np.array([*rng.uniform(-5, 5, 2), *rng.uniform(-2, 2, 2), rng.uniform(-4, 4)])
        x_dot = holonomic_f(x) + holonomic_g(x) @ holonomic_baseline(x, goal, 1.7, 2.0)
        grad_V = np.array([*(2 * (x[:2] - goal)), *(2 * x[2:4]), 0.0])
        assert grad_V @ x_dot == pytest.approx(-2 * 1.7 * (x[2:4] @ x[2:4]), abs=1e-9)


@pytest.mark.parametrize("start", [(-5, -5, 0, 0, 0), (3, 4, 0, np.pi, 0), (4, -3, 0, 1.0, 0)])
def test_bicycle_baseline_reaches_the_goal_within_its_steering_limits(start):
    from sea_mujoco.control.baseline import bicycle_baseline
    from sea_mujoco.robots.dynamics import bicycle_f, bicycle_g

    goal, L, steer_max = np.array([0.0, 5.0]), 0.4, 0.5
    x = np.array(start, dtype=float)
    for _ in range(3000):
        u = np.clip(bicycle_baseline(x, goal, 1.5, 2.0, L, steer_max), [-1, -2], [1, 2])
        u[1] = np.clip(u[1], (-steer_max - x[4]) / 0.05, (steer_max - x[4]) / 0.05)
        x = _rk4(lambda z, u=u: bicycle_f(z, L) + bicycle_g(z) @ u, x, 0.05)
        assert abs(x[4]) <= steer_max + 1e-9
    # a turning radius of L / tan(steer_max) = 0.73 m: (43-44) park it within 0.35 m
    # (measured 0.32 m from the first start); a smaller side offset needs a manoeuvre
    assert np.linalg.norm(x[:2] - goal) < 0.35 and abs(x[2]) < 0.1
