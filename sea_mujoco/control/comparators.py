"""Comparators: the safe controllers that BIS compares SSA with, behind one interface.

Each comparator has the interface of `controller.SafetyController`: `step(x_r, robot,
y_h, u_ref) -> ControlStep` and `reset()`. It learns and predicts each human with the
same belief (RLS-PAA + MSEE, run by an inner SafetyController with algorithm "none",
so its logs carry the same predictions and errors), and differs only in the law that
turns the reference u_ref into u. `make_controller` builds any algorithm of
`config.ALGORITHMS`; `COMPARATORS` is the registry of the four below.

All four act on the robot's base point and its control-affine model x_dot = f + g u
(2), with the human rates x_hat_dot of (9) (the belief's prediction, its acceleration
saturated at `human_accel_max` and zero until learnt for `accel_after`, as for SSA).
With phi_dot = L u + b, L = dphi/dx_R g and b = dphi/dx_R f + dphi/dx_H x_hat_dot:

- "pf", potential field (Khatib's FIRAS): U_j = eta/2 (1/d_j - 1/d_0)^2 for d_j < d_0
  (0 beyond); the force F = -sum_j grad_p U_j acts on the base's velocity through the
  transpose of the input map, u = clip(u_ref + (J_v g)^T F), J_v = d(v e_theta)/dx_R.
- "sm", sliding mode: sliding variable s = max_j phi_j with the paper's index
  phi = D* - d^2 - k_phi d_dot (Sec. VI-B, D* with SSA's margins); where s > 0 the
  reaching law s_dot = -kappa min(1, s / epsilon) is imposed with the least Q-norm
  change of u_ref (the equivalent control plus the switching term), then saturated.
- "zbf", zeroing barrier function (BIS): h_j = d_j + t d_dot_j - d_min >= 0 is the safe
  set; written phi_j = -h_j, every row phi_dot_j <= -gamma phi_j holds at all times
  (h_dot >= -gamma h), projected by the QP (16).
- "sss", safe sublevel set (BIS's SublevelSafeSet): the paper's index with the
  sublevel condition phi_dot_j <= -gamma phi_j at all times, by the QP (16), where SSA
  asks phi_dot <= -eta_R - lambda only when phi >= 0. It applies where the index has
  authority (L != 0): at rest with a human abeam L = 0 and the row is infeasible,
  flagged as such, the weakness of the paper's index that `approach` removes.

`config.Config.index` does not apply here: each comparator uses its own index above.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from sea_mujoco.config import ALGORITHMS, COMPARATOR_ALGORITHMS, Config
from sea_mujoco.control.controller import ControlAffine, ControlStep, SafetyController
from sea_mujoco.control.qp import INFEASIBLE, SOLVED, SafeSetQP
from sea_mujoco.control.safety import (
    INACTIVE_S,
    SafeSet,
    _rates,
    _stand_in_unknown,
    relative_distance,
    safety_gradients,
)
from sea_mujoco.errors import ConfigError

#: |L|^2 below this counts as no authority over phi_dot (sliding mode).
_NO_AUTHORITY = 1e-12
#: Slack (in phi_dot units) within which the sliding law counts as met after saturation.
_LAW_TOL = 1e-9


class Controller(Protocol):
    """What every loop needs of a safety controller."""

    def step(
        self, x_r: np.ndarray, robot: ControlAffine, y_h: np.ndarray, u_ref: np.ndarray
    ) -> ControlStep: ...

    def reset(self) -> None: ...


# --- the defining equations, as pure functions ---------------------------------------------


def repulsive_potential(p_r: np.ndarray, p_h: np.ndarray, gain: float, d0: float) -> np.ndarray:
    """FIRAS potential U_j = gain/2 (1/d_j - 1/d0)^2 for d_j < d0, else 0 (m^2/s^2).

    Args:
        p_r: robot position (2,), m; p_h: human positions (K, 2), m.
        gain: eta, m^3/s^2; d0: the distance of influence, m.
    """
    d = np.linalg.norm(np.asarray(p_r)[None, :2] - np.asarray(p_h)[:, :2], axis=1)
    return np.where(d < d0, 0.5 * gain * (1.0 / d - 1.0 / d0) ** 2, 0.0)


def repulsive_force(p_r: np.ndarray, p_h: np.ndarray, gain: float, d0: float) -> np.ndarray:
    """F = -grad_{p_r} sum_j U_j (m/s^2), shape (2,).

    Each term is gain (1/d - 1/d0) / d^2 along (p_r - p_h) / d, away from the human.
    """
    dp = np.asarray(p_r)[None, :2] - np.asarray(p_h)[:, :2]
    d = np.linalg.norm(dp, axis=1)
    near = d < d0
    mag = np.where(near, gain * (1.0 / d - 1.0 / d0) / d**2, 0.0)
    return (mag[:, None] * dp / np.where(near, d, 1.0)[:, None]).sum(axis=0)


def zbf_index(
    x_r: np.ndarray, x_h: np.ndarray, d_min: float, horizon: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """phi = d_min - d - t d_dot (m) = -h of the ZBF, and its gradients.

    Returns:
        phi (K,), dphi/dx_R (K, 4), dphi/dx_H (K, 4). From the paper index's analytic
        gradients, linear in k_phi: grad(k) = -2 d grad d - k grad d_dot.
    """
    d, d_dot = relative_distance(x_r, x_h)
    g0_r, g0_h = safety_gradients(x_r, x_h, 0.0)  # -2 d grad d
    gt_r, gt_h = safety_gradients(x_r, x_h, horizon)  # -2 d grad d - t grad d_dot
    w = ((2.0 * d - 1.0) / (2.0 * d))[:, None]  # -grad d - t grad d_dot = grad(t) - w grad(0)
    return d_min - d - horizon * d_dot, gt_r - w * g0_r, gt_h - w * g0_h


def paper_index(
    x_r: np.ndarray, x_h: np.ndarray, cfg: Config
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's phi = D* - d^2 - k_phi d_dot (m^2), D* = d_min^2 + (eta_R + lambda_SSA) T_s.

    Returns:
        phi (K,), dphi/dx_R (K, 4), dphi/dx_H (K, 4).
    """
    d, d_dot = relative_distance(x_r, x_h)
    grad_r, grad_h = safety_gradients(x_r, x_h, cfg.k_phi)
    d_star = cfg.d_min**2 + (cfg.eta_r + cfg.lambda_ssa) * cfg.ts
    return d_star - d * d - cfg.k_phi * d_dot, grad_r, grad_h


