"""The paper's vehicle (42) as numpy: x_R = [R_x, R_y, v_R, theta_R], u = [v_dot, theta_dot].

x_dot = f(x) + g(x) u with f = [v cos theta, v sin theta, 0, 0] and g = B (42).
World frame, SI units.
"""

from __future__ import annotations

import numpy as np

#: B of (42): u = [v_dot, theta_dot] enters the speed and the heading.
B_UNICYCLE = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])


def unicycle_f(x: np.ndarray) -> np.ndarray:
    """Drift f*_Rx(x_R) of (42), shape (4,)."""
    return np.array([x[2] * np.cos(x[3]), x[2] * np.sin(x[3]), 0.0, 0.0])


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
