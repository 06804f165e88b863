"""Adversarial safe-set QPs and an exact long-double reference, written apart from the solver.

The reference works in the raw coordinates of the problem, in np.longdouble,
with no scaling: it shares nothing with `sea_mujoco.control._qp_kernels` but the idea
that a 2-D QP or LP over a polygon is decided by enumerating its vertices and
active sets. Used by tests/test_qp.py (a seeded sample) and by
scripts/qp_adversarial.py (the full set).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from fractions import Fraction
from itertools import combinations
from typing import NamedTuple

import numpy as np

LD = np.longdouble

#: tau (largest row violation / (|L_j| * box diagonal), minimised over the box)
#: at or below this: feasible up to the rounding of the data to doubles.
FEASIBLE_TAU = 1e-15
#: above this: clearly infeasible. Between the two the status may go either way.
INFEASIBLE_TAU = 1e-9


class Problem(NamedTuple):
    u_ref: np.ndarray
    L: np.ndarray
    S: np.ndarray


class Group(NamedTuple):
    """Problems that share Q, the box and the row count: one workspace solves them all."""

    family: str
    Q: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    problems: list[Problem]


class Reference(NamedTuple):
    tau: float  # normalised least largest violation (<= 0: feasible)
    t_star: float  # least largest violation in the rows' own units
    u: np.ndarray  # the exact answer: the projection, or the least-violation answer


# -- the reference ---------------------------------------------------------------------


def _minmax(L, S, lb, ub, w):  # noqa: N803
    """min over the box of max_j w_j (L_j u - S_j), rows with w_j = 0 left out (long double)."""
    rows = [j for j in range(L.shape[0]) if w[j] != 0]
    cand = [np.array([x, y], dtype=LD) for x in (lb[0], ub[0]) for y in (lb[1], ub[1])]
    # one face (u_p fixed) and two rows at equal weighted violation
    for i, j in combinations(rows, 2):
        for p in (0, 1):
            q = 1 - p
            coef = w[i] * L[i, q] - w[j] * L[j, q]
            if coef == 0:
                continue
            for s in (lb[p], ub[p]):
                uq = (w[i] * S[i] - w[j] * S[j] - (w[i] * L[i, p] - w[j] * L[j, p]) * s) / coef
                if lb[q] <= uq <= ub[q]:
                    u = np.empty(2, dtype=LD)
                    u[p], u[q] = s, uq
                    cand.append(u)
    # three rows at equal weighted violation: [w L_r, -1] (u, t) = w S_r
    for i, j, m in combinations(rows, 3):
        M = np.array([[w[r] * L[r, 0], w[r] * L[r, 1], -1] for r in (i, j, m)], dtype=LD)
        rhs = np.array([w[r] * S[r] for r in (i, j, m)], dtype=LD)
        det = np.linalg.det(M.astype(float))
        if det == 0:
            continue
        u = _solve3(M, rhs)[:2]
        if np.all(u >= lb) and np.all(u <= ub):
            cand.append(u)
    P = np.array(cand, dtype=LD)
    wr = np.array([w[j] for j in rows], dtype=LD)
    vals = ((P @ L[rows].T - S[rows]) * wr).max(axis=1) if rows else np.full(len(P), -np.inf)
    best = int(np.argmin(vals))
    return vals[best], P[best]


def _solve3(M, rhs):  # noqa: N803
    """Gaussian elimination with partial pivoting in long double (numpy's solve is double)."""
    A = np.concatenate([M, rhs[:, None]], axis=1).astype(LD)
    n = 3
    for c in range(n):
        p = c + int(np.argmax(np.abs(A[c:, c])))
        A[[c, p]] = A[[p, c]]
        for r in range(c + 1, n):
            A[r] -= A[r, c] / A[c, c] * A[c]
    x = np.zeros(n, dtype=LD)
    for r in range(n - 1, -1, -1):
        x[r] = (A[r, n] - A[r, r + 1 : n] @ x[r + 1 :]) / A[r, r]
    return x


def _project(Q, u_ref, L, S, lb, ub, tol):  # noqa: N803
    """Exact min 1/2 |u - u_ref|_Q^2 over {L u <= S, lb <= u <= ub} (to tol), long double."""
    G = np.vstack([L, np.eye(2, dtype=LD), -np.eye(2, dtype=LD)])
    h = np.concatenate([S, ub, -lb])
    tol = np.concatenate([tol, 1e-17 * (np.abs(np.concatenate([ub, lb])) + (ub - lb).max())])
    ok = np.abs(G).sum(axis=1) > 0
    G, h, tol = G[ok], h[ok], tol[ok]
    Qi = np.linalg.inv(Q.astype(float)).astype(LD)  # refined below
    Qi = Qi + Qi @ (np.eye(2, dtype=LD) - Q @ Qi)  # one Newton step: long-double accurate
    cand = [u_ref.copy()]
    for i in range(len(G)):
        d = Qi @ G[i]
        cand.append(u_ref - d * (G[i] @ u_ref - h[i]) / (G[i] @ d))
    for i, j in combinations(range(len(G)), 2):
        M = np.array([[G[i, 0], G[i, 1], 0], [G[j, 0], G[j, 1], 0], [0, 0, 1]], dtype=LD)
        if G[i, 0] * G[j, 1] - G[i, 1] * G[j, 0] == 0:
            continue
        cand.append(_solve3(M, np.array([h[i], h[j], 0], dtype=LD))[:2])
    P = np.array(cand, dtype=LD)
    feas = np.all(P @ G.T - h <= tol, axis=1)
    if not feas.any():
        return None
    D = P[feas] - u_ref
    cost = np.einsum("ij,jk,ik->i", D, Q, D)
    return P[feas][int(np.argmin(cost))]


def reference(Q, lb, ub, prob: Problem) -> Reference:  # noqa: N803
    """The exact answer of the safe-set QP in long double (see the module docstring)."""
    Q, lb, ub = (np.asarray(x, dtype=LD) for x in (Q, lb, ub))
    u_ref, L, S = (np.asarray(x, dtype=LD) for x in prob)
    diag = np.sqrt(((ub - lb) ** 2).sum())
    norms = np.sqrt((L**2).sum(axis=1))
    zero = norms == 0
    if np.any(zero & (S < 0)):
        tau = np.inf
    else:
        w = np.where(zero, 0, 1 / np.where(zero, 1, norms * diag))
        tau, _ = _minmax(L, S, lb, ub, w)
    scale = norms * diag + np.abs(S)  # the size of each row's terms
    if tau <= FEASIBLE_TAU:  # feasible (to the rounding of the data when tau > 0)
        t_star = 0.0
        relax = (max(tau, 0) + 4e-18) * norms * diag
        u = _project(Q, u_ref, L, S + relax, lb, ub, 2e-17 * scale)
    else:
        const = max([-S[j] for j in range(len(S)) if zero[j]], default=-np.inf)
        t_lp, _ = _minmax(L, S, lb, ub, np.where(zero, 0, 1))
        t_star = max(t_lp, const)
        u = _project(Q, u_ref, L, S + t_star, lb, ub, 2e-17 * (scale + abs(t_star)))
    assert u is not None, "the reference found no candidate"
    return Reference(float(tau), float(t_star), u.astype(float))


# -- the families ----------------------------------------------------------------------


def _spd(rng, cond):
    c, s = np.cos(t := rng.uniform(0, np.pi)), np.sin(t)
    R = np.array([[c, -s], [s, c]])
    scale = 10 ** rng.uniform(-2, 2)
    return scale * R @ np.diag([1.0, 1.0 / cond]) @ R.T


def _box(rng):
    lo = -(10 ** rng.uniform(-1, 0.7, 2))
    hi = 10 ** rng.uniform(-1, 0.7, 2)
    return lo, hi


def _unit(rng):
    t = rng.uniform(0, 2 * np.pi)
    return np.array([np.cos(t), np.sin(t)])


def _in_box(rng, lb, ub, edge=False):
    p = rng.uniform(lb, ub)
    if edge:  # on an edge or at a corner
        p[int(rng.integers(2))] = lb[0] if rng.random() < 0.5 else ub[0]
    return np.clip(p, lb, ub)


def _benign(rng, Q, lb, ub, k):
    L = rng.normal(size=(k, 2))
    p = _in_box(rng, lb, ub)
    S = L @ p + rng.exponential(0.5, k) * (1 if rng.random() < 0.8 else -1)
    return Problem(rng.normal(scale=3.0, size=2), L, S)


def _parallel(rng, Q, lb, ub, k):
    """Rows nearly parallel (angles 1e-9..1e-2), crossing near a box point: wedges and slivers."""
    d = _unit(rng)
    p = _in_box(rng, lb, ub)
    rows, rhs = [], []
    for _ in range(k):
        th = (10 ** rng.uniform(-9, -2)) * rng.choice([-1, 1])
        r = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]) @ d
        r = r * rng.choice([-1.0, 1.0]) if rng.random() < 0.3 else r
        rows.append(r)
        rhs.append(r @ p + rng.choice([0.0, 1e-9, 1e-6, -1e-6]) * np.linalg.norm(ub - lb))
    return Problem(p + rng.normal(scale=2.0, size=2), np.array(rows), np.array(rhs))


