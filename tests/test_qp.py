"""The proxsuite projection against independent solvers (daqp, quadprog) and eq. 17."""

import numpy as np
import pytest
from qp_families import Problem, reference
from qpsolvers import solve_qp

from sea_mujoco.control.qp import INFEASIBLE, SOLVED, SafeSetQP


def _random_spd(rng):
    A = rng.normal(size=(2, 2))
    return A @ A.T + 0.1 * np.eye(2)


def _least_violation_reference(Q, u_ref, L, S, lb, ub):  # noqa: N803
    """t* = min_u max_j (L_j u - S_j) over the box, and the Q-projection of u_ref onto
    {L u <= S + t*}: the exact long-double enumeration of tests/qp_families.py."""
    return reference(Q, lb, ub, Problem(u_ref, L, S))


def _random_feasible(rng):
    k = int(rng.integers(1, 11))
    Q = _random_spd(rng)
    lb, ub = -rng.uniform(0.1, 3.0, 2), rng.uniform(0.1, 3.0, 2)
    u_ref = rng.normal(scale=3.0, size=2)
    L = rng.normal(size=(k, 2))
    S = L @ rng.uniform(lb, ub) + rng.exponential(0.5, k)  # a point of the box is feasible
    return Q, u_ref, L, S, lb, ub


def test_agrees_with_daqp_on_10000_random_feasible_problems():
    """Workspaces are reused across problems of the same (Q, bounds, rows), as in the controller."""
    rng = np.random.default_rng(2026)
    workspaces = {}
    setups = [
        (_random_spd(rng), -rng.uniform(0.1, 3.0, 2), rng.uniform(0.1, 3.0, 2)) for _ in range(5)
    ]
    worst, wrong, count = 0.0, 0, 0
    for i in range(10_000):
        _, u_ref, L, _, _, _ = _random_feasible(rng)
        Q, lb, ub = setups[i % 5]
        S = L @ rng.uniform(lb, ub) + rng.exponential(0.5, L.shape[0])
        key = (L.shape[0], i % 5)
        qp = workspaces.setdefault(key, SafeSetQP(Q, lb, ub, L.shape[0]))
        res = qp.solve(u_ref, L, S)
        ref = solve_qp(Q, -Q @ u_ref, L, S, lb=lb, ub=ub, solver="daqp")
        assert ref is not None
        err = np.max(np.abs(res.u - ref))
        worst = max(worst, err)
        wrong += err > 1e-6
        count += res.status == SOLVED
    assert wrong == 0, f"{wrong} answers off by more than 1e-6 (worst {worst:.2e})"
    assert count == 10_000


def test_fresh_workspaces_agree_with_quadprog():
    rng = np.random.default_rng(7)
    for _ in range(500):
        Q, u_ref, L, S, lb, ub = _random_feasible(rng)
        res = SafeSetQP(Q, lb, ub, L.shape[0]).solve(u_ref, L, S)
        ref = solve_qp(Q, -Q @ u_ref, L, S, lb=lb, ub=ub, solver="quadprog")
        np.testing.assert_allclose(res.u, ref, atol=1e-6)
        assert res.feasible and res.slack.min() >= -1e-6


def test_eq17_closed_form_for_one_row_without_bounds():
    """u* = u_ref - c Q^-1 L^T / (L Q^-1 L^T), c = (L u_ref - S)^+ (17)."""
    rng = np.random.default_rng(3)
    for _ in range(1000):
        A = rng.normal(size=(2, 2))
        Q = A @ A.T + 0.2 * np.eye(2)
        qp = SafeSetQP(Q, np.full(2, -1e6), np.full(2, 1e6), 1)
        u_ref = rng.normal(scale=2, size=2)
        L = rng.normal(size=(1, 2))
        S = rng.normal(size=1)
        Qi = np.linalg.inv(Q)
        c = max(0.0, (L @ u_ref - S)[0])
        expected = u_ref - c * (Qi @ L.T).ravel() / (L @ Qi @ L.T)[0, 0]
        np.testing.assert_allclose(qp.solve(u_ref, L, S).u, expected, atol=1e-6)


