"""The set of safe control (Sec. III-A, IV-B, VI-B) for both safety indices.

`safe_set` builds the rows L u <= S of either index, chosen by `Config.index`:

- "approach" (the default): the closest-approach index of `sea_mujoco.control.approach`,
  in metres, with distance margins, at the robot's reference point. It is
  feasible under the robot's bounds on the certified envelope
  (`sea_mujoco.control.synthesis`).
- "paper": the paper's phi = D* - d^2 - k_phi d_dot with margins in m^2/s,
  kept to reproduce the paper; its safe set is empty on most active steps.

The rest of this module is the paper's index. It acts on the robot's reference
point at zero look-ahead (`robot.reference(x_R, 0)`: its planar position p_R,
velocity v_R and their Jacobians), so any kinematic class fits; for the paper's
vehicle x_R = [R_x, R_y, v_R, theta_R] (42) that is the base, moving at
v_R e_theta. Human state x_H = [H_x, H_y, H_x_dot, H_y_dot] (Sec. VI), both in
the world frame (m, m/s, rad).
The safety index is phi = D* - d^2 - k_phi d_dot with d the robot-human distance.
Every function here is pure and vectorised over humans: human arrays have a
leading axis of length K (one row of the safe set per human).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from sea_mujoco.config import Config
from sea_mujoco.control.approach import _rows, arc_wheelbase, heading_state

#: Right-hand side of a row that is not active (phi < 0): the row is 0 u <= 1.
INACTIVE_S = 1.0
#: The fractions alpha of the shortfall-closing demand that the approach index's tiers
#: ask, largest first: phi_dot <= -eta - alpha phi / tau*; alpha = 0 is the certified
#: row (6). Where the whole demand does not fit, the largest fraction that does, for
#: the rows whose phi exceeds the margin (`approach_tiers`).
RESOLVE_FRACTIONS = np.array([1.0, 0.5, 0.25, 0.125, 0.0625, 0.03125, 0.0])


def _vehicle_point(x: np.ndarray, lookahead: float) -> tuple[np.ndarray, ...]:
    """The paper's vehicle's base (42): p = [x, y], v = v e_theta, and their Jacobians."""
    c, s, v = math.cos(x[0, 3]), math.sin(x[0, 3]), x[0, 2]
    J_p = np.array([[[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]]])  # noqa: N806
    J_v = np.array([[[0.0, 0.0, c, -v * s], [0.0, 0.0, s, v * c]]])  # noqa: N806
    return x[:, :2], np.array([[v * c, v * s]]), J_p, J_v


def _geometry(x_r: np.ndarray, x_h: np.ndarray, k_phi: float, robot=None) -> tuple[np.ndarray, ...]:
    """d, d_dot, d phi / d x_R and d phi / d x_H in one pass (see `safety_gradients`).

    The robot's planar position and velocity are its reference point's at zero
    look-ahead; `robot` None is the paper's vehicle (42).
    """
    reference = _vehicle_point if robot is None else robot.reference
    p, v_ref, J_p, J_v = reference(x_r[None], 0.0)  # noqa: N806
    dp = p[0] - x_h[:, :2]
    dv = v_ref[0] - x_h[:, 2:]
    d = np.sqrt((dp * dp).sum(axis=1))
    d_dot = (dp * dv).sum(axis=1) / d
    inv_d = (1.0 / d)[:, None]
    ddot_dp = (dv - d_dot[:, None] * dp * inv_d) * inv_d  # d d_dot / d p_R
    grad_pos = 2.0 * dp + k_phi * ddot_dp  # = -d phi / d p_R = d phi / d p_H
    # chain rule through the reference point: d d_dot / d v_R = dp / d
    grad_r = -grad_pos @ J_p[0] - (k_phi * dp * inv_d) @ J_v[0]
    grad_h = np.empty((x_h.shape[0], 4))
    grad_h[:, :2] = grad_pos
    grad_h[:, 2:] = k_phi * dp * inv_d
    return d, d_dot, grad_r, grad_h


def relative_distance(x_r: np.ndarray, x_h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance d (m) and its rate d_dot (m/s) between the robot and each human.

    Args:
        x_r: robot state, shape (4,) (the paper's vehicle).
        x_h: human states, shape (K, 4).
    """
    d, d_dot, _, _ = _geometry(x_r, x_h, 0.0)
    return d, d_dot