def _sliver(rng, Q, lb, ub, k):
    """A strip of width 1e-6..1e-3 (of the box diagonal) through the box, plus other rows."""
    d = _unit(rng)
    p = _in_box(rng, lb, ub)
    width = 10 ** rng.uniform(-6, -3) * np.linalg.norm(ub - lb)
    L = [d, -d]
    S = [d @ p + width / 2, -(d @ p) + width / 2]
    for _ in range(k - 2):
        r = rng.normal(size=2)
        L.append(r)
        S.append(r @ p + rng.exponential(0.3))
    return Problem(rng.normal(scale=3.0, size=2), np.array(L)[:k], np.array(S)[:k])


def _scales(rng, Q, lb, ub, k):
    """Rows scaled 1e-6..1e6 and S up to 1e4, as SEA's margins make."""
    L = rng.normal(size=(k, 2)) * 10 ** rng.uniform(-6, 6, (k, 1))
    if rng.random() < 0.5:
        p = _in_box(rng, lb, ub)
        S = L @ p + 10 ** rng.uniform(-6, 4, k) * rng.choice([1, 1, 1, -1], k)
    else:
        S = rng.choice([-1, 1], k) * 10 ** rng.uniform(-3, 4, k)
    return Problem(rng.normal(scale=3.0, size=2), L, S)


