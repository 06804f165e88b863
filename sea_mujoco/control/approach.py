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

A second backup manoeuvre (`brake` > 0, `Config.approach_brake`) judges the
path of a robot that keeps its velocity for tau_0 and then brakes at a_b to a
stop, instead of the velocity held over the window (`_backup`). Braking moves
that path back for every human, so where two humans flank the path (each row
asking for a turn away from its human, the speed without authority on either)
both ask to brake. The controller uses its rows where those of the velocity
held leave no safe control.

The go backups (`go` = +-a_g, `Config.approach_go`), for a robot whose state begins
[x, y, v, theta] (`heading_state`), judge the path it drives accelerating from now
at a_g along its heading to the speed cap, the heading held (`_go_backup`). At rest
with a human abeam, n lies across the heading and the throttle has no authority on
the line's closest approach; on the path driven off sideways it has. From rest
that path has moved only a_g tau_0^2 / 2 by tau_0, so its window starts later,
at `go_start` = max(tau_0, tau_g - |v| / a_g) (`Config.approach_go_tau`): the
time the path has been under way for tau_g, counting a speed |v| as |v| / a_g
spent reaching it. A robot under way is judged from tau_0, as on the line. The
controller tries them last, forward then reverse.

The SEA margin is the paper's (27) in distance units: m = 3 sqrt(g X g^T) with
g = dd_c/dx_H = -[n, tau n], the 3-sigma extent of Gamma_j(k) (22) along the
direction of closest approach (tau: tau* made continuous at small |w|, see
`W_SOFT`). SSA's margin is a constant distance.

Every function is pure and vectorised over a leading axis of N rows (humans,
or sampled states for the certificate).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

#: |w|^2 below this (m^2/s^2) counts as no relative motion: tau* = tau_0.
_STILL = 1e-12
#: Relative speed (m/s) below which the SEA margin stops trusting tau*: the
#: margin weighs the velocity uncertainty with tau_m = -r.w / (|w|^2 + W_SOFT^2)
#: (clipped like tau*), so that two agents standing still, whose tau* flips
#: between tau_0 and T with the sign of a noisy w, get a steady margin.
W_SOFT = 0.3
#: The 3 of (27): the margin covers the 3-sigma region Gamma_j(k) (22).
KAPPA = 3.0
_NO_MSEE = np.zeros((1, 4, 4))  # stands in for X_pred under SSA (never read)


class Approach(NamedTuple):
    """Closest approach of N robot-human pairs, and the gradient of its distance."""

    d_c: np.ndarray  # (N,) distance of closest approach, m
    n: np.ndarray  # (N, 2) unit vector from the human to the robot at closest approach
    tau: np.ndarray  # (N,) time of closest approach, s, in [tau_min, T]
    grad_r: np.ndarray  # (N, 2) dd_c/dr
    grad_w: np.ndarray  # (N, 2) dd_c/dw


@numba.njit(cache=True)
def _closest(r0, r1, w0, w1, horizon, tau_min):
    """(d_c, n0, n1, tau) of one pair; see `closest_approach`."""
    ww = w0 * w0 + w1 * w1
    raw = -(r0 * w0 + r1 * w1) / ww if ww > _STILL else 0.0
    tau = min(max(raw, tau_min), horizon)
    c0, c1 = r0 + w0 * tau, r1 + w1 * tau
    d_c = np.sqrt(c0 * c0 + c1 * c1)
    if d_c >= 1e-12:
        return d_c, c0 / d_c, c1 / d_c, tau
    norm = np.sqrt(w1 * w1 + w0 * w0)  # through the human: the side is arbitrary, take w's left
    if norm > 0.0:
        return d_c, -w1 / norm, w0 / norm, tau
    return d_c, 1.0, 0.0, tau


#: Grid cells searched for the closest point of the braking segment (then refined).
_BRAKE_CELLS = 16


@numba.njit(cache=True)
def _brake_point(c0, c1, w0, w1, q0, q1, dhi):
    """delta in [0, dhi] minimising |c + w delta + q delta^2| (the braking segment)."""
    best, f_best = 0.0, np.inf
    step = dhi / _BRAKE_CELLS
    for i in range(_BRAKE_CELLS + 1):
        dl = i * step
        x0, x1 = c0 + w0 * dl + q0 * dl * dl, c1 + w1 * dl + q1 * dl * dl
        f = x0 * x0 + x1 * x1
        if f < f_best:
            best, f_best = dl, f
    lo, hi = max(best - step, 0.0), min(best + step, dhi)
    for _ in range(60):  # golden section on the best cell (|r|^2 is unimodal there)
        a = hi - 0.6180339887498949 * (hi - lo)
        b = lo + 0.6180339887498949 * (hi - lo)
        xa0, xa1 = c0 + w0 * a + q0 * a * a, c1 + w1 * a + q1 * a * a
        xb0, xb1 = c0 + w0 * b + q0 * b * b, c1 + w1 * b + q1 * b * b
        if xa0 * xa0 + xa1 * xa1 < xb0 * xb0 + xb1 * xb1:
            hi = b
        else:
            lo = a
        if hi - lo < 1e-12:
            break
    mid = 0.5 * (lo + hi)
    x0, x1 = c0 + w0 * mid + q0 * mid * mid, c1 + w1 * mid + q1 * mid * mid
    return mid if x0 * x0 + x1 * x1 <= f_best else best


