import numpy as np
import pytest

from sea_mujoco.control.belief import HumanBelief
from sea_mujoco.errors import ConfigError, MeasurementError
from sea_mujoco.experiments.fig3 import simulate_fig3


def _belief(n=2, m=1, **kw):
    args = dict(
        C0=np.zeros((n, n + m)),
        W=0.01 * np.eye(n),
        forgetting=0.98,
        gain0=1.0,
        theta_mse0=0.5,
        dtheta=1e-3,
    )
    args.update(kw)
    return HumanBelief(**args)


def _system(seed, steps, n=2, m=1):
    rng = np.random.default_rng(seed)
    A = np.array([[0.9, 0.1], [-0.2, 0.7]])[:n, :n]
    B = rng.normal(size=(n, m))
    x = np.zeros((steps + 1, n))
    u = rng.normal(size=(steps + 1, m))
    for k in range(steps):
        x[k + 1] = A @ x[k] + B @ u[k] + rng.normal(0, 0.01, n)
    return A, B, x, u


def test_rls_matches_batch_weighted_least_squares():
    """RLS with forgetting (15, 37) equals the exponentially weighted batch LS solution."""
    _, _, x, u = _system(0, 60)
    lam, gain0 = 0.95, 1e6  # a huge initial gain makes the prior negligible
    b = _belief(forgetting=lam, gain0=gain0)
    for k in range(61):
        b.update(x[k], u[k])
    phi = np.hstack([x[:-1], u[:-1]])  # phi(k) for k = 0..59
    w = lam ** np.arange(59, -1, -1.0)
    C_batch = np.linalg.solve(phi.T @ (w[:, None] * phi), phi.T @ (w[:, None] * x[1:])).T
    np.testing.assert_allclose(b.C, C_batch, atol=1e-6)


def test_stabilized_forgetting_is_the_prior_regularised_weighted_least_squares():
    """Forgetting toward the prior: C(k) = argmin sum lambda^(k-i) |e_i|^2 + |C - C0|^2 / gain0.

    The prior's weight stays 1 / gain0 at every k (lambda^k + (1 - lambda) sum lambda^j = 1),
    where (15) lets it decay as lambda^k.
    """
    _, _, x, u = _system(0, 60)
    lam, gain0 = 0.9, 0.05
    C0 = np.array([[1.0, 0.1, 0.0], [0.0, 1.0, 0.2]])
    b = _belief(forgetting=lam, gain0=gain0, C0=C0, stabilized=True)
    for k in range(61):
        b.update(x[k], u[k])
    phi = np.hstack([x[:-1], u[:-1]])
    w = lam ** np.arange(59, -1, -1.0)
    R = phi.T @ (w[:, None] * phi) + np.eye(3) / gain0
    C_batch = np.linalg.solve(R, phi.T @ (w[:, None] * x[1:]) + C0.T / gain0).T
    np.testing.assert_allclose(b.C, C_batch, atol=1e-9)
    np.testing.assert_allclose(b.F, np.linalg.inv(R), rtol=1e-9)
    plain = _belief(forgetting=lam, gain0=gain0, C0=C0)
    for k in range(61):
        plain.update(x[k], u[k])
    assert np.abs(plain.C - C_batch).max() > 1e-3  # (15) does not regularise: a real difference


def test_stabilized_forgetting_keeps_a_standing_humans_velocity_prior():
    """A standing human's rebuilt velocity is noise: (15) fits it, the stabilized RLS keeps v' = v.

    x = [p, v] per axis with p fixed and v white noise (0.05 m/s); the prior is the
    constant-velocity model. The learnt velocity coefficient A[1, 1] of (15) falls
    toward the noise's regression (0); forgetting toward the prior keeps it near 1.
    """
    rng = np.random.default_rng(4)
    C0 = np.array([[1.0, 0.1, 0.0], [0.0, 1.0, 0.0]])
    kw = dict(C0=C0, forgetting=0.98, gain0=0.1, theta_mse0=1.0, dtheta=1e-4)
    plain, stable = _belief(**kw), _belief(**kw, stabilized=True)
    for _ in range(300):
        y = np.array([2.0, rng.normal(0, 0.05)])
        plain.update(y, np.array([1.0]))
        stable.update(y, np.array([1.0]))
    assert plain.C[1, 1] < 0.5
    assert abs(stable.C[1, 1] - 1.0) < 0.05
    assert np.isfinite(stable.X_theta).all()
    assert np.linalg.eigvalsh(stable.theta_mse()).min() > 0.0  # still a covariance