def test_infeasible_rows_get_the_least_violation_answer_flagged():
    rng = np.random.default_rng(11)
    for _ in range(200):
        Q, u_ref, L, _, lb, ub = _random_feasible(rng)
        k = L.shape[0]
        S = 2 * rng.normal(size=k)
        S[0] = np.sum(np.minimum(L[0] * lb, L[0] * ub)) - rng.uniform(0.1, 1.0)  # beyond the box
        qp = SafeSetQP(Q, lb, ub, k)
        res = qp.solve(u_ref, L, S)
        assert res.status == INFEASIBLE and not res.feasible
        assert (
            np.all(np.isfinite(res.u)) and np.all(res.u >= lb - 1e-9) and np.all(res.u <= ub + 1e-9)
        )
        assert res.violation == pytest.approx(max(0.0, np.max(L @ res.u - S)))
        # no point of the box satisfies row 0 better than its best corner
        assert res.violation >= np.sum(np.minimum(L[0] * lb, L[0] * ub)) - S[0] - 1e-9
        # the exact least-violation answer (t* first, then the projection)
        ref = _least_violation_reference(Q, u_ref, L, S, lb, ub)
        assert res.violation == pytest.approx(ref.t_star, rel=1e-9)
        np.testing.assert_allclose(res.u, ref.u, atol=1e-6)


def test_workspace_recovers_after_an_infeasible_step():
    qp = SafeSetQP(np.eye(2), -np.ones(2), np.ones(2), 1)
    bad = qp.solve(np.zeros(2), np.array([[1.0, 0.0]]), np.array([-5.0]))
    assert bad.status == INFEASIBLE and bad.u[0] == pytest.approx(-1.0)
    good = qp.solve(np.array([0.5, 0.5]), np.array([[1.0, 0.0]]), np.array([0.2]))
    assert good.status == SOLVED
    np.testing.assert_allclose(good.u, [0.2, 0.5], atol=1e-8)


def test_bad_input_is_a_clear_error():
    qp = SafeSetQP(np.eye(2), -np.ones(2), np.ones(2), 2)
    with pytest.raises(ValueError, match="S must be finite"):
        qp.solve(np.zeros(2), np.ones((2, 2)), np.array([np.nan, 1.0]))
    with pytest.raises(ValueError, match="expected u_ref"):
        qp.solve(np.zeros(2), np.ones((3, 2)), np.ones(3))
    with pytest.raises(ValueError, match="u_min < u_max"):
        SafeSetQP(np.eye(2), np.ones(2), -np.ones(2), 1)
    with pytest.raises(ValueError, match="n_rows"):
        SafeSetQP(np.eye(2), -np.ones(2), np.ones(2), 0)
    with pytest.raises(ValueError, match="positive definite"):
        SafeSetQP(np.diag([1.0, -1.0]), -np.ones(2), np.ones(2), 1)


def test_feasibility_check_agrees_with_a_phase_one_lp():
    """is_feasible_2d against min t s.t. L u - t <= S, box (solved by daqp as a QP in (u, t))."""
    from sea_mujoco.control.qp import is_feasible_2d

    rng = np.random.default_rng(5)
    agree = 0
    for _ in range(2000):
        k = int(rng.integers(1, 8))
        lb, ub = -rng.uniform(0.1, 3, 2), rng.uniform(0.1, 3, 2)
        L = rng.normal(size=(k, 2))
        S = rng.normal(scale=2.0, size=k)
        # min_t 1e-8/2 t^2 + t: the least uniform violation t*
        P = np.diag([1e-8, 1e-8, 1e-8])
        x = solve_qp(
            P,
            np.array([0.0, 0.0, 1.0]),
            np.hstack([L, -np.ones((k, 1))]),
            S,
            lb=np.r_[lb, -100.0],
            ub=np.r_[ub, 100.0],
            solver="daqp",
        )
        t_star = x[2]
        if abs(t_star) < 1e-5:
            continue  # on the edge: either answer is right
        assert is_feasible_2d(L, S, lb, ub) == (t_star < 0)
        agree += 1
    assert agree > 1900


def test_least_violation_with_huge_margins_is_well_scaled():
    """|S| ~ 1e4 (an unseen human's margin): same answer as quadprog, in few iterations."""
    rng = np.random.default_rng(21)
    for _ in range(50):
        Q, u_ref, L, _, lb, ub = _random_feasible(rng)
        k = L.shape[0]
        S = -rng.uniform(1e3, 5e4, k)
        qp = SafeSetQP(Q, lb, ub, k)
        res = qp.solve(u_ref, L, S)
        ref = _least_violation_reference(Q, u_ref, L, S, lb, ub)
        assert res.status == INFEASIBLE and res.iterations < 200
        assert res.violation == pytest.approx(ref.t_star, rel=1e-9)
        np.testing.assert_allclose(res.u, ref.u, atol=1e-6)