@numba.njit(cache=True)
def _backup(r0, r1, v0, v1, h0, h1, horizon, tau_min, brake):
    """(d, n0, n1, t, h, k): the closest approach of the backup manoeuvre in [tau_0, T].

    r, v: the robot's reference point minus the human, and its velocity v_ref; h0, h1:
    the human's velocity (kept). brake 0: the velocity held, the closest approach of
    r + w t (`_closest`). brake a_b > 0: v_ref for tau_0, then braking at a_b along
    e = v_ref / |v_ref| to a stop, so the robot's offset is v_ref h(t) with
    h = t, then tau_0 + dl - a_b dl^2 / (2 |v_ref|) (dl = t - tau_0), then
    tau_0 + |v_ref| / (2 a_b) once stopped. Returns the distance d at t = t*, its
    unit direction n, t*, and h, k of dd/dv_ref = h n + k (n.e) e (the envelope
    theorem; k = |v_ref| dh/d|v_ref|).
    """
    if brake <= 0.0:  # constant velocity: the closest approach of r + w t
        d, n0, n1, t = _closest(r0, r1, v0 - h0, v1 - h1, horizon, tau_min)
        return d, n0, n1, t, t, 0.0
    sigma = np.sqrt(v0 * v0 + v1 * v1)
    e0, e1 = (v0 / sigma, v1 / sigma) if sigma > 1e-12 else (1.0, 0.0)
    w0, w1 = v0 - h0, v1 - h1
    t_stop = tau_min + sigma / brake
    t, d2 = tau_min, np.inf
    if t_stop > tau_min:  # braking: r + w t - (brake / 2) e (t - tau_0)^2
        dhi = min(t_stop, horizon) - tau_min
        c0, c1 = r0 + w0 * tau_min, r1 + w1 * tau_min
        q0, q1 = -0.5 * brake * e0, -0.5 * brake * e1
        dl = _brake_point(c0, c1, w0, w1, q0, q1, dhi)
        x0, x1 = c0 + w0 * dl + q0 * dl * dl, c1 + w1 * dl + q1 * dl * dl
        t, d2 = tau_min + dl, x0 * x0 + x1 * x1
    if t_stop < horizon:  # stopped: r + v_ref (tau_0 + sigma / 2 a) - v_H t
        s = tau_min + sigma / (2.0 * brake)
        a0, a1 = r0 + v0 * s, r1 + v1 * s
        hh = h0 * h0 + h1 * h1
        ts = (a0 * h0 + a1 * h1) / hh if hh > _STILL else t_stop
        ts = min(max(ts, max(t_stop, tau_min)), horizon)
        x0, x1 = a0 - h0 * ts, a1 - h1 * ts
        if x0 * x0 + x1 * x1 < d2:
            t, d2 = ts, x0 * x0 + x1 * x1
    if t > t_stop or t_stop <= tau_min:  # h and k of dd/dv_ref = h n + k (n.e) e
        h, k = tau_min + sigma / (2.0 * brake), sigma / (2.0 * brake)
    else:
        dl = t - tau_min
        k = brake * dl * dl / (2.0 * sigma)
        h = t - k
    if t <= t_stop:
        x0 = r0 + w0 * t - 0.5 * brake * e0 * (t - tau_min) ** 2
        x1 = r1 + w1 * t - 0.5 * brake * e1 * (t - tau_min) ** 2
    else:
        x0, x1 = r0 + v0 * h - h0 * t, r1 + v1 * h - h1 * t
    d = np.sqrt(x0 * x0 + x1 * x1)
    if d >= 1e-12:
        return d, x0 / d, x1 / d, t, h, k
    norm = np.sqrt(w0 * w0 + w1 * w1)  # through the human: the side is arbitrary
    if norm > 0.0:
        return d, -w1 / norm, w0 / norm, t, h, k
    return d, 1.0, 0.0, t, h, k