def test_gain_is_the_small_rls_gain_of_eq15():
    b = _belief(forgetting=0.9, gain0=2.0)
    phi = np.array([0.3, -0.2, 1.0])
    b.update(phi[:2], phi[2:])
    b.update(np.array([0.1, 0.2]), np.array([0.0]))
    F0 = 2.0 * np.eye(3)
    F1 = (F0 - np.outer(F0 @ phi, F0 @ phi) / (0.9 + phi @ F0 @ phi)) / 0.9
    np.testing.assert_allclose(b.F, F1, rtol=1e-12)


@pytest.mark.parametrize("stabilized", [False, True])
def test_msee_update_equals_eq40_with_full_matrices(stabilized):
    """The tensor update equals (40) written with the full Phi, F and X_theta.

    Stabilized, F(k+1) = (lambda F^-1 + (1 - lambda) / gain0 I + phi phi^T)^-1 and the
    prior's pull (1 - lambda) / gain0 F(k+1) (C0 - C) is a known shift of the
    estimate: (39-40) hold with the drift d_theta - pull.
    """
    rng = np.random.default_rng(3)
    n, m = 2, 2
    p = n + m
    C0 = rng.normal(size=(n, p))
    b = _belief(n, m, dtheta=2e-3, C0=C0, stabilized=stabilized)
    b.update(rng.normal(size=n), rng.normal(size=m))
    y0, u0 = rng.normal(size=n), rng.normal(size=m)
    b.update(y0, u0)  # one learning step happened; now record the state before the next
    X0, E0, F_small = b.theta_mse(), b.E_theta.reshape(-1).copy(), b.F.copy()
    phi = np.concatenate([y0, u0])
    X_xx, C_before = b.prediction.cov, b.C.copy()
    b.update(rng.normal(size=n), rng.normal(size=m))
    lam = b.forgetting
    if stabilized:
        rho = (1 - lam) / 1.0  # gain0 = 1
        F1 = np.linalg.inv(lam * np.linalg.inv(F_small) + rho * np.eye(p) + np.outer(phi, phi))
        pull = (rho * (C0 - C_before) @ F1).reshape(-1)
    else:
        Fp = F_small @ phi
        F1 = (F_small - np.outer(Fp, Fp) / (lam + phi @ Fp)) / lam
        pull = 0.0
    np.testing.assert_allclose(b.F, F1, rtol=1e-10)
    Phi = np.kron(np.eye(n), phi[None, :])  # (32)
    F = np.kron(np.eye(n), F1)
    dth = np.full(n * p, 2e-3) - pull
    E1 = (np.eye(n * p) - F @ Phi.T @ Phi) @ E0 + dth  # (39)
    X1 = (
        F @ Phi.T @ X_xx @ Phi @ F
        - X0 @ Phi.T @ Phi @ F
        - F @ Phi.T @ Phi @ X0
        + np.outer(E1, dth)
        + np.outer(dth, E1)
        - np.outer(dth, dth)
        + X0
    )  # (40)
    np.testing.assert_allclose(b.E_theta.reshape(-1), E1, atol=1e-12)
    np.testing.assert_allclose(b.theta_mse(), X1, atol=1e-12)


def test_prediction_covariance_is_eq36():
    rng = np.random.default_rng(4)
    b = _belief(2, 1)
    for _ in range(5):
        step = b.update(rng.normal(size=2), rng.normal(size=1))
    phi = np.concatenate([step.posterior, [0.0]])
    phi[2] = b._phi[2]
    Phi = np.kron(np.eye(2), phi[None, :])
    np.testing.assert_allclose(step.prediction.cov, Phi @ b.theta_mse() @ Phi.T + b.W, atol=1e-12)
    np.testing.assert_allclose(step.prediction.mean, b.C @ phi, atol=1e-12)