def safety_index(
    x_r: np.ndarray, x_h: np.ndarray, d_star: np.ndarray | float, k_phi: float
) -> np.ndarray:
    """phi = D* - d^2 - k_phi d_dot (Sec. VI-B), per human, in m^2."""
    d, d_dot = relative_distance(x_r, x_h)
    return d_star - d**2 - k_phi * d_dot


def safety_gradients(
    x_r: np.ndarray, x_h: np.ndarray, k_phi: float
) -> tuple[np.ndarray, np.ndarray]:
    """Analytic d phi / d x_R, shape (K, 4), and d phi / d x_H, shape (K, 4).

    D* is constant in x, so it drops out. With dp = p_R - p_H,
    dv = v_R e_theta - v_H and d_dot = dp . dv / d:
    d d_dot / d p_R = dv / d - d_dot dp / d^2 = -d d_dot / d p_H,
    d d_dot / d v_H = -dp / d, d d_dot / d v_R = dp . e_theta / d,
    d d_dot / d theta_R = v_R dp . e_perp / d.
    """
    _, _, grad_r, grad_h = _geometry(x_r, x_h, k_phi)
    return grad_r, grad_h


def sea_margin(grad_h: np.ndarray, X_pred: np.ndarray, cfg: Config) -> np.ndarray:  # noqa: N803
    """lambda_SEA per human (29): (3 / T_s) sqrt(dphi/dx_j X_j(k+1|k) dphi/dx_j^T) + lambda_o.

    Args:
        grad_h: d phi / d x_H, shape (K, 4).
        X_pred: a-priori MSEE X_j(k+1|k), shape (K, 4, 4).
    Returns:
        Margins in m^2/s, shape (K,).
    """
    quad = (grad_h[:, None, :] @ X_pred @ grad_h[:, :, None]).ravel()
    return (3.0 / cfg.ts) * np.sqrt(np.maximum(quad, 0.0)) + cfg.lambda_o


def worst_case_state(
    x_pred: np.ndarray,
    X_pred: np.ndarray,  # noqa: N803
    grad_h: np.ndarray,
) -> np.ndarray:
    """x_j*(k+1) of (27): the point of Gamma_j(k) (22) that maximises phi, shape (K, 4).

    The paper writes the minimiser of dphi/dx x; the constraint is tightest
    where phi grows, so this is its mirror, x_hat + 3 X g / sqrt(g X g).
    """
    Xg = np.einsum("kij,kj->ki", X_pred, grad_h)
    root = np.sqrt(np.maximum(np.einsum("ki,ki->k", grad_h, Xg), 1e-300))[:, None]
    return x_pred + 3.0 * Xg / root


def gamma_ellipse(X_pos: np.ndarray) -> tuple[np.ndarray, float]:  # noqa: N803
    """Gamma(k) of (22) mapped in 2D: semi-axes (m) and angle (rad) of the 3-sigma ellipse.

    Args:
        X_pos: the 2x2 position block of X(k+1|k).
    Returns:
        (radii, angle): radii (2,) = 3 sqrt(eigenvalues), major axis first; angle of
        the major axis from the world x axis.
    """
    w, v = np.linalg.eigh(0.5 * (X_pos + X_pos.T))
    radii = 3.0 * np.sqrt(np.maximum(w[::-1], 0.0))
    return radii, float(np.arctan2(v[1, 1], v[0, 1]))


def ssa_equivalent_radius(cfg: Config) -> float:
    """Radius (m) of the uncertainty that SSA's constant margin stands for, as in Fig. 5b.

    Approach index: the margin is a distance, `cfg.ssa_margin`. Paper's index:
    from (29), lambda = 3 |dphi/dp| sigma / T_s with |dphi/dp| ~ 2 d; at d = d_min
    the 3-sigma radius is lambda_SSA T_s / (2 d_min).
    """
    if cfg.index == "approach":
        return cfg.ssa_margin
    return cfg.lambda_ssa * cfg.ts / (2.0 * cfg.d_min)