def rate_terms(
    grad_r: np.ndarray, grad_h: np.ndarray, f: np.ndarray, g: np.ndarray, x_h_dot: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(L, b) with phi_dot = L u + b (7-8).

    L = dphi/dx_R g, shape (K, m); b = dphi/dx_R f + dphi/dx_H x_H_dot, shape (K,).
    """
    return grad_r @ g, grad_r @ f + np.einsum("kj,kj->k", grad_h, x_h_dot)


def sliding_control(
    u_ref: np.ndarray,
    s: float,
    L: np.ndarray,  # noqa: N803
    b: float,
    rate: float,
    layer: float,
    Q: np.ndarray,  # noqa: N803
) -> tuple[np.ndarray, float]:
    """The least Q-norm change of u_ref that gives s_dot = L u + b = -rate min(1, s/layer).

    Returns:
        (u, target s_dot); u = u_ref where s <= 0 or L = 0 (no authority). Unsaturated.
    """
    if s <= 0.0:
        return u_ref.copy(), 0.0
    target = -rate * min(1.0, s / layer)
    QiL = np.linalg.solve(Q, L)  # noqa: N806
    den = float(L @ QiL)
    if den < _NO_AUTHORITY:
        return u_ref.copy(), target
    return u_ref + QiL * (target - b - float(L @ u_ref)) / den, target


# --- the controllers -------------------------------------------------------------------------


class _Comparator:
    """The part every comparator shares: the belief, the human rates, the ControlStep."""

    algorithm: str

    def __init__(
        self,
        cfg: Config,
        n_humans: int,
        human_goals: Sequence[Sequence[float]] | np.ndarray | None = None,
    ) -> None:
        self._belief = SafetyController(cfg, n_humans, "none", human_goals)
        self.cfg, self.n_humans = cfg, self._belief.n_humans
        self.reset()

    @property
    def beliefs(self):
        """The `BeliefBank` of the humans."""
        return self._belief.beliefs

    def reset(self) -> None:
        """Forget everything learnt: a new episode."""
        self._belief.reset()
        self._age = np.zeros(self.n_humans, dtype=int)  # updates learnt since the prior
        self._unseen = np.zeros(self.n_humans, dtype=int)

    def step(
        self, x_r: np.ndarray, robot: ControlAffine, y_h: np.ndarray, u_ref: np.ndarray
    ) -> ControlStep:
        """One control step (see `SafetyController.step`: same arguments, checks and result)."""
        base = self._belief.step(x_r, robot, y_h, u_ref)  # checks, learns; u = clip(u_ref)
        cfg = self.cfg
        seen = np.isfinite(np.asarray(y_h, dtype=float).sum(axis=1))
        self._unseen = np.where(seen, 0, self._unseen + 1)
        self._age = np.where(self._unseen > round(cfg.forget_after / cfg.ts), 0, self._age)
        self._age += base.accepted
        x_r = np.asarray(x_r, dtype=float)
        known, x_h, x_pred, _ = _stand_in_unknown(x_r, base.x_post, base.x_pred, base.X_pred)
        rates = _rates(x_h, x_pred, cfg, self._age * cfg.ts > cfg.accel_after)  # (9)
        with np.errstate(divide="ignore", invalid="ignore"):  # d = 0 is handled below
            u, status, violation, rows, fallback = self._control(
                x_r, robot, x_h, rates, known, base.u
            )
        if not np.all(np.isfinite(u)) or np.any(known & np.isnan(rows.phi)):
            # a human at the robot's very point (d = 0): the indices are undefined; brake
            u, status, violation = -np.sign(x_r[2]) * np.array([cfg.a_max, 0.0]), INFEASIBLE, np.inf
        u = np.clip(u, cfg.u_min, cfg.u_max)
        return base._replace(
            u=u,
            status=status,
            violation=violation,
            intervention=float(np.linalg.norm(u - base.u)),
            safe_set=rows,
            fallback=fallback,
        )

    def _control(self, x_r, robot, x_h, rates, known, u_box):  # pragma: no cover - abstract
        """(u, status, violation, rows, fallback) from the base state, the humans
        x_hat(k|k) (unknown ones stood in far away), their rates, and clip(u_ref)."""
        raise NotImplementedError

    def _rows(self, phi, L, S, margin, d_star, known, active):  # noqa: N803
        """A SafeSet of the comparator's own rows; unknown humans are 0 u <= INACTIVE_S,
        and so is a row left undefined (not finite) by a human at the robot's point."""
        on = active & known & np.isfinite(S) & np.isfinite(L).all(axis=1)
        return SafeSet(
            np.where(on[:, None], L, 0.0),
            np.where(on, S, INACTIVE_S),
            np.where(known, phi, -np.inf),
            np.where(known, margin, np.nan),
            np.where(known, d_star, np.nan),
            on,
        )


class PotentialField(_Comparator):
    """Khatib's repulsive potential field on top of u_ref (see the module docstring)."""

    algorithm = "pf"

    def _control(self, x_r, robot, x_h, rates, known, u_box):
        cfg = self.cfg
        force = repulsive_force(x_r[:2], x_h[known, :2], cfg.pf_gain, cfg.pf_range)
        _, _, _, J_v = robot.reference(x_r[None], 0.0)  # d(v e_theta)/dx_R at the base
        u = u_box + (J_v[0] @ robot.g(x_r)).T @ force
        # No constraint to meet: reported against the paper's index as a yardstick.
        phi, grad_r, grad_h = paper_index(x_r, x_h, cfg)
        L, b = rate_terms(grad_r, grad_h, robot.f(x_r), robot.g(x_r), rates)
        margin = np.full(phi.shape, cfg.lambda_ssa)
        d_star = np.full(phi.shape, cfg.d_min**2 + (cfg.eta_r + cfg.lambda_ssa) * cfg.ts)
        S = -cfg.eta_r - cfg.lambda_ssa - b
        return u, SOLVED, 0.0, self._rows(phi, L, S, margin, d_star, known, phi >= 0.0), False


class SlidingMode(_Comparator):
    """Sliding mode on s = max_j phi_j of the paper's index (see the module docstring)."""

    algorithm = "sm"

    def _control(self, x_r, robot, x_h, rates, known, u_box):
        cfg = self.cfg
        phi, grad_r, grad_h = paper_index(x_r, x_h, cfg)
        L, b = rate_terms(grad_r, grad_h, robot.f(x_r), robot.g(x_r), rates)
        phi_known = np.where(known, phi, -np.inf)
        j = int(np.argmax(phi_known))
        s = float(phi_known[j])
        u, target = sliding_control(u_box, s, L[j], float(b[j]), cfg.sm_rate, cfg.sm_layer, cfg.Q)
        u = np.clip(u, cfg.u_min, cfg.u_max)
        miss = max(0.0, float(L[j] @ u + b[j] - target)) if s > 0.0 else 0.0
        status = INFEASIBLE if miss > _LAW_TOL else SOLVED
        active = np.zeros(self.n_humans, dtype=bool)
        active[j] = s > 0.0
        margin = np.full(phi.shape, cfg.lambda_ssa)
        d_star = np.full(phi.shape, cfg.d_min**2 + (cfg.eta_r + cfg.lambda_ssa) * cfg.ts)
        S = np.full(phi.shape, target) - b
        return u, status, miss, self._rows(phi, L, S, margin, d_star, known, active), False


class _Sublevel(_Comparator):
    """phi_dot_j <= -gamma phi_j for every known human at all times, by the QP (16)."""

    def __init__(self, cfg, n_humans, human_goals=None) -> None:
        super().__init__(cfg, n_humans, human_goals)
        self.qp = SafeSetQP(cfg.Q, cfg.u_min, cfg.u_max, self.n_humans)

    def _index(self, x_r, x_h):  # pragma: no cover - abstract
        raise NotImplementedError

    def _control(self, x_r, robot, x_h, rates, known, u_box):
        phi, grad_r, grad_h, gamma, margin, d_star = self._index(x_r, x_h)
        L, b = rate_terms(grad_r, grad_h, robot.f(x_r), robot.g(x_r), rates)
        rows = self._rows(phi, L, -gamma * phi - b, margin, d_star, known, known)
        result = self.qp.solve(u_box, rows.L, rows.S)
        return result.u, result.status, result.violation, rows, result.fallback


class ZeroingBarrier(_Sublevel):
    """ZBF as in BIS: h = d + t d_dot - d_min, h_dot >= -gamma h (see the module docstring)."""

    algorithm = "zbf"

    def _index(self, x_r, x_h):
        cfg = self.cfg
        phi, grad_r, grad_h = zbf_index(x_r, x_h, cfg.d_min, cfg.zbf_horizon)
        zeros = np.zeros(phi.shape)
        return phi, grad_r, grad_h, cfg.zbf_gamma, zeros, np.full(phi.shape, cfg.d_min)


class SublevelSafeSet(_Sublevel):
    """SSS as in BIS: the paper's index, phi_dot <= -gamma phi (see the module docstring)."""

    algorithm = "sss"

    def _index(self, x_r, x_h):
        cfg = self.cfg
        phi, grad_r, grad_h = paper_index(x_r, x_h, cfg)
        margin = np.full(phi.shape, cfg.lambda_ssa)
        d_star = np.full(phi.shape, cfg.d_min**2 + (cfg.eta_r + cfg.lambda_ssa) * cfg.ts)
        return phi, grad_r, grad_h, cfg.sss_gamma, margin, d_star


#: The comparators by their `--algo` name.
COMPARATORS: dict[str, type[_Comparator]] = {
    c.algorithm: c for c in (PotentialField, SlidingMode, ZeroingBarrier, SublevelSafeSet)
}
assert tuple(COMPARATORS) == COMPARATOR_ALGORITHMS


def make_controller(
    cfg: Config,
    n_humans: int,
    algorithm: str = "sea",
    human_goals: Sequence[Sequence[float]] | np.ndarray | None = None,
) -> Controller:
    """The controller of any algorithm of `config.ALGORITHMS` (SafetyController's arguments).

    Raises:
        ConfigError: an unknown algorithm, listing the valid ones.
    """
    if algorithm in COMPARATORS:
        return COMPARATORS[algorithm](cfg, n_humans, human_goals)
    if algorithm not in ALGORITHMS:
        raise ConfigError(f"algorithm must be one of {ALGORITHMS}, got {algorithm!r}")
    return SafetyController(cfg, n_humans, algorithm, human_goals)
