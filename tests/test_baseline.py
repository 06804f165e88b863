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