def _zero_rows(rng, Q, lb, ub, k):
    """Rows exactly zero (S >= 0, sometimes < 0) and rows of size 1e-14..1e-8."""
    base = _benign(rng, Q, lb, ub, k)
    L, S = base.L.copy(), base.S.copy()
    for j in range(k):
        r = rng.random()
        if r < 0.3:
            L[j] = 0.0
            S[j] = abs(S[j]) if rng.random() < 0.9 else -abs(S[j])
        elif r < 0.6:
            L[j] *= 10 ** rng.uniform(-14, -8)
            S[j] *= 10 ** rng.uniform(-14, -8)
    return Problem(base.u_ref, L, S)


def _degenerate(rng, Q, lb, ub, k):
    """Several rows through one point (in the box, on an edge or a corner), u_ref beyond it."""
    p = _in_box(rng, lb, ub, edge=rng.random() < 0.5)
    L = np.array([_unit(rng) for _ in range(k)])
    S = L @ p
    out = p + 3.0 * L.sum(axis=0) / max(np.linalg.norm(L.sum(axis=0)), 1e-3)
    return Problem(out, L, S)


def _far(rng, Q, lb, ub, k):
    """u_ref 10..1e6 away from the box."""
    base = _benign(rng, Q, lb, ub, k)
    return Problem(_unit(rng) * 10 ** rng.uniform(1, 6), base.L, base.S)


def _touching(rng, Q, lb, ub, k):
    """Regions that are a line, a point, or meet the box at one corner or edge."""
    kind = rng.integers(3)
    p = _in_box(rng, lb, ub)
    d = _unit(rng)
    if kind == 0:  # a line: d u <= d p and -d u <= -d p
        L, S = [d, -d], [d @ p, -(d @ p)]
    elif kind == 1:  # one corner: a row through the corner excluding the rest of the box
        c = np.array(
            [lb[0] if rng.random() < 0.5 else ub[0], lb[1] if rng.random() < 0.5 else ub[1]]
        )
        inward = np.sign((lb + ub) / 2 - c) * rng.uniform(0.2, 1.0, 2)
        L, S = [inward], [inward @ c]
    else:  # two half-planes touching at p
        e = _unit(rng)
        L, S = [d, -d + 1e-3 * e], [d @ p, (-d + 1e-3 * e) @ p]
    while len(L) < k:
        r = rng.normal(size=2)
        L.append(r)
        S.append(r @ p + rng.exponential(0.5))
    return Problem(rng.normal(scale=3.0, size=2), np.array(L)[:k], np.array(S)[:k])