@numba.njit(cache=True)
def _go_backup(r0, r1, v, c, sn, h0, h1, horizon, tau_min, go, v_max):
    """(d, n0, n1, t, ds/dv, s): the closest approach over [tau_0, T] of a robot that
    accelerates from now at `go` (m/s^2, signed: > 0 forward) along its heading
    [c, sn], its speed v capped at +-v_max, the heading held, to a human walking on
    at [h0, h1]. r: its reference point minus the human now. The path is the
    reference point plus s(t) e, s = v t + go t^2 / 2 until the cap at t_c, then
    on at the cap; ds/dv = min(t, t_c) (t where the speed is held from the start).
    Returns the distance d at t = t*, its unit direction n (human to robot), t*,
    ds/dv and s there (the envelope theorem gives dd/dv = (n.e) ds/dv and
    dd/dtheta = (n.e_perp)(s + l)).
    """
    cap = v_max if go > 0.0 else -v_max
    t_c = max((cap - v) / go, 0.0)
    t, d2 = tau_min, np.inf
    if t_c > tau_min:  # accelerating: r + (v e - h) t + (go / 2) e t^2, as delta = t - tau_0
        dhi = min(t_c, horizon) - tau_min
        w0, w1 = v * c - h0 + go * tau_min * c, v * sn - h1 + go * tau_min * sn
        s0 = v * tau_min + 0.5 * go * tau_min * tau_min
        c0, c1 = r0 + s0 * c - h0 * tau_min, r1 + s0 * sn - h1 * tau_min
        dl = _brake_point(c0, c1, w0, w1, 0.5 * go * c, 0.5 * go * sn, dhi)
        x0 = c0 + w0 * dl + 0.5 * go * c * dl * dl
        x1 = c1 + w1 * dl + 0.5 * go * sn * dl * dl
        t, d2 = tau_min + dl, x0 * x0 + x1 * x1
    if t_c < horizon:  # at the cap (or held): r + s(t_c) e + v_c e (t - t_c) - h t
        v_c = v + go * t_c
        s_c = v * t_c + 0.5 * go * t_c * t_c
        a0, a1 = r0 + (s_c - v_c * t_c) * c, r1 + (s_c - v_c * t_c) * sn
        d, _, _, tl = _closest(a0, a1, v_c * c - h0, v_c * sn - h1, horizon, max(t_c, tau_min))
        if d * d < d2:
            t = tl
    if t < t_c:
        s, ds_dv = v * t + 0.5 * go * t * t, t
    else:
        s = v * t_c + 0.5 * go * t_c * t_c + (v + go * t_c) * (t - t_c)
        ds_dv = t_c if t_c > 0.0 else t
    x0, x1 = r0 + s * c - h0 * t, r1 + s * sn - h1 * t
    d = np.sqrt(x0 * x0 + x1 * x1)
    if d >= 1e-12:
        return d, x0 / d, x1 / d, t, ds_dv, s
    return d, -sn, c, t, ds_dv, s  # through the human: the side is arbitrary, take the left


@numba.njit(cache=True)
def go_start(tau_min: float, go_tau: float, speed: float, a_g: float, horizon: float) -> float:
    """Where the go backup's window starts (s): max(tau_0, tau_g - |v| / a_g), at most
    T; tau_0 where tau_g is 0. speed v (m/s), a_g (m/s^2) != 0."""
    return min(max(tau_min, go_tau - abs(speed) / abs(a_g)), horizon)


def heading_state(robot) -> bool:
    """Whether a robot's state begins [x, y, v, theta] (`Robot.state_names`; the paper's
    vehicle when it has none) with its reference point l ahead along theta: the go
    backup (`Config.approach_go`) judges such a robot accelerating along its heading."""
    names = tuple(getattr(robot, "state_names", ("x", "y", "v", "theta")))
    return names[:4] == ("x", "y", "v", "theta")


#: Grid cells searched for the closest point of an arc (then refined): at the car's
#: full lock and top speed (2.7 rad/s) a cell of a 5 s window turns it 0.4 rad.
_ARC_CELLS = 32
#: |kappa s| below this takes the arc's series (its closed forms divide by kappa^2).
_ARC_SERIES = 1e-2
#: The most the arc turns the heading (rad); the judged path goes on along its tangent:
#: held over T at full lock the car would circle (2.7 rad/s), past humans it has left.
ARC_TURN = 0.5 * np.pi


def arc_wheelbase(robot) -> float:
    """The wheelbase L (m) of the arc a robot's state holds (`Robot.arc_wheelbase`: the
    bicycle's), for `Config.approach_arc`; 0.0 for a robot without one (the line)."""
    return float(getattr(robot, "arc_wheelbase", 0.0))


