"""Exact 2-D kernels of the safe-set QP, compiled by numba (cache=True).

All of them work on the scaled problem of `sea_mujoco.control.qp`: u = c + h * z with z
in the box [-1, 1]^2, and each live safety row normalised to unit length,
a_j z <= b_j. The box faces are the constraints +-z_i <= 1. A constraint is
"satisfied" when a z - q <= tol * (1 + |q|).

- `prepare`: the scaled rows, which rows matter, and the violation that no u
  can avoid (rows with L_j = 0 and S_j < 0).
- `minmax_lp`: min over the box of max_j w_j (a_j z - b_j), by vertex
  enumeration of the epigraph (3 active constraints among rows and faces).
- `enumerate_qp`: the exact QP by enumeration of every active set of at most
  two constraints; the feasible candidate of least cost is the optimum.
- `polish`: the certificate of a proxsuite answer (see `sea_mujoco.control.qp`).
- `box_qp`: the QP when no row is live, certified, without proxsuite.
"""

from __future__ import annotations

import numba
import numpy as np

_TINY_ROW = 1e-280  # a row with |L_j h|_1 below this is treated as L_j = 0


@numba.njit(cache=True)
def prepare(L, S, c, h, a, b, nrm, live):  # noqa: N803
    """Fill a (k, 2), b (k,), nrm (k,) = |L_j h|, live (k,); return the unavoidable violation.

    A row that the whole box satisfies is not live (a = (1, 0), b = 2, never
    active). A row with L_j h ~ 0 and S_j < 0 is violated by -S_j wherever u is:
    the largest such -S_j is returned (-inf when none).
    """
    const = -np.inf
    for j in range(L.shape[0]):
        a0 = L[j, 0] * h[0]
        a1 = L[j, 1] * h[1]
        r = S[j] - (L[j, 0] * c[0] + L[j, 1] * c[1])
        l1 = abs(a0) + abs(a1)
        live[j] = False
        a[j, 0], a[j, 1], b[j], nrm[j] = 1.0, 0.0, 2.0, 0.0
        if l1 <= r:  # the whole box satisfies the row
            continue
        if l1 < _TINY_ROW:  # L_j = 0 (in effect) and S_j < 0
            const = max(const, -r)
            continue
        m = max(abs(a0), abs(a1))
        x0, x1 = a0 / m, a1 / m
        nn = np.sqrt(x0 * x0 + x1 * x1)
        a[j, 0], a[j, 1] = x0 / nn, x1 / nn
        b[j] = (r / m) / nn
        nrm[j] = m * nn
        live[j] = True
    return const


@numba.njit(cache=True)
def _solve2(p0, p1, pr, q0, q1, qr):
    """Solve [p0 p1; q0 q1] z = [pr; qr] by elimination with partial pivoting.

    Backward stable, unlike Cramer's rule, whose residual grows with the
    condition number (nearly parallel lines). Returns (ok, z0, z1).
    """
    if abs(q0) > abs(p0):
        p0, p1, pr, q0, q1, qr = q0, q1, qr, p0, p1, pr
    if p0 == 0.0:
        return False, 0.0, 0.0
    f = q0 / p0
    d = q1 - f * p1
    if d == 0.0:
        return False, 0.0, 0.0
    z1 = (qr - f * pr) / d
    z0 = (pr - p1 * z1) / p0
    return True, z0, z1


@numba.njit(cache=True)
def _max_weighted(a, b, w, live, const, z0, z1):
    """max(const, max_j w_j (a_j z - b_j)), the max taken from its most accurate tied row.

    Rows tied at a vertex share one exact value, but rounding perturbs row j's
    value by ~ w_j eps (1 + |b_j|): a row of size 1e5 can be off by 1e-11
    where a row of size 1e-6 is off by 1e-15. The tied row with the least
    error gives the value, so that vertices are compared, and t* is fixed,
    as finely as the most sensitive row needs (t* / w_j sets its boundary).
    """
    eps = 4.0 * 2.220446049250313e-16
    t_max, err_max = -np.inf, 0.0
    for j in range(a.shape[0]):
        if live[j]:
            v = w[j] * (a[j, 0] * z0 + a[j, 1] * z1 - b[j])
            if v > t_max:
                t_max, err_max = v, w[j] * eps * (1.0 + abs(b[j]))
    best, best_err = t_max, err_max
    for j in range(a.shape[0]):
        if live[j]:
            err = w[j] * eps * (1.0 + abs(b[j]))
            if err < best_err:
                v = w[j] * (a[j, 0] * z0 + a[j, 1] * z1 - b[j])
                if v >= t_max - (err + err_max):
                    best, best_err = v, err
    return max(best, const)