def test_adversarial_sample_against_the_long_double_reference():
    """2,250 problems of the families of tests/qp_families.py, 10 per workspace.

    Feasible ones are solved, infeasible ones flagged with the exact t*, every
    answer within 1e-6 of the box size of the exact one, finite and in the box.
    """
    from qp_families import groups, judge

    counts = {"feasible": 0, "infeasible": 0, "band": 0, "at_rounding": 0}
    bad = []
    for grp in groups(seed=99, n_groups_per_family=25):
        qp = SafeSetQP(grp.Q, grp.lb, grp.ub, grp.problems[0].L.shape[0])
        for prob in grp.problems:
            res = qp.solve(*prob)
            c = judge(grp.Q, grp.lb, grp.ub, prob, res)
            counts[c.kind] += 1
            counts["at_rounding"] += c.at_rounding
            off = c.error > 1e-6 and not c.at_rounding
            if not c.in_box or c.wrong_status or off or c.violation_error > 1e-6:
                bad.append((grp.family, c))
    assert not bad, f"{len(bad)} wrong answers, the first: {bad[:3]}"
    assert counts["feasible"] > 1500 and counts["infeasible"] > 400  # both paths exercised
    # least-violation answers decided below double rounding (qp_families._at_rounding): rare
    assert counts["at_rounding"] <= 3


def test_infeasible_families_report_the_exact_least_violation():
    """t* of the reference on scaled, zero-row and nearly parallel infeasible problems."""
    from qp_families import groups, reference

    checked = 0
    for grp in groups(seed=5, n_groups_per_family=10):
        if grp.family not in ("scales", "zero_rows", "near_parallel"):
            continue
        qp = SafeSetQP(grp.Q, grp.lb, grp.ub, grp.problems[0].L.shape[0])
        for prob in grp.problems:
            res = qp.solve(*prob)
            ref = reference(grp.Q, grp.lb, grp.ub, prob)
            if ref.tau > 1e-9:
                size = np.max(np.linalg.norm(prob.L, axis=1) * np.max(grp.ub - grp.lb))
                assert res.status == INFEASIBLE
                assert abs(res.violation - ref.t_star) <= 1e-9 * (size + np.abs(prob.S).max())
                checked += 1
    assert checked > 50


def test_three_inputs_agree_with_quadprog_and_count_fallbacks():
    """n = 3 (proxsuite, certified; daqp as the fallback) against quadprog."""
    rng = np.random.default_rng(17)
    for _ in range(100):
        A = rng.normal(size=(3, 3))
        Q = A @ A.T + 0.1 * np.eye(3)
        lb, ub = -rng.uniform(0.1, 3, 3), rng.uniform(0.1, 3, 3)
        k = int(rng.integers(1, 6))
        L = rng.normal(size=(k, 3))
        S = L @ rng.uniform(lb, ub) + rng.exponential(0.5, k)
        u_ref = rng.normal(scale=3, size=3)
        qp = SafeSetQP(Q, lb, ub, k)
        res = qp.solve(u_ref, L, S)
        ref = solve_qp(Q, -Q @ u_ref, L, S, lb=lb, ub=ub, solver="quadprog")
        assert res.status == SOLVED and qp.fallbacks == int(res.fallback)
        np.testing.assert_allclose(res.u, ref, atol=1e-6)


