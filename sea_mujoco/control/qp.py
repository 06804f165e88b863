"""The projection onto the set of safe control (16): proxsuite, certified, with an exact fallback.

    min_u 1/2 (u - u_ref)^T Q (u - u_ref)   s.t.  L u <= S,  u_min <= u <= u_max

proxsuite 0.8 alone is not reliable on this problem: on adversarial data it
marks wrong answers solved, gives false "primal infeasible" verdicts and can
run for seconds (DESIGN.md, "Facts measured"). So every solve goes:

1. **Scale.** u = c + h z maps the box onto z in [-1, 1]^n; each row is divided
   by its length (a_j z <= b_j, |a_j| = 1); rows the whole box satisfies are
   left out (proxsuite gets z_1 <= 2 in their place); the cost is divided by
   lambda_max(h Q h). Rows from 1e-6 to 1e6 then look alike to every stage.
2. **Feasible?** In 2-D, exactly: tau* = min over the box of max_j (a_j z - b_j)
   by vertex enumeration (`_qp_kernels.minmax_lp`); feasible when
   tau* <= FEASIBILITY_TOL (1e-12 of the half box). For n > 2 an LP (HiGHS).
3. **proxsuite, on a budget**: `max_iter_in = 1`, `max_iter = MAX_ITER`, the
   dense workspace reused across solves (only g, C and the upper bounds change).
   When no row is live (the usual step: no human near), only the box can bind:
   in 2-D the active sets of faces are tried by the certificate's own KKT
   check (step 4) instead (`_qp_kernels.box_qp`); should none pass, proxsuite
   answers as for any other problem.
4. **Certificate (polish and verify).** The active set is read off proxsuite's
   multipliers (and, failing that, the rows tight at its x); the equality-
   constrained QP on that set is solved exactly, and the result is accepted
   only if it is a KKT point: primal feasible on the unit rows (PRIMAL_TOL),
   multipliers >= -1e-9 lambda_min (an error below 1e-9 half box), stationary
   to rounding; complementarity holds by construction. A residual threshold
   alone cannot tell right from wrong answers; this check can.
5. **Fallback.** If the certificate fails (or the budget ran out with no
   certifiable answer), an exact method answers: active-set enumeration in
   2-D, daqp through qpsolvers for n > 2. `SafeSetQP.fallbacks` counts them.
6. **Least violation** when no u in the box meets every row. First the least
   largest violation t* = min_u max_j (L_j u - S_j) over the box (in the rows'
   own units; the 2-D LP by vertex enumeration), then u_ref projected in the
   Q-norm onto {L u <= S + t*} within the box (the exact enumeration again).
   Status INFEASIBLE, `violation` = max_j (L_j u - S_j) = t*. Rows tied at the
   LP's vertex give t* from the one least perturbed by rounding, and the
   bounds S + t* are kept through that vertex (`_qp_kernels.relaxed_bounds`):
   a row of size 1e-6 next to one of size 1e6 needs both.

Every stage is bounded: the proxsuite budget, one or two min-max LPs of
O(K^3) vertices (O(K^4) work, K rows) and at most one enumeration of O(K^2)
active sets (O(K^3) work). Measured worst solve, K <= 10: under 1 ms
(BENCHMARKS.md).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import proxsuite

from sea_mujoco.control import _qp_kernels as _k
from sea_mujoco.errors import ConfigError

_px = proxsuite.proxqp
_INF = 1e20  # proxsuite's stand-in for an absent bound

#: QPResult.status values.
SOLVED = "solved"
INFEASIBLE = "infeasible"

#: proxsuite's outer-iteration budget (with max_iter_in = 1 it bounds the work).
MAX_ITER = 30
#: A constraint a z <= q of the scaled problem holds when a z - q <= PRIMAL_TOL (1 + |q|).
PRIMAL_TOL = 1e-13
#: The same, on the set {L u <= S + t*} of a least-violation answer (t* met to rounding).
LV_TOL = 1e-15
#: The rows are feasible when tau* <= FEASIBILITY_TOL (unit rows, box half-width 1).
FEASIBILITY_TOL = 1e-12


class QPResult(NamedTuple):
    """The answer of one projection."""

    u: np.ndarray  # the safe control, shape (n,), finite and within the bounds
    status: str  # SOLVED, or INFEASIBLE (least-violation answer)
    violation: float  # max_j (L_j u - S_j)^+ in the rows' units; 0.0 when SOLVED
    slack: np.ndarray  # S - L u per row (>= 0 where satisfied)
    iterations: int  # proxsuite's iterations + 1 per exact stage (LP, polish, enumeration)
    fallback: bool = False  # True when proxsuite's answer failed its certificate

    @property
    def feasible(self) -> bool:
        """True when u satisfies every safety row (to FEASIBILITY_TOL of the box)."""
        return self.status == SOLVED


def _name_non_finite(u_ref: np.ndarray, L: np.ndarray, S: np.ndarray) -> None:  # noqa: N803
    for name, x in (("u_ref", u_ref), ("L", L), ("S", S)):
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{name} must be finite, got {x}")


def _check_box(lb: np.ndarray, ub: np.ndarray) -> None:
    if lb.ndim != 1 or ub.shape != lb.shape or not np.all(lb < ub):
        raise ConfigError(f"need u_min < u_max elementwise, got {lb}, {ub}")
    if not np.all(np.isfinite(lb)) or not np.all(np.isfinite(ub)):
        raise ConfigError(f"u_min and u_max must be finite, got {lb}, {ub}")


def is_feasible_2d(
    L: np.ndarray,  # noqa: N803
    S: np.ndarray,  # noqa: N803
    lb: np.ndarray,
    ub: np.ndarray,
    tol: float = 1e-9,
) -> bool:
    """Whether {u in R^2 : L u <= S, lb <= u <= ub} is non-empty, to tol.

    Exactly: tau* = min over the box of the largest row violation, each row
    normalised to unit length in the box scaled to [-1, 1]^2, is computed by
    vertex enumeration; the set counts as non-empty when tau* <= tol.
    """
    L, S = np.asarray(L, dtype=float), np.asarray(S, dtype=float)  # noqa: N806
    lb, ub = np.asarray(lb, dtype=float), np.asarray(ub, dtype=float)
    _check_box(lb, ub)
    return _k.first_feasible(L, S[None], 0.5 * (lb + ub), 0.5 * (ub - lb), tol) == 0


def _configure(qp: _px.dense.QP, max_iter: int = MAX_ITER) -> None:
    s = qp.settings
    s.max_iter = max_iter
    s.max_iter_in = 1
    s.eps_abs = 1e-6  # enough to read the active set; the certificate does the rest
    s.eps_rel = 0.0
    s.check_duality_gap = False  # the certificate decides, not proxsuite's status
    s.default_mu_in = 1e-3  # fewer iterations on the unit-scaled problem (BENCHMARKS.md)
    s.eps_primal_inf = 1e-15
    s.eps_dual_inf = 1e-15
    s.initial_guess = _px.InitialGuess.NO_INITIAL_GUESS
    s.verbose = False


class SafeSetQP:
    """The QP (16) for a fixed Q, bounds and number of rows, its workspace kept across steps.

    Args:
        Q: the positive-definite weight of (16), shape (n, n).
        u_min, u_max: saturation bounds of u, shape (n,), finite.
        n_rows: number of rows L u <= S per solve (safety rows, speed limits, ...).
        max_iter: proxsuite's outer-iteration budget (tests starve it to exercise
            the fallback).

    Attributes:
        solves: number of `solve` calls.
        fallbacks: solves of a feasible problem whose proxsuite answer failed
            the certificate, so that the exact method answered.
    """

    def __init__(
        self,
        Q: np.ndarray,  # noqa: N803
        u_min: np.ndarray,
        u_max: np.ndarray,
        n_rows: int,
        max_iter: int = MAX_ITER,
    ) -> None:
        if int(n_rows) != n_rows or n_rows < 1:
            raise ConfigError(f"n_rows must be an integer >= 1, got {n_rows!r}")
        self.u_min = np.asarray(u_min, dtype=float).copy()
        self.u_max = np.asarray(u_max, dtype=float).copy()
        _check_box(self.u_min, self.u_max)
        self.n = n = self.u_min.size
        self.Q = np.array(Q, dtype=float)
        if self.Q.shape != (n, n) or not np.all(np.isfinite(self.Q)):
            raise ConfigError(f"Q must be a finite {n}x{n} matrix, got {Q!r}")
        if not np.allclose(self.Q, self.Q.T) or np.linalg.eigvalsh(self.Q).min() <= 0:
            raise ConfigError(f"Q must be symmetric positive definite, got {Q!r}")
        self.n_rows = k = int(n_rows)
        self.solves = 0
        self.fallbacks = 0
        self._c = 0.5 * (self.u_min + self.u_max)
        self._h = 0.5 * (self.u_max - self.u_min)
        H = self._h[:, None] * self.Q * self._h[None, :]  # noqa: N806 - the cost in z
        eig = np.linalg.eigvalsh(0.5 * (H + H.T))
        if eig.min() <= 0.0:
            raise ConfigError(f"Q is too ill-conditioned for the bounds, got {Q!r}")
        self._cost_scale = float(eig.max())
        self._H = H / self._cost_scale
        self._Hinv = np.linalg.inv(self._H)
        self._dual_tol = 1e-9 * float(eig.min()) / self._cost_scale
        self._a, self._b = np.empty((k, n)), np.empty(k)
        self._nrm, self._live = np.empty(k), np.empty(k, dtype=np.bool_)
        self._z = np.empty(n)  # the answer, in z
        self._z_lp = np.empty(n)  # the vertex of the last min-max LP
        self._zero = np.zeros(k)
        self._all_live = np.ones(k, dtype=np.bool_)  # the live rows given to proxsuite
        self._g = np.empty(n)
        self._max_iter = int(max_iter)
        # One proxsuite workspace per number of live rows (made on first use): the
        # rows the whole box satisfies are left out, which halves proxsuite's time
        # on the usual step with one or two binding rows (BENCHMARKS.md).
        self._workspaces: dict[int, _px.dense.QP] = {}
        self.last_workspace: _px.dense.QP | None = None

    def solve(
        self,
        u_ref: np.ndarray,
        L: np.ndarray,  # noqa: N803
        S: np.ndarray,  # noqa: N803
    ) -> QPResult:
        """Project u_ref onto {u : L u <= S, u_min <= u <= u_max} in the Q-norm.

        Args:
            u_ref: the reference control, shape (n,).
            L: the rows, shape (n_rows, n); S: their bounds, shape (n_rows,).
        Returns:
            A `QPResult`; its u is always finite and within the bounds. When
            no u in the box meets every row, the least-violation answer
            (status INFEASIBLE, module docstring, step 6).
        Raises:
            ValueError: on wrong shapes or non-finite data (naming the argument).
        """
        u_ref = np.asarray(u_ref, dtype=float)
        L, S = np.asarray(L, dtype=float), np.asarray(S, dtype=float)  # noqa: N806
        k, n = self.n_rows, self.n
        if u_ref.shape != (n,) or L.shape != (k, n) or S.shape != (k,):
            raise ValueError(
                f"expected u_ref {(n,)}, L {(k, n)}, S {(k,)}; "
                f"got {u_ref.shape}, {L.shape}, {S.shape}"
            )
        if n != 2:
            if not np.isfinite(u_ref.sum() + L.sum() + S.sum()):
                _name_non_finite(u_ref, L, S)
            self.solves += 1
            return self._solve_nd(u_ref, L, S)
        a, b, nrm, live, z, g = self._a, self._b, self._nrm, self._live, self._z, self._g
        u, slack = np.empty(2), np.empty(k)
        bad, const, tau, boxed = _k.front(
            u_ref, L, S, self._c, self._h, self._H, self.u_min, self.u_max, PRIMAL_TOL,
            self._dual_tol, a, b, nrm, live, g, self._z_lp, z, u, slack,
        )  # fmt: skip
        if bad:
            _name_non_finite(u_ref, L, S)
        self.solves += 1
        if boxed:
            return QPResult(u, SOLVED, 0.0, slack, 2, False)  # feasibility, box QP
        if tau > FEASIBILITY_TOL:
            return self._least_violation(g, L, S, const, 1)
        a_l, b_l = a[live], b[live]
        x, y, zb, px_iters = self._proxsuite(g, a_l, b_l)
        iters = 1 + px_iters + 1  # feasibility LP, proxsuite, polish
        every = self._all_live[: len(b_l)]
        ok = _k.polish(self._H, g, a_l, b_l, every, x, y, zb, PRIMAL_TOL, self._dual_tol, z)
        if ok:
            return self._result(z, L, S, SOLVED, iters, False)
        self.fallbacks += 1
        q = b
        if tau > 0.0:  # tau <= FEASIBILITY_TOL: meet every row to tau
            q = np.empty(k)
            _k.relaxed_bounds(a, b, np.ones(k), live, tau, self._z_lp, q)
        z_lp = self._z_lp.copy()
        found = _k.enumerate_qp(self._H, self._Hinv, g, a, q, self._zero, live, PRIMAL_TOL, z)
        if not found:  # not seen; the LP's vertex is feasible to tau
            z[:] = z_lp
        return self._result(z, L, S, SOLVED, iters + 1, True)

    def first_feasible(self, L: np.ndarray, candidates: np.ndarray, tol: float = 1e-9) -> int:  # noqa: N803
        """The first i for which {u in the box : L u <= candidates[i]} is non-empty.

        Args:
            L: (k, n) rows; candidates: (C, k) right-hand sides, tried in order.
        Returns:
            An index in [0, C): the first feasible candidate, judged on the scaled
            rows by their least largest violation (to tol): exactly in 2-D (as
            `is_feasible_2d`), by an LP (HiGHS) for n > 2; C when none is.
        """
        if self.n == 2:
            return int(_k.first_feasible(L, candidates, self._c, self._h, tol))
        for i, S in enumerate(candidates):  # noqa: N806
            a, b, _, live, const = self._scaled_nd(L, S)
            if (
                const <= 0.0
                and _minmax_lp_nd(a[live], b[live], np.ones(live.sum()), -np.inf)[0] <= tol
            ):
                return i
        return len(candidates)

    def _result(self, z: np.ndarray, L, S, status, iters, fallback) -> QPResult:  # noqa: N803
        if self.n == 2:
            u, slack = np.empty(2), np.empty(self.n_rows)
            worst = _k.finish(z, self._c, self._h, self.u_min, self.u_max, L, S, u, slack)
        else:
            u = np.clip(self._c + self._h * z, self.u_min, self.u_max)
            slack = S - L @ u
            worst = float(max(0.0, -slack.min()))
        return QPResult(u, status, 0.0 if status == SOLVED else worst, slack, iters, fallback)

    def _proxsuite(self, g, a, b) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:  # noqa: N803
        """One budgeted proxsuite solve of the scaled problem on its live rows a z <= b.

        Returns (x, duals of the rows, duals of the box, iterations).
        """
        nl = len(b)
        qp = self._workspaces.get(nl)
        if qp is None:
            n = self.n
            qp = self._workspaces[nl] = _px.dense.QP(n, 0, nl, True)
            _configure(qp, self._max_iter)
            rows = (a, np.full(nl, -_INF), b) if nl else (None, None, None)
            qp.init(self._H, g, None, None, *rows, -np.ones(n), np.ones(n))
        elif nl:
            qp.update(None, g, None, None, a, None, b, None, None)
        else:
            qp.update(g=g)
        qp.solve()
        self.last_workspace = qp
        res = qp.results
        return res.x, res.z[:nl], res.z[nl:], int(res.info.iter)

    def _least_violation(self, g, L, S, const, iters) -> QPResult:  # noqa: N803
        """t* = min_u max_j (L_j u - S_j) over the box; u_ref projected onto {L u <= S + t*}."""
        a, b, nrm, live, z, z_lp = self._a, self._b, self._nrm, self._live, self._z, self._z_lp
        t_star = _k.minmax_lp(a, b, nrm, live, const, z_lp)
        q = np.empty(self.n_rows)  # in the scaled rows: a_j z <= b_j + t*/|L_j h|
        _k.relaxed_bounds(a, b, nrm, live, t_star, z_lp, q)
        found = _k.enumerate_qp(self._H, self._Hinv, g, a, q, self._zero, live, LV_TOL, z)
        if not found:  # rounding left no candidate: the LP's own vertex attains t*
            z[:] = z_lp
        return self._result(z, L, S, INFEASIBLE, iters + 2, False)

    # -- n > 2: the same stages with an LP (HiGHS), a generic KKT check and daqp ----------

    def _scaled_nd(self, L, S) -> tuple[np.ndarray, ...]:  # noqa: N803
        """`_qp_kernels.prepare` for any n (numpy): (a, b, nrm, live, const)."""
        A = L * self._h  # noqa: N806 - rows in z
        r = S - L @ self._c
        l1 = np.abs(A).sum(axis=1)
        live = l1 > r  # rows that some point of the box violates
        zero = live & (l1 < 1e-280)
        const = float(np.max(-r[zero])) if zero.any() else -np.inf
        live &= ~zero
        nrm = np.where(live, np.linalg.norm(A, axis=1), 1.0)
        a = np.where(live[:, None], A / nrm[:, None], np.eye(1, self.n))
        b = np.where(live, r / nrm, 2.0)
        return a, b, nrm, live, const

    def _solve_nd(self, u_ref, L, S) -> QPResult:  # noqa: N803
        n = self.n
        a, b, nrm, live, const = self._scaled_nd(L, S)
        g = -self._H @ ((u_ref - self._c) / self._h)
        if const > 0.0:
            return self._least_violation_nd(g, L, S, a, b, nrm, live, const, 0)
        tau, _ = _minmax_lp_nd(a[live], b[live], np.ones(int(live.sum())), -np.inf)
        if tau > FEASIBILITY_TOL:
            return self._least_violation_nd(g, L, S, a, b, nrm, live, const, 1)
        x, y, zb, px_iters = self._proxsuite(g, a[live], b[live])
        iters = 1 + px_iters + 1
        z = _polish_nd(self._H, g, a[live], b[live], x, y, zb, self._dual_tol)
        if z is not None:
            return self._result(z, L, S, SOLVED, iters, False)
        self.fallbacks += 1
        z = _daqp(self._H, g, a[live], b[live] + max(tau, 0.0) + PRIMAL_TOL)
        return self._result(np.zeros(n) if z is None else z, L, S, SOLVED, iters + 1, True)

    def _least_violation_nd(self, g, L, S, a, b, nrm, live, const, iters) -> QPResult:  # noqa: N803
        t_star, z_lp = _minmax_lp_nd(a[live], b[live], nrm[live], const)
        extra = t_star / nrm[live]
        z = _daqp(self._H, g, a[live], b[live] + extra + PRIMAL_TOL * (1.0 + np.abs(extra)))
        return self._result(z_lp if z is None else z, L, S, INFEASIBLE, iters + 2, False)


def _minmax_lp_nd(a, b, w, const) -> tuple[float, np.ndarray]:  # noqa: N803
    """min over z in [-1, 1]^n of max(const, max_j w_j (a_j z - b_j)), by HiGHS; (t*, z)."""
    from scipy.optimize import linprog

    n = a.shape[1]
    if a.shape[0] == 0:
        return const, np.zeros(n)
    c = np.zeros(n + 1)
    c[-1] = 1.0
    res = linprog(
        c,
        A_ub=np.hstack([w[:, None] * a, -np.ones((a.shape[0], 1))]),
        b_ub=w * b,
        bounds=[(-1.0, 1.0)] * n + [(const if np.isfinite(const) else None, None)],
        method="highs",
    )
    return float(res.x[-1]), res.x[:n]


def _polish_nd(H, g, a, b, x, y, zb, dual_tol) -> np.ndarray | None:  # noqa: N803
    """The KKT certificate of `_qp_kernels.polish` for any n (numpy): z, or None."""
    n = H.shape[0]
    P = np.vstack([a, np.eye(n), -np.eye(n)])  # noqa: N806
    q = np.concatenate([b, np.ones(2 * n)])
    mult = np.concatenate([y, np.maximum(zb, 0.0), np.maximum(-zb, 0.0)])
    scale = 1.0 + np.abs(g).sum()
    pos = mult > 1e-8 * scale
    tight = P @ x - q >= -1e-7 * (1.0 + np.abs(q))
    for act in (pos, pos | tight):
        idx = np.flatnonzero(act)
        if idx.size > n:
            continue
        m = idx.size
        K = np.zeros((n + m, n + m))  # noqa: N806
        K[:n, :n], K[:n, n:], K[n:, :n] = H, P[idx].T, P[idx]
        try:
            sol = np.linalg.solve(K, np.concatenate([-g, q[idx]]))
        except np.linalg.LinAlgError:
            continue
        z, mu = sol[:n], sol[n:]
        stat = H @ z + g + P[idx].T @ mu
        if (
            np.all(mu >= -dual_tol)
            and np.all(P @ z - q <= PRIMAL_TOL * (1.0 + np.abs(q)))
            and np.abs(stat).sum() <= 1e-12 * (scale + np.abs(H @ z).sum() + np.abs(mu).sum())
        ):
            return z
    return None


def _daqp(H, g, a, b) -> np.ndarray | None:  # noqa: N803
    """min 1/2 z'Hz + g'z s.t. a z <= b, z in [-1, 1]^n by daqp (qpsolvers); None if it fails."""
    from qpsolvers import solve_qp

    n = H.shape[0]
    z = solve_qp(H, g, a, b, lb=-np.ones(n), ub=np.ones(n), solver="daqp")
    return z if z is not None and np.all(np.isfinite(z)) else None


__all__ = [
    "FEASIBILITY_TOL",
    "INFEASIBLE",
    "MAX_ITER",
    "PRIMAL_TOL",
    "SOLVED",
    "QPResult",
    "SafeSetQP",
    "is_feasible_2d",
]
