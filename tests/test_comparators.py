"""Each comparator against its own defining equation, on states where the answer is known.

The controllers see a human for the first time in these tests, so the belief's
x_hat(k|k) is the measurement (41) and its rates are the constant-velocity prior's:
x_hat_dot = [v_H, 0] (no acceleration before `accel_after`).
"""

import json

import numpy as np
import pytest

from sea_mujoco.config import ALGORITHMS, COMPARATOR_ALGORITHMS, Config
from sea_mujoco.control import comparators as cmp
from sea_mujoco.control.controller import SafetyController
from sea_mujoco.control.qp import INFEASIBLE, SOLVED
from sea_mujoco.control.safety import safety_index
from sea_mujoco.errors import ConfigError
from sea_mujoco.experiments.episode import metrics
from sea_mujoco.experiments.experiment import run_paper
from sea_mujoco.experiments.metrics import json_safe
from sea_mujoco.robots.dynamics import unicycle_f, unicycle_g, unicycle_reference


class Unicycle:
    f = staticmethod(unicycle_f)
    g = staticmethod(unicycle_g)
    reference = staticmethod(unicycle_reference)


def _phi_dot_fd(index, x_r, u, x_h, eps=1e-6):
    """Central difference of index(x_r, x_h) along x_r_dot = f + g u and x_h_dot = [v_H, 0]."""
    xr_dot = unicycle_f(x_r) + unicycle_g(x_r) @ u
    xh_dot = np.hstack([x_h[:, 2:], np.zeros_like(x_h[:, 2:])])
    hi = index(x_r + eps * xr_dot, x_h + eps * xh_dot)
    lo = index(x_r - eps * xr_dot, x_h - eps * xh_dot)
    return (hi - lo) / (2 * eps)


def _projection(u_ref, L, S, Q):  # noqa: N803
    """Eq. 17: the Q-projection onto one half-plane L u <= S, no bounds (the test oracle)."""
    if L @ u_ref <= S:
        return u_ref
    QiL = np.linalg.solve(Q, L)  # noqa: N806
    return u_ref - QiL * (L @ u_ref - S) / (L @ QiL)


# A robot at 1 m/s heading +x, a human ahead and a little to the side walking toward it.
X_R = np.array([0.0, 0.0, 1.0, 0.1])
X_H = np.array([[3.2, 0.8, -0.6, 0.1]])


@pytest.mark.parametrize(
    ("algo", "index"),
    [
        (
            "zbf",
            lambda cfg: lambda xr, xh: cmp.zbf_index(xr, xh, cfg.d_min, cfg.zbf_horizon)[0],
        ),
        (
            "sss",
            lambda cfg: (
                lambda xr, xh: safety_index(
                    xr, xh, cfg.d_min**2 + (cfg.eta_r + cfg.lambda_ssa) * cfg.ts, cfg.k_phi
                )
            ),
        ),
    ],
)
def test_sublevel_rows_hold_with_equality_when_active(algo, index):
    """ZBF and SSS: phi_dot <= -gamma phi, met with equality when u_ref breaks it."""
    cfg = Config(a_max=20.0, omega_max=20.0)  # wide bounds: the answer is eq. 17's
    phi_of = index(cfg)
    gamma = cfg.zbf_gamma if algo == "zbf" else cfg.sss_gamma
    phi = phi_of(X_R, X_H)[0]
    ctrl = cmp.make_controller(cfg, 1, algo)
    u_ref = np.array([2.0, 0.3])  # speeding up toward the human
    step = ctrl.step(X_R, Unicycle, X_H, u_ref)
    assert step.status == SOLVED and step.safe_set.active[0]
    assert step.safe_set.phi[0] == pytest.approx(phi, rel=1e-12)
    # the row is phi_dot = L u + b, checked against finite differences of the index
    L, S = step.safe_set.L[0], step.safe_set.S[0]
    for u in (u_ref, np.zeros(2), np.array([-1.0, 2.0])):
        b = -gamma * phi - S
        assert L @ u + b == pytest.approx(_phi_dot_fd(phi_of, X_R, u, X_H)[0], rel=1e-6, abs=1e-8)
    assert L @ u_ref > S  # u_ref breaks it ...
    phi_dot = _phi_dot_fd(phi_of, X_R, step.u, X_H)[0]
    assert phi_dot == pytest.approx(-gamma * phi, abs=1e-6)  # ... u meets it with equality
    np.testing.assert_allclose(step.u, _projection(u_ref, L, S, cfg.Q), atol=1e-9)
    # a reference that already meets the row passes unchanged
    u_ok = step.u + 0.5 * np.linalg.solve(cfg.Q, -L)
    again = cmp.make_controller(cfg, 1, algo).step(X_R, Unicycle, X_H, u_ok)
    np.testing.assert_allclose(again.u, u_ok, atol=1e-12)
    assert again.intervention < 1e-12


def test_zbf_index_is_d_plus_t_ddot_minus_dmin():
    x_h = np.array([[4.0, 0.0, 0.0, 0.0]])  # 4 m ahead, still; closing at 1 m/s
    phi, _, _ = cmp.zbf_index(np.array([0.0, 0.0, 1.0, 0.0]), x_h, 3.0, 0.5)
    assert phi[0] == pytest.approx(-(4.0 + 0.5 * -1.0 - 3.0))  # phi = -h, h = d + t d_dot - d_min


