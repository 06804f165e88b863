"""The safety controller: belief per human, margins, safe set and QP, once per step.

It sees the robot only through the robot interface (its planar state and its
control-affine f, g) and the humans only through measurements.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple, Protocol

import numpy as np

from sea_mujoco.config import ALGORITHMS, Config
from sea_mujoco.control.belief import BeliefBank
from sea_mujoco.control.qp import SOLVED, QPResult, SafeSetQP, is_feasible_2d
from sea_mujoco.control.safety import INACTIVE_S, SafeSet, safe_set
from sea_mujoco.errors import ConfigError, MeasurementError

#: QP status reported when no filter runs (algorithm "none").
UNFILTERED = "unfiltered"


class ControlAffine(Protocol):
    """What the controller needs of a robot: x_dot = f(x) + g(x) u (2), and its
    reference point (see `dynamics.unicycle_reference`) for the approach index.

    A robot may also give `u_min`, `u_max`, `weight` (Q), `n_x` and
    `limit_rows(x, ts)` (its own rows, `n_limit_rows` of them); without them the
    controller takes the paper's vehicle: the config's box and Q, 4 states and the
    speed rows |v + v_dot T_s| <= v_max.
    """

    def f(self, x: np.ndarray) -> np.ndarray: ...

    def g(self, x: np.ndarray) -> np.ndarray: ...

    def reference(self, x: np.ndarray, lookahead: float) -> tuple[np.ndarray, ...]: ...


class ControlStep(NamedTuple):
    """Everything one controller step decided, for logs and diagnostics."""

    u: np.ndarray  # safe control, (n_u,) (the paper's vehicle: [v_dot, theta_dot])
    u_ref: np.ndarray  # reference control, (n_u,)
    status: str  # qp.SOLVED, qp.INFEASIBLE or UNFILTERED
    violation: float  # max row violation of u (0 when feasible)
    intervention: float  # |u - clip(u_ref)|: the filter's own change (saturation excluded)
    safe_set: SafeSet | None  # rows L u <= S (None for "none")
    x_post: np.ndarray  # x_hat_j(k|k), (K, 4)
    x_pred: np.ndarray  # x_hat_j(k+1|k), (K, 4)
    X_pred: np.ndarray  # X_j(k+1|k), (K, 4, 4)
    error: np.ndarray  # a-priori errors y_j(k) - x_hat_j(k|k-1), (K, 4)
    accepted: np.ndarray  # (K,) bool: the measurement of j was used
    fallback: bool = False  # the QP's certificate failed: an exact method answered


def human_prior(ts: float) -> np.ndarray:
    """Initial C = [A, B] of the human model: constant velocity (A), no input (B).

    Shape (4, 10): x_H(4) then u_cl = [x_R(4), G_H(2)] (10).
    """
    A = np.eye(4)
    A[0, 2] = A[1, 3] = ts
    return np.hstack([A, np.zeros((4, 6))])


class SafetyController:
    """SSA / SEA for K humans around one robot.

    Args:
        cfg: the validated config.
        n_humans: K >= 1.
        algorithm: "sea", "ssa", or "none" (u = u_ref saturated; beliefs still learn).
        human_goals: (K, 2) goals G_H of the humans (footnote 2: assumed known);
            zeros if unknown.
    """

    def __init__(
        self,
        cfg: Config,
        n_humans: int,
        algorithm: str = "sea",
        human_goals: Sequence[Sequence[float]] | np.ndarray | None = None,
    ) -> None:
        if algorithm not in ALGORITHMS:
            raise ConfigError(f"algorithm must be one of {ALGORITHMS}, got {algorithm!r}")
        if int(n_humans) != n_humans or n_humans < 1:
            raise ConfigError(f"n_humans must be an integer >= 1, got {n_humans!r}")
        goals = np.zeros((n_humans, 2)) if human_goals is None else np.array(human_goals, float)
        if goals.shape != (n_humans, 2):
            raise ConfigError(f"human_goals must have shape ({n_humans}, 2), got {goals.shape}")
        self.cfg, self.algorithm, self.n_humans = cfg, algorithm, int(n_humans)
        self.human_goals = goals
        # The approach index adds the present-distance rows and the speed limit.
        n_rows = 2 * self.n_humans + 2 if cfg.index == "approach" else self.n_humans
        self.qp = SafeSetQP(cfg.Q, cfg.u_min, cfg.u_max, n_rows)
        self._robot = None
        self._lo, self._hi, self._n_x = cfg.u_min, cfg.u_max, 4
        self.reset()

    def _bind(self, robot: ControlAffine) -> None:
        """Take the robot's bounds, Q and own rows (default: the paper's vehicle's)."""
        cfg = self.cfg
        self._robot = robot
        lo = np.asarray(getattr(robot, "u_min", cfg.u_min), dtype=float)
        hi = np.asarray(getattr(robot, "u_max", cfg.u_max), dtype=float)
        Q = np.asarray(getattr(robot, "weight", cfg.Q), dtype=float)  # noqa: N806
        self._n_x = int(getattr(robot, "n_x", 4))
        n_limit = int(getattr(robot, "n_limit_rows", 2))
        n_rows = 2 * self.n_humans + n_limit if cfg.index == "approach" else self.n_humans
        qp = self.qp
        same = (
            qp.n_rows == n_rows
            and qp.u_min.shape == lo.shape
            and np.array_equal(qp.u_min, lo)
            and np.array_equal(qp.u_max, hi)
            and np.array_equal(qp.Q, Q)
        )
        if not same:
            self.qp = SafeSetQP(Q, lo, hi, n_rows)
        self._lo, self._hi = lo, hi

    def _limit_rows(self, x_r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The robot's own rows; the paper's vehicle: |v + v_dot T_s| <= v_max."""
        rows = getattr(self._robot, "limit_rows", None)
        if rows is not None:
            return rows(x_r, self.cfg.ts)
        v, ts, cfg = float(x_r[2]), self.cfg.ts, self.cfg
        return np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array(
            [(cfg.v_max - v) / ts, (cfg.v_max + v) / ts]
        )

    def _feasible(self, L: np.ndarray, S: np.ndarray) -> bool:  # noqa: N803
        """{u : L u <= S} meets the box: exactly in 2-D, by an LP (HiGHS) otherwise."""
        if self._lo.size == 2:
            return is_feasible_2d(L, S, self._lo, self._hi)
        from scipy.optimize import linprog

        n = self._lo.size
        norm = np.maximum(np.linalg.norm(L, axis=1), 1e-300)
        res = linprog(
            np.r_[np.zeros(n), 1.0],
            A_ub=np.hstack([L / norm[:, None], -np.ones((L.shape[0], 1))]),
            b_ub=S / norm,
            bounds=[*zip(self._lo, self._hi, strict=True), (None, None)],
            method="highs",
        )
        return bool(res.status == 0 and res.x[-1] <= 1e-9)

    def reset(self) -> None:
        """Forget everything learnt: a new episode."""
        cfg = self.cfg
        self.beliefs = BeliefBank(
            self.n_humans,
            human_prior(cfg.ts),
            cfg.W,
            cfg.forgetting,
            cfg.gain0,
            cfg.theta_mse0,
            cfg.dtheta,
            cfg.gain_max_trace,
            cfg.dtheta_tracking,
        )
        self._unseen = np.zeros(self.n_humans, dtype=int)
        self._forget_steps = int(round(cfg.forget_after / cfg.ts))
        self._age = np.zeros(self.n_humans, dtype=int)  # updates learnt since the prior
        self._u_cl = np.zeros((self.n_humans, 6))  # u_H^cl = [x_R, G_H] (10) per human
        self._u_cl[:, 4:] = self.human_goals

    def _approach_rows(
        self,
        rows: SafeSet,
        L_lim: np.ndarray,
        S_lim: np.ndarray,  # noqa: N803
    ) -> tuple[np.ndarray, np.ndarray]:
        """L, S for the approach index: its certified rows, the present-distance rows
        and the robot's own rows, with the tightest right-hand sides that still fit.

        Rows: K window rows, K present-distance rows, the robot's rows (speed
        |v| <= v_max; the car's steering angle).
        Tried in order, the first feasible wins: S_resolve with the present rows,
        S with them, S_resolve alone, then S alone (the certified safe set (6),
        which the QP gets whatever happens, feasible or not). Rows left out are
        0 u <= INACTIVE_S.
        """
        cfg = self.cfg
        speed = S_lim
        off = np.full(self.n_humans, INACTIVE_S)
        L = np.vstack([rows.L, rows.L_now, L_lim])
        certified = np.concatenate([rows.S, off, speed])
        if rows.active.any() or rows.active_now.any():
            window = [rows.S_resolve, rows.S] if cfg.approach_resolve else [rows.S]
            present = [rows.S_now, off] if rows.active_now.any() else [off]
            for sw, sp in [(sw, sp) for sp in present for sw in window][:-1]:
                S = np.concatenate([sw, sp, speed])
                if self._feasible(L, S):
                    return L, S
        return L, certified

    def step(
        self, x_r: np.ndarray, robot: ControlAffine, y_h: np.ndarray, u_ref: np.ndarray
    ) -> ControlStep:
        """One control step.

        Args:
            x_r: robot state, world frame (the paper's vehicle: [x, y, v, theta]).
            robot: gives f(x_r), g(x_r) and, optionally, its bounds (`ControlAffine`).
            y_h: rebuilt human states, (K, 4); a row with NaN is "not measured".
            u_ref: reference control (the paper's vehicle: [v_dot, theta_dot]).
        Returns:
            A `ControlStep`; its u is finite and within the saturation bounds.
        Raises:
            MeasurementError: x_r or u_ref not finite, or wrong shapes.
        """
        if robot is not self._robot:
            self._bind(robot)
        x_r = np.asarray(x_r, dtype=float)
        u_ref = np.asarray(u_ref, dtype=float)
        y_h = np.asarray(y_h, dtype=float)
        if x_r.shape != (self._n_x,) or not np.isfinite(x_r.sum()):
            raise MeasurementError(f"robot state must be {self._n_x} finite numbers, got {x_r}")
        if u_ref.shape != self._lo.shape or not np.isfinite(u_ref.sum()):
            raise MeasurementError(f"u_ref must be {self._lo.size} finite numbers, got {u_ref}")
        if y_h.shape != (self.n_humans, 4):
            raise MeasurementError(f"y_h must have shape ({self.n_humans}, 4), got {y_h.shape}")
        seen = np.isfinite(y_h.sum(axis=1))
        self._unseen = np.where(seen, 0, self._unseen + 1)
        for j in np.flatnonzero(self._unseen > self._forget_steps):  # unseen too long
            self.beliefs.reset(j)  # forget the human: its belief restarts from the prior
            self._age[j] = 0
        self._u_cl[:, :4] = x_r[:4]  # (10): the first 4 states (paper: all of x_R)
        b = self.beliefs.update(y_h, self._u_cl)
        x_post, x_pred, X_pred, error, accepted = (
            b.posterior,
            b.prediction,
            b.covariance,
            b.error,
            b.accepted,
        )
        u_box = np.clip(u_ref, self._lo, self._hi)
        if self.algorithm == "none":
            return ControlStep(
                u_box, u_ref, UNFILTERED, 0.0, 0.0, None, x_post, x_pred, X_pred, error, accepted
            )
        self._age += accepted
        learnt = self._age * self.cfg.ts > self.cfg.accel_after
        rows = safe_set(x_r, robot, x_post, x_pred, X_pred, self.cfg, self.algorithm, learnt)
        if self.cfg.index == "approach":
            L, S = self._approach_rows(rows, *self._limit_rows(x_r))
        else:
            L, S = rows.L, rows.S
        result: QPResult = self.qp.solve(u_ref, L, S)
        return ControlStep(
            result.u,
            u_ref,
            result.status,
            result.violation,
            float(np.linalg.norm(result.u - u_box)),
            rows,
            x_post,
            x_pred,
            X_pred,
            error,
            accepted,
            result.fallback,
        )


__all__ = ["SOLVED", "UNFILTERED", "ControlStep", "SafetyController", "human_prior"]