class SafeSet(NamedTuple):
    """The rows L u <= S of the set of safe control (6), one per human.

    Units depend on the index: "paper" has phi and D* in m^2 and margins in
    m^2/s; "approach" has phi, D* (= d_min + l + m) and margins in m.
    """

    L: np.ndarray  # (K, 2), (7) and (45)
    S: np.ndarray  # (K,), (8), (9), (28); INACTIVE_S where the row is inactive
    phi: np.ndarray  # (K,) safety index at x_hat(k|k); -inf for an unknown human
    margin: np.ndarray  # (K,) SSA / SEA margin (NaN for an unknown human)
    d_star: np.ndarray  # (K,) D*, the level phi is measured from
    active: np.ndarray  # (K,) bool: phi >= 0 and the human is known
    # Approach index only: (K,) S tightened so that phi closes by the closest
    # approach; the rows of the present distance (K, 2), (K,) and where active.
    S_resolve: np.ndarray | None = None
    L_now: np.ndarray | None = None
    S_now: np.ndarray | None = None
    active_now: np.ndarray | None = None


def safe_set(
    x_r: np.ndarray,
    robot,
    x_post: np.ndarray,
    x_pred: np.ndarray,
    X_pred: np.ndarray,  # noqa: N803
    cfg: Config,
    algorithm: str,
    learnt: np.ndarray | None = None,
) -> SafeSet:
    """The rows L u <= S of every human for the index `cfg.index`.

    Args:
        x_r: robot state (4,); robot: gives f(x), g(x) and, for the approach
            index, reference(x, lookahead) (see `dynamics.unicycle_reference`).
        x_post, x_pred, X_pred, algorithm: as in `paper_safe_set`.
        learnt: (K,) bool, approach index only: False where the belief has not
            yet learnt for `cfg.accel_after` seconds; there the rows take the
            human's acceleration as 0 (the prediction is still the prior's).
    """
    if algorithm not in ("ssa", "sea"):
        raise ValueError(f"algorithm must be 'ssa' or 'sea', got {algorithm!r}")
    if cfg.index == "paper":
        f_r, g_r = robot.f(x_r), robot.g(x_r)
        return paper_safe_set(x_r, f_r, g_r, x_post, x_pred, X_pred, cfg, algorithm, robot)
    K = x_post.shape[0]  # noqa: N806
    learnt = np.ones(K, dtype=np.bool_) if learnt is None else np.asarray(learnt, dtype=np.bool_)
    side = _robot_side(x_r, robot, cfg.lookahead, cfg.approach_arc)
    rows = _new_rows(K, side[5].shape[2])
    humans = (np.ascontiguousarray(a, dtype=float) for a in (x_post, x_pred, X_pred))
    _approach_set(
        *side, *humans, learnt, algorithm == "sea", approach_params(cfg, algorithm),
        rows.phi, rows.margin, rows.d_star, rows.S, rows.S_resolve, rows.S_now, np.empty(K),
        rows.L, rows.L_now, np.empty(K, dtype=np.bool_), rows.active, rows.active_now,
    )  # fmt: skip
    return rows


def approach_params(
    cfg: Config, algorithm: str, braking: bool = False, go: float = 0.0, v_max: float | None = None
) -> np.ndarray:
    """The parameters `prm` of the approach index's kernels for `algorithm` ("ssa", "sea").

    prm = [T_s, human_accel_max, margin, d_min, l, T, tau_0, eta, INACTIVE_S, a_b,
    accel_speed, arc, a_g, v_max, tau_g]; the margin is SEA's bound for other uncertainties or
    SSA's constant; a_b is `cfg.approach_brake` for the braking backup (`braking`), else 0
    (the velocity held); arc is 1 where `cfg.approach_arc` asks for the arc of a robot's
    curvature; a_g (m/s^2, signed) is the go backup's acceleration along the heading
    (`go`; 0: none) up to the speed v_max (m/s; default `cfg.v_max`), its window
    starting at `approach.go_start` (tau_g = `cfg.approach_go_tau`, prm[14]).
    """
    sea = algorithm == "sea"
    return np.array([
        cfg.ts, cfg.human_accel_max, cfg.sea_margin_o if sea else cfg.ssa_margin,
        cfg.d_min, cfg.lookahead, cfg.horizon, cfg.tau_min, cfg.approach_eta, INACTIVE_S,
        cfg.approach_brake if braking else 0.0, cfg.accel_speed, float(cfg.approach_arc),
        go, cfg.v_max if v_max is None else v_max, cfg.approach_go_tau if go != 0.0 else 0.0,
    ])  # fmt: skip


