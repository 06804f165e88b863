"""The closest-approach safety index: feasible under the robot's bounds by design.

The paper's index phi = D* - d^2 - k_phi d_dot (Sec. VI-B) loses all control
authority when the unicycle stands still with a human abeam: (45) vanishes and
the safe set is empty (issue 8). This index instead measures the distance of
closest approach within a horizon T, the quantity a walker judges ("will we
pass clear?"), at a reference point of the robot:

    r = p_ref - p_H,  w = v_ref - v_H,            (relative position, velocity)
    tau* = clip(-r.w / |w|^2, tau_0, T),          (time of closest approach)
    d_c = |r + w tau*|,  n = (r + w tau*) / d_c,  (its distance and direction)
    phi = d_min + l + m - d_c                      (m: SSA / SEA margin, metres)

Rows follow the paper's (6-8) with this phi: L = dphi/dx_R g, and
S = -eta - dphi/dx_R f - dphi/dx_H x_H_dot. By the envelope theorem
dphi/dr = -n and dphi/dw = -tau* n, so phi_dot carries the robot's acceleration
weighted by tau* along n: the direction that opens the gap. For a human
crossing in front of a robot at rest, n lies along the robot's heading, where
it can accelerate. For the unicycle the reference point is l metres ahead of
the base (a look-ahead point), so the heading rate moves it sideways and the
two inputs never both lose authority. The approach is judged no earlier than
tau_0 > 0: at tau* = 0 the robot's acceleration would drop out of phi_dot (the
relative degree would become 2, as in the paper's index), while with tau_0 it
keeps the weight tau_0; where the closest approach is less than tau_0 away,
the distance at tau_0 is already growing (n.w >= 0), so the rate term helps.
What the window does not see, the present distance of a human being passed
closely, has rows of its own (`L_now`, `S_now`) that the controller keeps
where they fit.

The SEA margin is the paper's (27) in distance units: m = 3 sqrt(g X g^T) with
g = dd_c/dx_H = -[n, tau n], the 3-sigma extent of Gamma_j(k) (22) along the
direction of closest approach (tau: tau* made continuous at small |w|, see
`W_SOFT`). SSA's margin is a constant distance.

Every function is pure and vectorised over a leading axis of N rows (humans,
or sampled states for the certificate).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: |w|^2 below this (m^2/s^2) counts as no relative motion: tau* = tau_0.
_STILL = 1e-12
#: Relative speed (m/s) below which the SEA margin stops trusting tau*: the
#: margin weighs the velocity uncertainty with tau_m = -r.w / (|w|^2 + W_SOFT^2)
#: (clipped like tau*), so that two agents standing still, whose tau* flips
#: between tau_0 and T with the sign of a noisy w, get a steady margin.
W_SOFT = 0.3


class Approach(NamedTuple):
    """Closest approach of N robot-human pairs, and the gradient of its distance."""

    d_c: np.ndarray  # (N,) distance of closest approach, m
    n: np.ndarray  # (N, 2) unit vector from the human to the robot at closest approach
    tau: np.ndarray  # (N,) time of closest approach, s, in [tau_min, T]
    grad_r: np.ndarray  # (N, 2) dd_c/dr
    grad_w: np.ndarray  # (N, 2) dd_c/dw


def closest_approach(r: np.ndarray, w: np.ndarray, horizon: float, tau_min: float) -> Approach:
    """Closest approach of r + w t over t in [tau_min, horizon].

    Args:
        r: (N, 2) robot reference point minus human position, m.
        w: (N, 2) robot reference velocity minus human velocity, m/s.
        horizon: T, s; tau_min: the earliest time judged, s (0 < tau_min <= T).
    Returns:
        An `Approach` with the analytic gradient of d_c (envelope theorem:
        dd_c/dr = n, dd_c/dw = tau* n). Where the approach passes through the
        human (d_c = 0), n is taken perpendicular to w (to the left).
    """
    ww = np.einsum("ij,ij->i", w, w)
    moving = ww > _STILL
    raw = np.where(moving, -np.einsum("ij,ij->i", r, w) / np.where(moving, ww, 1.0), 0.0)
    tau = np.clip(raw, tau_min, horizon)
    c = r + w * tau[:, None]
    d_c = np.sqrt(np.einsum("ij,ij->i", c, c))
    hit = d_c < 1e-12
    if hit.any():  # through the human: the side is arbitrary, take w's left
        left = np.column_stack([-w[:, 1], w[:, 0]])
        norm = np.sqrt(np.einsum("ij,ij->i", left, left))
        fallback = np.where((norm > 0)[:, None], left / np.where(norm > 0, norm, 1.0)[:, None], 0.0)
        fallback[norm == 0] = (1.0, 0.0)
        c = np.where(hit[:, None], fallback, c)
    n = c / np.where(hit, 1.0, d_c)[:, None]
    return Approach(d_c, n, tau, n, tau[:, None] * n)


class ApproachRows(NamedTuple):
    """Rows of the safe set (6) for the closest-approach index, one per pair."""

    phi: np.ndarray  # (N,) index at the estimate, m
    margin: np.ndarray  # (N,) the margin m inside phi, m
    L: np.ndarray  # (N, m) dphi/dx_R g (7)
    S: np.ndarray  # (N,) right-hand side when phi >= 0 (8), m/s
    S_resolve: np.ndarray  # (N,) S - phi / tau*: close the shortfall by the closest approach
    grad_r: np.ndarray  # (N, n) dphi/dx_R
    grad_h: np.ndarray  # (N, 4) dphi/dx_H
    approach: Approach
    # The present distance, as a second index phi_now = d_min + l + m_now - |r|
    # (m_now: the margin's position part): rows meant to be kept where they fit.
    phi_now: np.ndarray  # (N,) m
    L_now: np.ndarray  # (N, m)
    S_now: np.ndarray  # (N,) m/s


def approach_rows(
    p_ref: np.ndarray,
    v_ref: np.ndarray,
    J_p: np.ndarray,  # noqa: N803
    J_v: np.ndarray,  # noqa: N803
    f: np.ndarray,
    g: np.ndarray,
    x_h: np.ndarray,
    x_h_dot: np.ndarray,
    margin: np.ndarray | float,
    d_min: float,
    lookahead: float,
    horizon: float,
    tau_min: float,
    eta: float,
    X_pred: np.ndarray | None = None,  # noqa: N803
) -> ApproachRows:
    """phi, L and S of the closest-approach index for N pairs.

    Args:
        p_ref: (N, 2) the robot's reference point, m (world frame).
        v_ref: (N, 2) its drift velocity J_p f, m/s.
        J_p: (N, 2, n) d p_ref / d x_R.
        J_v: (N, 2, n) d v_ref / d x_R.
        f: (N, n) drift of x_R; g: (N, n, m) input matrix (2).
        x_h: (N, 4) human states [H_x, H_y, H_x_dot, H_y_dot] (x_hat(k|k)).
        x_h_dot: (N, 4) their rates (the paper's x_hat_dot: position rate and acceleration).
        margin: (N,) or scalar margin m, metres: SSA's constant, or SEA's
            bound for other uncertainties when X_pred is given.
        d_min, lookahead, horizon, tau_min: d_min (m), l (m), T (s), tau_0 (s).
        eta: required decrease rate of phi where phi >= 0 (m/s).
        X_pred: (N, 4, 4) the a-priori MSEE X_j(k+1|k); when given (SEA), its
            3-sigma extent along the gradient is added to the margin (27).
    Returns:
        `ApproachRows`; L u <= S is phi_dot <= -eta, the safe set (6) (rows are
        meant to be used where phi >= 0); L u <= S_resolve also asks that the
        shortfall phi close by the time of closest approach:
        phi_dot <= -eta - phi / tau*. L_now u <= S_now is the same condition
        for the present distance, which the window [tau_0, T] does not see:
        judging the gap tau_0 ahead, phi alone lets a robot turn toward a human
        it is passing closely.
    """
    r = p_ref - x_h[:, :2]
    w = v_ref - x_h[:, 2:]
    a = closest_approach(r, w, horizon, tau_min)
    grad_h = np.hstack([a.grad_r, a.grad_w])  # dphi/dx_H: r and w fall as p_H, v_H grow
    margin_o = margin
    margin = np.broadcast_to(np.asarray(margin, dtype=float), a.d_c.shape)
    if X_pred is not None:
        ww = np.einsum("ij,ij->i", w, w) + W_SOFT**2
        tau_m = np.clip(-np.einsum("ij,ij->i", r, w) / ww, tau_min, horizon)
        margin = margin + sea_margin_distance(np.hstack([a.n, tau_m[:, None] * a.n]), X_pred)
    phi = d_min + lookahead + margin - a.d_c
    grad_r = -np.einsum("ki,kij->kj", a.grad_r, J_p) - np.einsum("ki,kij->kj", a.grad_w, J_v)
    L = np.einsum("kj,kjm->km", grad_r, g)
    S = -eta - np.einsum("kj,kj->k", grad_r, f) - np.einsum("kj,kj->k", grad_h, x_h_dot)
    S_resolve = S - np.maximum(phi, 0.0) / a.tau
    d_now = np.sqrt(np.einsum("ij,ij->i", r, r))
    n_now = r / np.maximum(d_now, 1e-12)[:, None]
    m_now = np.broadcast_to(np.asarray(margin_o, dtype=float), d_now.shape)
    if X_pred is not None:
        m_now = m_now + sea_margin_distance(np.hstack([n_now, 0.0 * n_now]), X_pred)
    grad_r_now = -np.einsum("ki,kij->kj", n_now, J_p)
    S_now = (
        -eta - np.einsum("kj,kj->k", grad_r_now, f) - np.einsum("kj,kj->k", n_now, x_h_dot[:, :2])
    )
    return ApproachRows(
        phi,
        margin,
        L,
        S,
        S_resolve,
        grad_r,
        grad_h,
        a,
        d_min + lookahead + m_now - d_now,
        np.einsum("kj,kjm->km", grad_r_now, g),
        S_now,
    )


def sea_margin_distance(grad_h: np.ndarray, X_pred: np.ndarray, kappa: float = 3.0) -> np.ndarray:  # noqa: N803
    """kappa sqrt(g X(k+1|k) g^T) per pair (27 in distance units), m.

    Args:
        grad_h: (N, 4) dphi/dx_H (= -dd_c/dx_H; the sign does not matter).
        X_pred: (N, 4, 4) a-priori MSEE X_j(k+1|k).
    """
    quad = np.einsum("ki,kij,kj->k", grad_h, X_pred, grad_h)
    return kappa * np.sqrt(np.maximum(quad, 0.0))
