"""The paper's vehicle (42) as numpy: x_R = [R_x, R_y, v_R, theta_R], u = [v_dot, theta_dot].

x_dot = f(x) + g(x) u with f = [v cos theta, v sin theta, 0, 0] and g = B (42).
World frame, SI units.
"""

from __future__ import annotations

import math

import numpy as np

#: B of (42): u = [v_dot, theta_dot] enters the speed and the heading.
B_UNICYCLE = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])


def unicycle_f(x: np.ndarray) -> np.ndarray:
    """Drift f*_Rx(x_R) of (42): shape (4,) for one state, (N, 4) for N states."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:  # one state: the cheap path of the controller step
        v, th = float(x[2]), float(x[3])
        return np.array([v * math.cos(th), v * math.sin(th), 0.0, 0.0])
    v, th = x[..., 2], x[..., 3]
    zero = np.zeros_like(v)
    return np.stack([v * np.cos(th), v * np.sin(th), zero, zero], axis=-1)


def unicycle_g(x: np.ndarray) -> np.ndarray:
    """Input matrix B of (42), shape (4, 2); constant in x."""
    return B_UNICYCLE


def unicycle_step(x: np.ndarray, u: np.ndarray, dt: float, substeps: int = 4) -> np.ndarray:
    """Integrate (42) over dt with u held constant (RK4 with `substeps` steps)."""
    h = dt / substeps
    x = np.asarray(x, dtype=float).copy()
    gu = B_UNICYCLE @ np.asarray(u, dtype=float)

    def rhs(z: np.ndarray) -> np.ndarray:
        return unicycle_f(z) + gu

    for _ in range(substeps):
        k1 = rhs(x)
        k2 = rhs(x + 0.5 * h * k1)
        k3 = rhs(x + 0.5 * h * k2)
        k4 = rhs(x + h * k3)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def unicycle_reference(
    x: np.ndarray, lookahead: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The look-ahead reference point of the unicycle and its Jacobians, for N states.

    p_ref = [x, y] + l e_theta is `lookahead` metres ahead of the base; its
    drift velocity is v_ref = J_p f = v e_theta (the heading rate is an input).

    Args:
        x: (N, 4) states [x, y, v, theta].
    Returns:
        p_ref (N, 2) m, v_ref (N, 2) m/s, J_p = dp_ref/dx (N, 2, 4) and
        J_v = dv_ref/dx (N, 2, 4).
    """
    x = np.atleast_2d(x)
    if x.shape[0] == 1:  # one state: the controller's step, in floats
        c, s, v = math.cos(x[0, 3]), math.sin(x[0, 3]), float(x[0, 2])
        p_ref = np.array([[x[0, 0] + lookahead * c, x[0, 1] + lookahead * s]])
        J_p = np.array([[[1.0, 0.0, 0.0, -lookahead * s], [0.0, 1.0, 0.0, lookahead * c]]])
        J_v = np.array([[[0.0, 0.0, c, -v * s], [0.0, 0.0, s, v * c]]])
        return p_ref, np.array([[v * c, v * s]]), J_p, J_v
    c, s, v = np.cos(x[:, 3]), np.sin(x[:, 3]), x[:, 2]
    N = x.shape[0]
    p_ref = x[:, :2] + lookahead * np.column_stack([c, s])
    v_ref = v[:, None] * np.column_stack([c, s])
    J_p = np.zeros((N, 2, 4))
    J_p[:, 0, 0] = J_p[:, 1, 1] = 1.0
    J_p[:, 0, 3], J_p[:, 1, 3] = -lookahead * s, lookahead * c
    J_v = np.zeros((N, 2, 4))
    J_v[:, 0, 2], J_v[:, 1, 2] = c, s
    J_v[:, 0, 3], J_v[:, 1, 3] = -v * s, v * c
    return p_ref, v_ref, J_p, J_v
