"""Learning in the belief space: RLS-PAA with a-priori MSEE propagation (Sec. III-B, V).

The model is the LTV system (30) x(k+1) = A(k) x(k) + B(k) u(k) + w(k), written
as (33) x(k+1) = Phi(k) theta(k) + w(k) with theta the rows of C = [A, B] (31) and
Phi(k) = I_n (x) phi(k)^T (32). Because of that Kronecker structure the gain of
(37) is I_n (x) F with F the small (n+m) x (n+m) RLS gain of (15); the full
n(n+m) x n(n+m) gain is never built. The parameter MSEE X_theta is kept as a
tensor of shape (n, p, n, p), p = n + m, whose block [i, :, j, :] couples row i
and row j of C.

The measurement is taken as the state (41), i.e. alpha = 1 in (13).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from sea_mujoco.errors import ConfigError, MeasurementError


class Prediction(NamedTuple):
    """The one-step prediction N(mean, cov) of the state at k+1 given data up to k (19)."""

    mean: np.ndarray  # x_hat(k+1|k), shape (n,)
    cov: np.ndarray  # X(k+1|k), shape (n, n)


class BeliefStep(NamedTuple):
    """What one call of `HumanBelief.update` did."""

    accepted: bool  # False when the measurement was missing or not finite
    error: np.ndarray  # a-priori error y(k) - x_hat(k|k-1), NaN where none exists
    posterior: np.ndarray  # x_hat(k|k)
    prediction: Prediction  # N(x_hat(k+1|k), X(k+1|k))


class HumanBelief:
    """RLS-PAA parameter adaptation with MSEE propagation for one agent.

    Args:
        C0: initial parameter matrix [A, B], shape (n, n+m).
        W: process-noise covariance, shape (n, n) (36).
        forgetting: forgetting factor lambda in (0, 1) of (15).
        gain0: initial RLS gain, F(0) = gain0 * I.
        theta_mse0: initial parameter MSEE, X_theta(0) = theta_mse0 * I.
        dtheta: average time-varying rate d_theta used for Delta_theta in (39-40).
            With `dtheta_tracking` > 0 it is the floor of the tracked rate.
        gain_max_trace: trace(F) is scaled down to this bound after (15).
        dtheta_tracking: weight beta in [0, 1) of an online estimate of the rate:
            r <- beta r + (1 - beta) (theta_hat(k+1) - theta_hat(k)), and
            d_theta = dtheta + |r| elementwise. 0 keeps d_theta constant.
        stabilized: forget toward the prior instead of forgetting into nothing
            (stabilized forgetting, Kulhavy & Zarrop 1993): the information
            F^-1 decays to lambda F^-1 + (1 - lambda) F(0)^-1 before phi phi^T is
            added, and the estimate is pulled toward C0 with the same weight.
            Where the data excite a direction of theta weakly (the velocity of a
            standing human, whose rebuilt velocity is noise) the prior keeps it;
            (15) alone fits the noise there. False: the paper's (15).
    """

    def __init__(
        self,
        C0: np.ndarray,  # noqa: N803 - the paper's name
        W: np.ndarray,  # noqa: N803
        forgetting: float,
        gain0: float,
        theta_mse0: float,
        dtheta: float,
        gain_max_trace: float = np.inf,
        dtheta_tracking: float = 0.0,
        stabilized: bool = False,
    ) -> None:
        C0 = np.array(C0, dtype=float)
        if C0.ndim != 2 or C0.shape[1] <= C0.shape[0]:
            raise ConfigError(f"C0 must have shape (n, n+m) with m >= 1, got {C0.shape}")
        n, p = C0.shape
        W = np.array(W, dtype=float)
        if W.shape != (n, n):
            raise ConfigError(f"W must have shape ({n}, {n}), got {W.shape}")
        if not np.allclose(W, W.T) or np.linalg.eigvalsh(W).min() < 0.0:
            raise ConfigError("W must be symmetric positive semi-definite")
        if not 0.0 < forgetting < 1.0:
            raise ConfigError(f"forgetting must be in (0, 1), got {forgetting!r}")
        if gain0 <= 0.0 or theta_mse0 <= 0.0 or gain_max_trace <= 0.0:
            raise ConfigError("gain0, theta_mse0 and gain_max_trace must be > 0")
        if dtheta < 0.0:
            raise ConfigError(f"dtheta must be >= 0, got {dtheta!r}")
        if not 0.0 <= dtheta_tracking < 1.0:
            raise ConfigError(f"dtheta_tracking must be in [0, 1), got {dtheta_tracking!r}")
        self.n, self.p = n, p
        self.W = W
        self.forgetting = float(forgetting)
        self.gain_max_trace = float(gain_max_trace)
        self.C0 = C0.copy()  # the prior the stabilized forgetting pulls toward
        self.C = C0  # [A_hat, B_hat]
        self.F = gain0 * np.eye(p)  # small RLS gain of (15)
        # weight (1 - lambda) F(0)^-1 of the prior's information per step; 0: (15)
        self.prior_pull = (1.0 - self.forgetting) / gain0 if stabilized else 0.0
        self.X_theta = theta_mse0 * np.eye(n * p).reshape(n, p, n, p)
        self.E_theta = np.zeros((n, p))  # E[theta_tilde] (39), rows of C
        self.dtheta_floor = float(dtheta)
        self.dtheta_tracking = float(dtheta_tracking)
        self.dtheta = np.full((n, p), self.dtheta_floor)  # Delta_theta ~ d_theta
        self._rate = np.zeros((n, p))  # tracked rate r of theta_hat
        self._phi: np.ndarray | None = None  # phi(k-1), None if unusable
        self._phi_measured = False  # was phi(k-1) built from a measurement?
        self.prediction: Prediction | None = None  # N(x_hat(k|k-1), X(k|k-1))

    @property
    def A(self) -> np.ndarray:  # noqa: N802 - the paper's name
        """Current estimate A_hat, shape (n, n)."""
        return self.C[:, : self.n]

    @property
    def B(self) -> np.ndarray:  # noqa: N802 - the paper's name
        """Current estimate B_hat, shape (n, m)."""
        return self.C[:, self.n :]

    def update(self, y: np.ndarray | None, u: np.ndarray) -> BeliefStep:
        """Take the measurement y(k) and input u(k); learn and predict k+1.

        A missing (`None`) or non-finite y is rejected: nothing is learnt, the
        prediction is propagated from the last one, and its covariance grows.

        Returns:
            A `BeliefStep` with the a-priori error, x_hat(k|k) and the
            prediction N(x_hat(k+1|k), X(k+1|k)) in the units of y.
        """
        u = np.asarray(u, dtype=float)
        if u.shape != (self.p - self.n,):
            raise MeasurementError(f"u must have shape ({self.p - self.n},), got {u.shape}")
        if not np.isfinite(u.sum()):
            raise MeasurementError(f"u must be finite, got {u}")
        accepted = y is not None
        if accepted:
            y = np.asarray(y, dtype=float)
            if y.shape != (self.n,):
                raise MeasurementError(f"y must have shape ({self.n},), got {y.shape}")
            accepted = bool(np.isfinite(y.sum()))
        error = np.full(self.n, np.nan)
        if accepted:
            if self.prediction is not None:
                error = y - self.prediction.mean  # x_tilde(k|k-1) (35)
                if self._phi_measured:
                    self._learn(self._phi, error, self.prediction.cov)
                else:
                    self._drift()
            posterior, state_cov = y, None  # alpha = 1 (41)
        elif self.prediction is not None:
            self._drift()
            posterior, state_cov = self.prediction.mean, self.prediction.cov
        else:  # nothing measured yet: nothing to predict from
            self._phi, self._phi_measured = None, False
            nan = np.full(self.n, np.nan)
            return BeliefStep(False, error, nan, Prediction(nan, np.full((self.n, self.n), np.nan)))
        phi = np.concatenate([posterior, u])
        self.prediction = self._predict(phi, state_cov)
        self._phi, self._phi_measured = phi, accepted
        return BeliefStep(accepted, error, posterior.copy(), self.prediction)

    def _predict(self, phi: np.ndarray, state_cov: np.ndarray | None) -> Prediction:
        mean = self.C @ phi  # (34)
        cov = (self.X_theta @ phi).transpose(0, 2, 1) @ phi + self.W  # (36): Phi X Phi^T + W
        if state_cov is not None:  # the state in phi is itself a prediction
            A = self.C[:, : self.n]
            cov = cov + A @ state_cov @ A.T
        return Prediction(mean, 0.5 * (cov + cov.T))

    def _learn(self, phi: np.ndarray, error: np.ndarray, x_cov: np.ndarray) -> None:
        lam, rho = self.forgetting, self.prior_pull
        if rho > 0.0:  # (lambda F^-1 + rho I)^-1 = (lambda I + rho F)^-1 F: forget toward F(0)
            F = np.linalg.solve(lam * np.eye(self.p) + rho * self.F, self.F)
            F = 0.5 * (F + F.T)
        else:
            F = self.F / lam
        Fphi = F @ phi
        F = F - np.outer(Fphi, Fphi) / (1.0 + phi @ Fphi)  # (15), + phi phi^T
        trace = F.trace()
        if trace > self.gain_max_trace:
            F *= self.gain_max_trace / trace
        self.F = F  # symmetric: every term of (15) is, elementwise
        g = self.F @ phi  # F(k+1) phi(k): the gain of row i of C
        pull = rho * (self.C0 - self.C) @ self.F if rho > 0.0 else 0.0  # the prior's pull
        step = np.outer(error, g) + pull
        self.C = self.C + step  # (37), equivalently (14)
        # The pull is a known shift of the estimate, so it enters (39-40) as a
        # drift next to d_theta: the error theta - theta_hat moves by d_theta - pull.
        drift = self.dtheta - pull
        # (39): E(k+1) = (I - F Phi^T Phi) E(k) + d_theta
        E = self.E_theta - np.outer(self.E_theta @ phi, g) + drift
        # (40) with Phi = I (x) phi^T, F = I (x) F_small, [i, a, j, b] indexing:
        # F Phi^T X_xx Phi F = X_xx[i, j] g[a] g[b]; X Phi^T Phi F = (X phi)[i, a, j] g[b];
        # F Phi^T Phi X is the transpose of the latter (X is symmetric).
        # With Y = (X phi - X_xx g / 2)[i, a, j] g[b] - O, O = (E - d/2) d^T for the
        # drift terms E d^T + d E^T - d d^T = O + O^T, (40) is X - Y - Y^T.
        k = self.n * self.p
        w = self.X_theta @ phi - 0.5 * x_cov[:, None, :] * g[None, :, None]
        e, d = E.reshape(k), drift.reshape(k)
        Y = (w[..., None] * g).reshape(k, k) - np.outer(e - 0.5 * d, d)
        X = self.X_theta.reshape(k, k)
        self.E_theta = E
        self.X_theta = (X - Y - Y.T).reshape(self.X_theta.shape)  # symmetric by construction
        if self.dtheta_tracking > 0.0:  # d_theta for the next step
            beta = self.dtheta_tracking
            self._rate = beta * self._rate + (1.0 - beta) * step
            self.dtheta = self.dtheta_floor + np.abs(self._rate)

    def _drift(self) -> None:
        """No data this step: theta_tilde(k+1) = theta_tilde(k) + Delta_theta (38-40, F = 0)."""
        self.E_theta = self.E_theta + self.dtheta
        self.X_theta = self._add_drift(self.X_theta, self.E_theta)

    def _add_drift(self, X: np.ndarray, E: np.ndarray) -> np.ndarray:
        """Add E dtheta^T + dtheta E^T - dtheta dtheta^T of (40), written O + O^T."""
        k = self.n * self.p
        e, d = E.reshape(k), self.dtheta.reshape(k)
        O = np.outer(e - 0.5 * d, d)  # noqa: E741
        return (X.reshape(k, k) + O + O.T).reshape(X.shape)

    def theta_mse(self) -> np.ndarray:
        """The parameter MSEE X_theta as the n(n+m) x n(n+m) matrix of (40)."""
        k = self.n * self.p
        return self.X_theta.reshape(k, k).copy()


class BankStep(NamedTuple):
    """What one call of `BeliefBank.update` did, for all K agents (fresh arrays)."""

    posterior: np.ndarray  # x_hat_j(k|k), (K, n); NaN where nothing was ever measured
    prediction: np.ndarray  # x_hat_j(k+1|k), (K, n)
    covariance: np.ndarray  # X_j(k+1|k), (K, n, n)
    error: np.ndarray  # a-priori errors y_j(k) - x_hat_j(k|k-1), (K, n), NaN where none
    accepted: np.ndarray  # (K,) bool: the measurement of j was used
    age: np.ndarray  # (K,) int: measurements learnt from since j's prior (a copy)


class BeliefBank:
    """K independent `HumanBelief`s updated together in one compiled call.

    Same model, same parameters and the same arithmetic as K `HumanBelief`
    objects (equal to rounding; tests/test_belief.py checks 1e-9 on recorded
    runs), at a fraction of the cost: the whole step for all K agents is one
    numba kernel (cache=True) instead of ~50 numpy calls per agent.

    Args:
        n_agents: K >= 1.
        C0, W, forgetting, gain0, theta_mse0, dtheta, gain_max_trace,
            dtheta_tracking, stabilized: as for `HumanBelief`, shared by all K agents.

    API (what the controller uses):
        `update(y, u) -> BankStep`: y (K, n) measurements, a row with any
            non-finite entry meaning "not measured" (as y = None in
            `HumanBelief.update`); u (K, m) inputs, finite. Returns a
            `BankStep` (posterior (K, n), prediction (K, n), covariance
            (K, n, n), error (K, n), accepted (K,)), in new arrays.
        `reset(j)`: agent j restarts from the prior (C0, gain0, theta_mse0),
            as a new `HumanBelief` would.
        An agent unseen for more than `forget_after` updates in a row is reset
        (forgotten) before each further update, until it is seen again.
        `C`: the K estimates [A_hat, B_hat], (K, n, n+m) (read-only use).

    Raises:
        MeasurementError: y or u of the wrong shape, or u not finite.
    """

    def __init__(
        self,
        n_agents: int,
        C0: np.ndarray,  # noqa: N803 - the paper's name
        W: np.ndarray,  # noqa: N803
        forgetting: float,
        gain0: float,
        theta_mse0: float,
        dtheta: float,
        gain_max_trace: float = np.inf,
        dtheta_tracking: float = 0.0,
        forget_after: int | None = None,
        stabilized: bool = False,
    ) -> None:
        if int(n_agents) != n_agents or n_agents < 1:
            raise ConfigError(f"n_agents must be an integer >= 1, got {n_agents!r}")
        if forget_after is not None and (int(forget_after) != forget_after or forget_after < 0):
            raise ConfigError(f"forget_after must be an integer >= 0 or None, got {forget_after!r}")
        self._forget = -1 if forget_after is None else int(forget_after)
        # one HumanBelief validates the parameters and gives the prior state
        proto = HumanBelief(
            C0, W, forgetting, gain0, theta_mse0, dtheta, gain_max_trace, dtheta_tracking,
            stabilized,
        )  # fmt: skip
        self._proto = proto
        self.K, self.n, self.p = K, n, p = int(n_agents), proto.n, proto.p
        self._params = np.array(
            [
                proto.forgetting,
                proto.gain_max_trace,
                proto.dtheta_floor,
                proto.dtheta_tracking,
                proto.prior_pull,
            ]
        )
        self._W = proto.W.copy()
        self.C = np.empty((K, n, p))
        self._F = np.empty((K, p, p))
        self._X = np.empty((K, n * p, n * p))
        self._E = np.empty((K, n, p))
        self._dth = np.empty((K, n, p))
        self._rate = np.empty((K, n, p))
        self._phi = np.empty((K, p))
        self._flags = np.zeros((K, 2), dtype=np.bool_)  # phi(k-1) measured, prediction exists
        self._mean = np.empty((K, n))
        self._cov = np.empty((K, n, n))
        self._unseen = np.zeros(K, dtype=np.int64)  # updates in a row without a measurement
        self._age = np.zeros(K, dtype=np.int64)
        self._prior = (proto.C.copy(), proto.F.copy(), proto.theta_mse().copy())
        for j in range(K):
            self.reset(j)

    def reset(self, j: int) -> None:
        """Agent j forgets everything learnt and restarts from the prior."""
        proto = self._proto
        self.C[j] = proto.C
        self._F[j] = proto.F
        self._X[j] = proto.theta_mse()
        self._E[j] = 0.0
        self._dth[j] = proto.dtheta_floor
        self._rate[j] = 0.0
        self._flags[j] = False
        self._mean[j] = np.nan
        self._cov[j] = np.nan
        self._age[j] = 0

    def update(self, y: np.ndarray, u: np.ndarray) -> BankStep:
        """Take the K measurements y(k) and inputs u(k); learn and predict k+1 for each agent."""
        y = np.asarray(y, dtype=float)
        u = np.asarray(u, dtype=float)
        K, n, m = self.K, self.n, self.p - self.n  # noqa: N806
        if y.shape != (K, n):
            raise MeasurementError(f"y must have shape ({K}, {n}), got {y.shape}")
        if u.shape != (K, m):
            raise MeasurementError(f"u must have shape ({K}, {m}), got {u.shape}")
        post, err, acc = np.empty((K, n)), np.empty((K, n)), np.empty(K, dtype=np.bool_)
        if not _bank_update(
            self.C, self._F, self._X, self._E, self._dth, self._rate, self._phi, self._flags,
            self._mean, self._cov, self._W, self._params, y, u, post, err, acc,
            self._unseen, self._age, self._forget, *self._prior,
        ):  # fmt: skip
            raise MeasurementError(f"u must be finite, got {u}")
        return BankStep(post, self._mean.copy(), self._cov.copy(), err, acc, self._age.copy())


@numba.njit(cache=True)
def _x_phi(X, ph, n, p, out):  # noqa: N803
    """out[i, a, j'] = sum_b X[i p + a, j' p + b] ph[b]: the MSEE times phi, per block."""
    for i in range(n):
        for a in range(p):
            for jj in range(n):
                s = 0.0
                for b in range(p):
                    s += X[i * p + a, jj * p + b] * ph[b]
                out[i, a, jj] = s


@numba.njit(cache=True)
def _spd_solve(M, B, out):  # noqa: N803
    """out = M^-1 B for a symmetric positive-definite M (p, p), by Cholesky; M is overwritten."""
    p = M.shape[0]
    for c in range(p):  # M = R R^T, R lower, kept in M's lower triangle
        s = M[c, c]
        for q in range(c):
            s -= M[c, q] * M[c, q]
        M[c, c] = np.sqrt(s)
        for r in range(c + 1, p):
            s = M[r, c]
            for q in range(c):
                s -= M[r, q] * M[c, q]
            M[r, c] = s / M[c, c]
    for col in range(B.shape[1]):
        for r in range(p):  # R z = b
            s = B[r, col]
            for q in range(r):
                s -= M[r, q] * out[q, col]
            out[r, col] = s / M[r, r]
        for r in range(p - 1, -1, -1):  # R^T x = z
            s = out[r, col]
            for q in range(r + 1, p):
                s -= M[q, r] * out[q, col]
            out[r, col] = s / M[r, r]


@numba.njit(cache=True)
def _bank_update(  # noqa: C901
    C, F, X, E, dth, rate, phi, flags, mean, cov, W, params, y, u, post, err, acc,  # noqa: N803
    unseen, age, forget, C0, F0, X0,  # noqa: N803
):  # fmt: skip
    """One `HumanBelief.update` per agent j, on stacked state; see `HumanBelief` for the math.

    Before it, an agent unseen for more than `forget` updates (>= 0) restarts
    from the prior (C0, F0, X0), as `BeliefBank.reset` does; `age` counts the
    measurements each agent learnt from since its prior. Returns False, having
    changed nothing, when some u is not finite.
    """
    K, n, p = C.shape
    for j in range(K):
        for a in range(p - n):
            if not np.isfinite(u[j, a]):
                return False
    k = n * p
    lam, gmax, dfloor, beta, rho = params[0], params[1], params[2], params[3], params[4]
    Fphi = np.empty(p)
    M, Fm, pull = np.empty((p, p)), np.empty((p, p)), np.zeros((n, p))
    g = np.empty(p)
    wv = np.empty((k, n))
    er = np.empty(k)
    dd = np.empty(k)
    Xphi = np.empty((n, p, n))
    cov_in = np.empty((n, n))
    for j in range(K):
        accepted = True
        for i in range(n):
            accepted = accepted and np.isfinite(y[j, i])
        unseen[j] = 0 if accepted else unseen[j] + 1
        if 0 <= forget < unseen[j]:  # unseen too long: forget j
            C[j], F[j], X[j] = C0, F0, X0
            E[j], dth[j], rate[j] = 0.0, dfloor, 0.0
            flags[j] = False
            mean[j], cov[j] = np.nan, np.nan
            age[j] = 0
        age[j] += accepted
        acc[j] = accepted
        err[j, :] = np.nan
        measured, has_pred = flags[j, 0], flags[j, 1]
        if not accepted and not has_pred:  # nothing measured yet: nothing to predict
            flags[j, 0] = False
            post[j, :] = np.nan
            continue
        drift = not accepted or not measured
        if accepted and has_pred:
            for i in range(n):
                err[j, i] = y[j, i] - mean[j, i]  # (35)
        if accepted and has_pred and measured:  # learn: (15), (37), (39), (40)
            ph = phi[j]
            if rho > 0.0:  # (lambda I + rho F)^-1 F: forget toward F(0)
                for a in range(p):
                    for b in range(p):
                        M[a, b] = rho * F[j, a, b] + (lam if a == b else 0.0)
                _spd_solve(M, F[j], Fm)
                for a in range(p):
                    for b in range(a + 1, p):
                        avg = 0.5 * (Fm[a, b] + Fm[b, a])
                        Fm[a, b], Fm[b, a] = avg, avg
            else:
                for a in range(p):
                    for b in range(p):
                        Fm[a, b] = F[j, a, b] / lam
            den = 1.0
            for a in range(p):
                s = 0.0
                for b in range(p):
                    s += Fm[a, b] * ph[b]
                Fphi[a] = s
                den += ph[a] * s
            tr = 0.0
            for a in range(p):
                for b in range(p):
                    F[j, a, b] = Fm[a, b] - Fphi[a] * Fphi[b] / den
                tr += F[j, a, a]
            if tr > gmax:
                f = gmax / tr
                for a in range(p):
                    for b in range(p):
                        F[j, a, b] *= f
            for a in range(p):
                s = 0.0
                for b in range(p):
                    s += F[j, a, b] * ph[b]
                g[a] = s
            if rho > 0.0:  # the prior's pull rho F (C0 - C); it stays 0 for (15)
                for i in range(n):
                    for a in range(p):
                        s = 0.0
                        for b in range(p):
                            s += F[j, a, b] * (C0[i, b] - C[j, i, b])
                        pull[i, a] = rho * s
            for i in range(n):  # E(k+1) = E - (E phi) g^T + d - pull (39), C += e g^T + pull (37)
                ephi = 0.0
                for a in range(p):
                    ephi += E[j, i, a] * ph[a]
                for a in range(p):
                    C[j, i, a] += err[j, i] * g[a] + pull[i, a]
                    E[j, i, a] = E[j, i, a] - ephi * g[a] + dth[j, i, a] - pull[i, a]
            _x_phi(X[j], ph, n, p, Xphi)  # X phi, as [i, a, j']
            # (40) as X - Y - Y^T, Y = (X phi - X_xx g / 2) g^T - (e - d/2) d^T, per row r = (i, a)
            # and column c = (jj, b); Y + Y^T is symmetric, so the upper triangle suffices
            for r in range(k):
                i, a = r // p, r % p
                dd[r] = dth[j, i, a] - pull[i, a]  # the drift, pull included
                er[r] = E[j, i, a] - 0.5 * dd[r]
                for jj in range(n):
                    wv[r, jj] = Xphi[i, a, jj] - 0.5 * cov[j, i, jj] * g[a]
            Xj = X[j]  # noqa: N806
            for i in range(n):
                for a in range(p):
                    r = i * p + a
                    e_r, d_r, g_a, row = er[r], dd[r], g[a], Xj[r]
                    for jj in range(i, n):  # c = jj p + b >= r
                        w_rj = wv[r, jj]
                        for b in range(a if jj == i else 0, p):
                            c = jj * p + b
                            row[c] -= w_rj * g[b] - e_r * dd[c] + wv[c, i] * g_a - er[c] * d_r
            for r in range(k):  # the lower triangle: the mirror
                for c in range(r + 1, k):
                    Xj[c, r] = Xj[r, c]
            if beta > 0.0:
                for i in range(n):
                    for a in range(p):
                        step = err[j, i] * g[a] + pull[i, a]
                        rate[j, i, a] = beta * rate[j, i, a] + (1.0 - beta) * step
                        dth[j, i, a] = dfloor + abs(rate[j, i, a])
        elif has_pred and drift:  # (38-40) with F = 0
            for i in range(n):
                for a in range(p):
                    E[j, i, a] += dth[j, i, a]
            for r in range(k):  # + O + O^T, O = (e - d/2) d^T
                i, a = r // p, r % p
                er[r] = E[j, i, a] - 0.5 * dth[j, i, a]
                dd[r] = dth[j, i, a]
            for r in range(k):
                for c in range(r, k):
                    v = X[j, r, c] + er[r] * dd[c] + er[c] * dd[r]
                    X[j, r, c] = v
                    X[j, c, r] = v
        # the posterior (alpha = 1 (41)) and the prediction (34), (36)
        use_cov = not accepted
        for i in range(n):
            post[j, i] = y[j, i] if accepted else mean[j, i]
            for jj in range(n):
                cov_in[i, jj] = cov[j, i, jj]
        for i in range(n):
            phi[j, i] = post[j, i]
        for a in range(p - n):
            phi[j, n + a] = u[j, a]
        ph = phi[j]
        for i in range(n):
            s = 0.0
            for a in range(p):
                s += C[j, i, a] * ph[a]
            mean[j, i] = s
        _x_phi(X[j], ph, n, p, Xphi)
        for i in range(n):
            for jj in range(n):
                s = W[i, jj]
                for a in range(p):
                    s += Xphi[i, a, jj] * ph[a]
                if use_cov:  # + A X(k|k-1) A^T: the state in phi is a prediction
                    for q in range(n):
                        for r in range(n):
                            s += C[j, i, q] * cov_in[q, r] * C[j, jj, r]
                cov[j, i, jj] = s
        for i in range(n):
            for jj in range(i + 1, n):
                avg = 0.5 * (cov[j, i, jj] + cov[j, jj, i])
                cov[j, i, jj] = avg
                cov[j, jj, i] = avg
        flags[j, 0] = accepted
        flags[j, 1] = True
    return True
