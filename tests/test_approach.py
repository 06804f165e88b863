"""The closest-approach index against brute force, finite differences and its definition."""

import numpy as np
import pytest

from sea_mujoco.config import Config
from sea_mujoco.control.approach import approach_rows, closest_approach, sea_margin_distance
from sea_mujoco.control.qp import is_feasible_2d
from sea_mujoco.control.safety import (
    INACTIVE_S,
    RESOLVE_FRACTIONS,
    approach_params,
    approach_tiers,
    safe_set,
)
from sea_mujoco.robots.dynamics import B_UNICYCLE, unicycle_f, unicycle_reference

L_AHEAD, T, TAU0, D_MIN, V_MAX = 0.2, 4.0, 0.5, 3.0, 2.0


def _states(rng, n):
    x_r = np.column_stack(
        [rng.uniform(-3, 3, (n, 2)), rng.uniform(-2, 2, n), rng.uniform(-np.pi, np.pi, n)]
    )
    x_h = np.hstack([rng.uniform(-8, 8, (n, 2)), rng.uniform(-2.5, 2.5, (n, 2))])
    rate = np.hstack([x_h[:, 2:], rng.uniform(-1, 1, (n, 2))])
    return x_r, x_h, rate


def _rows(x_r, x_h, rate, margin=0.3, X=None, brake=0.0, go=0.0, go_tau=0.0):
    n = x_r.shape[0]
    p, v, J_p, J_v = unicycle_reference(x_r, L_AHEAD)
    g = np.broadcast_to(B_UNICYCLE, (n, 4, 2))
    return approach_rows(
        p, v, J_p, J_v, unicycle_f(x_r), g, x_h, rate, margin, D_MIN, L_AHEAD, T, TAU0, 0.05, X,
        brake, x_r=x_r, go=go, v_max=V_MAX, go_tau=go_tau,
    )  # fmt: skip


def _go_path(x_r, x_h, taus, go):
    """(N, len(taus), 2) robot minus human along the go backup, written out: the
    robot's point L_AHEAD ahead accelerates at `go` along the heading from now, its
    speed clipped to [-V_MAX, V_MAX] (integrated numerically); the human walks on."""
    heading = np.column_stack([np.cos(x_r[:, 3]), np.sin(x_r[:, 3])])
    dt = taus[1] - taus[0]
    t = np.arange(0.0, T + dt / 2, dt / 10)
    speed = np.clip(x_r[:, 2:3] + go * t[None], -V_MAX, V_MAX)
    steps = 0.5 * (speed[:, 1:] + speed[:, :-1]) * (dt / 10)  # the trapezoid rule
    s = np.concatenate([np.zeros((len(x_r), 1)), np.cumsum(steps, axis=1)], axis=1)
    s_at = np.stack([np.interp(taus, t, row) for row in s])
    robot = x_r[:, None, :2] + (s_at + L_AHEAD)[..., None] * heading[:, None, :]
    return robot - x_h[:, None, :2] - x_h[:, None, 2:] * taus[None, :, None]


def _backup_path(p, v, x_h, taus, brake):
    """(N, len(taus), 2) robot minus human along the backup manoeuvre, written out:
    the robot keeps v for tau_0, then brakes at `brake` to a stop; the human keeps
    its velocity."""
    speed = np.linalg.norm(v, axis=1)[:, None]
    dl = np.clip(taus[None] - TAU0, 0.0, speed / brake)  # time spent braking
    travelled = speed * np.minimum(taus[None], TAU0) + speed * dl - 0.5 * brake * dl**2
    heading = v / np.where(speed > 0, speed, 1.0)
    robot = p[:, None, :] + heading[:, None, :] * travelled[..., None]
    return robot - x_h[:, None, :2] - x_h[:, None, 2:] * taus[None, :, None]