def go_backups(cfg: Config, robot) -> list[tuple[float, float]]:
    """(a_g, v_max) of each go backup for `robot` (None: the paper's vehicle): forward,
    then reverse, at `Config.approach_go` (m/s^2) up to the robot's v_max (m/s; else the
    config's). None where approach_go is 0, where the robot is judged on its arc
    (`Config.approach_arc`: the kernel's arc branch would take their rows) or has no
    heading (`approach.heading_state`)."""
    a_g = cfg.approach_go
    if a_g <= 0.0 or cfg.approach_arc or not heading_state(robot):
        return []
    v_max = float(getattr(robot, "v_max", cfg.v_max))
    return [(a_g, v_max), (-a_g, v_max)]


def approach_tiers(
    x_r: np.ndarray,
    robot,
    x_post: np.ndarray,
    x_pred: np.ndarray,
    X_pred: np.ndarray,  # noqa: N803
    age: np.ndarray,
    accel_after: float,
    sea: bool,
    prm: np.ndarray,
    L_lim: np.ndarray,  # noqa: N803
    S_lim: np.ndarray,  # noqa: N803
    resolve: bool,
    L: np.ndarray,  # noqa: N803
    tiers: np.ndarray,
) -> tuple[SafeSet, bool]:
    """The approach index's `SafeSet` (as `safe_set`) and the QP's rows and tiers, in one call.

    Args:
        x_r, robot: as in `safe_set`.
        x_post, x_pred, X_pred: as in `safe_set`, C-contiguous float arrays (as
            `BeliefBank.update` gives them).
        age: (K,) int64, the measurements each belief learnt from: the rows take
            a human as learnt (see `safe_set`) where age T_s > accel_after (s).
        sea: SEA (else SSA); prm: `approach_params`.
        L_lim, S_lim: the robot's own rows (r, n_u), (r,).
        resolve: the window rows ask that the shortfall close (S_resolve), in the
            fractions `RESOLVE_FRACTIONS`; else S in every tier.
        L: filled with the rows (2K + r, n_u): K window rows, K present-distance
            rows, the robot's rows.
        tiers: filled with the right-hand sides (2A, 2K + r), A = len(RESOLVE_FRACTIONS),
            tried in order: with the present rows, the window rows at
            S + alpha (S_resolve - S) for each fraction alpha (largest first, so
            each tier's set contains the one before), then the same without the
            present rows; the last is S alone (the certified safe set (6)). The
            fractions 0 < alpha < 1 grade only the rows whose phi exceeds their
            margin m (the window predicts the human within d_min + l); the others
            keep S there (the full demand or none, as within the margin phi is
            mostly the estimate's noise). Rows left out are 0 u <= INACTIVE_S.
    Returns:
        (the SafeSet, whether any window or present row is active).
    """
    side = _robot_side(x_r, robot, float(prm[4]), bool(prm[11]))  # prm[4]: l, prm[11]: arc
    rows = _new_rows(x_post.shape[0], side[5].shape[2])
    any_active = _approach_tiers(
        *side, x_post, x_pred, X_pred, age, float(accel_after), sea, prm,
        rows.phi, rows.margin, rows.d_star, rows.S, rows.S_resolve, rows.S_now, rows.L,
        rows.L_now, rows.active, rows.active_now, np.ascontiguousarray(L_lim, dtype=float),
        np.ascontiguousarray(S_lim, dtype=float), resolve, RESOLVE_FRACTIONS, L, tiers,
    )  # fmt: skip
    return rows, any_active