@pytest.mark.parametrize("stabilized", [False, True])
def test_parameters_converge_and_msee_bounds_the_errors(stabilized):
    A, B, x, u = _system(1, 600)
    b = _belief(W=0.01**2 * np.eye(2), dtheta=1e-4, stabilized=stabilized)
    errors, sigmas = [], []
    for k in range(601):
        if b.prediction is not None:
            sigmas.append(np.sqrt(np.diag(b.prediction.cov)))
        s = b.update(x[k], u[k])
        if k > 0:
            errors.append(s.error)
    np.testing.assert_allclose(b.A, A, atol=0.02)
    np.testing.assert_allclose(b.B, B, atol=0.02)
    errors, sigmas = np.array(errors[50:]), np.array(sigmas[50:])
    assert np.mean(np.abs(errors) <= 3 * sigmas) >= 0.99


@pytest.mark.parametrize("bad", [np.array([np.nan, 0.0]), np.array([np.inf, 1.0]), None])
def test_bad_measurement_is_rejected_and_uncertainty_grows(bad):
    _, _, x, u = _system(2, 40)
    b = _belief()
    for k in range(30):
        b.update(x[k], u[k])
    C_before = b.C.copy()
    cov_before = np.trace(b.prediction.cov)
    traces = []
    for k in range(30, 35):
        s = b.update(bad, u[k])
        assert not s.accepted
        assert np.all(np.isfinite(s.prediction.mean)) and np.all(np.isfinite(s.prediction.cov))
        traces.append(np.trace(s.prediction.cov))
    np.testing.assert_array_equal(b.C, C_before)  # not poisoned
    # this system is stable, so the open-loop covariance grows toward a limit
    assert min(traces) > cov_before and traces[-1] > traces[0]
    s = b.update(x[35], u[35])  # a good measurement is taken again
    assert s.accepted and np.all(np.isfinite(s.error))


def test_uncertainty_of_a_constant_velocity_human_grows_every_missed_step():
    from sea_mujoco.control.controller import human_prior

    b = HumanBelief(human_prior(0.1), 0.01 * np.eye(4), 0.98, 0.1, 0.1, 1e-4)
    goal = np.zeros(6)
    for k in range(20):
        b.update(np.array([0.1 * k, 0.0, 1.0, 0.0]), goal)
    traces = [np.trace(b.update(None, goal).prediction.cov) for _ in range(10)]
    assert np.all(np.diff(traces) > 0)


def test_wrong_shapes_and_parameters_are_errors():
    b = _belief()
    with pytest.raises(MeasurementError, match="y must have shape"):
        b.update(np.zeros(3), np.zeros(1))
    with pytest.raises(MeasurementError, match="u must have shape"):
        b.update(np.zeros(2), np.zeros(2))
    with pytest.raises(MeasurementError, match="u must be finite"):
        b.update(np.zeros(2), np.array([np.nan]))
    with pytest.raises(ConfigError, match="forgetting"):
        _belief(forgetting=1.0)
    with pytest.raises(ConfigError, match="W must have shape"):
        _belief(W=np.eye(3))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fig3_reproduced(seed):
    r = simulate_fig3(seed)
    k = np.arange(r.A.size)
    assert r.coverage() >= 0.99  # the 3 sigma bound covers the one-step errors
    assert np.mean(np.abs(r.A_hat - r.A)[k >= 100]) < 0.03  # A_hat tracks A(k)
    assert abs(r.B_hat[-1] - r.B) < 0.01  # B_hat converges to B
    assert np.max(np.abs(r.B_hat[k >= 800] - r.B)) < 0.02
    # sigma is larger where A changes (second half) than where it is still
    assert np.median(r.sigma[k >= 600]) > 1.1 * np.median(r.sigma[(k >= 100) & (k < 500)])