def test_closest_approach_is_the_minimum_over_the_window():
    rng = np.random.default_rng(0)
    r, w = rng.uniform(-8, 8, (500, 2)), rng.uniform(-3, 3, (500, 2))
    a = closest_approach(r, w, T, TAU0)
    taus = np.linspace(TAU0, T, 20001)
    brute = np.linalg.norm(r[:, None, :] + w[:, None, :] * taus[None, :, None], axis=2).min(axis=1)
    np.testing.assert_allclose(a.d_c, brute, atol=1e-6)
    assert np.all((a.tau >= TAU0) & (a.tau <= T))
    np.testing.assert_allclose(np.linalg.norm(a.n, axis=1), 1.0)


def test_closest_approach_through_the_human_keeps_a_unit_normal():
    a = closest_approach(np.array([[-3.0, 0.0]]), np.array([[1.0, 0.0]]), T, TAU0)
    assert a.d_c[0] == 0.0 and np.isclose(np.linalg.norm(a.n[0]), 1.0)
    still = closest_approach(np.array([[2.0, 0.0]]), np.zeros((1, 2)), T, TAU0)
    assert still.d_c[0] == 2.0 and still.tau[0] == TAU0


@pytest.mark.parametrize("brake", [0.5, 1.0, 3.0])
def test_backup_approach_is_the_minimum_along_the_braking_path(brake):
    rng = np.random.default_rng(int(brake * 10))
    x_r, x_h, rate = _states(rng, 500)
    x_r[:20, 2] = 0.0  # at rest: the path is the point p_ref
    rows = _rows(x_r, x_h, rate, brake=brake)
    p, v, _, _ = unicycle_reference(x_r, L_AHEAD)
    taus = np.linspace(TAU0, T, 20001)
    path = _backup_path(p, v, x_h, taus, brake)
    brute = np.linalg.norm(path, axis=2)
    np.testing.assert_allclose(rows.approach.d_c, brute.min(axis=1), atol=1e-6)
    assert np.all((rows.approach.tau >= TAU0) & (rows.approach.tau <= T))
    # a standing human: the braking path is a prefix of the held path (both are
    # within T), so braking never judges the robot closer, and often farther
    x_h[:, 2:] = 0.0
    braking, held = _rows(x_r, x_h, rate, brake=brake), _rows(x_r, x_h, rate)
    assert np.all(braking.phi <= held.phi + 1e-9) and np.mean(braking.phi < held.phi - 0.1) > 0.2


@pytest.mark.parametrize("go", [1.0, -1.0, 0.5])
def test_go_approach_is_the_minimum_along_the_go_path(go):
    rng = np.random.default_rng(int(10 + go * 10))
    x_r, x_h, rate = _states(rng, 500)
    x_r[:20, 2] = 0.0  # at rest
    x_r[20:40, 2] = np.sign(go) * V_MAX  # at the cap: the speed held
    rows = _rows(x_r, x_h, rate, go=go)
    taus = np.linspace(TAU0, T, 4001)
    brute = np.linalg.norm(_go_path(x_r, x_h, taus, go), axis=2)
    np.testing.assert_allclose(rows.approach.d_c, brute.min(axis=1), atol=2e-5)
    assert np.all((rows.approach.tau >= TAU0) & (rows.approach.tau <= T))


@pytest.mark.parametrize("go", [1.0, -1.0])
def test_the_go_window_starts_later_the_slower_the_robot(go):
    """`go_start`: with tau_g = 1.5 s the go backup's closest approach is the minimum
    of the path written out over [max(tau_0, tau_g - |v| / a_g), T] (from tau_g at
    rest, from tau_0 = 0.5 s at |v| >= 1 m/s); tau_g 0 is the window [tau_0, T]."""
    rng = np.random.default_rng(int(20 + go * 10))
    x_r, x_h, rate = _states(rng, 400)
    x_r[:20, 2] = 0.0  # at rest
    rows = _rows(x_r, x_h, rate, go=go, go_tau=1.5)
    start = np.maximum(TAU0, 1.5 - np.abs(x_r[:, 2]) / abs(go))
    assert (start == 1.5).sum() >= 20 and (start == TAU0).sum() > 100
    taus = np.linspace(TAU0, T, 7001)
    dist = np.linalg.norm(_go_path(x_r, x_h, taus, go), axis=2)
    brute = np.where(taus[None] >= start[:, None] - 1e-12, dist, np.inf).min(axis=1)
    at_start = [  # the path at the window's own start, off the grid
        np.linalg.norm(_go_path(x_r[i : i + 1], x_h[i : i + 1], start[i] + [0, 1e-3], go)[0, 0])
        for i in range(len(x_r))
    ]
    brute = np.minimum(brute, at_start)
    np.testing.assert_allclose(rows.approach.d_c, brute, atol=2e-5)
    assert np.all(rows.approach.tau >= start - 1e-12)
    np.testing.assert_array_equal(_rows(x_r, x_h, rate, go=go).phi, _rows(
        x_r, x_h, rate, go=go, go_tau=TAU0).phi)  # fmt: skip


