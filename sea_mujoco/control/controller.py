"""The safety controller: belief per human, margins, safe set and QP, once per step.

It sees the robot only through the robot interface (its planar state and its
control-affine f, g) and the humans only through measurements.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any, NamedTuple, Protocol

import numba
import numpy as np

from sea_mujoco.config import CONTACT_DISTANCE, SAFE_SET_ALGORITHMS, Config
from sea_mujoco.control.approach import arc_wheelbase, nearest_pass
from sea_mujoco.control.belief import BeliefBank
from sea_mujoco.control.evasion import clearance, limited, manoeuvres
from sea_mujoco.control.qp import SOLVED, QPResult, SafeSetQP
from sea_mujoco.control.safety import (
    INACTIVE_S,
    RESOLVE_FRACTIONS,
    SafeSet,
    approach_params,
    approach_tiers,
    go_backups,
    joint_certified,
    safe_set,
)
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
    braking: bool = False  # the rows are the braking backup's (approach index, `_approach`)
    evasive: bool = False  # the QP's answer ran into a human: a manoeuvre replaced it (`evasion`)
    arc: bool = False  # the rows are the arc backup's (`Config.approach_arc_backup`)
    joint: bool = False  # the rows are the joint index's (`Config.approach_joint`)
    go: bool = False  # the rows are a go backup's (`Config.approach_go`)


def human_prior(ts: float) -> np.ndarray:
    """Initial C = [A, B] of the human model: constant velocity (A), no input (B).

    Shape (4, 10): x_H(4) then u_cl = [x_R(4), G_H(2)] (10).
    """
    A = np.eye(4)
    A[0, 2] = A[1, 3] = ts
    return np.hstack([A, np.zeros((4, 6))])


def belief_parameters(cfg: Config) -> dict[str, Any]:
    """The keyword arguments `HumanBelief` and `BeliefBank` share, from the config: the
    prior `human_prior(cfg.ts)` and the RLS-PAA / MSEE settings (13-15, 30-41)."""
    return dict(
        C0=human_prior(cfg.ts),
        W=cfg.W,
        forgetting=cfg.forgetting,
        gain0=cfg.gain0,
        theta_mse0=cfg.theta_mse0,
        dtheta=cfg.dtheta,
        gain_max_trace=cfg.gain_max_trace,
        dtheta_tracking=cfg.dtheta_tracking,
        stabilized=cfg.stabilized_forgetting,
    )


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
        if algorithm not in SAFE_SET_ALGORITHMS:
            raise ConfigError(
                f"algorithm must be one of {SAFE_SET_ALGORITHMS} (comparators: "
                f"control.make_controller), got {algorithm!r}"
            )
        if int(n_humans) != n_humans or n_humans < 1:
            raise ConfigError(f"n_humans must be an integer >= 1, got {n_humans!r}")
        goals = np.zeros((n_humans, 2)) if human_goals is None else np.array(human_goals, float)
        if goals.shape != (n_humans, 2):
            raise ConfigError(f"human_goals must have shape ({n_humans}, 2), got {goals.shape}")
        self.cfg, self.algorithm, self.n_humans = cfg, algorithm, int(n_humans)
        self.human_goals = goals
        filtered = algorithm != "none"
        self._prm = approach_params(cfg, algorithm) if filtered else None
        self._prm_brake = (  # the braking backup's (Config.approach_brake; 0: none)
            approach_params(cfg, algorithm, True) if filtered and cfg.approach_brake > 0 else None
        )
        # (prm, braking, arc, go) of each backup, tried in turn where the line's set
        # is empty: the braking backup, then the arc's, held and braking, for a robot
        # whose state holds its curvature (Config.approach_arc_backup), then the go
        # backups, forward and reverse, for a robot with a heading (Config.approach_go;
        # `_bind`, which knows the robot)
        brake = [(self._prm_brake, True, False, False)] if self._prm_brake is not None else []
        self._line_backups, self._arc_backups = brake, []
        if filtered and cfg.approach_arc_backup and not cfg.approach_arc:
            arc = dataclasses.replace(cfg, approach_arc=True)
            braking = (False, True) if cfg.approach_brake > 0 else (False,)
            self._arc_backups = [
                (approach_params(arc, algorithm, b), b, True, False) for b in braking
            ]
        self._backups = self._line_backups + self._go_for(None)
        # The approach index adds the present-distance rows and the speed limit.
        n_rows = 2 * self.n_humans + 2 if cfg.index == "approach" else self.n_humans
        self.qp = SafeSetQP(cfg.Q, cfg.u_min, cfg.u_max, n_rows)
        self._robot = None
        self._lo, self._hi, self._n_x = cfg.u_min, cfg.u_max, 4
        self._rows_for(n_rows, 2)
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
        self._rows_for(n_rows, lo.size)
        curved = arc_wheelbase(robot) > 0.0  # a robot whose state holds its curvature
        arcs = self._arc_backups if curved else []
        self._backups = self._line_backups + arcs + self._go_for(robot)

    def _go_for(self, robot: ControlAffine | None) -> list[tuple[np.ndarray, bool, bool, bool]]:
        """The go backups' (prm, braking, arc, go) for `robot` (None: the paper's vehicle):
        forward, then reverse, at `Config.approach_go` up to the robot's v_max (m/s),
        judged from `Config.approach_go_tau` on (`safety.go_backups`); none under
        another index or unfiltered."""
        cfg = self.cfg
        if cfg.index != "approach" or self.algorithm == "none":
            return []
        return [
            (approach_params(cfg, self.algorithm, go=go, v_max=v_max), False, False, True)
            for go, v_max in go_backups(cfg, robot)
        ]

    def _rows_for(self, n_rows: int, n_u: int) -> None:
        """Workspaces of the approach index's rows L (n_rows, n_u) and its tiers of S
        (`safety.approach_tiers`), for the velocity held and for the braking backup."""
        n_tiers = 2 * len(RESOLVE_FRACTIONS)
        self._L, self._L_brake = np.zeros((n_rows, n_u)), np.zeros((n_rows, n_u))
        self._tiers = np.full((n_tiers, n_rows), INACTIVE_S)
        self._tiers_brake = np.full((n_tiers, n_rows), INACTIVE_S)

    def _limit_rows(self, x_r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The robot's own rows; the paper's vehicle: |v + v_dot T_s| <= v_max."""
        rows = getattr(self._robot, "limit_rows", None)
        if rows is not None:
            return rows(x_r, self.cfg.ts)
        v, ts, cfg = float(x_r[2]), self.cfg.ts, self.cfg
        return np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array(
            [(cfg.v_max - v) / ts, (cfg.v_max + v) / ts]
        )

    def reset(self) -> None:
        """Forget everything learnt: a new episode."""
        cfg = self.cfg
        self.beliefs = BeliefBank(
            self.n_humans,
            forget_after=int(round(cfg.forget_after / cfg.ts)),  # unseen this long: forgotten
            **belief_parameters(cfg),
        )
        self._u_cl = np.zeros((self.n_humans, 6))  # u_H^cl = [x_R, G_H] (10) per human
        self._u_cl[:, 4:] = self.human_goals
        self._belief = None  # the latest BeliefBank update (prediction of every human)
        self._manoeuvre = None  # the evasive manoeuvre of the step before, if it took one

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
        x_r, u_ref = self._robot_inputs(x_r, robot, u_ref)
        y_h = np.asarray(y_h, dtype=float)
        if y_h.shape != (self.n_humans, 4):
            raise MeasurementError(f"y_h must have shape ({self.n_humans}, 4), got {y_h.shape}")
        self._u_cl[:, :4] = x_r[:4]  # (10): the first 4 states (paper: all of x_R)
        b = self.beliefs.update(y_h, self._u_cl)
        self._belief = b
        return self._solve(x_r, robot, u_ref)

    def replan(
        self, x_r: np.ndarray, robot: ControlAffine, u_ref: np.ndarray, elapsed: float = 0.0
    ) -> ControlStep:
        """The safe set and the QP again, at the robot's current state, with the latest
        prediction (no belief update): what a loop calls between two sensor samples.

        Args: as in `step`; x_r is the robot's state now, `elapsed` the time since the
            last `step` (s): the human estimates x_hat(k|k) and x_hat(k+1|k) move on
            along their predicted rate (x_hat(k+1|k) - x_hat(k|k)) / T_s by that much,
            so that robot and humans are taken at the same time. Call `step` first.
        Raises:
            MeasurementError: x_r or u_ref not finite, or no `step` yet.
        """
        x_r, u_ref = self._robot_inputs(x_r, robot, u_ref)
        if self._belief is None:
            raise MeasurementError("replan needs a belief: call step first")
        return self._solve(x_r, robot, u_ref, elapsed)

    def _robot_inputs(
        self, x_r: np.ndarray, robot: ControlAffine, u_ref: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """x_r and u_ref as float arrays, checked against the (bound) robot's sizes.

        Raises:
            MeasurementError: a wrong shape or a non-finite entry, naming the input.
        """
        if robot is not self._robot:
            self._bind(robot)
        x_r = np.asarray(x_r, dtype=float)
        u_ref = np.asarray(u_ref, dtype=float)
        n_x, n_u = self._n_x, self._lo.size
        if x_r.shape == (n_x,) and u_ref.shape == (n_u,) and _all_finite(x_r, u_ref):
            return x_r, u_ref
        if x_r.shape != (n_x,) or not np.isfinite(x_r.sum()):
            raise MeasurementError(f"robot state must be {n_x} finite numbers, got {x_r}")
        raise MeasurementError(f"u_ref must be {n_u} finite numbers, got {u_ref}")

    def _solve(
        self, x_r: np.ndarray, robot: ControlAffine, u_ref: np.ndarray, elapsed: float = 0.0
    ) -> ControlStep:
        """Safe set (6-9) and QP (16) from the latest belief, `elapsed` s after it."""
        b, cfg = self._belief, self.cfg
        x_post, x_pred = b.posterior, b.prediction
        if elapsed > 0.0:  # both estimates move on along the predicted rate (same rate)
            shift = (elapsed / cfg.ts) * (x_pred - x_post)
            x_post, x_pred = x_post + shift, x_pred + shift
        if self.algorithm == "none":
            u_box = np.minimum(np.maximum(u_ref, self._lo), self._hi)
            return ControlStep(
                u_box, u_ref, UNFILTERED, 0.0, 0.0, None, x_post, x_pred, b.covariance, b.error,
                b.accepted,
            )  # fmt: skip
        braking = arc = joint = go = False
        if cfg.index == "approach":
            L, S, rows, braking, arc, joint, go = self._approach(x_r, robot, x_post, x_pred)  # noqa: N806
        else:
            learnt = b.age * cfg.ts > cfg.accel_after
            rows = safe_set(x_r, robot, x_post, x_pred, b.covariance, cfg, self.algorithm, learnt)
            L, S = rows.L, rows.S  # noqa: N806
        result: QPResult = self.qp.solve(u_ref, L, S)
        u, violation, evasive = result.u, result.violation, False
        if cfg.index == "approach" and cfg.evasion:
            chosen = None  # a human's row is active, and no safe control or contact ahead
            if rows.active.any() and (
                not result.feasible
                or _predicts_contact(rows, cfg.lookahead)
                or _passes_within_reach(x_r, robot, x_post, cfg)
            ):
                u, chosen = self._evade(x_r, robot, x_post, u)
            evasive, self._manoeuvre = chosen is not None, chosen
            if evasive:
                violation = max(float(np.max(L @ u - S)), 0.0)
        return ControlStep(
            u,
            u_ref,
            result.status,
            violation,
            _intervention(u, u_ref, self._lo, self._hi),
            rows,
            x_post,
            x_pred,
            b.covariance,
            b.error,
            b.accepted,
            result.fallback,
            braking,
            evasive,
            arc,
            joint,
            go,
        )

    def _evade(
        self, x_r: np.ndarray, robot: ControlAffine, x_post: np.ndarray, u_qp: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """(u, manoeuvre): the manoeuvre of the box that keeps the humans farthest over
        the window (`evasion`), where the QP's answer u_qp, held, is predicted to end in
        contact and the manoeuvre does better; else (u_qp, None). u is the manoeuvre
        met with the robot's own rows now (`Robot.limit_box`: no speed past v_max).

        The manoeuvre of the step before is kept while it is predicted to stay clear
        of contact and no closer than the QP's answer: two turns away from a human
        ahead clear it about equally, and choosing afresh each step flipped between
        them (full left, full right, ...), as did handing back to the QP's answer
        for a step (its own turn flips with the side of closest approach).
        """
        cfg = self.cfg
        reach = CONTACT_DISTANCE + cfg.lookahead
        humans = x_post[np.isfinite(x_post).all(axis=1)]
        U = np.vstack([manoeuvres(self._lo, self._hi), u_qp])  # noqa: N806
        d = clearance(robot, x_r, U, humans, cfg.horizon, cfg.ts, cfg.lookahead)
        best, last, chosen = int(np.argmax(d)), self._manoeuvre, None
        if last is not None:
            same = np.flatnonzero((U[:-1] == last).all(axis=1))
            if same.size and d[same[0]] >= reach and d[same[0]] >= d[-1]:
                chosen = U[same[0]]
        if chosen is None and d[-1] < reach and d[best] > d[-1]:
            chosen = U[best]
        if chosen is None:
            return u_qp, None
        u = limited(robot, x_r[None], chosen[None], cfg.ts)[0]
        return np.minimum(np.maximum(u, self._lo), self._hi), chosen.copy()

    def _approach(
        self, x_r: np.ndarray, robot: ControlAffine, x_post: np.ndarray, x_pred: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, SafeSet, bool, bool, bool, bool]:
        """(L, S, the SafeSet, braking, arc, joint, go) of the approach index for the QP.

        The tiers of `safety.approach_tiers` are tried in order and the first that
        fits wins (`_first_fitting`): with the present rows, the largest fraction of
        the shortfall-closing demand that fits, else the same without them; the
        last, the certified safe set (6), is the QP's whatever happens, feasible or
        not. Where even it leaves the set empty, the braking backup's tiers are
        tried the same way (`Config.approach_brake`): the index is safe while either
        backup is (the union of their safe sets), so keeping the braking backup's
        phi_dot <= -eta is a projection onto a certified safe set too. A robot whose
        state holds its curvature then tries the arc's rows, held and braking
        (`Config.approach_arc_backup`), and a robot with a heading the go backups,
        accelerating along it forward, then in reverse (`Config.approach_go`). Where
        every backup's set is empty too, the
        certified rows of the joint index max_j phi_j (`safety.joint_certified`,
        `Config.approach_joint`) are tried in the same order: they certify the same
        safe set, asking only that its largest phi fall. braking, arc, joint and go
        say whose rows were taken.
        """
        b, cfg, qp = self._belief, self.cfg, self.qp
        sea, limits = self.algorithm == "sea", self._limit_rows(x_r)

        def fill(prm, L, tiers):  # noqa: N803 - L, tiers: the workspaces to fill
            return approach_tiers(
                x_r, robot, x_post, x_pred, b.covariance, b.age, cfg.accel_after, sea, prm,
                *limits, cfg.approach_resolve, L, tiers,
            )  # fmt: skip

        L, tiers = self._L, self._tiers  # noqa: N806
        block, last = len(RESOLVE_FRACTIONS), len(tiers) - 1
        rows, any_active = fill(self._prm, L, tiers)
        if not any_active:
            return L, tiers[last], rows, False, False, False, False
        tier = _first_fitting(qp, L, tiers, block)
        if tier <= last:  # tier > last: not even (6) fits
            return L, tiers[tier], rows, False, False, False, False
        L_b, tiers_b = self._L_brake, self._tiers_brake  # noqa: N806
        for prm, braking, arc, go in self._backups:
            backup, _ = fill(prm, L_b, tiers_b)
            tier_b = _first_fitting(qp, L_b, tiers_b, block)
            if tier_b < len(tiers_b):
                return L_b, tiers_b[tier_b], backup, braking, arc, False, go
        if cfg.approach_joint:
            S_joint = joint_certified(tiers[last], rows, cfg.ts)  # noqa: N806
            if qp.first_feasible(L, S_joint[None]) == 0:
                return L, S_joint, rows, False, False, True, False
            for prm, braking, arc, go in self._backups:
                backup, _ = fill(prm, L_b, tiers_b)
                S_joint = joint_certified(tiers_b[last], backup, cfg.ts)  # noqa: N806
                if qp.first_feasible(L_b, S_joint[None]) == 0:
                    return L_b, S_joint, backup, braking, arc, True, go
        return L, tiers[last], rows, False, False, False, False


def _first_fitting(qp: SafeSetQP, L: np.ndarray, tiers: np.ndarray, block: int) -> int:  # noqa: N803
    """The first tier whose set {u in the box : L u <= tiers[i]} is non-empty, or len(tiers).

    The tiers come in blocks of `block`, each ordered so that every set contains the
    one before (a smaller fraction of the same demand): per block, its strictest
    tier is checked first (the usual answer), then its loosest, then a bisection
    between them finds the first that fits.
    """

    def fits(i: int) -> bool:
        return qp.first_feasible(L, tiers[i : i + 1]) == 0

    for start in range(0, len(tiers), block):
        lo, hi = start + 1, start + block - 1  # hi: the block's loosest tier
        if fits(start):
            return start
        if not fits(hi):
            continue
        while lo < hi:
            mid = (lo + hi) // 2
            if fits(mid):
                hi = mid
            else:
                lo = mid + 1
        return lo
    return len(tiers)


def _passes_within_reach(
    x_r: np.ndarray, robot: ControlAffine, x_post: np.ndarray, cfg: Config
) -> bool:
    """Whether the reference point, keeping its velocity, passes within contact
    (CONTACT_DISTANCE + l) of a known human walking on at his over [0, T].

    The rows judge the approach from tau_0 on, so they miss one that comes sooner:
    in `fast_walkers.py --tracks --track-noise 0.12` episode 102 (SSA) a walker closed
    at 3.6 m/s, passing 0.62 m from the robot 0.25 s ahead, while the rows saw 1.09 m
    at tau_0 = 0.5 s, growing.
    """
    p_ref, v_ref = robot.reference(x_r[None], cfg.lookahead)[:2]
    return nearest_pass(p_ref[0], v_ref[0], x_post, cfg.horizon) < (
        CONTACT_DISTANCE + cfg.lookahead
    )


def _predicts_contact(rows: SafeSet, lookahead: float) -> bool:
    """Whether an active row's backup passes within contact of its human: the
    distance of closest approach d_c = D* - phi under CONTACT_DISTANCE + l."""
    return _within(rows.active, rows.d_star, rows.phi, CONTACT_DISTANCE + lookahead)


@numba.njit(cache=True)
def _within(active: np.ndarray, d_star: np.ndarray, phi: np.ndarray, reach: float) -> bool:
    """Whether d_star - phi < reach for some active row."""
    for j in range(active.size):
        if active[j] and d_star[j] - phi[j] < reach:
            return True
    return False


@numba.njit(cache=True)
def _all_finite(x: np.ndarray, y: np.ndarray) -> bool:
    """Whether every entry of x and of y is finite."""
    for v in x:
        if not np.isfinite(v):
            return False
    for v in y:
        if not np.isfinite(v):
            return False
    return True


@numba.njit(cache=True)
def _intervention(u: np.ndarray, u_ref: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """|u - clip(u_ref, lo, hi)|: the filter's own change of u_ref (saturation excluded)."""
    s = 0.0
    for i in range(u.size):
        d = u[i] - min(max(u_ref[i], lo[i]), hi[i])
        s += d * d
    return np.sqrt(s)


__all__ = ["SOLVED", "UNFILTERED", "ControlStep", "SafetyController", "human_prior"]