@numba.njit(cache=True)
def minmax_lp(a, b, w, live, const, z_out):  # noqa: C901
    """min over z in [-1, 1]^2 of max(const, max_j w_j (a_j z - b_j)); z_out gets the argmin.

    Returns t*. The optimum of an LP
    over a pointed polyhedron is a vertex, where 3 constraints of (z, t) are
    active: 2 faces + 1 row (a corner), 1 face + 2 rows, or 3 rows.
    """
    k = a.shape[0]
    best = np.inf
    for s0 in (-1.0, 1.0):  # the corners
        for s1 in (-1.0, 1.0):
            t = _max_weighted(a, b, w, live, const, s0, s1)
            if t < best:
                best, z_out[0], z_out[1] = t, s0, s1
    for i in range(k):
        if not live[i]:
            continue
        for j in range(i + 1, k):
            if not live[j]:
                continue
            # one face z_p = s and w_i (a_i z - b_i) = w_j (a_j z - b_j)
            for p in range(2):
                q = 1 - p
                coef = w[i] * a[i, q] - w[j] * a[j, q]
                if coef == 0.0:
                    continue
                for s in (-1.0, 1.0):
                    zq = (w[i] * b[i] - w[j] * b[j] - (w[i] * a[i, p] - w[j] * a[j, p]) * s) / coef
                    if not abs(zq) <= 1.0:
                        continue
                    z0, z1 = (s, zq) if p == 0 else (zq, s)
                    t = _max_weighted(a, b, w, live, const, z0, z1)
                    if t < best:
                        best, z_out[0], z_out[1] = t, z0, z1
            # three rows: w_r (a_r z - b_r) = t for r = i, j, l
            for m in range(j + 1, k):
                if not live[m]:
                    continue
                # subtract row i from rows j and m: two equations in z
                p0 = w[j] * a[j, 0] - w[i] * a[i, 0]
                p1 = w[j] * a[j, 1] - w[i] * a[i, 1]
                pr = w[j] * b[j] - w[i] * b[i]
                q0 = w[m] * a[m, 0] - w[i] * a[i, 0]
                q1 = w[m] * a[m, 1] - w[i] * a[i, 1]
                qr = w[m] * b[m] - w[i] * b[i]
                ok, z0, z1 = _solve2(p0, p1, pr, q0, q1, qr)
                if not ok:
                    continue
                if not (abs(z0) <= 1.0 and abs(z1) <= 1.0):
                    continue
                t = _max_weighted(a, b, w, live, const, z0, z1)
                if t < best:
                    best, z_out[0], z_out[1] = t, z0, z1
    return best