@numba.njit(cache=True)
def _arc_offset(s, kappa, look):
    """(a0, a1, b0, b1, q0, q1, k0, k1) of the point l ahead of a rear axle that drives
    an arc length s at curvature kappa, in the frame [e_theta, e_perp] of its start.

    a = the offset from the start; b = d a / ds (the unit tangent plus the
    look-ahead's turn); q = d a / dtheta (a turned by 90 deg); k = d a / d kappa.
    """
    z = kappa * s
    if abs(z) > ARC_TURN:  # turned a quarter: on along the tangent, heading theta + z_c
        zc = ARC_TURN if z > 0.0 else -ARC_TURN
        cz, sz, k2 = np.cos(zc), np.sin(zc), kappa * kappa
        run = s - zc / kappa + look  # the straight run after the turn, to the look-ahead
        a0, a1 = sz / kappa + run * cz, (1.0 - cz) / kappa + run * sz
        k0, k1 = (zc * cz - sz) / k2, (zc * sz - 1.0 + cz) / k2
        return a0, a1, cz, sz, -a1, a0, k0, k1
    cz, sz = np.cos(z), np.sin(z)
    if abs(z) < _ARC_SERIES:  # A = sin(z) / kappa, B = (1 - cos z) / kappa and their d/dkappa
        z2 = z * z
        A, B = s * (1.0 - z2 / 6.0 + z2 * z2 / 120.0), s * (0.5 * z - z * z2 / 24.0)  # noqa: N806
        A_k = s * s * (-z / 3.0 + z * z2 / 30.0)  # noqa: N806
        B_k = s * s * (0.5 - z2 / 8.0 + z2 * z2 / 144.0)  # noqa: N806
    else:
        A, B = sz / kappa, (1.0 - cz) / kappa  # noqa: N806
        A_k = (z * cz - sz) / (kappa * kappa)  # noqa: N806
        B_k = (z * sz - 1.0 + cz) / (kappa * kappa)  # noqa: N806
    a0, a1 = A + look * cz, B + look * sz
    b0, b1 = cz - look * kappa * sz, sz + look * kappa * cz
    return a0, a1, b0, b1, -a1, a0, A_k - look * s * sz, B_k + look * s * cz


@numba.njit(cache=True)
def _arc_length(t, v, tau_min, brake):
    """(s, ds/dv, ds/dt): the arc length (m, signed) driven by t under the backup: speed
    v held (brake 0), or held for tau_0 and then braked at a_b to a stop."""
    if brake <= 0.0 or t <= tau_min:
        return v * t, t, v
    sp = abs(v)
    t_stop = tau_min + sp / brake
    if t < t_stop:
        dl = t - tau_min
        return v * t - np.sign(v) * 0.5 * brake * dl * dl, t, v - np.sign(v) * brake * dl
    return v * (tau_min + 0.5 * sp / brake), tau_min + sp / brake, 0.0


@numba.njit(cache=True)
def _arc_gap(t, x0, x1, v, c, sn, kappa, look, h0, h1, hv0, hv1, tau_min, brake):
    """(r0, r1, ds/dv, ds/dt, offset): the look-ahead point on the arc minus the human at
    time t (world frame), the arc length's derivatives and `_arc_offset` there."""
    s, ds_dv, ds_dt = _arc_length(t, v, tau_min, brake)
    a = _arc_offset(s, kappa, look)
    r0 = x0 + c * a[0] - sn * a[1] - h0 - hv0 * t
    return r0, x1 + sn * a[0] + c * a[1] - h1 - hv1 * t, ds_dv, ds_dt, a


