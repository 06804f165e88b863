"""The bicycle's arc backup (`Config.approach_arc`) against an integrated path, finite
differences and the straight line it becomes with the wheels straight."""

import numpy as np
import pytest

from sea_mujoco.control.approach import ARC_TURN, approach_rows
from sea_mujoco.robots.dynamics import bicycle_f, bicycle_g, bicycle_reference

WHEELBASE, LOOK, T, TAU0, D_MIN = 0.4, 0.1, 5.0, 0.25, 3.0


def _states(rng, n):
    x_r = np.column_stack([
        rng.uniform(-2, 2, (n, 2)), rng.uniform(-2, 2, n), rng.uniform(-np.pi, np.pi, n),
        rng.uniform(-0.5, 0.5, n),
    ])  # fmt: skip
    x_h = np.hstack([rng.uniform(-7, 7, (n, 2)), rng.uniform(-3, 3, (n, 2))])
    rate = np.hstack([x_h[:, 2:], rng.uniform(-0.5, 0.5, (n, 2))])
    return x_r, x_h, rate


def _rows(x_r, x_h, rate, brake, arc=WHEELBASE):
    n = x_r.shape[0]
    p, v, J_p, J_v = bicycle_reference(x_r, LOOK, WHEELBASE)
    g = np.broadcast_to(bicycle_g(x_r), (n, 5, 2))
    return approach_rows(
        p, v, J_p, J_v, bicycle_f(x_r, WHEELBASE), g, x_h, rate, 0.3, D_MIN, LOOK, T, TAU0,
        0.05, brake=brake, x_r=x_r, arc=arc,
    )  # fmt: skip


def _integrated_path(x, brake, dt):
    """(times, look-ahead points) of the bicycle x = [x, y, v, theta, delta] integrated
    with RK4 at dt, its steering held until the heading has turned by ARC_TURN (then
    straight) and its speed held (brake 0) or braked at `brake` after tau_0 to a stop:
    an independent account of the arc."""

    def rhs(z, t):
        accel = 0.0
        if brake > 0.0 and t >= TAU0 and abs(z[2]) > 1e-12:
            accel = -np.sign(z[2]) * brake
        return np.array([
            z[2] * np.cos(z[3]), z[2] * np.sin(z[3]), accel, z[2] * np.tan(z[4]) / WHEELBASE, 0.0,
        ])  # fmt: skip

    def rk4(z, t, h):
        k1 = rhs(z, t)
        k2 = rhs(z + h / 2 * k1, t + h / 2)
        k3 = rhs(z + h / 2 * k2, t + h / 2)
        k4 = rhs(z + h * k3, t + h)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if brake > 0.0 and t + h > TAU0 and np.sign(z[2]) != np.sign(x[2]):
            z[2] = 0.0  # stopped: braking does not reverse it
        return z

    def turned(z):
        return abs(z[3] - x[3])

    times = np.arange(0.0, T + dt / 2, dt)
    z, points = x.astype(float).copy(), []
    for t in times:
        points.append(z[:2] + LOOK * np.array([np.cos(z[3]), np.sin(z[3])]))
        nxt = rk4(z, t, dt)
        if z[4] != 0.0 and turned(nxt) > ARC_TURN:  # straighten exactly at the quarter turn
            lo, hi = 0.0, dt
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if turned(rk4(z, t, mid)) < ARC_TURN else (lo, mid)
            z = rk4(z, t, lo)
            z[4] = 0.0
            nxt = rk4(z, t + lo, dt - lo)
        z = nxt
    return times, np.array(points)


@pytest.mark.parametrize("brake", [0.0, 1.0])
def test_arc_approach_is_the_minimum_along_the_integrated_path(brake):
    rng = np.random.default_rng(3 + int(brake))
    x_r, x_h, rate = _states(rng, 40)
    rows = _rows(x_r, x_h, rate, brake)
    dt = 2e-3
    for i in range(len(x_r)):
        times, points = _integrated_path(x_r[i], brake, dt)
        gap = points - x_h[i, :2] - x_h[i, 2:] * times[:, None]
        window = times >= TAU0 - 1e-9
        brute = np.linalg.norm(gap[window], axis=1).min()
        # braking stops on a grid point within dt of the exact stop: |v| dt of path
        assert abs(rows.approach.d_c[i] - brute) < 2e-3, (i, rows.approach.d_c[i], brute)
        assert TAU0 <= rows.approach.tau[i] <= T


