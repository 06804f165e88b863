import numpy as np
import pytest

from sea_mujoco.config import Config
from sea_mujoco.control.safety import (
    INACTIVE_S,
    paper_safe_set,
    relative_distance,
    safety_gradients,
    safety_index,
    sea_margin,
    worst_case_state,
)
from sea_mujoco.robots.dynamics import unicycle_f, unicycle_g, unicycle_step
from sea_mujoco.world.sensing import range_bearing


def _random_states(rng, k=5):
    x_r = np.array([*rng.uniform(-3, 3, 2), rng.uniform(0.1, 2.0), rng.uniform(-np.pi, np.pi)])
    x_h = np.hstack([rng.uniform(-6, 6, (k, 2)), rng.uniform(-1.5, 1.5, (k, 2))])
    return x_r, x_h


@pytest.mark.parametrize("seed", range(5))
def test_gradients_match_finite_differences(seed):
    rng = np.random.default_rng(seed)
    x_r, x_h = _random_states(rng)
    k_phi, d_star, h = 0.8, 12.0, 1e-6
    grad_r, grad_h = safety_gradients(x_r, x_h, k_phi)
    for i in range(4):
        e = np.zeros(4)
        e[i] = h
        fd_r = (
            safety_index(x_r + e, x_h, d_star, k_phi) - safety_index(x_r - e, x_h, d_star, k_phi)
        ) / (2 * h)
        fd_h = (
            safety_index(x_r, x_h + e, d_star, k_phi) - safety_index(x_r, x_h - e, d_star, k_phi)
        ) / (2 * h)
        np.testing.assert_allclose(grad_r[:, i], fd_r, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(grad_h[:, i], fd_h, rtol=1e-6, atol=1e-6)


def test_L_is_eq45_in_terms_of_the_bearing():
    """L = dphi/dx_R B = k_phi [cos theta_rel, v sin theta_rel] (45).

    The paper prints -v sin theta_rel: its theta_rel is measured clockwise;
    ours is counter-clockwise from the heading (sensing.range_bearing).
    """
    rng = np.random.default_rng(7)
    for _ in range(20):
        x_r, x_h = _random_states(rng, 1)
        grad_r, _ = safety_gradients(x_r, x_h, 1.3)
        _, bearing = range_bearing(x_r, x_h[0, :2])
        L = grad_r @ unicycle_g(x_r)
        np.testing.assert_allclose(
            L[0], 1.3 * np.array([np.cos(bearing), x_r[2] * np.sin(bearing)]), atol=1e-12
        )


@pytest.mark.parametrize("algorithm", ["ssa", "sea"])
def test_a_control_in_the_safe_set_decreases_phi_on_a_simulated_step(algorithm):
    """L u <= S with the human moving as predicted gives phi_dot <= -eta - lambda."""
    cfg = Config()
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(200):
        x_r, x_h = _random_states(rng, 3)
        x_pred = x_h + cfg.ts * np.hstack([x_h[:, 2:], rng.normal(0, 0.3, (3, 2))])
        X = np.stack([np.diag(rng.uniform(1e-4, 1e-2, 4)) for _ in range(3)])
        rows = paper_safe_set(x_r, unicycle_f(x_r), unicycle_g(x_r), x_h, x_pred, X, cfg, algorithm)
        for j in np.nonzero(rows.active)[0]:
            # a control just inside row j; phi_dot by central differences over +-dt
            L, S = rows.L[j], rows.S[j]
            u = (S - 0.05) * L / (L @ L)
            dt = 1e-6
            h_dot = (x_pred[j] - x_h[j]) / cfg.ts
            phi = [
                safety_index(unicycle_step(x_r, u, s), (x_h[j] + s * h_dot)[None], 0.0, cfg.k_phi)[
                    0
                ]
                for s in (-dt, dt)
            ]
            phi_dot = (phi[1] - phi[0]) / (2 * dt)
            assert phi_dot <= -cfg.eta_r - rows.margin[j] - 0.05 + 1e-4 * (1 + abs(S))
            checked += 1
    assert checked > 20


def test_sea_margin_is_the_worst_case_of_the_3_sigma_ellipsoid():
    """S_SEA (28-29) equals S (8) evaluated at x_j* of (27), plus lambda_o."""
    cfg = Config()
    rng = np.random.default_rng(5)
    x_r, x_h = _random_states(rng, 4)
    x_pred = x_h + 0.1 * rng.normal(size=x_h.shape)
    A = rng.normal(size=(4, 4, 4)) * 0.05
    X = np.einsum("kij,klj->kil", A, A) + 1e-4 * np.eye(4)
    _, grad_h = safety_gradients(x_r, x_h, cfg.k_phi)
    worst = worst_case_state(x_pred, X, grad_h)
    # the worst point lies on the boundary of Gamma (22)
    delta = worst - x_pred
    np.testing.assert_allclose(np.einsum("ki,kij,kj->k", delta, np.linalg.inv(X), delta), 9.0)
    lam = sea_margin(grad_h, X, cfg)
    by_worst = np.einsum("ki,ki->k", grad_h, worst - x_pred) / cfg.ts + cfg.lambda_o
    np.testing.assert_allclose(lam, by_worst, rtol=1e-12)
    # and no point of Gamma is worse: sample the ellipsoid surface
    for j in range(4):
        z = rng.normal(size=(500, 4))
        z = 3 * z / np.linalg.norm(z, axis=1, keepdims=True)
        pts = x_pred[j] + z @ np.linalg.cholesky(X[j]).T
        assert np.max((pts - x_pred[j]) @ grad_h[j]) <= (worst[j] - x_pred[j]) @ grad_h[j] + 1e-12


def test_rows_follow_eqs_9_28_and_d_star():
    cfg = Config()
    x_r = np.array([0.0, 0.0, 1.0, 0.0])
    x_h = np.array([[3.2, 0.5, -0.5, 0.0], [12.0, 0.0, 0.0, 0.0]])  # one close, one far
    x_pred = x_h + cfg.ts * np.hstack([x_h[:, 2:], np.zeros((2, 2))])
    X = np.stack([0.01 * np.eye(4)] * 2)
    for algo in ("ssa", "sea"):
        rows = paper_safe_set(x_r, unicycle_f(x_r), unicycle_g(x_r), x_h, x_pred, X, cfg, algo)
        grad_r, grad_h = safety_gradients(x_r, x_h, cfg.k_phi)
        lam = sea_margin(grad_h, X, cfg) if algo == "sea" else np.full(2, cfg.lambda_ssa)
        np.testing.assert_allclose(rows.margin, lam)
        np.testing.assert_allclose(rows.d_star, cfg.d_min**2 + (cfg.eta_r + lam) * cfg.ts)
        assert rows.active.tolist() == [True, False]
        S0 = (
            -cfg.eta_r
            - lam[0]
            - grad_h[0] @ x_h[0] * 0
            - grad_h[0] @ ((x_pred[0] - x_h[0]) / cfg.ts)
        )
        S0 -= grad_r[0] @ unicycle_f(x_r)
        np.testing.assert_allclose(rows.S[0], S0)
        np.testing.assert_allclose(rows.L[0], grad_r[0] @ unicycle_g(x_r))
        assert rows.S[1] == INACTIVE_S and np.all(rows.L[1] == 0)


def test_unknown_humans_give_inactive_rows():
    cfg = Config()
    x_r = np.zeros(4)
    x_h = np.array([[np.nan] * 4, [3.5, 0.0, 0.0, 0.0]])
    rows = paper_safe_set(
        x_r,
        unicycle_f(x_r),
        unicycle_g(x_r),
        x_h,
        x_h.copy(),
        np.stack([np.eye(4)] * 2),
        cfg,
        "sea",
    )
    assert not rows.active[0] and rows.S[0] == INACTIVE_S
    assert rows.active[1]
    with pytest.raises(ValueError, match="algorithm"):
        paper_safe_set(
            x_r, unicycle_f(x_r), unicycle_g(x_r), x_h, x_h, np.stack([np.eye(4)] * 2), cfg, "foo"
        )


def test_relative_distance_rate_matches_motion():
    x_r = np.array([0.0, 0.0, 1.0, 0.0])
    x_h = np.array([[5.0, 0.0, -1.0, 0.0]])
    d, d_dot = relative_distance(x_r, x_h)
    assert d[0] == pytest.approx(5.0) and d_dot[0] == pytest.approx(-2.0)


def test_human_rates_difference_mask_and_saturate():
    """x_hat_dot of (9): (x_pred - x_post) / T_s; the acceleration part zero until
    learnt and cut to human_accel_max along its own direction."""
    from sea_mujoco.control.safety import _rates

    cfg = Config()
    x_post = np.array([[0.0, 0.0, 1.0, 0.0], [1.0, 1.0, 0.0, 0.0]])
    x_pred = x_post + np.array([[0.1, 0.0, 0.3, 0.4], [0.0, 0.05, 0.0, 0.02]])
    rate = _rates(x_post, x_pred, cfg)
    np.testing.assert_allclose(rate[:, :2], [[1.0, 0.0], [0.0, 0.5]])
    a = cfg.human_accel_max  # 5 m/s^2 along (0.6, 0.8), cut to a; 0.2 m/s^2 kept
    np.testing.assert_allclose(rate[:, 2:], [[0.6 * a, 0.8 * a], [0.0, 0.2]])
    masked = _rates(x_post, x_pred, cfg, np.array([True, False]))
    np.testing.assert_allclose(masked[1], [0.0, 0.5, 0.0, 0.0])


def test_a_slow_humans_acceleration_is_scaled_by_its_speed_squared():
    """With accel_speed = 0.3 m/s, a human at 0.06 m/s (a standing one's rebuilt noise)
    keeps (0.06 / 0.3)^2 = 0.04 of its saturated acceleration, one at 0.3 m/s and more
    all of it; the positions' rates are untouched. The approach rows see the same
    scaling: the rows of the gated human equal those of a prediction whose velocity
    change is the scaled one, the gate off."""
    from sea_mujoco.control.safety import _rates, safe_set
    from sea_mujoco.robots.base import Unicycle

    gated, plain = Config(accel_speed=0.3), Config()
    x_post = np.array([[4.0, 1.0, 0.06, 0.0], [5.0, -1.0, 0.0, 0.3], [6.0, 0.0, -1.0, 0.0]])
    x_pred = x_post.copy()
    x_pred[:, :2] += 0.1 * x_post[:, 2:]
    x_pred[:, 2:] += [[0.0, 0.03], [0.02, 0.0], [0.1, 0.2]]  # 0.3, 0.2, 2.2 -> 0.5 m/s^2
    r_plain, r_gated = _rates(x_post, x_pred, plain), _rates(x_post, x_pred, gated)
    np.testing.assert_allclose(r_gated[:, :2], r_plain[:, :2])
    np.testing.assert_allclose(r_gated[0, 2:], 0.04 * r_plain[0, 2:], rtol=1e-12)
    np.testing.assert_allclose(r_gated[1:, 2:], r_plain[1:, 2:], rtol=1e-12)
    assert np.linalg.norm(r_plain[2, 2:]) == pytest.approx(plain.human_accel_max)
    x_r = np.array([0.0, 0.0, 0.8, 0.2])
    X = np.tile(np.eye(4) * 0.01, (3, 1, 1))
    scaled = x_pred.copy()
    scaled[0, 2:] = x_post[0, 2:] + 0.04 * (x_pred[0, 2:] - x_post[0, 2:])
    for algo in ("ssa", "sea"):
        a = safe_set(x_r, Unicycle, x_post, x_pred, X, gated, algo)
        b = safe_set(x_r, Unicycle, x_post, scaled, X, plain, algo)
        np.testing.assert_allclose(a.S, b.S, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(a.L, b.L, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_the_paper_index_acts_on_the_reference_point_of_any_class(seed):
    """Holonomic x = [x, y, vx, vy, psi]: phi and its gradient from the base's own velocity."""
    from sea_mujoco.control.safety import _geometry
    from sea_mujoco.robots.base import Holonomic

    rng = np.random.default_rng(seed)
    x_r = np.array([*rng.uniform(-3, 3, 2), *rng.uniform(-1.5, 1.5, 2), rng.uniform(-3, 3)])
    x_h = np.hstack([rng.uniform(-6, 6, (3, 2)), rng.uniform(-1.5, 1.5, (3, 2))])
    k_phi, h = 0.8, 1e-6

    def phi(x):
        dp = x[:2] - x_h[:, :2]
        d = np.linalg.norm(dp, axis=1)
        return -(d**2) - k_phi * (dp * (x[2:4] - x_h[:, 2:])).sum(axis=1) / d

    d, d_dot, grad_r, _ = _geometry(x_r, x_h, k_phi, Holonomic)
    np.testing.assert_allclose(-(d**2) - k_phi * d_dot, phi(x_r), rtol=1e-12)
    fd = np.column_stack(
        [(phi(x_r + h * np.eye(5)[i]) - phi(x_r - h * np.eye(5)[i])) / (2 * h) for i in range(5)]
    )
    np.testing.assert_allclose(grad_r, fd, rtol=1e-6, atol=1e-6)
    assert np.all(grad_r[:, 4] == 0.0)  # the yaw does not move the base