def test_fig3_with_constant_dtheta_has_no_such_contrast():
    """The contrast above comes from the tracked rate, not from the data alone."""
    r = simulate_fig3(0, dtheta_tracking=0.0)
    k = np.arange(r.A.size)
    tracked = simulate_fig3(0)
    ratio = np.median(r.sigma[k >= 600]) / np.median(r.sigma[(k >= 100) & (k < 500)])
    ratio_tracked = np.median(tracked.sigma[k >= 600]) / np.median(
        tracked.sigma[(k >= 100) & (k < 500)]
    )
    assert ratio_tracked > ratio


def _recorded_run(seed, K, steps, **kw):  # noqa: N803
    """Inputs of a seeded run: K walkers' states (some steps unmeasured) and u_cl per step."""
    from sea_mujoco.control.controller import human_prior

    rng = np.random.default_rng(seed)
    pos, vel = rng.uniform(-5, 5, (K, 2)), rng.normal(0, 0.5, (K, 2))
    ys, us = [], []
    for _ in range(steps):
        vel += rng.normal(0, 0.3, (K, 2)) * 0.1
        pos += vel * 0.1
        y = np.hstack([pos, vel]) + rng.normal(0, 0.01, (K, 4))
        y[rng.random(K) < 0.15] = np.nan  # not measured this step
        ys.append(y)
        us.append(np.hstack([rng.normal(0, 2, (K, 4)), rng.uniform(-5, 5, (K, 2))]))
    cfg = dict(
        C0=human_prior(0.1),
        W=np.diag([1e-4, 1e-4, 1e-2, 1e-2]),
        forgetting=0.98,
        gain0=0.1,
        theta_mse0=1.0,
        dtheta=1e-4,
        gain_max_trace=100.0,
    )
    cfg.update(kw)
    return ys, us, cfg


@pytest.mark.parametrize("tracking, stabilized", [(0.0, False), (0.9, False), (0.0, True)])
def test_belief_bank_equals_human_belief_on_a_recorded_run(tracking, stabilized):
    """BeliefBank.update == K HumanBelief.update calls to 1e-9, missing rows and resets included."""
    from sea_mujoco.control.belief import BeliefBank

    K = 4  # noqa: N806
    ys, us, cfg = _recorded_run(12, K, 300, dtheta_tracking=tracking, stabilized=stabilized)
    ys[0][1] = np.nan  # an agent unseen at the start
    singles = [HumanBelief(**cfg) for _ in range(K)]
    bank = BeliefBank(K, **cfg)
    for k, (y, u) in enumerate(zip(ys, us, strict=True)):
        if k == 150:  # restart agent 2, as the controller does for a forgotten human
            singles[2] = HumanBelief(**cfg)
            bank.reset(2)
        out = bank.update(y, u)
        for j in range(K):
            ref = singles[j].update(y[j] if np.isfinite(y[j]).all() else None, u[j])
            assert out.accepted[j] == ref.accepted
            for got, want in [
                (out.posterior[j], ref.posterior),
                (out.prediction[j], ref.prediction.mean),
                (out.covariance[j], ref.prediction.cov),
                (out.error[j], ref.error),
            ]:
                np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9, equal_nan=True)
    for j in range(K):
        np.testing.assert_allclose(bank.C[j], singles[j].C, rtol=1e-9, atol=1e-12)


def test_belief_bank_rejects_bad_shapes_and_inputs():
    from sea_mujoco.control.belief import BeliefBank

    _, _, cfg = _recorded_run(0, 1, 1)
    bank = BeliefBank(2, **cfg)
    with pytest.raises(MeasurementError, match="y must have shape"):
        bank.update(np.zeros((3, 4)), np.zeros((2, 6)))
    with pytest.raises(MeasurementError, match="u must be finite"):
        bank.update(np.zeros((2, 4)), np.full((2, 6), np.nan))
    with pytest.raises(ConfigError, match="n_agents"):
        BeliefBank(0, **cfg)