@pytest.mark.parametrize("brake", [0.0, 1.0])
def test_arc_rows_match_finite_differences(brake):
    """dd_c/dx_R (the envelope theorem through the arc) against central differences,
    away from the quarter turn's corner: a closest approach right there has a kink in
    delta (the look-ahead's heading turns with kappa s before it, not after)."""
    rng = np.random.default_rng(11 + int(brake))
    x_r, x_h, rate = _states(rng, 200)
    rows = _rows(x_r, x_h, rate, brake)
    t, v = rows.approach.tau, x_r[:, 2]
    dl = np.clip(t - TAU0, 0.0, np.abs(v) / brake) if brake > 0.0 else 0.0
    s = v * np.minimum(t, TAU0) + v * dl - np.sign(v) * 0.5 * brake * dl**2 if brake else v * t
    smooth = np.abs(np.abs(np.tan(x_r[:, 4]) / WHEELBASE * s) - ARC_TURN) > 1e-3
    assert smooth.mean() > 0.98
    eps = 1e-6
    for j in range(5):
        e = np.zeros(5)
        e[j] = eps
        fd = (_rows(x_r + e, x_h, rate, brake).phi - _rows(x_r - e, x_h, rate, brake).phi) / (
            2 * eps
        )
        np.testing.assert_allclose(rows.grad_r[smooth, j], fd[smooth], rtol=1e-5, atol=1e-5)
    # the human's side: dphi/dx_H = [n, t* n]
    for j in range(4):
        e = np.zeros(4)
        e[j] = eps
        fd = (_rows(x_r, x_h + e, rate, brake).phi - _rows(x_r, x_h - e, rate, brake).phi) / (
            2 * eps
        )
        np.testing.assert_allclose(rows.grad_h[:, j], fd, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("brake", [0.0, 1.0])
def test_arc_with_the_wheels_straight_is_the_straight_index_plus_the_steering_lever(brake):
    """At delta = 0 the arc is the line: phi, S and the v_dot column agree; the steering
    column gains -(n . e_perp) s*^2 / (2 L): the bend a steering change puts into the
    path by the closest approach (s* = the arc length driven by then)."""
    rng = np.random.default_rng(5)
    x_r, x_h, rate = _states(rng, 300)
    x_r[:, 4] = 0.0
    arc, line = _rows(x_r, x_h, rate, brake), _rows(x_r, x_h, rate, brake, arc=0.0)
    np.testing.assert_allclose(arc.phi, line.phi, atol=1e-9)
    # S and L carry t* (dphi/dx_H = [n, t* n]); where braking, both searches (the line's
    # braking segment too) find it only to ~1e-6 s, where d_c is flat at its minimum
    tol = 1e-5 if brake > 0.0 else 1e-8
    np.testing.assert_allclose(arc.S, line.S, atol=tol)
    np.testing.assert_allclose(arc.L[:, 0], line.L[:, 0], atol=tol)
    t, v = arc.approach.tau, x_r[:, 2]
    if brake > 0.0:
        dl = np.clip(t - TAU0, 0.0, np.abs(v) / brake)
        s = v * np.minimum(t, TAU0) + v * dl - np.sign(v) * 0.5 * brake * dl**2
    else:
        s = v * t
    perp = np.column_stack([-np.sin(x_r[:, 3]), np.cos(x_r[:, 3])])
    bend = np.sum(arc.approach.n * perp, axis=1) * s**2 / (2 * WHEELBASE)
    np.testing.assert_allclose(arc.L[:, 1], line.L[:, 1] - bend, atol=tol)


def test_arc_needs_the_states():
    x_r, x_h, rate = _states(np.random.default_rng(0), 2)
    p, v, J_p, J_v = bicycle_reference(x_r, LOOK, WHEELBASE)
    f, g = bicycle_f(x_r, WHEELBASE), np.broadcast_to(bicycle_g(x_r), (2, 5, 2))
    with pytest.raises(ValueError, match="x_r"):
        approach_rows(p, v, J_p, J_v, f, g, x_h, rate, 0.3, D_MIN, LOOK, T, TAU0, 0.05,
                      arc=WHEELBASE)  # fmt: skip
    with pytest.raises(ValueError, match=r"\(2, 5\).*got shape \(2, 4\)"):
        approach_rows(p, v, J_p, J_v, f, g, x_h, rate, 0.3, D_MIN, LOOK, T, TAU0, 0.05,
                      x_r=x_r[:, :4], arc=WHEELBASE)  # fmt: skip
    # one g for 2 rows of p_ref: `_rows` would read past it
    with pytest.raises(ValueError, match=r"2 rows \(one per human\) or 1, got .* g \(1, 5, 2\)"):
        approach_rows(p, v, J_p, J_v, f, g[:1], x_h, rate, 0.3, D_MIN, LOOK, T, TAU0, 0.05,
                      x_r=x_r, arc=WHEELBASE)  # fmt: skip


def test_the_controllers_rows_take_the_cars_arc_when_asked():
    """`safe_set` (the controller's rows) with `approach_arc` uses the robot's
    `arc_wheelbase`: its window rows are `approach_rows` on the arc; without the
    flag, or for a robot with no arc, they are the straight line's."""
    import dataclasses

    from sea_mujoco.config import Config
    from sea_mujoco.control.safety import safe_set

    class Car:
        arc_wheelbase = WHEELBASE
        f = staticmethod(lambda x: bicycle_f(x, WHEELBASE))
        g = staticmethod(bicycle_g)
        reference = staticmethod(lambda x, look: bicycle_reference(x, look, WHEELBASE))

    cfg = dataclasses.replace(Config(), lookahead=LOOK, horizon=T, tau_min=TAU0)
    x_r = np.array([0.0, 0.0, 1.2, 0.3, 0.35])
    x_h = np.array([[3.5, 2.5, -0.8, 0.0]])
    X = np.tile(0.01 * np.eye(4), (1, 1, 1))  # noqa: N806
    rate = np.zeros((1, 4))
    rate[0, :2] = x_h[0, 2:]
    for arc in (True, False):
        rows = safe_set(x_r, Car, x_h, x_h, X, dataclasses.replace(cfg, approach_arc=arc), "ssa")
        ref = _rows(x_r[None], x_h, rate, 0.0, arc=WHEELBASE if arc else 0.0)
        assert rows.active[0]
        np.testing.assert_allclose(rows.phi, ref.phi, atol=1e-12)
        np.testing.assert_allclose(rows.L, ref.L, atol=1e-12)
    with_arc = safe_set(x_r, Car, x_h, x_h, X, dataclasses.replace(cfg, approach_arc=True), "ssa")
    assert abs(with_arc.phi[0] - rows.phi[0]) > 0.1  # the car turning at 0.35 rad: not the line


def test_the_arc_raises_the_cars_certificate():
    """Measured on the car's own index and 20,000 sampled states (seed 0): the line
    leaves 5.9% of the active states without a safe control (0.941 feasible), the arc
    0.7% (0.993; README, the car's certificate). The line is held and braking, without
    the go backups (with them: 0.960)."""
    import dataclasses

    from sea_mujoco.control import synthesis
    from sea_mujoco.robots.defaults import robot_config
    from sea_mujoco.world.scene import World

    cfg = robot_config("car", {"approach_arc_backup": False, "approach_go": 0.0})  # the line
    robot = World("car", 1, cfg).robot
    envelope = synthesis.Envelope(a_h_max=cfg.human_accel_max)
    states = synthesis.sample_states(cfg, envelope, 20_000, 0, robot)
    line = synthesis.certify(dataclasses.replace(cfg, approach_arc=False), states, robot)
    arc = synthesis.certify(dataclasses.replace(cfg, approach_arc=True), states, robot)
    fraction = [f[a].mean() for a, f in (line, arc)]
    assert fraction[0] < 0.95 and fraction[1] > 0.985, fraction


def test_the_arc_is_the_cars_last_backup_where_the_line_leaves_no_safe_control():
    """`Config.approach_arc_backup`: a car whose line rows, held and braking, leave the
    set empty takes the arc's rows where they fit (`arc` says so), and meets them; a
    car without the flag keeps the least-violation answer there. The certificate is
    the union: line or arc, on the same sampled states."""
    import dataclasses

    from sea_mujoco.control import synthesis
    from sea_mujoco.control.controller import SafetyController
    from sea_mujoco.control.qp import INFEASIBLE, SOLVED
    from sea_mujoco.robots.defaults import robot_config
    from sea_mujoco.world.scene import World

    line = {"evasion": False, "approach_arc_backup": False, "approach_go": 0.0}
    cfg = robot_config("car", line)  # the line, held and braking
    robot = World("car", 1, cfg).robot
    states = synthesis.sample_states(cfg, synthesis.Envelope(v_h_max=2.0), 3000, 4, robot)
    backup = dataclasses.replace(cfg, approach_arc_backup=True)
    active, line = synthesis.certify(cfg, states, robot)
    union = synthesis.certify(backup, states, robot)[1]
    arc = synthesis.certify(dataclasses.replace(cfg, approach_arc=True), states, robot)[1]
    np.testing.assert_array_equal(union, line | arc)
    assert union[active].mean() > line[active].mean() + 0.03
    taken = 0
    for i in np.flatnonzero(active & ~line & arc)[:40]:
        y = states.x_h[i : i + 1]
        u_ref = np.array([robot.u_max[0], 0.0])
        plain = SafetyController(cfg, 1, "ssa").step(states.x_r[i], robot, y, u_ref)
        step = SafetyController(backup, 1, "ssa").step(states.x_r[i], robot, y, u_ref)
        assert not plain.arc and not step.evasive
        if step.arc:
            taken += 1
            assert plain.status == INFEASIBLE and step.status == SOLVED
            rows = step.safe_set
            assert np.all(rows.L @ step.u <= rows.S + 1e-9)
        else:  # the controller's belief is not the sampled state: its own rows decide
            assert step.status == plain.status and np.array_equal(step.u, plain.u)
    print(f"arc taken in {taken} of 40")
    assert taken >= 30  # measured: 33 of 40
