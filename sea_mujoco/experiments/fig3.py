"""Fig. 3 of the paper: the MSEE propagation algorithm on a first-order system.

x(k+1) = A(k) x(k) + B u(k) + w(k), w ~ N(0, W), W = 0.005^2, lambda = 0.98.
A(k) is constant (0.5) for the first half and varies as 0.5 + 0.1 sin(.) in the
second, so that the MSEE can be compared where A is still and where it moves.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sea_mujoco.control.belief import HumanBelief


class Fig3Result(NamedTuple):
    """Per-step arrays of the Fig. 3 simulation (index k = 0..steps)."""

    A: np.ndarray  # true A(k)
    B: float  # true constant B
    A_hat: np.ndarray  # estimate after the update at k
    B_hat: np.ndarray
    error: np.ndarray  # one-step prediction error x(k) - x_hat(k|k-1); NaN at k = 0
    sigma: np.ndarray  # sqrt(X(k|k-1)); NaN at k = 0

    def coverage(self, start: int = 1) -> float:
        """Fraction of the errors from `start` on that lie within +-3 sigma."""
        e, s = self.error[start:], self.sigma[start:]
        return float(np.mean(np.abs(e) <= 3.0 * s))


def true_A(steps: int) -> np.ndarray:  # noqa: N802 - the paper's name
    """A(k): 0.5 for k < steps/2, then 0.5 + 0.1 sin(2 pi (k - steps/2) / (steps/2))."""
    k = np.arange(steps + 1)
    half = steps // 2
    return 0.5 + 0.1 * np.sin(2.0 * np.pi * np.maximum(k - half, 0) / half)


def simulate_fig3(
    seed: int = 0,
    steps: int = 1000,
    B: float = 0.5,  # noqa: N803
    noise_std: float = 0.005,
    forgetting: float = 0.98,
    dtheta: float = 1e-3,
    dtheta_tracking: float = 0.9,
) -> Fig3Result:
    """Run the first-order system of Fig. 3 and the RLS-PAA + MSEE belief on it.

    The input is a persistently exciting two-tone signal plus seeded noise.
    Returns a `Fig3Result` (dimensionless units).
    """
    rng = np.random.default_rng(seed)
    A = true_A(steps)
    k = np.arange(steps + 1)
    u = (
        np.sin(2 * np.pi * k / 25)
        + 0.5 * np.sin(2 * np.pi * k / 7.3)
        + 0.3 * rng.normal(size=k.size)
    )
    x = np.zeros(steps + 1)
    for i in range(steps):
        x[i + 1] = A[i] * x[i] + B * u[i] + rng.normal(0.0, noise_std)
    belief = HumanBelief(
        C0=np.zeros((1, 2)),
        W=np.array([[noise_std**2]]),
        forgetting=forgetting,
        gain0=1.0,
        theta_mse0=1.0,
        dtheta=dtheta,
        dtheta_tracking=dtheta_tracking,
    )
    A_hat, B_hat = np.empty(steps + 1), np.empty(steps + 1)
    error, sigma = np.full(steps + 1, np.nan), np.full(steps + 1, np.nan)
    for i in range(steps + 1):
        if belief.prediction is not None:
            sigma[i] = np.sqrt(belief.prediction.cov[0, 0])
        step = belief.update(x[i : i + 1], u[i : i + 1])
        error[i] = step.error[0]
        A_hat[i], B_hat[i] = belief.A[0, 0], belief.B[0, 0]
    return Fig3Result(A, B, A_hat, B_hat, error, sigma)