def test_going_off_sideways_clears_a_human_setting_off_abeam():
    """The robot at rest, a human 3.4 m abeam walking at it at 0.05 m/s and speeding
    up at 0.5 m/s^2 (`synthesis.setting_off_states`): the line held and braking
    leave no safe control (the throttle has no authority across n), and the path
    accelerated along the heading, away from the human's line, does."""
    lo, hi = np.array([-1.0, -2.0]), np.array([1.0, 2.0])
    for bearing in np.radians([75.0, 90.0, 105.0, -75.0, -90.0, -105.0]):
        at = 3.4 * np.array([np.cos(bearing), np.sin(bearing)])
        toward = -at / 3.4
        x_r, x_h = np.zeros((1, 4)), np.r_[at, 0.05 * toward][None]
        rate = np.r_[0.05 * toward, 0.5 * toward][None]
        for brake in (0.0, 1.0):
            line = _rows(x_r, x_h, rate, brake=brake)
            assert line.phi[0] > 0 and not is_feasible_2d(line.L, line.S, lo, hi)
        ahead = _rows(x_r, x_h, rate, go=1.0)
        assert ahead.phi[0] < 0 or is_feasible_2d(ahead.L, ahead.S, lo, hi)


def test_two_humans_flanking_the_path_leave_braking_as_the_way_out():
    """Two standing humans either side of the path, both rows active: holding the
    velocity, each asks for a turn away from it (opposite turns, the speed has no
    authority: the set is empty); judging the backup manoeuvre, braking serves both."""
    x_r = np.array([[0.0, 0.0, 1.5, 0.0]] * 2)
    x_h = np.array([[4.0, 3.2, 0.0, 0.0], [4.0, -3.2, 0.0, 0.0]])
    lo, hi = np.array([-1.0, -2.0]), np.array([1.0, 2.0])
    held = _rows(x_r, x_h, np.zeros((2, 4)), brake=0.0)
    assert np.all(held.phi > 0) and abs(held.L[0, 0]) < 1e-9
    assert not is_feasible_2d(held.L, held.S, lo, hi)
    x_h[:, 0] = 2.4  # closer, so that the braking path is active too
    backup = _rows(x_r, x_h, np.zeros((2, 4)), brake=1.0)
    assert np.all(backup.phi > 0) and np.all(backup.L[:, 0] > 0.1)  # braking opens both
    assert is_feasible_2d(backup.L, backup.S, lo, hi)


BACKUPS = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0)]
BACKUPS += [(0.0, 1.0, 1.5), (0.0, -1.0, 1.5)]  # the go window from `go_start`


@pytest.mark.parametrize("brake, go, go_tau", BACKUPS)
@pytest.mark.parametrize("seed", range(3))
def test_gradients_match_finite_differences(seed, brake, go, go_tau):
    rng = np.random.default_rng(seed)
    x_r, x_h, rate = _states(rng, 300)
    rows = _rows(x_r, x_h, rate, brake=brake, go=go, go_tau=go_tau)
    h = 1e-6

    def phi(xr, xh):
        return _rows(xr, xh, rate, brake=brake, go=go, go_tau=go_tau).phi

    for i in range(4):
        e = np.zeros(4)
        e[i] = h
        fd_r = (phi(x_r + e, x_h) - phi(x_r - e, x_h)) / (2 * h)
        fd_h = (phi(x_r, x_h + e) - phi(x_r, x_h - e)) / (2 * h)
        # kinks where tau* meets a bound are measure zero; compare where smooth
        ok = np.abs(fd_r - rows.grad_r[:, i]) < 1e-4
        assert ok.mean() > 0.99
        assert (np.abs(fd_h - rows.grad_h[:, i]) < 1e-4).mean() > 0.99