@numba.njit(cache=True)
def _constraints(a, b, extra, live):
    """Live rows (b + extra) then the faces z0 <= 1, -z0 <= 1, z1 <= 1, -z1 <= 1."""
    k = a.shape[0]
    n_live = 0
    for j in range(k):
        n_live += live[j]
    P = np.empty((n_live + 4, 2))
    q = np.empty(n_live + 4)
    idx = np.empty(n_live + 4, dtype=np.int64)  # row index, or -1 - face
    m = 0
    for j in range(k):
        if live[j]:
            P[m, 0], P[m, 1], q[m], idx[m] = a[j, 0], a[j, 1], b[j] + extra[j], j
            m += 1
    for f in range(4):
        P[m, 0] = 0.0
        P[m, 1] = 0.0
        P[m, f // 2] = 1.0 if f % 2 == 0 else -1.0
        q[m], idx[m] = 1.0, -1 - f
        m += 1
    return P, q, idx


@numba.njit(cache=True)
def _feasible(P, q, tol, z0, z1):
    for i in range(P.shape[0]):
        if P[i, 0] * z0 + P[i, 1] * z1 - q[i] > tol * (1.0 + abs(q[i])):
            return False
    return True


@numba.njit(cache=True)
def _cost(H, g, z0, z1):
    return 0.5 * (H[0, 0] * z0 * z0 + 2.0 * H[0, 1] * z0 * z1 + H[1, 1] * z1 * z1) + (
        g[0] * z0 + g[1] * z1
    )


@numba.njit(cache=True)
def enumerate_qp(H, Hinv, g, a, b, extra, live, tol, z_out):  # noqa: N803
    """Exact min 1/2 z'Hz + g'z s.t. a_j z <= b_j + extra_j (live j), z in [-1, 1]^2.

    Every active set of at most two constraints gives a candidate (the
    minimiser on the intersection of their lines); the optimum is the feasible
    candidate of least cost. Returns whether a candidate was feasible.
    """
    P, q, _ = _constraints(a, b, extra, live)
    m = P.shape[0]
    u0 = -(Hinv[0, 0] * g[0] + Hinv[0, 1] * g[1])
    u1 = -(Hinv[1, 0] * g[0] + Hinv[1, 1] * g[1])
    best = np.inf
    found = False
    if _feasible(P, q, tol, u0, u1):
        best, z_out[0], z_out[1], found = _cost(H, g, u0, u1), u0, u1, True
    for i in range(m):  # one active constraint
        d0 = Hinv[0, 0] * P[i, 0] + Hinv[0, 1] * P[i, 1]
        d1 = Hinv[1, 0] * P[i, 0] + Hinv[1, 1] * P[i, 1]
        s = P[i, 0] * d0 + P[i, 1] * d1
        mu = (P[i, 0] * u0 + P[i, 1] * u1 - q[i]) / s
        z0, z1 = u0 - mu * d0, u1 - mu * d1
        if _feasible(P, q, tol, z0, z1):
            cost = _cost(H, g, z0, z1)
            if cost < best:
                best, z_out[0], z_out[1], found = cost, z0, z1, True
    for i in range(m):  # two active constraints: their lines' crossing
        for j in range(i + 1, m):
            ok, z0, z1 = _solve2(P[i, 0], P[i, 1], q[i], P[j, 0], P[j, 1], q[j])
            if not ok:
                continue
            if _feasible(P, q, tol, z0, z1):
                cost = _cost(H, g, z0, z1)
                if cost < best:
                    best, z_out[0], z_out[1], found = cost, z0, z1, True
    return found


@numba.njit(cache=True)
def _verify(H, g, P, q, act, n_act, tol, dual_tol, z_out):  # noqa: N803, C901
    """Solve the equality QP on the active set `act` and check it is a KKT point."""
    if n_act == 0:
        det = H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]
        z0 = -(H[1, 1] * g[0] - H[0, 1] * g[1]) / det
        z1 = -(-H[1, 0] * g[0] + H[0, 0] * g[1]) / det
        m0 = m1 = 0.0
    elif n_act == 1:
        i = act[0]
        det = H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]
        u0 = -(H[1, 1] * g[0] - H[0, 1] * g[1]) / det
        u1 = -(-H[1, 0] * g[0] + H[0, 0] * g[1]) / det
        d0 = (H[1, 1] * P[i, 0] - H[0, 1] * P[i, 1]) / det
        d1 = (-H[1, 0] * P[i, 0] + H[0, 0] * P[i, 1]) / det
        s = P[i, 0] * d0 + P[i, 1] * d1
        m0 = (P[i, 0] * u0 + P[i, 1] * u1 - q[i]) / s
        m1 = 0.0
        z0, z1 = u0 - m0 * d0, u1 - m0 * d1
    else:
        i, j = act[0], act[1]
        ok, z0, z1 = _solve2(P[i, 0], P[i, 1], q[i], P[j, 0], P[j, 1], q[j])
        if not ok:
            return False
        r0 = -(H[0, 0] * z0 + H[0, 1] * z1 + g[0])  # [P_i P_j] mu = -(Hz + g)
        r1 = -(H[1, 0] * z0 + H[1, 1] * z1 + g[1])
        ok, m0, m1 = _solve2(P[i, 0], P[j, 0], r0, P[i, 1], P[j, 1], r1)
        if not ok:
            return False
    # dual feasibility (complementarity holds by construction: inactive mu = 0,
    # active constraints are met with equality)
    if m0 < -dual_tol or m1 < -dual_tol:
        return False
    # primal feasibility of every constraint
    if not _feasible(P, q, tol, z0, z1):
        return False
    # stationarity: H z + g + sum mu_i P_i = 0 holds for any active set by
    # construction; this checks the arithmetic (rounding grows with cond(H))
    s0 = H[0, 0] * z0 + H[0, 1] * z1 + g[0]
    s1 = H[1, 0] * z0 + H[1, 1] * z1 + g[1]
    size = abs(g[0]) + abs(g[1]) + abs(m0) + abs(m1)
    size += abs(H[0, 0] * z0) + abs(H[0, 1] * z1) + abs(H[1, 0] * z0) + abs(H[1, 1] * z1)
    if n_act >= 1:
        s0 += m0 * P[act[0], 0]
        s1 += m0 * P[act[0], 1]
    if n_act == 2:
        s0 += m1 * P[act[1], 0]
        s1 += m1 * P[act[1], 1]
    if abs(s0) + abs(s1) > 1e-9 * (1.0 + size):  # the arithmetic; the set is judged above
        return False
    z_out[0], z_out[1] = z0, z1
    return True