def joint_certified(S: np.ndarray, rows: SafeSet, ts: float) -> np.ndarray:
    """The certified right-hand sides (6, 8) of the one index phi = max_j phi_j.

    The paper's index is one function of the minimum distance among all agents
    (Sec. III-A); one row per human asks more: that every active phi_j falls, which
    two humans closing from opposite sides can make impossible. The joint index
    only needs its largest value to fall, by eta over the next period T_s:
    phi_j + T_s phi_dot_j <= phi_max - eta T_s for every active j, i.e. each
    window row gets the slack (phi_max - phi_j) / T_s (0 for the largest). Its
    safe set {phi_max <= 0} is the per-human one, so the rows certify the same
    set; they differ only in how fast a lower phi_j may rise toward the largest.

    Args:
        S: a tier of right-hand sides (2K + r,) as `approach_tiers` fills them,
            the window rows first (m/s).
        rows: that tier's `SafeSet` (phi in m, the active window rows).
        ts: T_s (s), the period over which the answer is held.
    Returns:
        A new (2K + r,) array: S with the slack added to the active window rows.
    """
    out = np.array(S, dtype=float)
    window = np.flatnonzero(rows.active)  # the window rows come first in S
    if window.size:
        phi = rows.phi[window]
        out[window] += (phi.max() - phi) / ts
    return out


def _robot_side(x_r: np.ndarray, robot, lookahead: float, arc: bool) -> list:
    """p_ref, v_ref, J_p, J_v, f, g, x_R of one robot, each with a leading axis of 1 (all
    K rows), and the wheelbase of its arc (`arc_wheelbase`; 0: the straight line)."""
    p_ref, v_ref, J_p, J_v = robot.reference(x_r[None], lookahead)  # noqa: N806
    c = np.ascontiguousarray
    wheelbase = arc_wheelbase(robot) if arc else 0.0
    return [c(p_ref, float), c(v_ref, float), c(J_p, float), c(J_v, float),
            c(robot.f(x_r)[None], float), c(robot.g(x_r)[None], float),
            c(x_r[None], float), wheelbase]  # fmt: skip


def _new_rows(K: int, nu: int) -> SafeSet:  # noqa: N803
    """A `SafeSet` of fresh arrays (the approach index's) for K humans and nu inputs."""
    e, flag = np.empty, np.bool_
    return SafeSet(e((K, nu)), e(K), e(K), e(K), e(K), e(K, flag), e(K), e((K, nu)), e(K),
                   e(K, flag))  # fmt: skip


@numba.njit(cache=True)
def _approach_set(  # noqa: C901
    p_ref, v_ref, J_p, J_v, f, g, x_r, arc, x_post, x_pred, X_pred, learnt, sea, prm,  # noqa: N803
    phi, margin, d_star, S, S_res, S_now, phi_now, L, L_now,  # noqa: N803
    known, active, active_now,
):  # fmt: skip
    """The approach index's `SafeSet` in one pass (compiled): unknown humans, rates, rows, masks.

    prm: `approach_params`; `arc` (the argument) is the wheelbase of `_robot_side`.
    An unknown human (a NaN row) is replaced by a far-away stand-in and masked.
    The rates are `_rates`'.
    """
    K = x_post.shape[0]  # noqa: N806
    ts, a_max, m0, d_min, look, T, tau0, eta, off = (  # noqa: N806
        prm[0],
        prm[1],
        prm[2],
        prm[3],
        prm[4],
        prm[5],
        prm[6],
        prm[7],
        prm[8],
    )
    brake, v_gate, go, v_max, go_tau = prm[9], prm[10], prm[12], prm[13], prm[14]
    x_h, rate, X = np.empty((K, 4)), np.empty((K, 4)), np.zeros((K, 4, 4))  # noqa: N806
    for j in range(K):
        known[j] = True
        for i in range(4):
            known[j] &= np.isfinite(x_post[j, i]) and np.isfinite(x_pred[j, i])
        if not known[j]:  # a far-away stand-in, masked below
            x_h[j, 0], x_h[j, 1], x_h[j, 2], x_h[j, 3] = p_ref[0, 0] + 1e6, p_ref[0, 1], 0.0, 0.0
            rate[j] = 0.0
            continue
        x_h[j] = x_post[j]
        X[j] = X_pred[j]
        _human_rate(x_post[j], x_pred[j], learnt[j], ts, a_max, v_gate, rate[j])
    margins = np.full(K, m0)
    grad_r, grad_h = np.empty((K, J_p.shape[2])), np.empty((K, 4))
    d_c, n, tau = np.empty(K), np.empty((K, 2)), np.empty(K)
    _rows(
        p_ref, v_ref, J_p, J_v, f, g, x_r, arc, x_h, rate, margins, X, sea,
        d_min, look, T, tau0, eta, brake, go, v_max, go_tau,
        phi, margin, L, S, S_res, grad_r, grad_h, d_c, n, tau, phi_now, L_now, S_now,
    )  # fmt: skip
    for j in range(K):
        d_star[j] = d_min + look + margin[j]
        active[j] = known[j] and phi[j] >= 0.0
        active_now[j] = known[j] and phi_now[j] >= 0.0
        if not active[j]:
            L[j] = 0.0
            S[j], S_res[j] = off, off
        if not active_now[j]:
            L_now[j] = 0.0
            S_now[j] = off
        if not known[j]:
            phi[j], margin[j], d_star[j] = -np.inf, np.nan, np.nan