def test_three_inputs_least_violation_meets_the_lp_value():
    """n = 3, a row beyond the box: violation = min over the box of the row's value."""
    rng = np.random.default_rng(23)
    for _ in range(50):
        lb, ub = -rng.uniform(0.1, 3, 3), rng.uniform(0.1, 3, 3)
        L = rng.normal(size=(1, 3))
        best = np.sum(np.minimum(L[0] * lb, L[0] * ub))  # min over the box of L u
        S = np.array([best - rng.uniform(0.1, 1.0)])
        res = SafeSetQP(np.eye(3), lb, ub, 1).solve(rng.normal(size=3), L, S)
        assert res.status == INFEASIBLE
        assert res.violation == pytest.approx(best - S[0], rel=1e-9)
        assert np.all(res.u >= lb) and np.all(res.u <= ub)
    # a zero row with S < 0 is violated by -S wherever u is; u_ref is then kept (clipped)
    res = SafeSetQP(np.eye(3), -np.ones(3), np.ones(3), 1).solve(
        np.array([0.5, 2.0, -0.2]), np.zeros((1, 3)), np.array([-0.3])
    )
    assert res.status == INFEASIBLE and res.violation == pytest.approx(0.3)
    np.testing.assert_allclose(res.u, [0.5, 1.0, -0.2], atol=1e-6)


def test_an_uncertified_proxsuite_answer_falls_back_and_is_counted():
    """With proxsuite starved (1 iteration) its answers fail the certificate; the exact
    enumeration answers instead, each time counted, and the answers stay right."""
    rng = np.random.default_rng(31)
    Q, lb, ub = np.diag([1.0, 4.0]), -np.ones(2), np.ones(2)
    qp = SafeSetQP(Q, lb, ub, 3, max_iter=1)
    n_fallback = 0
    for _ in range(200):
        L = rng.normal(size=(3, 2))
        S = L @ rng.uniform(lb, ub) + rng.exponential(0.2, 3)
        u_ref = rng.normal(scale=3, size=2)
        res = qp.solve(u_ref, L, S)
        n_fallback += res.fallback
        ref = solve_qp(Q, -Q @ u_ref, L, S, lb=lb, ub=ub, solver="daqp")
        np.testing.assert_allclose(res.u, ref, atol=1e-6)
    assert qp.fallbacks == n_fallback > 20 and qp.solves == 200


@pytest.mark.parametrize("n", [2, 3])
def test_non_finite_input_names_the_argument(n):
    qp = SafeSetQP(np.eye(n), -np.ones(n), np.ones(n), 2)
    u_ref, L, S = np.zeros(n), np.ones((2, n)), np.ones(2)
    for name, bad in [
        ("u_ref", (np.full(n, np.inf), L, S)),
        ("L", (u_ref, np.where(np.eye(2, n) > 0, np.nan, L), S)),
        ("S", (u_ref, L, np.array([1.0, -np.inf]))),
    ]:
        with pytest.raises(ValueError, match=f"{name} must be finite"):
            qp.solve(*bad)
    assert qp.solves == 0  # nothing counted for rejected data


def test_iterations_count_every_stage():
    """proxsuite's iterations + 1 per exact stage: feasibility LP and certificate when
    proxsuite's answer holds; the two LPs and the projection when the rows conflict."""
    qp = SafeSetQP(np.eye(2), -np.ones(2), np.ones(2), 1)
    res = qp.solve(np.array([0.9, 0.9]), np.array([[1.0, 1.0]]), np.array([0.5]))
    assert res.status == SOLVED and not res.fallback
    assert res.iterations == qp.last_workspace.results.info.iter + 2 > 2
    res = qp.solve(np.zeros(2), np.array([[1.0, 0.0]]), np.array([-5.0]))
    assert res.status == INFEASIBLE and res.iterations == 3


def test_rows_the_box_meets_are_solved_without_proxsuite_and_exactly():
    """No live row (every row holds on the whole box): the box QP is solved exactly and
    certified without proxsuite, for any SPD Q (not only diagonal ones), u_ref anywhere."""
    rng = np.random.default_rng(11)
    for i in range(2000):
        Q, u_ref, L, _, lb, ub = _random_feasible(rng)
        Q = Q if i % 2 else np.diag(np.diag(Q))
        u_ref = u_ref * rng.choice([0.1, 1.0, 100.0])
        S = np.abs(L) @ np.maximum(-lb, ub) + rng.exponential(0.5, L.shape[0])  # box inside
        qp = SafeSetQP(Q, lb, ub, L.shape[0])
        res = qp.solve(u_ref, L, S)
        assert res.status == SOLVED and not res.fallback and res.iterations == 2
        assert qp.last_workspace is None  # proxsuite never ran
        ref = _least_violation_reference(Q, u_ref, L, S, lb, ub).u
        np.testing.assert_allclose(res.u, ref, rtol=0, atol=1e-9 * np.max(ub - lb))
