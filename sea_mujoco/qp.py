"""The projection onto the set of safe control (16), solved by proxsuite.

    min_u 1/2 (u - u_ref)^T Q (u - u_ref)   s.t.  L u <= S,  u_min <= u <= u_max

proxsuite 0.8's dense solver with its default settings returns wrong answers
marked solved on tiny problems like this one (see DESIGN.md). The settings in
`_configure` are the ones measured right over 20,000 random problems (see
tests/test_qp.py): absolute tolerance 1e-9 with no relative part, the
duality-gap check (1e-9 absolute plus 1e-10 relative; 0 relative left a
well-scaled problem at max_iter), and infeasibility tolerances of 1e-15,
without which the gap check gives false "primal infeasible" verdicts on
nearly degenerate problems. With detection that strict proxsuite takes thousands of
iterations (milliseconds) to call a problem infeasible, so feasibility is
decided first and exactly by `is_feasible_2d`, a vertex enumeration that costs
a few microseconds for u in R^2.

When the safety rows conflict with the bounds, the least-violation answer is
returned instead and flagged: one slack s_j >= 0 per row with a weight of
1e3 x the largest eigenvalue of Q, L u - s <= S, the bounds kept hard.
(A weight of 1e6 left proxsuite unable to converge on 1 in 12 problems.)
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import proxsuite

from sea_mujoco.errors import ConfigError

_px = proxsuite.proxqp
_INF = 1e20  # proxsuite's stand-in for an absent bound

#: QPResult.status values.
SOLVED = "solved"
INFEASIBLE = "infeasible"


class QPResult(NamedTuple):
    """The answer of one projection."""

    u: np.ndarray  # the safe control, shape (2,)
    status: str  # SOLVED, or INFEASIBLE (least-violation answer)
    violation: float  # max_j (L_j u - S_j)^+, 0 when feasible
    slack: np.ndarray  # S - L u per row (>= 0 where satisfied)
    iterations: int

    @property
    def feasible(self) -> bool:
        """True when u satisfies every safety row (within 1e-6)."""
        return self.status == SOLVED


def _configure(qp: _px.dense.QP, max_iter: int) -> None:
    s = qp.settings
    s.max_iter = max_iter
    s.eps_abs = 1e-9
    s.eps_rel = 0.0
    s.check_duality_gap = True
    s.eps_duality_gap_abs = 1e-9
    s.eps_duality_gap_rel = 1e-10
    s.eps_primal_inf = 1e-15
    s.eps_dual_inf = 1e-15
    s.initial_guess = _px.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
    s.verbose = False


def is_feasible_2d(
    L: np.ndarray,  # noqa: N803
    S: np.ndarray,  # noqa: N803
    lb: np.ndarray,
    ub: np.ndarray,
    tol: float = 1e-9,
) -> bool:
    """Whether {u in R^2 : L u <= S + tol, lb <= u <= ub} is non-empty.

    The set is a bounded polygon, so it is non-empty exactly when one of its
    candidate vertices is in it: the box corners, each row's line cut with the
    box edges, and the pairwise crossings of the rows' lines.
    """
    if L.shape[0] == 1:  # one row: its minimum over the box, in floats
        a, b, s = float(L[0, 0]), float(L[0, 1]), float(S[0])
        low = min(a * lb[0], a * ub[0]) + min(b * lb[1], b * ub[1])
        return low <= s + tol * (1.0 + abs(s))
    scale = S + tol * (1.0 + np.abs(S))
    corners = np.array([[lb[0], lb[1]], [lb[0], ub[1]], [ub[0], lb[1]], [ub[0], ub[1]]])
    at_corners = corners @ L.T <= scale
    if not at_corners.any(axis=0).all():  # some row excludes the whole box
        return False
    if at_corners.all(axis=1).any():  # a corner satisfies every row
        return True
    cand = [corners]
    a, b = L[:, 0], L[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        for x in (lb[0], ub[0]):  # row lines on the vertical edges
            cand.append(np.column_stack([np.full_like(a, x), (S - a * x) / b]))
        for y in (lb[1], ub[1]):  # and on the horizontal edges
            cand.append(np.column_stack([(S - b * y) / a, np.full_like(b, y)]))
        i, j = np.triu_indices(L.shape[0], 1)
        det = a[i] * b[j] - a[j] * b[i]
        cand.append(
            np.column_stack([(S[i] * b[j] - S[j] * b[i]) / det, (a[i] * S[j] - a[j] * S[i]) / det])
        )
    pts = np.vstack(cand)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    inside = np.all(pts >= lb - tol, axis=1) & np.all(pts <= ub + tol, axis=1)
    inside &= np.all(pts @ L.T <= scale, axis=1)
    return bool(inside.any())


class _Workspace:
    """One proxsuite dense QP of fixed size, Hessian and bounds.

    It is initialised on the first solve; later solves update only the parts
    that change (g, C and the upper side of C u), which is what makes reuse pay.
    """

    def __init__(
        self,
        H: np.ndarray,  # noqa: N803
        n_in: int,
        lb: np.ndarray,
        ub: np.ndarray,
        max_iter: int,
    ):
        self.qp = _px.dense.QP(H.shape[0], 0, n_in, True)
        _configure(self.qp, max_iter)
        self.H, self.lb, self.ub = H, lb, ub
        self.lower = np.full(n_in, -_INF)
        self.initialised = False

    def solve(self, g, C, upper, H=None) -> tuple[np.ndarray, object, int]:  # noqa: N803
        """Solve with new g, C, upper (and H when given); returns (x, status, iterations)."""
        if self.initialised:
            self.qp.update(H, g, None, None, C, None, upper, None, None)
        else:
            self.qp.init(
                self.H if H is None else H, g, None, None, C, self.lower, upper, self.lb, self.ub
            )
            self.initialised = True
        self.qp.solve()
        res = self.qp.results
        return res.x.copy(), res.info.status, int(res.info.iter)


class SafeSetQP:
    """The QP (16) for a fixed Q, bounds and number of rows, its workspace kept across steps.

    Args:
        Q: the positive-definite weight of (16), shape (n, n).
        u_min, u_max: saturation bounds of u, shape (n,).
        n_rows: number of safety rows K (one per human).
        slack_weight: weight of the squared slacks, relative to the largest
            eigenvalue of Q, in the least-violation problem.
        tol: a row is satisfied when L u - S <= tol.
    """

    def __init__(
        self,
        Q: np.ndarray,  # noqa: N803
        u_min: np.ndarray,
        u_max: np.ndarray,
        n_rows: int,
        slack_weight: float = 1e3,
        tol: float = 1e-6,
    ) -> None:
        if int(n_rows) != n_rows or n_rows < 1:
            raise ConfigError(f"n_rows must be an integer >= 1, got {n_rows!r}")
        self.u_min = np.asarray(u_min, dtype=float).copy()
        self.u_max = np.asarray(u_max, dtype=float).copy()
        self.n = self.u_min.size
        if self.u_max.shape != (self.n,) or not np.all(self.u_min < self.u_max):
            raise ConfigError(f"need u_min < u_max elementwise, got {self.u_min}, {self.u_max}")
        self.Q = np.array(Q, dtype=float)
        if self.Q.shape != (self.n, self.n) or not np.all(np.isfinite(self.Q)):
            raise ConfigError(f"Q must be a finite {self.n}x{self.n} matrix, got {Q!r}")
        if not np.allclose(self.Q, self.Q.T) or np.linalg.eigvalsh(self.Q).min() <= 0:
            raise ConfigError(f"Q must be symmetric positive definite, got {Q!r}")
        self.n_rows = int(n_rows)
        self.slack_weight = float(slack_weight)
        self.tol = float(tol)
        # Feasible problems take at most ~60 iterations (20,000 random ones).
        self._exact = _Workspace(self.Q, self.n_rows, self.u_min, self.u_max, max_iter=1000)
        self._relaxed: _Workspace | None = None  # built on the first infeasible step
        self._relaxed_C = np.hstack([np.zeros((self.n_rows, self.n)), -np.eye(self.n_rows)])

    def solve(
        self,
        u_ref: np.ndarray,
        L: np.ndarray,  # noqa: N803
        S: np.ndarray,  # noqa: N803
    ) -> QPResult:
        """Project u_ref onto {u : L u <= S, u_min <= u <= u_max} in the Q-norm.

        Returns:
            A `QPResult`; its u is always finite and within the bounds.
        Raises:
            ValueError: on wrong shapes or non-finite data.
        """
        u_ref, L, S = (np.asarray(a, dtype=float) for a in (u_ref, L, S))
        k, n = self.n_rows, self.n
        if u_ref.shape != (n,) or L.shape != (k, n) or S.shape != (k,):
            raise ValueError(
                f"expected u_ref {(n,)}, L {(k, n)}, S {(k,)}; "
                f"got {u_ref.shape}, {L.shape}, {S.shape}"
            )
        if not np.isfinite(u_ref.sum() + L.sum() + S.sum()):  # one check; name the culprit
            for name, a in (("u_ref", u_ref), ("L", L), ("S", S)):
                if not np.all(np.isfinite(a)):
                    raise ValueError(f"{name} must be finite, got {a}")
        g = -self.Q @ u_ref
        if n == 2 and not is_feasible_2d(L, S, self.u_min, self.u_max):
            return self._least_violation(g, L, S)
        u, status, iters = self._exact.solve(g, L, S)
        if status == _px.QPSolverOutput.PROXQP_SOLVED and np.all(np.isfinite(u)):
            u = np.clip(u, self.u_min, self.u_max)
            slack = S - L @ u
            if slack.min() >= -self.tol:
                return QPResult(u, SOLVED, 0.0, slack, iters)
        return self._least_violation(g, L, S)

    def _least_violation(self, g, L, S) -> QPResult:  # noqa: N803
        """min 1/2 |u - u_ref|_Q^2 + rho/2 |s|^2 s.t. L u - s <= S, s >= 0, u in the box.

        Solved in the scaled variables s = sigma t, sigma = max(1, |S|_inf), with
        the objective divided by rho sigma^2: the same minimiser, but data of
        order 1 when the margins are huge (|S| ~ 1e4 took proxsuite 10,000
        iterations unscaled and 10 scaled).
        """
        k, n = self.n_rows, self.n
        sigma = max(1.0, float(np.abs(S).max()))
        rho = self.slack_weight * float(np.linalg.eigvalsh(self.Q).max())
        scale = 1.0 / (rho * sigma**2)
        H = np.eye(n + k)
        H[:n, :n] = self.Q * scale
        if self._relaxed is None:
            lb = np.concatenate([self.u_min, np.zeros(k)])
            ub = np.concatenate([self.u_max, np.full(k, _INF)])
            self._relaxed = _Workspace(H, k, lb, ub, max_iter=2000)
        C = self._relaxed_C.copy()
        C[:, :n] = L / sigma
        z, status, iters = self._relaxed.solve(
            np.concatenate([g * scale, np.zeros(k)]), C, S / sigma, H=H
        )
        u = z[:n]
        if status != _px.QPSolverOutput.PROXQP_SOLVED or not np.all(np.isfinite(u)):
            # Not reached in the tests: the box corner of least violation.
            corners = (
                np.array(np.meshgrid(*zip(self.u_min, self.u_max, strict=True))).reshape(n, -1).T
            )
            u = corners[np.argmin((corners @ L.T - S).max(axis=1))]
        u = np.clip(u, self.u_min, self.u_max)
        slack = S - L @ u
        violation = float(max(0.0, -slack.min()))
        status_out = SOLVED if violation <= self.tol else INFEASIBLE
        return QPResult(u, status_out, violation, slack, iters)