@numba.njit(cache=True)
def _approach_tiers(
    p_ref, v_ref, J_p, J_v, f, g, x_r, arc, x_post, x_pred, X_pred, age, accel_after, sea, prm,  # noqa: N803
    phi, margin, d_star, S, S_res, S_now, L_win, L_now, active, active_now,  # noqa: N803
    L_lim, S_lim, resolve, fractions, L, tiers,  # noqa: N803
):  # fmt: skip
    """`_approach_set`, then the rows L and tiers of `approach_tiers`; returns whether any
    window or present row is active."""
    K = S.shape[0]  # noqa: N806
    learnt = age * prm[0] > accel_after  # prm[0]: T_s
    phi_now, known = np.empty(K), np.empty(K, dtype=np.bool_)
    _approach_set(
        p_ref, v_ref, J_p, J_v, f, g, x_r, arc, x_post, x_pred, X_pred, learnt, sea, prm,
        phi, margin, d_star, S, S_res, S_now, phi_now, L_win, L_now, known, active, active_now,
    )  # fmt: skip
    r, A = S_lim.shape[0], fractions.shape[0]  # noqa: N806
    any_active = False
    for j in range(K):
        any_active |= active[j] or active_now[j]
        L[j], L[K + j] = L_win[j], L_now[j]
        demand = S_res[j] - S[j] if resolve else 0.0  # -phi / tau* (<= 0)
        graded = demand if phi[j] > margin[j] else 0.0  # an intrusion into d_min + l
        for a in range(A):
            part = demand if fractions[a] == 1.0 else graded
            tiers[a, j] = tiers[A + a, j] = S[j] + fractions[a] * part
            tiers[a, K + j], tiers[A + a, K + j] = S_now[j], prm[8]
    for i in range(r):
        L[2 * K + i] = L_lim[i]
        for t in range(2 * A):
            tiers[t, 2 * K + i] = S_lim[i]
    return any_active


@numba.njit(cache=True)
def _human_rate(x_post, x_pred, learnt, ts, a_max, v_gate, out):
    """x_hat_dot of (9), (28) for one human into out (4,); see `_rates`."""
    for i in range(4):
        out[i] = (x_pred[i] - x_post[i]) / ts
    if not learnt:
        out[2], out[3] = 0.0, 0.0
    acc = np.sqrt(out[2] ** 2 + out[3] ** 2)
    if acc > a_max:
        out[2] *= a_max / acc
        out[3] *= a_max / acc
    if v_gate > 0.0:
        slow = (x_post[2] ** 2 + x_post[3] ** 2) / v_gate**2  # (|v| / v_gate)^2
        if slow < 1.0:
            out[2] *= slow
            out[3] *= slow


@numba.njit(cache=True)
def _human_rates(x_post, x_pred, learnt, ts, a_max, v_gate, out):
    for j in range(x_post.shape[0]):
        _human_rate(x_post[j], x_pred[j], learnt[j], ts, a_max, v_gate, out[j])