@numba.njit(cache=True)
def _arc_backup(x0, x1, v, theta, kappa, look, h0, h1, hv0, hv1, horizon, tau_min, brake):
    """(d, n0, n1, t, g_x, g_y, g_v, g_theta, g_kappa): the closest approach over [tau_0, T]
    of a robot that holds its path's curvature (a bicycle: kappa = tan(delta) / L) and
    its speed v (brake 0) or brakes at a_b after tau_0, judged at its point l ahead of
    the rear axle, to a human walking on at [hv0, hv1]. d at t = t*, its unit direction
    n (human to robot) and dd/d[x, y, v, theta, kappa] there (the envelope theorem).
    The arc can curl back within T, so the search is a grid then a golden section.
    """
    c, sn = np.cos(theta), np.sin(theta)
    step = (horizon - tau_min) / _ARC_CELLS
    best, f_best = tau_min, np.inf
    for i in range(_ARC_CELLS + 1):
        t = tau_min + i * step
        r = _arc_gap(t, x0, x1, v, c, sn, kappa, look, h0, h1, hv0, hv1, tau_min, brake)
        f = r[0] * r[0] + r[1] * r[1]
        if f < f_best:
            best, f_best = t, f
    cell_lo, cell_hi = max(best - step, tau_min), min(best + step, horizon)
    lo, hi = cell_lo, cell_hi
    for _ in range(50):  # golden section on the best cell
        if hi - lo < 1e-9:
            break
        ta = hi - 0.6180339887498949 * (hi - lo)
        tb = lo + 0.6180339887498949 * (hi - lo)
        ra = _arc_gap(ta, x0, x1, v, c, sn, kappa, look, h0, h1, hv0, hv1, tau_min, brake)
        rb = _arc_gap(tb, x0, x1, v, c, sn, kappa, look, h0, h1, hv0, hv1, tau_min, brake)
        if ra[0] * ra[0] + ra[1] * ra[1] < rb[0] * rb[0] + rb[1] * rb[1]:
            hi = tb
        else:
            lo = ta
    mid = 0.5 * (lo + hi)
    r = _arc_gap(mid, x0, x1, v, c, sn, kappa, look, h0, h1, hv0, hv1, tau_min, brake)
    t = mid if r[0] * r[0] + r[1] * r[1] <= f_best else best
    for _ in range(2):  # Gauss-Newton on r.r_dot = 0: the section leaves t* to ~1e-7 s
        r0, r1, _, ds_dt, a = _arc_gap(
            t, x0, x1, v, c, sn, kappa, look, h0, h1, hv0, hv1, tau_min, brake
        )
        b0, b1 = a[2], a[3]
        u0, u1 = (c * b0 - sn * b1) * ds_dt - hv0, (sn * b0 + c * b1) * ds_dt - hv1  # r_dot
        uu = u0 * u0 + u1 * u1
        if uu <= _STILL:
            break
        tn = min(max(t - (r0 * u0 + r1 * u1) / uu, cell_lo), cell_hi)
        g = _arc_gap(tn, x0, x1, v, c, sn, kappa, look, h0, h1, hv0, hv1, tau_min, brake)
        if g[0] * g[0] + g[1] * g[1] > (r0 * r0 + r1 * r1) * (1.0 + 1e-12):  # worse: keep t
            break
        t = tn
    r0, r1, ds_dv, _, a = _arc_gap(
        t, x0, x1, v, c, sn, kappa, look, h0, h1, hv0, hv1, tau_min, brake
    )
    _, _, b0, b1, q0, q1, k0, k1 = a
    d = np.sqrt(r0 * r0 + r1 * r1)
    if d >= 1e-12:
        n0, n1 = r0 / d, r1 / d
    else:  # through the human: the side is arbitrary, take the path's left
        n0, n1 = -(sn * b0 + c * b1), c * b0 - sn * b1
        norm = np.sqrt(n0 * n0 + n1 * n1)
        n0, n1 = (n0 / norm, n1 / norm) if norm > 0.0 else (1.0, 0.0)
    ne, np_ = n0 * c + n1 * sn, -n0 * sn + n1 * c  # n in the start's frame
    g_v = (ne * b0 + np_ * b1) * ds_dv
    g_theta = ne * q0 + np_ * q1
    g_kappa = ne * k0 + np_ * k1
    return d, n0, n1, t, n0, n1, g_v, g_theta, g_kappa


@numba.njit(cache=True)
def nearest_pass(p_ref: np.ndarray, v_ref: np.ndarray, x_h: np.ndarray, horizon: float) -> float:
    """The least distance (m) over t in [0, T] between p_ref + v_ref t and the known
    humans x_h (K, 4: [x, y, vx, vy], world frame; a row with a NaN is unknown) walking
    on at their velocity; inf where none is known. The rows judge the approach from
    tau_0 on (`closest_approach`); the evasion's trigger asks this from now on."""
    best = np.inf
    for j in range(x_h.shape[0]):
        h = x_h[j]
        if not (
            np.isfinite(h[0]) and np.isfinite(h[1]) and np.isfinite(h[2]) and np.isfinite(h[3])
        ):
            continue
        r0, r1 = p_ref[0] - h[0], p_ref[1] - h[1]
        d = _closest(r0, r1, v_ref[0] - h[2], v_ref[1] - h[3], horizon, 0.0)[0]
        best = min(best, d)
    return best


@numba.njit(cache=True)
def _closest_all(r, w, horizon, tau_min, d_c, n, tau):
    for i in range(r.shape[0]):
        d_c[i], n[i, 0], n[i, 1], tau[i] = _closest(
            r[i, 0], r[i, 1], w[i, 0], w[i, 1], horizon, tau_min
        )