@numba.njit(cache=True)
def polish(H, g, a, b, live, x, y, zb, tol, dual_tol, z_out):  # noqa: N803, C901
    """Certify a proxsuite answer (x, row duals y, box duals zb) of the scaled problem.

    The candidates for the active set are the constraints with a clearly
    positive multiplier and those tight at x (at most 6 kept, largest
    multipliers first). The set of positive multipliers is tried first, then
    every set of at most two candidates. For each, the equality-constrained QP
    is solved exactly; the first that is a KKT point (primal feasible to tol,
    multipliers >= -dual_tol, stationary) is the optimum, the problem being
    strictly convex. Returns whether one was accepted.
    """
    extra = np.zeros(a.shape[0])
    P, q, idx = _constraints(a, b, extra, live)
    m = P.shape[0]
    mult = np.empty(m)
    for i in range(m):
        f = idx[i]
        if f >= 0:
            mult[i] = y[f]
        else:
            v = zb[(-1 - f) // 2]
            mult[i] = v if (-1 - f) % 2 == 0 else -v
    scale = 1.0 + abs(g[0]) + abs(g[1])
    order = np.argsort(-mult)
    cand = np.full(6, -1, dtype=np.int64)
    n_pos = 0
    n_cand = 0
    for r in range(m):  # positive multipliers, the largest first
        i = order[r]
        if mult[i] > 1e-8 * scale and n_cand < 6:
            cand[n_cand] = i
            n_cand += 1
    n_pos = n_cand
    for r in range(m):  # then the tight constraints
        i = order[r]
        if n_cand < 6 and not mult[i] > 1e-8 * scale:
            if P[i, 0] * x[0] + P[i, 1] * x[1] - q[i] >= -1e-7 * (1.0 + abs(q[i])):
                cand[n_cand] = i
                n_cand += 1
    act = np.full(2, -1, dtype=np.int64)
    if n_pos <= 2:
        act[0], act[1] = cand[0], cand[1]
        if _verify(H, g, P, q, act, n_pos, tol, dual_tol, z_out):
            return True
    for s0 in range(-1, n_cand):  # every set of at most two candidates
        for s1 in range(s0 + 1, n_cand):
            if s0 == -1:
                act[0], n_act = cand[s1], 1
            else:
                act[0], act[1], n_act = cand[s0], cand[s1], 2
            if _verify(H, g, P, q, act, n_act, tol, dual_tol, z_out):
                return True
    return _verify(H, g, P, q, act, 0, tol, dual_tol, z_out)


@numba.njit(cache=True)
def box_qp(H, g, a, b, zero, live, tol, dual_tol, z, c, h, lb, ub, L, S, u, slack):  # noqa: N803
    """The QP when no row is live (the box alone can bind), without proxsuite.

    Each active set of faces (none, one, or one of each coordinate) is put
    through the certificate's own check (`_verify`); the first KKT point found
    is the optimum, the problem being strictly convex. Returns whether one
    passed; if so, z is the answer and u, slack are filled as by `finish`.
    """
    P, q, _ = _constraints(a, b, zero, live)  # the 4 faces: z0 <= 1, -z0 <= 1, z1 <= 1, -z1 <= 1
    act = np.empty(2, dtype=np.int64)
    ok = _verify(H, g, P, q, act, 0, tol, dual_tol, z)
    for f in range(4):
        if not ok:
            act[0] = f
            ok = _verify(H, g, P, q, act, 1, tol, dual_tol, z)
    for f in range(4):  # a corner: a face of z0 and one of z1
        if not ok:
            act[0], act[1] = f // 2, 2 + f % 2
            ok = _verify(H, g, P, q, act, 2, tol, dual_tol, z)
    if ok:
        finish(z, c, h, lb, ub, L, S, u, slack)
    return ok


@numba.njit(cache=True)
def front(u_ref, L, S, c, h, H, lb, ub, tol, dual_tol, a, b, nrm, live, g, z_lp, z, u, slack):  # noqa: N803
    """Check the data, scale it (`prepare`), build g and decide feasibility (`minmax_lp`);
    with no live row, answer at once (`box_qp`).

    Returns (bad, const, tau, boxed): bad = 0, or 1, 2, 3 when u_ref, L or S is not
    finite; const the unavoidable violation; tau the normalised least largest
    violation (+inf when const > 0, the LP being pointless then; 0 when boxed, the LP
    skipped); boxed: no row was live and `box_qp` answered (z, u, slack filled).
    """
    for i in range(u_ref.size):
        if not np.isfinite(u_ref[i]):
            return 1, 0.0, 0.0, False
    for j in range(L.shape[0]):
        if not (np.isfinite(L[j, 0]) and np.isfinite(L[j, 1])):
            return 2, 0.0, 0.0, False
        if not np.isfinite(S[j]):
            return 3, 0.0, 0.0, False
    const = prepare(L, S, c, h, a, b, nrm, live)
    r0 = (u_ref[0] - c[0]) / h[0]
    r1 = (u_ref[1] - c[1]) / h[1]
    g[0] = -(H[0, 0] * r0 + H[0, 1] * r1)
    g[1] = -(H[1, 0] * r0 + H[1, 1] * r1)
    if const > 0.0:
        return 0, const, np.inf, False
    n_live = 0
    for j in range(L.shape[0]):
        n_live += live[j]
    if n_live == 0:  # the box alone binds: no LP needed where box_qp answers
        zero = np.zeros(L.shape[0])
        if box_qp(H, g, a, b, zero, live, tol, dual_tol, z, c, h, lb, ub, L, S, u, slack):
            return 0, const, 0.0, True
    tau = minmax_lp(a, b, np.ones(a.shape[0]), live, -np.inf, z_lp)
    return 0, const, tau, False


@numba.njit(cache=True)
def first_feasible(L, S, c, h, tol):  # noqa: N803
    """Index of the first row of S (C, k) whose set {L u <= S_i} meets the box, to tol; else C.

    Each candidate is scaled (`prepare`) and judged by its least largest
    violation (`minmax_lp`), as in `front`.
    """
    k = L.shape[0]
    a, b, nrm = np.empty((k, 2)), np.empty(k), np.empty(k)
    live, w, z = np.empty(k, dtype=np.bool_), np.ones(k), np.empty(2)
    for i in range(S.shape[0]):
        if prepare(L, S[i], c, h, a, b, nrm, live) > 0.0:
            continue
        if minmax_lp(a, b, w, live, -np.inf, z) <= tol:
            return i
    return S.shape[0]


@numba.njit(cache=True)
def finish(z, c, h, lb, ub, L, S, u, slack):  # noqa: N803
    """u = c + h z clipped to the box, slack = S - L u; returns max(0, -min slack)."""
    for i in range(2):
        u[i] = min(max(c[i] + h[i] * z[i], lb[i]), ub[i])
    worst = 0.0
    for j in range(L.shape[0]):
        slack[j] = S[j] - (L[j, 0] * u[0] + L[j, 1] * u[1])
        worst = max(worst, -slack[j])
    return worst


@numba.njit(cache=True)
def relaxed_bounds(a, b, nrm, live, t, z_lp, q):  # noqa: N803
    """q_j = max(b_j + t / nrm_j, a_j z_lp): the rows met with violation t.

    In exact arithmetic the max is b_j + t / nrm_j (z_lp attains t). In floats
    it keeps the LP's vertex z_lp inside the set and spares the rows that
    attain t the cancellation of b_j + t / nrm_j (both ~1e10 for a row of
    size 1e-6 and S ~ 1e4), which no tolerance could absorb.
    """
    for j in range(a.shape[0]):
        if live[j]:
            q[j] = max(b[j] + t / nrm[j], a[j, 0] * z_lp[0] + a[j, 1] * z_lp[1])
        else:
            q[j] = b[j]