@pytest.mark.parametrize("brake, go, go_tau", BACKUPS)
def test_rows_are_phi_dot_le_minus_eta(brake, go, go_tau):
    """L u - (S + eta) equals phi_dot of a small step of the unicycle and the human."""
    rng = np.random.default_rng(4)
    x_r, x_h, rate = _states(rng, 200)
    rows = _rows(x_r, x_h, rate, brake=brake, go=go, go_tau=go_tau)
    u = rng.uniform([-1, -2], [1, 2], (200, 2))
    dt = 1e-6
    x_next = x_r + dt * (unicycle_f(x_r) + u @ B_UNICYCLE.T)
    after = _rows(x_next, x_h + dt * rate, rate, brake=brake, go=go, go_tau=go_tau)
    phi_dot = (after.phi - rows.phi) / dt
    predicted = np.einsum("km,km->k", rows.L, u) - rows.S - 0.05
    ok = np.abs(phi_dot - predicted) < 1e-3
    assert ok.mean() > 0.99


def test_sea_margin_is_three_sigma_along_the_gradient_and_shrinks_with_x():
    rng = np.random.default_rng(5)
    g = rng.normal(size=(10, 4))
    A = rng.normal(size=(10, 4, 4))
    X = A @ A.transpose(0, 2, 1)
    m = sea_margin_distance(g, X)
    np.testing.assert_allclose(m, 3.0 * np.sqrt(np.einsum("ki,kij,kj->k", g, X, g)))
    np.testing.assert_allclose(sea_margin_distance(g, 0.25 * X), 0.5 * m)


def test_safe_set_under_the_approach_index():
    cfg = Config()
    x_r = np.array([0.0, 0.0, 1.0, 0.0])

    class Robot:
        f = staticmethod(unicycle_f)
        g = staticmethod(lambda x: B_UNICYCLE)
        reference = staticmethod(unicycle_reference)

    x_h = np.array([[4.0, 0.2, -1.0, 0.0], [30.0, 30.0, 0.0, 0.0], [np.nan] * 4])
    rows = safe_set(x_r, Robot, x_h, x_h, np.tile(0.01 * np.eye(4), (3, 1, 1)), cfg, "ssa")
    assert rows.active.tolist() == [True, False, False]
    np.testing.assert_allclose(rows.d_star[:2], cfg.d_min + cfg.lookahead + cfg.ssa_margin)
    assert rows.phi[2] == -np.inf and np.isnan(rows.margin[2])
    assert rows.L[1].tolist() == [0.0, 0.0] and rows.S[1] > 0
    sea = safe_set(x_r, Robot, x_h, x_h, np.tile(0.01 * np.eye(4), (3, 1, 1)), cfg, "sea")
    assert sea.margin[0] > cfg.sea_margin_o and np.all(sea.S_resolve[:1] < sea.S[:1])