def closest_approach(r: np.ndarray, w: np.ndarray, horizon: float, tau_min: float) -> Approach:
    """Closest approach of r + w t over t in [tau_min, horizon].

    Args:
        r: (N, 2) robot reference point minus human position, m.
        w: (N, 2) robot reference velocity minus human velocity, m/s.
        horizon: T, s; tau_min: the earliest time judged, s (0 <= tau_min <= T;
            the rows take tau_0 > 0).
    Returns:
        An `Approach` with the analytic gradient of d_c (envelope theorem:
        dd_c/dr = n, dd_c/dw = tau* n). Where the approach passes through the
        human (d_c = 0), n is taken perpendicular to w (to the left).
    """
    r, w = np.ascontiguousarray(r, dtype=float), np.ascontiguousarray(w, dtype=float)
    N = r.shape[0]  # noqa: N806
    d_c, n, tau = np.empty(N), np.empty((N, 2)), np.empty(N)
    _closest_all(r, w, float(horizon), float(tau_min), d_c, n, tau)
    return Approach(d_c, n, tau, n, tau[:, None] * n)


@numba.njit(cache=True)
def _extent(g0, g1, g2, g3, X):  # noqa: N803
    """KAPPA sqrt(g X g^T) for one pair (27 in distance units)."""
    g = (g0, g1, g2, g3)
    quad = 0.0
    for a in range(4):
        row = 0.0
        for b in range(4):
            row += X[a, b] * g[b]
        quad += g[a] * row
    return KAPPA * np.sqrt(max(quad, 0.0))


def sea_margin_distance(grad_h: np.ndarray, X_pred: np.ndarray) -> np.ndarray:  # noqa: N803
    """KAPPA sqrt(g X(k+1|k) g^T) per pair (27 in distance units), m.

    Args:
        grad_h: (N, 4) dphi/dx_H (= -dd_c/dx_H; the sign does not matter).
        X_pred: (N, 4, 4) a-priori MSEE X_j(k+1|k).
    """
    return np.array([_extent(*g, X) for g, X in zip(grad_h, X_pred, strict=True)])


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