def _rates(
    x_post: np.ndarray, x_pred: np.ndarray, cfg: Config, learnt: np.ndarray | None = None
) -> np.ndarray:
    """x_hat_dot of (9), (28), (K, 4): position rate and acceleration of each human.

    The acceleration part is zeroed where `learnt` is False and saturated at
    cfg.human_accel_max: the belief's predicted velocity change is junk until the
    RLS has learnt (a few m/s^2 in the first steps), and the approach index weighs
    it by tau* (up to T seconds); beyond the certified envelope it only makes rows
    infeasible. Below the speed cfg.accel_speed (when > 0) it is scaled by
    (|v| / accel_speed)^2, |v| the human's estimated speed: to 0 at rest, where it is
    fitted noise.
    """
    K = x_post.shape[0]  # noqa: N806
    learnt = np.ones(K, dtype=np.bool_) if learnt is None else np.asarray(learnt, dtype=np.bool_)
    out = np.empty((K, 4))
    _human_rates(
        np.ascontiguousarray(x_post, dtype=float),
        np.ascontiguousarray(x_pred, dtype=float),
        learnt,
        float(cfg.ts),
        float(cfg.human_accel_max),
        float(cfg.accel_speed),
        out,
    )
    return out


def _stand_in_unknown(x_r, x_post, x_pred, X_pred):  # noqa: N803
    """Unknown humans (a NaN row) are replaced by a far-away stand-in, masked later."""
    known = np.isfinite(x_post.sum(axis=1) + x_pred.sum(axis=1))
    if not known.all():
        far = np.array([x_r[0] + 1e6, x_r[1], 0.0, 0.0])
        x_post = np.where(known[:, None], x_post, far)
        x_pred = np.where(known[:, None], x_pred, far)
        X_pred = np.where(known[:, None, None], X_pred, 0.0)
    return known, x_post, x_pred, X_pred


def _finish(L, S, phi, margin, d_star, known) -> SafeSet:  # noqa: N803
    """Mask inactive rows (0 u <= INACTIVE_S) and unknown humans."""
    active = (phi >= 0.0) & known
    L = np.where(active[:, None], L, 0.0)
    S = np.where(active, S, INACTIVE_S)
    if not known.all():
        phi, margin, d_star = (
            np.where(known, a, nan)
            for a, nan in ((phi, -np.inf), (margin, np.nan), (d_star, np.nan))
        )
    return SafeSet(L, S, phi, margin, d_star, active)


def paper_safe_set(
    x_r: np.ndarray,
    f_r: np.ndarray,
    g_r: np.ndarray,
    x_post: np.ndarray,
    x_pred: np.ndarray,
    X_pred: np.ndarray,  # noqa: N803
    cfg: Config,
    algorithm: str,
    robot=None,
) -> SafeSet:
    """Build L u <= S for every human with the paper's index (6-9, 28-29, 45).

    Args:
        x_r: robot state x_R (n,).
        f_r, g_r: the robot's control-affine dynamics at x_R, shapes (n,) and (n, m) (2).
        robot: gives `reference` (see `_geometry`); None is the paper's vehicle.
        x_post: x_hat_j(k|k), shape (K, 4); a row of NaN marks an unknown human.
        x_pred: x_hat_j(k+1|k), shape (K, 4).
        X_pred: X_j(k+1|k), shape (K, 4, 4).
        algorithm: "ssa" (constant margin, 9) or "sea" (margin from the MSEE, 28-29).
    Returns:
        A `SafeSet`; inactive rows are 0 u <= INACTIVE_S.
    """
    if algorithm not in ("ssa", "sea"):
        raise ValueError(f"algorithm must be 'ssa' or 'sea', got {algorithm!r}")
    known, x_post, x_pred, X_pred = _stand_in_unknown(x_r, x_post, x_pred, X_pred)
    d, d_dot, grad_r, grad_h = _geometry(x_r, x_post, cfg.k_phi, robot)
    if algorithm == "sea":
        lam = sea_margin(grad_h, X_pred, cfg)
    else:
        lam = np.full(d.shape, cfg.lambda_ssa)
    d_star = cfg.d_min**2 + (cfg.eta_r + lam) * cfg.ts  # D* (Sec. VI-B)
    phi = d_star - d * d - cfg.k_phi * d_dot
    xh_dot = (x_pred - x_post) / cfg.ts  # x_hat_dot of (9), (28)
    S = -cfg.eta_r - lam - (grad_h * xh_dot).sum(axis=1) - grad_r @ f_r  # (9), (28)
    return _finish(grad_r @ g_r, S, phi, lam, d_star, known)  # L of (7)