@pytest.mark.parametrize("algorithm", ["ssa", "sea"])
def test_approach_tiers_gives_the_safe_set_and_its_tiers(algorithm):
    """The controller's one call: the same SafeSet as `safe_set`, and rows and tiers laid
    out as K window rows, K present rows and the robot's rows."""
    cfg, rng = Config(), np.random.default_rng(5)

    class Robot:
        f = staticmethod(unicycle_f)
        g = staticmethod(lambda x: B_UNICYCLE)
        reference = staticmethod(unicycle_reference)

    seen = set()
    for _ in range(50):
        x_r, x_h, rate = _states(rng, 4)
        x_h[rng.random(4) < 0.2] = np.nan
        x_pred = x_h + cfg.ts * rate
        A = rng.normal(size=(4, 4, 4))
        X = 0.01 * A @ A.transpose(0, 2, 1)
        age = rng.integers(0, 20, 4)
        learnt = age * cfg.ts > cfg.accel_after
        L_lim, S_lim = np.array([[1.0, 0.0], [-1.0, 0.0]]), rng.uniform(0, 5, 2)
        resolve = bool(rng.random() < 0.5)
        L, tiers = np.zeros((10, 2)), np.zeros((2 * len(RESOLVE_FRACTIONS), 10))
        rows, any_active = approach_tiers(
            x_r[0], Robot, x_h, x_pred, X, age, cfg.accel_after, algorithm == "sea",
            approach_params(cfg, algorithm), L_lim, S_lim, resolve, L, tiers,
        )  # fmt: skip
        ref = safe_set(x_r[0], Robot, x_h, x_pred, X, cfg, algorithm, learnt)
        for a, b in zip(rows, ref, strict=True):
            np.testing.assert_array_equal(a, b)
        assert any_active == bool(ref.active.any() or ref.active_now.any())
        np.testing.assert_array_equal(L, np.vstack([ref.L, ref.L_now, L_lim]))
        demand = ref.S_resolve - ref.S if resolve else np.zeros(4)
        graded = np.where(ref.phi > ref.margin, demand, 0.0)  # an intrusion into d_min + l
        seen |= {"graded"} if resolve and np.any(ref.phi > ref.margin) else set()
        seen |= (
            {"within"} if resolve and np.any((ref.phi >= 0) & (ref.phi <= ref.margin)) else set()
        )
        window = [ref.S + a * (demand if a == 1 else graded) for a in RESOLVE_FRACTIONS]
        off = np.full(4, INACTIVE_S)
        np.testing.assert_array_equal(
            tiers,
            [np.concatenate([w, ref.S_now, S_lim]) for w in window]
            + [np.concatenate([w, off, S_lim]) for w in window],
        )
        np.testing.assert_allclose(tiers[0, :4], ref.S_resolve if resolve else ref.S)
        np.testing.assert_array_equal(tiers[-1, :4], ref.S)  # the certified rows (6)
        assert np.all(np.diff(tiers[:7, :4], axis=0) >= 0)  # each tier contains the last
    assert seen == {"graded", "within"}  # both kinds of active row were laid out


def test_reference_of_one_state_equals_its_row_among_many():
    """The controller's one-state path of unicycle_reference (floats) against the
    vectorised one, and J_p against finite differences of p_ref."""
    x = np.random.default_rng(3).uniform([-5, -5, -2, -4], [5, 5, 2, 4], (6, 4))
    many = unicycle_reference(x, L_AHEAD)
    for i in range(len(x)):
        one = unicycle_reference(x[i : i + 1], L_AHEAD)
        for a, b in zip(one, many, strict=True):
            np.testing.assert_allclose(a[0], b[i], rtol=0, atol=1e-15)
        eps = 1e-7
        fd = np.column_stack(
            [
                (unicycle_reference(x[i] + eps * e, L_AHEAD)[0][0] - one[0][0]) / eps
                for e in np.eye(4)
            ]
        )
        np.testing.assert_allclose(one[2][0], fd, atol=1e-6)


def test_nearest_pass_is_the_least_distance_from_now_on():
    """Against a dense sampling of t in [0, T], for random pairs; a human with a NaN
    is unknown and skipped, none known is inf."""
    from sea_mujoco.control.approach import nearest_pass

    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 5.0, 50_001)
    for _ in range(50):
        p, v = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        humans = np.column_stack([rng.uniform(-6, 6, (3, 2)), rng.uniform(-3, 3, (3, 2))])
        humans[1, 2] = np.nan  # unknown: skipped
        sampled = min(
            np.min(np.linalg.norm((p - h[:2])[None] + (v - h[2:])[None] * t[:, None], axis=1))
            for h in humans[[0, 2]]
        )
        assert nearest_pass(p, v, humans, 5.0) == pytest.approx(sampled, abs=1e-4)
    assert nearest_pass(p, v, np.full((2, 4), np.nan), 5.0) == np.inf