@numba.njit(cache=True)
def _rows(  # noqa: C901
    p_ref, v_ref, J_p, J_v, f, g, x_r, arc, x_h, x_h_dot, margin, X_pred, sea,  # noqa: N803
    d_min, lookahead, horizon, tau_min, eta, brake, go, v_max, go_tau,
    phi, m_out, L, S, S_res, grad_r, grad_h, d_c, n, tau, phi_now, L_now, S_now,  # noqa: N803
):  # fmt: skip
    """Every row of `approach_rows`; the robot arrays have N rows or 1 (shared by all)."""
    nx, nu = g.shape[1], g.shape[2]
    dd = np.empty(nx)  # dd_c/dx_R
    for i in range(x_h.shape[0]):
        k = i if p_ref.shape[0] > 1 else 0
        r0, r1 = p_ref[k, 0] - x_h[i, 0], p_ref[k, 1] - x_h[i, 1]
        w0, w1 = v_ref[k, 0] - x_h[i, 2], v_ref[k, 1] - x_h[i, 3]
        if arc > 0.0:  # the arc of the curvature held, x_R = [x, y, v, theta, delta]
            cd = np.cos(x_r[k, 4])
            d_c[i], n0, n1, t, dd[0], dd[1], dd[2], dd[3], g_kappa = _arc_backup(
                x_r[k, 0], x_r[k, 1], x_r[k, 2], x_r[k, 3], np.tan(x_r[k, 4]) / arc, lookahead,
                x_h[i, 0], x_h[i, 1], x_h[i, 2], x_h[i, 3], horizon, tau_min, brake,
            )  # fmt: skip
            dd[4] = g_kappa / (arc * cd * cd)  # dkappa/ddelta = 1 / (L cos^2 delta)
        elif go != 0.0:  # accelerating along the heading, x_R = [x, y, v, theta, ...]
            c, sn, v = np.cos(x_r[k, 3]), np.sin(x_r[k, 3]), x_r[k, 2]
            start = go_start(tau_min, go_tau, v, go, horizon)
            d_c[i], n0, n1, t, ds_dv, s_t = _go_backup(
                r0, r1, v, c, sn, x_h[i, 2], x_h[i, 3], horizon, start, go, v_max
            )
            for j in range(nx):
                dd[j] = 0.0
            dd[0], dd[1] = n0, n1
            dd[2] = (n0 * c + n1 * sn) * ds_dv
            if t == start and start > tau_min and start < horizon:  # judged at the start,
                # which moves with |v|: + (dd/dt)(dstart/dv), dd/dt = n.(v(t) e - h)
                v_t = min(max(v + go * t, -v_max), v_max)
                rate = n0 * (v_t * c - x_h[i, 2]) + n1 * (v_t * sn - x_h[i, 3])
                dd[2] -= rate * np.sign(v) / abs(go)
            dd[3] = (-n0 * sn + n1 * c) * (s_t + lookahead)
        else:  # dd_c/dx_R = n J_p + (h n + k (n.e) e) J_v (envelope theorem)
            d_c[i], n0, n1, t, hv, kv = _backup(
                r0, r1, v_ref[k, 0], v_ref[k, 1], x_h[i, 2], x_h[i, 3], horizon, tau_min, brake
            )
            sp = np.sqrt(v_ref[k, 0] ** 2 + v_ref[k, 1] ** 2)
            ne = kv * (n0 * v_ref[k, 0] + n1 * v_ref[k, 1]) / sp**2 if sp > 1e-12 else 0.0
            gv0, gv1 = hv * n0 + ne * v_ref[k, 0], hv * n1 + ne * v_ref[k, 1]  # dd_c/dv_ref
            for j in range(nx):
                # summed as (n J_p) + (g_v J_v), the order the rows were measured in
                dd[j] = (n0 * J_p[k, 0, j] + n1 * J_p[k, 1, j]) + (
                    gv0 * J_v[k, 0, j] + gv1 * J_v[k, 1, j]
                )
        n[i, 0], n[i, 1], tau[i] = n0, n1, t
        grad_h[i, 0], grad_h[i, 1], grad_h[i, 2], grad_h[i, 3] = n0, n1, t * n0, t * n1
        m, m_now = margin[i], margin[i]
        d_now = np.sqrt(r0 * r0 + r1 * r1)
        e0, e1 = r0 / max(d_now, 1e-12), r1 / max(d_now, 1e-12)
        if sea:  # (27) in metres: the 3-sigma extent of Gamma_j along the gradient
            tm = min(max(-(r0 * w0 + r1 * w1) / (w0 * w0 + w1 * w1 + W_SOFT**2), tau_min), horizon)
            m += _extent(n0, n1, tm * n0, tm * n1, X_pred[i])
            m_now += _extent(e0, e1, 0.0, 0.0, X_pred[i])
        m_out[i] = m
        phi[i] = d_min + lookahead + m - d_c[i]
        phi_now[i] = d_min + lookahead + m_now - d_now
        s = -eta - (grad_h[i, 0] * x_h_dot[i, 0] + grad_h[i, 1] * x_h_dot[i, 1])
        s -= grad_h[i, 2] * x_h_dot[i, 2] + grad_h[i, 3] * x_h_dot[i, 3]
        s_now = -eta - (e0 * x_h_dot[i, 0] + e1 * x_h_dot[i, 1])
        for a in range(nu):
            L[i, a] = 0.0
            L_now[i, a] = 0.0
        for j in range(nx):  # dphi/dx_R = -dd_c/dx_R
            gj = -dd[j]
            gn = -(e0 * J_p[k, 0, j] + e1 * J_p[k, 1, j])
            grad_r[i, j] = gj
            s -= gj * f[k, j]
            s_now -= gn * f[k, j]
            for a in range(nu):
                L[i, a] += gj * g[k, j, a]
                L_now[i, a] += gn * g[k, j, a]
        S[i], S_now[i] = s, s_now
        S_res[i] = s - max(phi[i], 0.0) / t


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
    brake: float = 0.0,
    x_r: np.ndarray | None = None,
    arc: float = 0.0,
    go: float = 0.0,
    v_max: float = np.inf,
    go_tau: float = 0.0,
) -> ApproachRows:
    """phi, L and S of the closest-approach index for N pairs (compiled: `_rows`).

    Args:
        p_ref: (N, 2) the robot's reference point, m (world frame).
        v_ref: (N, 2) its drift velocity J_p f, m/s.
        J_p: (N, 2, n) d p_ref / d x_R.
        J_v: (N, 2, n) d v_ref / d x_R.
        f: (N, n) drift of x_R; g: (N, n, m) input matrix (2).
            Each robot array may have 1 row instead of N: one robot for all pairs.
        x_h: (N, 4) human states [H_x, H_y, H_x_dot, H_y_dot] (x_hat(k|k)).
        x_h_dot: (N, 4) their rates (the paper's x_hat_dot: position rate and acceleration).
        margin: (N,) or scalar margin m, metres: SSA's constant, or SEA's
            bound for other uncertainties when X_pred is given.
        d_min, lookahead, horizon, tau_min: d_min (m), l (m), T (s), tau_0 (s).
        eta: required decrease rate of phi where phi >= 0 (m/s).
        X_pred: (N, 4, 4) the a-priori MSEE X_j(k+1|k); when given (SEA), its
            3-sigma extent along the gradient is added to the margin (27).
        brake: a_b (m/s^2) of the braking backup (`_backup`); 0: the velocity held.
        x_r, arc: with arc = the wheelbase L (m) > 0, the backup holds the path's
            curvature tan(delta) / L instead of its velocity (`_arc_backup`): x_r
            (N or 1, 5) are the bicycle states [x, y, v, theta, delta] at the rear
            axle, and the look-ahead point is l ahead of it. 0: the straight line.
        go, v_max: with go = a_g != 0 (m/s^2, signed; arc 0), the go backup: the
            robot accelerates from now at a_g along its heading to the speed cap
            +-v_max (m/s) (`_go_backup`); x_r (N or 1, n) are then states that begin
            [x, y, v, theta] (`heading_state`), the reference point l ahead of (x, y).
        go_tau: tau_g (s) of the go backup: its window starts at `go_start`, from
            tau_g at rest down to tau_0 at |v| >= a_g (tau_g - tau_0). 0: at tau_0.
    Returns:
        `ApproachRows`; L u <= S is phi_dot <= -eta, the safe set (6) (rows are
        meant to be used where phi >= 0); L u <= S_resolve also asks that the
        shortfall phi close by the time of closest approach:
        phi_dot <= -eta - phi / tau*. L_now u <= S_now is the same condition
        for the present distance, which the window [tau_0, T] does not see:
        judging the gap tau_0 ahead, phi alone lets a robot turn toward a human
        it is passing closely.
    """
    robot = [np.ascontiguousarray(a, dtype=float) for a in (p_ref, v_ref, J_p, J_v, f, g)]
    x_h, x_h_dot = (np.ascontiguousarray(a, dtype=float) for a in (x_h, x_h_dot))
    N, (nx, nu) = x_h.shape[0], robot[5].shape[1:]  # noqa: N806
    rows = {a.shape[0] for a in robot}
    if len(rows) > 1 or rows.pop() not in (1, N):  # `_rows` indexes them all alike, unchecked
        names = ("p_ref", "v_ref", "J_p", "J_v", "f", "g")
        got = ", ".join(f"{k} {a.shape}" for k, a in zip(names, robot, strict=True))
        raise ValueError(f"the robot arrays must all have {N} rows (one per human) or 1, got {got}")
    margin = np.ascontiguousarray(np.broadcast_to(np.asarray(margin, dtype=float), (N,)))
    sea = X_pred is not None
    X = np.ascontiguousarray(X_pred, dtype=float) if sea else _NO_MSEE  # noqa: N806
    phi, m_out, S, S_res, d_c, tau, phi_now, S_now = (np.empty(N) for _ in range(8))  # noqa: N806
    L, L_now, grad_r = np.empty((N, nu)), np.empty((N, nu)), np.empty((N, nx))  # noqa: N806
    grad_h, n = np.empty((N, 4)), np.empty((N, 2))
    if arc > 0.0:
        if x_r is None:
            raise ValueError("arc > 0 needs the bicycle states x_r")
        x_arc = np.ascontiguousarray(np.atleast_2d(x_r), dtype=float)
        if x_arc.shape != (robot[0].shape[0], 5):
            raise ValueError(
                f"x_r must be ({robot[0].shape[0]}, 5) bicycle states [x, y, v, theta, delta]"
                f" (one per row of p_ref), got shape {np.shape(x_r)}"
            )
    elif go != 0.0:
        if x_r is None or np.ndim(x_r) not in (1, 2) or np.shape(x_r)[-1] != nx or nx < 4:
            raise ValueError(
                f"go != 0 needs the robot states x_r, (N or 1, {nx}) beginning [x, y, v, theta],"
                f" got {None if x_r is None else np.shape(x_r)}"
            )
        x_arc = np.ascontiguousarray(np.atleast_2d(x_r), dtype=float)
        if x_arc.shape[0] != robot[0].shape[0]:
            raise ValueError(f"x_r must have one row per row of p_ref, got shape {np.shape(x_r)}")
    else:
        x_arc = np.zeros((1, nx))
    _rows(
        *robot, x_arc, float(arc), x_h, x_h_dot, margin, X, sea,
        float(d_min), float(lookahead), float(horizon), float(tau_min), float(eta), float(brake),
        float(go), float(v_max), float(go_tau),
        phi, m_out, L, S, S_res, grad_r, grad_h, d_c, n, tau, phi_now, L_now, S_now,
    )  # fmt: skip
    approach = Approach(d_c, n, tau, n, grad_h[:, 2:])
    return ApproachRows(phi, m_out, L, S, S_res, grad_r, grad_h, approach, phi_now, L_now, S_now)