def test_potential_field_force_is_minus_the_gradient():
    rng = np.random.default_rng(4)
    gain, d0 = 10.0, 3.0
    for _ in range(50):
        p_r = rng.uniform(-2, 2, 2)
        p_h = p_r + rng.uniform(-2.5, 2.5, (3, 2))
        grad = np.zeros(2)
        for i in range(2):
            e = np.zeros(2)
            e[i] = 1e-6
            hi = cmp.repulsive_potential(p_r + e, p_h, gain, d0).sum()
            lo = cmp.repulsive_potential(p_r - e, p_h, gain, d0).sum()
            grad[i] = (hi - lo) / 2e-6
        force = cmp.repulsive_force(p_r, p_h, gain, d0)
        np.testing.assert_allclose(force, -grad, rtol=1e-5, atol=1e-7)
    far = np.array([[10.0, 0.0]])
    assert cmp.repulsive_potential(np.zeros(2), far, gain, d0)[0] == 0.0
    assert np.all(cmp.repulsive_force(np.zeros(2), far, gain, d0) == 0.0)
    d = 1.5  # at 1.5 m: gain (1/d - 1/d0) / d^2 = 10 (2/3 - 1/3) / 2.25
    f = cmp.repulsive_force(np.zeros(2), np.array([[d, 0.0]]), gain, d0)
    np.testing.assert_allclose(f, [-10 * (1 / 1.5 - 1 / 3) / 2.25, 0.0], rtol=1e-12)


def test_potential_field_pushes_through_the_input_map():
    """u = clip(u_ref + (J_v g)^T F): a human dead ahead only brakes; abeam, only turns."""
    cfg = Config(a_max=50.0, omega_max=50.0)
    x_r = np.array([0.0, 0.0, 1.0, 0.0])
    u_ref = np.array([0.2, 0.1])
    ahead = np.array([[1.5, 0.0, 0.0, 0.0]])
    f = cmp.repulsive_force(x_r[:2], ahead[:, :2], cfg.pf_gain, cfg.pf_range)
    step = cmp.make_controller(cfg, 1, "pf").step(x_r, Unicycle, ahead, u_ref)
    np.testing.assert_allclose(step.u, u_ref + [f[0], 0.0], atol=1e-12)
    assert step.u[0] < u_ref[0]
    abeam = np.array([[0.0, 1.5, 0.0, 0.0]])  # to the left at v = 1: turn right by v F_y
    f = cmp.repulsive_force(x_r[:2], abeam[:, :2], cfg.pf_gain, cfg.pf_range)
    step = cmp.make_controller(cfg, 1, "pf").step(x_r, Unicycle, abeam, u_ref)
    np.testing.assert_allclose(step.u, u_ref + [0.0, 1.0 * f[1]], atol=1e-12)
    assert step.u[1] < u_ref[1]


def _sliding_phi(cfg):
    d_star = cfg.d_min**2 + (cfg.eta_r + cfg.lambda_ssa) * cfg.ts
    return lambda xr, xh: safety_index(xr, xh, d_star, cfg.k_phi)


@pytest.mark.parametrize("depth", ["outside_layer", "inside_layer"])
def test_sliding_mode_drives_s_down_at_the_chosen_rate(depth):
    cfg = Config(a_max=50.0, omega_max=50.0, sm_rate=3.0, sm_layer=1.0)
    phi_of = _sliding_phi(cfg)
    x_h = X_H.copy()
    x_h[0, 0] = 2.8 if depth == "outside_layer" else 3.2  # s = 2.75 or 0.37 m^2
    s = phi_of(X_R, x_h)[0]
    assert (s > cfg.sm_layer) if depth == "outside_layer" else (0.0 < s < cfg.sm_layer)
    step = cmp.make_controller(cfg, 1, "sm").step(X_R, Unicycle, x_h, np.array([0.5, 0.0]))
    assert step.status == SOLVED and step.safe_set.active[0]
    want = -cfg.sm_rate * min(1.0, s / cfg.sm_layer)
    assert _phi_dot_fd(phi_of, X_R, step.u, x_h)[0] == pytest.approx(want, abs=1e-6)


def test_sliding_mode_is_off_on_the_safe_side_and_flags_saturation():
    cfg = Config()
    far = np.array([[9.0, 0.0, 0.0, 0.0]])
    step = cmp.make_controller(cfg, 1, "sm").step(X_R, Unicycle, far, np.array([0.5, 0.2]))
    assert not step.safe_set.active.any() and step.status == SOLVED
    np.testing.assert_allclose(step.u, [0.5, 0.2])
    # closing fast on a near human the law asks for more than a_max: saturated, flagged
    near = np.array([[2.0, 0.0, -1.5, 0.0]])
    step = cmp.make_controller(cfg, 1, "sm").step(
        np.array([0.0, 0.0, 2.0, 0.0]), Unicycle, near, np.zeros(2)
    )
    assert step.status == INFEASIBLE and step.violation > 0.0
    assert np.all(np.abs(step.u) <= cfg.u_max + 1e-12)


