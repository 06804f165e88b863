"""The proxsuite projection against independent solvers (daqp, quadprog) and eq. 17."""

import numpy as np
import pytest
from qp_families import Problem, reference
from qpsolvers import solve_qp

from sea_mujoco.qp import INFEASIBLE, SOLVED, SafeSetQP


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
    from sea_mujoco.qp import is_feasible_2d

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