#: family name -> (problem generator, condition number of Q as a function of rng)
FAMILIES: dict[str, tuple[Callable, Callable]] = {
    "benign": (_benign, lambda r: 10 ** r.uniform(0, 1)),
    "near_parallel": (_parallel, lambda r: 10 ** r.uniform(0, 2)),
    "sliver": (_sliver, lambda r: 10 ** r.uniform(0, 2)),
    "scales": (_scales, lambda r: 10 ** r.uniform(0, 2)),
    "zero_rows": (_zero_rows, lambda r: 10 ** r.uniform(0, 2)),
    "degenerate": (_degenerate, lambda r: 10 ** r.uniform(0, 2)),
    "far_u_ref": (_far, lambda r: 10 ** r.uniform(0, 2)),
    "ill_cond_Q": (_benign, lambda r: 10 ** r.uniform(3, 6)),
    "touching": (_touching, lambda r: 10 ** r.uniform(0, 2)),
}


def groups(seed: int, n_groups_per_family: int, size: int = 10) -> Iterator[Group]:
    """Seeded groups of `size` problems per family, interleaved by family."""
    rng = np.random.default_rng(seed)
    for _ in range(n_groups_per_family):
        for name, (make, cond) in FAMILIES.items():
            Q = _spd(rng, cond(rng))
            lb, ub = _box(rng)
            k = (
                int(rng.integers(1, 11))
                if name not in ("sliver", "touching")
                else int(rng.integers(2, 11))
            )
            yield Group(name, Q, lb, ub, [make(rng, Q, lb, ub, k) for _ in range(size)])


class Check(NamedTuple):
    """One solver answer judged against the reference."""

    kind: str  # "feasible", "infeasible" or "band" (reference tau between the thresholds)
    wrong_status: bool
    error: float  # |u - u_exact|_inf / box size (NaN for band)
    violation_error: float  # |violation - t*| / row size (0 unless infeasible)
    in_box: bool
    at_rounding: bool = False  # see `_at_rounding`


def _exact_max_violation(L, S, u) -> Fraction:  # noqa: N803
    return max(
        Fraction(L[j, 0]) * Fraction(u[0]) + Fraction(L[j, 1]) * Fraction(u[1]) - Fraction(S[j])
        for j in range(len(S))
    )


def _at_rounding(prob: Problem, u: np.ndarray, ref: Reference, size: float) -> bool:
    """A least-violation answer that differs from the reference only below double rounding.

    Where a row is 1e9 times smaller than the largest one, t* must be known to
    below the rounding of the large rows' values (eps times their size) to place
    the small row's boundary to 1e-6 of the box: beyond double arithmetic, and at
    times beyond the long-double reference too. Such an answer is accepted when,
    in exact rational arithmetic, its largest violation is within 8 eps of the
    rows' size of t* (it is as least-violating as doubles can tell).
    """
    norms = np.linalg.norm(prob.L, axis=1)
    row = float(np.max(norms * size + np.abs(prob.S)))
    live = norms[norms > 0]
    if live.size == 0 or live.min() * size > 1e-9 * row:
        return False
    gap = _exact_max_violation(prob.L, prob.S, u) - Fraction(ref.t_star)
    return abs(float(gap)) <= 8 * 2.220446049250313e-16 * row


def judge(Q, lb, ub, prob: Problem, res) -> Check:  # noqa: N803
    """Compare a QPResult with the exact reference."""
    ref = reference(Q, lb, ub, prob)
    size = float(np.max(ub - lb))
    in_box = bool(np.all(np.isfinite(res.u)) and np.all(res.u >= lb) and np.all(res.u <= ub))
    if ref.tau <= FEASIBLE_TAU:
        kind, wrong = "feasible", res.status != "solved"
    elif ref.tau > INFEASIBLE_TAU:
        kind, wrong = "infeasible", res.status != "infeasible"
    else:
        return Check("band", False, float("nan"), 0.0, in_box)
    err = float(np.max(np.abs(res.u - ref.u))) / size
    v_err, at_rounding = 0.0, False
    if kind == "infeasible":
        row = float(np.max(np.linalg.norm(prob.L, axis=1) * size + np.abs(prob.S)))
        v_err = abs(res.violation - ref.t_star) / row
        at_rounding = err > 1e-6 and _at_rounding(prob, res.u, ref, size)
    return Check(kind, wrong, err, v_err, in_box, at_rounding)
