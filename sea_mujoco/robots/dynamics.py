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


def _rows(x: np.ndarray) -> np.ndarray:
    return np.atleast_2d(np.asarray(x, dtype=float))


def _shaped(x: np.ndarray, out: np.ndarray) -> np.ndarray:
    """out for N states, or its single row when x was one state."""
    return out[0] if np.asarray(x).ndim == 1 else out


#: Holonomic base: x = [x, y, vx, vy, psi] (world-frame velocity, yaw psi),
#: u = [ax, ay, psi_dot] (world-frame planar acceleration, yaw rate).
B_HOLONOMIC = np.array(
    [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
)


def holonomic_f(x: np.ndarray) -> np.ndarray:
    """Drift of the holonomic base: [vx, vy, 0, 0, 0]; (5,) or (N, 5)."""
    X = _rows(x)
    out = np.zeros_like(X)
    out[:, :2] = X[:, 2:4]
    return _shaped(x, out)


def holonomic_g(x: np.ndarray) -> np.ndarray:
    """Input matrix of the holonomic base, (5, 3); constant in x."""
    return B_HOLONOMIC


def holonomic_reference(
    x: np.ndarray, lookahead: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The holonomic base's reference point: the base itself (it has authority in every
    planar direction, so no look-ahead is needed; `lookahead` is ignored).

    Returns p_ref (N, 2), v_ref (N, 2), J_p (N, 2, 5), J_v (N, 2, 5) as in `unicycle_reference`.
    """
    X = _rows(x)
    N = X.shape[0]
    J_p = np.zeros((N, 2, 5))
    J_p[:, 0, 0] = J_p[:, 1, 1] = 1.0
    J_v = np.zeros((N, 2, 5))
    J_v[:, 0, 2] = J_v[:, 1, 3] = 1.0
    return X[:, :2].copy(), X[:, 2:4].copy(), J_p, J_v


#: Bicycle (kinematic single-track) model: x = [x, y, v, theta, delta] at the rear
#: axle, u = [v_dot, delta_dot]; theta_dot = v tan(delta) / L.
B_BICYCLE = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])


def bicycle_f(x: np.ndarray, wheelbase: float) -> np.ndarray:
    """Drift [v cos theta, v sin theta, 0, v tan(delta) / L, 0]; (5,) or (N, 5)."""
    X = _rows(x)
    v, th, de = X[:, 2], X[:, 3], X[:, 4]
    out = np.zeros_like(X)
    out[:, 0], out[:, 1] = v * np.cos(th), v * np.sin(th)
    out[:, 3] = v * np.tan(de) / wheelbase
    return _shaped(x, out)


def bicycle_g(x: np.ndarray) -> np.ndarray:
    """Input matrix of the bicycle model, (5, 2); constant in x."""
    return B_BICYCLE


def bicycle_reference(
    x: np.ndarray, lookahead: float, wheelbase: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The look-ahead point l ahead of the rear axle and its Jacobians, for N states.

    p_ref = [x, y] + l e_theta; v_ref = J_p f = v e_theta + l (v tan(delta) / L) e_perp.
    Returns p_ref (N, 2), v_ref (N, 2), J_p (N, 2, 5), J_v (N, 2, 5).
    """
    X = _rows(x)
    N = X.shape[0]
    v, th, de = X[:, 2], X[:, 3], X[:, 4]
    c, s = np.cos(th), np.sin(th)
    e, perp = np.column_stack([c, s]), np.column_stack([-s, c])
    rate = v * np.tan(de) / wheelbase  # theta_dot
    p_ref = X[:, :2] + lookahead * e
    v_ref = v[:, None] * e + (lookahead * rate)[:, None] * perp
    J_p = np.zeros((N, 2, 5))
    J_p[:, 0, 0] = J_p[:, 1, 1] = 1.0
    J_p[:, :, 3] = lookahead * perp
    J_v = np.zeros((N, 2, 5))
    J_v[:, :, 2] = e + (lookahead * np.tan(de) / wheelbase)[:, None] * perp
    J_v[:, :, 3] = v[:, None] * perp - (lookahead * rate)[:, None] * e
    J_v[:, :, 4] = (lookahead * v / (wheelbase * np.cos(de) ** 2))[:, None] * perp
    return p_ref, v_ref, J_p, J_v


def bicycle_lateral_limits(
    v: np.ndarray,
    delta: np.ndarray,
    lateral_max: float,
    wheelbase: float,
    v_max: float,
    steer_max: float,
    dv: float,
    ddelta: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(v_lim, delta_lim) that keep the lateral acceleration v^2 tan|delta| / L under
    `lateral_max` (m/s^2) from one period to the next.

    delta_lim = atan(A L / (|v| + dv)^2) at the fastest speed the next period can reach
    (dv = a_max T_s), and v_lim = sqrt(A L / tan(|delta| - ddelta)) at the least steering
    it can reach (ddelta = steer_rate_max T_s); each capped at v_max, steer_max (m/s,
    rad). A state with v^2 tan|delta| <= A L stays so under |delta'| <= delta_lim: the
    speed after the period is at most |v| + dv. Shaped as v and delta (scalars for one
    state).
    """
    AL = lateral_max * wheelbase  # noqa: N806
    fast = np.abs(v) + dv
    delta_lim = np.minimum(steer_max, np.arctan(AL / np.maximum(fast * fast, 1e-12)))
    least = np.tan(np.maximum(np.abs(delta) - ddelta, 0.0))
    v_lim = np.minimum(v_max, np.sqrt(AL / np.maximum(least, 1e-12)))
    return v_lim, delta_lim