def test_sliding_control_closed_form():
    Q = np.diag([0.25, 1.0])  # noqa: N806
    L, b, u_ref = np.array([1.0, -2.0]), 0.7, np.array([0.3, 0.4])
    u, target = cmp.sliding_control(u_ref, 5.0, L, b, 2.0, 1.0, Q)
    assert target == -2.0 and L @ u + b == pytest.approx(-2.0, abs=1e-12)
    # the least Q-norm change: u - u_ref is along Q^-1 L^T
    du = u - u_ref
    direction = np.linalg.solve(Q, L)
    assert abs(du[0] * direction[1] - du[1] * direction[0]) < 1e-12
    u, _ = cmp.sliding_control(u_ref, -1.0, L, b, 2.0, 1.0, Q)
    np.testing.assert_array_equal(u, u_ref)


def test_make_controller_builds_every_algorithm_and_names_the_valid_ones():
    cfg = Config()
    assert set(ALGORITHMS) == {"sea", "ssa", "none", *COMPARATOR_ALGORITHMS}
    assert tuple(cmp.COMPARATORS) == COMPARATOR_ALGORITHMS
    for algo in ALGORITHMS:
        ctrl = cmp.make_controller(cfg, 2, algo, [[0.0, 5.0], [1.0, 1.0]])
        kind = SafetyController if algo in ("sea", "ssa", "none") else cmp.COMPARATORS[algo]
        assert type(ctrl) is kind
    with pytest.raises(ConfigError, match="'cbf'") as err:
        cmp.make_controller(cfg, 1, "cbf")
    assert all(repr(a) in str(err.value) for a in ALGORITHMS)
    from sea_mujoco import control

    assert control.make_controller is cmp.make_controller


@pytest.mark.parametrize("algo", COMPARATOR_ALGORITHMS)
def test_comparators_give_finite_bounded_controls(algo):
    """Random states, unseen humans included: u finite and within the bounds; reset works."""
    cfg = Config()
    rng = np.random.default_rng(11)
    ctrl = cmp.make_controller(cfg, 3, algo)
    for k in range(60):
        x_r = np.array([*rng.uniform(-3, 3, 2), rng.uniform(-2, 2), rng.uniform(-np.pi, np.pi)])
        y = np.column_stack([rng.uniform(-4, 4, (3, 2)), rng.uniform(-1.5, 1.5, (3, 2))])
        y[rng.random(3) < 0.3] = np.nan
        step = ctrl.step(x_r, Unicycle, y, rng.uniform(-3, 3, 2))
        assert np.all(np.isfinite(step.u))
        assert np.all(step.u >= cfg.u_min - 1e-12) and np.all(step.u <= cfg.u_max + 1e-12)
        assert step.intervention >= 0.0 and step.violation >= 0.0
        unseen = ~np.isfinite(y.sum(axis=1))
        assert not step.safe_set.active[unseen & ~np.isfinite(step.x_post.sum(axis=1))].any()
        if k == 30:
            ctrl.reset()
            blind = ctrl.step(x_r, Unicycle, np.full((3, 4), np.nan), np.zeros(2))
            assert np.isnan(blind.x_post).all()  # nothing learnt survives a reset


@pytest.mark.parametrize("algo", COMPARATOR_ALGORITHMS)
def test_comparators_run_the_paper_scenario(algo):
    """The paper run: no collision, the goal reached, valid JSON metrics."""
    cfg = Config()
    log = run_paper(cfg, algo, seed=0)
    m = metrics(log, cfg)
    assert m["collision_events"] == 0 and m["reached_goal"]
    assert json.loads(json.dumps(json_safe(m), allow_nan=False))["steps"] == 300


def test_comparator_config_fields_are_validated():
    for field in ("pf_gain", "pf_range", "sm_rate", "sm_layer", "zbf_horizon", "zbf_gamma"):
        with pytest.raises(ConfigError, match=field):
            Config(**{field: 0.0})


def test_every_algorithm_is_selectable_on_the_command_line():
    from sea_mujoco.cli import build_parser

    parser = build_parser()
    for algo in ALGORITHMS:
        assert parser.parse_args(["run", "--algo", algo]).algo == algo
        args = ["suite", "run", "--domain", "unicycle", "--task", "crossing", "--filter", algo]
        assert parser.parse_args(args).filter == algo


@pytest.mark.parametrize("algo", COMPARATOR_ALGORITHMS)
def test_a_human_at_the_robots_point_gives_a_flagged_brake(algo):
    """d = 0 leaves every index undefined (0/0): u stays finite, brakes, and is flagged."""
    cfg = Config()
    x_r = np.array([1.0, 2.0, 0.5, 0.0])
    step = cmp.make_controller(cfg, 1, algo).step(
        x_r, Unicycle, np.array([[1.0, 2.0, 0.0, 0.0]]), np.array([0.3, 0.1])
    )
    np.testing.assert_array_equal(step.u, [-cfg.a_max, 0.0])
    assert step.status == INFEASIBLE
