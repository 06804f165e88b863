import numpy as np
import pytest

from sea_mujoco.config import Config
from sea_mujoco.control.controller import UNFILTERED, SafetyController
from sea_mujoco.control.qp import INFEASIBLE, SOLVED
from sea_mujoco.control.safety import INACTIVE_S
from sea_mujoco.errors import ConfigError, MeasurementError
from sea_mujoco.experiments.episode import EpisodeLog, metrics
from sea_mujoco.experiments.experiment import Experiment, run_paper


class Unicycle:
    from sea_mujoco.robots.dynamics import unicycle_f as f
    from sea_mujoco.robots.dynamics import unicycle_g as g
    from sea_mujoco.robots.dynamics import unicycle_reference as reference

    f = staticmethod(f)
    g = staticmethod(g)
    reference = staticmethod(reference)


def test_step_rejects_nan_robot_state_and_reference():
    ctrl = SafetyController(Config(), 1)
    y = np.full((1, 4), np.nan)
    with pytest.raises(MeasurementError, match="robot state"):
        ctrl.step(np.array([0, 0, np.nan, 0]), Unicycle, y, np.zeros(2))
    with pytest.raises(MeasurementError, match="u_ref"):
        ctrl.step(np.zeros(4), Unicycle, y, np.array([np.nan, 0]))
    with pytest.raises(MeasurementError, match="y_h must have shape"):
        ctrl.step(np.zeros(4), Unicycle, np.zeros((2, 4)), np.zeros(2))
    with pytest.raises(ConfigError, match="algorithm"):
        SafetyController(Config(), 1, "cbf")
    with pytest.raises(ConfigError, match="make_controller"):  # a comparator: not this class
        SafetyController(Config(), 1, "pf")


def test_nan_measurements_never_reach_the_control():
    cfg = Config()
    ctrl = SafetyController(cfg, 2, "sea")
    rng = np.random.default_rng(0)
    x_r = np.array([0.0, 0.0, 0.5, 0.0])
    for k in range(50):
        y = np.array([[3.5 - 0.05 * k, 0.2, -0.5, 0.0], [5.0, 5.0, 0.0, 0.0]])
        if k % 3 == 0:
            y[0] = np.nan
        if k % 7 == 0:
            y[1, 2] = np.inf
        step = ctrl.step(x_r, Unicycle, y, rng.normal(scale=3, size=2))
        assert np.all(np.isfinite(step.u))
        assert np.all(np.abs(step.u) <= cfg.u_max + 1e-9)
    assert not step.accepted[0] or k % 3


def test_none_is_a_saturated_pass_through():
    cfg = Config()
    ctrl = SafetyController(cfg, 1, "none")
    step = ctrl.step(np.zeros(4), Unicycle, np.array([[3.1, 0, 0, 0]]), np.array([5.0, -0.5]))
    assert step.status == UNFILTERED
    np.testing.assert_allclose(step.u, [cfg.a_max, -0.5])


def test_filter_brakes_when_heading_at_a_close_human():
    """The paper's index (45): closing at 2 m/s on a still human, the filter brakes."""
    cfg = Config.paper()
    for algo in ("ssa", "sea"):
        ctrl = SafetyController(cfg, 1, algo)
        x_r = np.array([0.0, 0.0, 2.0, 0.0])  # closing at 2 m/s on a still human
        for _ in range(5):
            step = ctrl.step(x_r, Unicycle, np.array([[3.3, 0.1, 0.0, 0.0]]), np.array([1.0, 0.0]))
        assert step.safe_set.active[0]
        assert step.u[0] < 0.0  # decelerates instead of following u_ref = +1
        assert step.safe_set.L[0] @ step.u <= step.safe_set.S[0] + 1e-6 or step.status != "solved"


@pytest.mark.parametrize("algorithm", ["ssa", "sea"])
def test_paper_scenario_runs_and_stays_apart(algorithm):
    cfg = Config()
    log = run_paper(cfg, algorithm, seed=0)
    m = metrics(log, cfg)
    assert m["steps"] == 300
    assert np.all(np.isfinite(log.u)) and np.all(np.abs(log.u) <= cfg.u_max + 1e-9)
    assert m["collisions"] == 0
    assert m["min_distance"] > 2.5
    assert m["sigma3_coverage"] > 0.95
    # the robot ends near its goal
    assert np.linalg.norm(log.robot[-1, :2] - np.array([0.0, 5.0])) < 1.5


def test_sea_margin_shrinks_as_it_learns():
    cfg = Config()
    m = metrics(run_paper(cfg, "sea", seed=0), cfg)
    assert m["mean_margin_first_50"] > 2 * m["mean_margin_last_50"]


def test_same_seed_same_run_and_log_roundtrip(tmp_path):
    cfg = Config()
    human = {"kind": "waypoints", "points": [[0, -3], [-5, 5]], "durations": [10.0]}
    exp = Experiment(scenario="paper", humans=(human,), duration=6.0, config=cfg.to_dict())
    a = exp.run("sea", 3)[1]
    b = exp.run("sea", 3)[1]
    np.testing.assert_array_equal(a.u, b.u)
    c = exp.run("sea", 4)[1]
    assert not np.array_equal(a.measured, c.measured)
    path = a.save(tmp_path / "log.npz", cfg)
    back = EpisodeLog.load(path)
    np.testing.assert_array_equal(back.X_pred, a.X_pred)
    assert back.algorithm == "sea" and back.meta["seed"] == 3
    with pytest.raises(FileNotFoundError, match="does not exist"):
        EpisodeLog.load(tmp_path / "missing.npz")
    # a log written before the braking, arc, joint and evasive columns reads as never any
    flags = ("braking", "arc", "joint", "evasive")
    with np.load(path) as data:
        old = {k: data[k] for k in data.files if k not in flags}
    np.savez(tmp_path / "old.npz", **old)
    back = EpisodeLog.load(tmp_path / "old.npz")
    assert not any(getattr(back, flag).any() for flag in flags)
    assert back.evasive.shape == back.t.shape
    del old["u"]
    np.savez(tmp_path / "broken.npz", **old)
    with pytest.raises(ValueError, match=r"missing arrays \['u'\]"):
        EpisodeLog.load(tmp_path / "broken.npz")


def test_approach_index_turns_away_from_a_close_human_and_passes_clear():
    """The same state under the approach index: on a collision course the CPA distance
    does not depend on the speed (first order), so the filter turns away (the human
    is 0.1 m to the left: theta_dot < 0), meets its row, and a 4 s rollout from
    there passes the still human without contact."""
    from sea_mujoco.config import CONTACT_DISTANCE
    from sea_mujoco.robots.dynamics import unicycle_step

    human = np.array([[3.3, 0.1, 0.0, 0.0]])
    for algo in ("ssa", "sea"):
        ctrl = SafetyController(Config(), 1, algo)
        x = np.array([0.0, 0.0, 2.0, 0.0])
        for _ in range(5):
            step = ctrl.step(x, Unicycle, human, np.array([1.0, 0.0]))
        rows = step.safe_set
        assert rows.active[0] and step.status == "solved"
        assert step.u[1] < -0.5 and rows.L[0] @ step.u <= rows.S[0] + 1e-9
        closest = np.inf
        for _ in range(40):
            step = ctrl.step(x, Unicycle, human, np.array([1.0, 0.0]))
            x = unicycle_step(x, step.u, 0.1)
            closest = min(closest, float(np.hypot(*(x[:2] - human[0, :2]))))
        assert closest > CONTACT_DISTANCE + 0.5


def test_two_humans_flanking_the_path_are_met_by_the_braking_backup():
    """Holding the velocity, the two rows ask for opposite turns and the speed has no
    authority: the set is empty, and the least-violation answer keeps accelerating.
    The braking backup's rows (Config.approach_brake) fit, and ask to brake."""
    x_r = np.array([0.0, 0.0, 1.5, 0.0])
    y = np.array([[3.0, 3.2, 0.0, 0.0], [3.0, -3.2, 0.0, 0.0]])
    u_ref = np.array([1.0, 0.0])
    line = Config(approach_brake=0.0, approach_go=0.0)  # the velocity held alone
    held = SafetyController(line, 2, "ssa").step(x_r, Unicycle, y, u_ref)
    assert held.status == INFEASIBLE and not held.braking and held.u[0] == 1.0
    step = SafetyController(Config(), 2, "ssa").step(x_r, Unicycle, y, u_ref)
    assert step.status == SOLVED and step.braking and step.violation == 0.0
    assert np.all(step.safe_set.active) and step.u[0] < -0.5
    rows = step.safe_set
    assert np.all(rows.L @ step.u <= rows.S + 1e-9)  # the backup's rows (8) are met


def test_joint_certified_adds_the_gap_to_the_largest_phi_over_a_period():
    """(phi_max - phi_j) / T_s on each active window row, nothing elsewhere."""
    from sea_mujoco.control.safety import SafeSet, joint_certified

    K = 3  # noqa: N806  (2K window and present rows, then 2 limit rows)
    phi = np.array([0.2, -0.4, 0.5])
    active = phi >= 0.0
    rows = SafeSet(np.zeros((K, 2)), np.zeros(K), phi, np.zeros(K), np.zeros(K), active)
    S = np.array([-1.0, INACTIVE_S, -2.0, 0.3, INACTIVE_S, INACTIVE_S, 4.0, 5.0])  # noqa: N806
    out = joint_certified(S, rows, 0.1)
    expected = S.copy()
    expected[0] += (0.5 - 0.2) / 0.1  # row 1 inactive, row 2 the largest: unchanged
    np.testing.assert_allclose(out, expected)
    assert out is not S and S[0] == -1.0  # a new array; the tier is left as it was
    none = rows._replace(active=np.zeros(K, dtype=bool))
    np.testing.assert_array_equal(joint_certified(S, none, 0.1), S)


def test_a_robot_squeezed_between_two_walkers_gets_the_joint_index():
    """At rest between a walker ahead and one behind, both closing: the per-human rows
    ask to brake and to go forward at once, and neither backup fits. The joint index's
    rows (Config.approach_joint) fit; checked against phi itself by finite differences:
    the largest phi falls at eta, and the lower one rises no further than
    phi_max - eta T_s over the period, which no per-human row allows. (By default a go
    backup's rows fit here: the line, held and braking, is measured without them.)"""
    from sea_mujoco.control.safety import safe_set

    x_r = np.array([0.0, 0.0, 0.0, 0.0])
    y = np.array([[3.8, 0.0, -0.4, 0.0], [-3.4, -0.1, 0.4, 0.0]])
    u_ref = np.array([1.0, 0.0])
    default = SafetyController(Config(), 2, "ssa").step(x_r, Unicycle, y, u_ref)
    assert default.status == SOLVED and default.go and not default.joint
    assert np.all(default.safe_set.L @ default.u <= default.safe_set.S + 1e-9)
    line = Config(approach_go=0.0)
    per_human = SafetyController(line, 2, "ssa").step(x_r, Unicycle, y, u_ref)
    assert per_human.status == INFEASIBLE and not per_human.joint
    cfg = Config(approach_joint=True, approach_go=0.0)  # off by default (README)
    step = SafetyController(cfg, 2, "ssa").step(x_r, Unicycle, y, u_ref)
    assert step.status == SOLVED and step.joint and not step.braking and step.violation == 0.0

    rate = (step.x_pred - step.x_post) / cfg.ts  # the rows' human rates (not yet learnt)
    rate[:, 2:] = 0.0

    def phi(x, h):
        return safe_set(x, Unicycle, h, h + cfg.ts * rate, step.X_pred, cfg, "ssa").phi

    dt, eta = 1e-6, cfg.approach_eta
    x_next = x_r + dt * (Unicycle.f(x_r) + Unicycle.g(x_r) @ step.u)
    phi_now = phi(x_r, step.x_post)
    phi_dot = (phi(x_next, step.x_post + dt * rate) - phi_now) / dt
    top, low = int(np.argmax(phi_now)), int(np.argmin(phi_now))
    assert np.all(phi_now >= 0.0) and phi_now[top] - phi_now[low] > 0.1
    assert phi_dot[top] <= -eta + 1e-4  # the largest falls, as one row would ask
    assert phi_dot[low] > -eta  # the lower one may rise: not a per-human safe control
    assert phi_now[low] + cfg.ts * phi_dot[low] <= phi_now[top] - eta * cfg.ts + 1e-5


def test_the_first_fitting_tier_is_the_one_a_scan_finds():
    """The bisection over nested tiers (`_first_fitting`) against the linear scan of
    `first_feasible`, on random 2-D sets in the tiers' layout: per block the window
    rows at S + alpha (S_resolve - S), then the same with some rows left out."""
    from sea_mujoco.control.controller import _first_fitting
    from sea_mujoco.control.qp import SafeSetQP
    from sea_mujoco.control.safety import RESOLVE_FRACTIONS

    rng = np.random.default_rng(11)
    qp = SafeSetQP(np.eye(2), np.array([-1.0, -2.0]), np.array([1.0, 2.0]), 4)
    found = set()
    for _ in range(400):
        L = rng.normal(size=(4, 2))  # noqa: N806
        S = rng.normal(0.0, 1.5, 4)  # noqa: N806
        demand = -rng.exponential(1.5, 4)
        block = np.array([S + a * demand for a in RESOLVE_FRACTIONS])
        alone = block.copy()
        alone[:, 2:] = INACTIVE_S
        L[2:] = np.where(rng.random((2, 1)) < 0.5, L[2:], 0.0)  # some rows inactive
        tiers = np.vstack([block, alone])
        first = _first_fitting(qp, L, tiers, len(RESOLVE_FRACTIONS))
        assert first == qp.first_feasible(L, tiers)
        found.add(first)
    assert len(found) >= 8  # blocks' interiors, both blocks and none were all seen


#: A walker (min-jerk waypoints, up to ~2.7 m/s) who cuts in ahead of the robot from its
#: side and keeps pace with it (scripts/fast_walkers.py's generator before this round,
#: episode 41), and one more walker.
CUT_IN = (
    {"kind": "waypoints", "points": [[6.423, -1.574], [6.142, -0.907], [0.019, 5.86],
     [6.456, -3.65], [4.261, -4.426]], "durations": [1.0, 7.284, 8.973, 1.585],
     "start_time": 2.047},
    {"kind": "waypoints", "points": [[-1.46, 1.967], [-2.863, 0.998], [-2.796, -6.354],
     [5.105, 5.267], [5.416, 1.624]], "durations": [1.283, 14.513, 12.997, 3.228],
     "start_time": 2.9},
)  # fmt: skip


def test_a_walker_cutting_in_is_met_by_the_largest_fraction_that_fits():
    """SSA against a fast walker who closes on the robot from its side while the robot
    drives at its top speed: the shortfall-closing rows do not fit whole, and the
    certified row alone (phi_dot <= -eta) let the shortfall stay at 2.5-3 m until
    contact (measured: 0.33 m, 1 event, on the code before the graded tiers). With
    the largest fraction of the demand that fits, no contact: measured 1.11 m."""
    from sea_mujoco.config import CONTACT_DISTANCE

    exp = Experiment(
        scenario="paper", humans=CUT_IN, start=(-4.2256, -5.5807, 7.2059), goal=(4.2256, 5.5807),
        human_goals="unknown",
    )  # fmt: skip
    m = metrics(exp.run("ssa", 41)[1], exp.cfg())
    assert m["collision_events"] == 0 and m["min_distance"] > CONTACT_DISTANCE


def _standing_walker(cfg: Config) -> tuple[float, float]:
    """(median predicted acceleration norm in m/s^2 over the last 14 s, learnt A_vv) of a
    human who walks at 1 m/s for 6 s and then stands, seen through 0.01 m of noise and
    the rebuilder's low pass by a robot creeping past at 0.3 m/s."""
    from sea_mujoco.world.sensing import HumanStateRebuilder

    ctrl = SafetyController(cfg, 1, "sea")
    rebuild = HumanStateRebuilder(cfg.ts, cfg.velocity_smoothing, 0.01, cfg.manoeuvre_false_alarm)
    rng = np.random.default_rng(7)
    human, accel = np.array([2.0, 6.0]), []
    for k in range(250):
        if k < 60:
            human = human + np.array([1.0, 0.0]) * cfg.ts
        x_r = np.array([0.03 * k, 0.0, 0.3, 0.0])
        rel = human + rng.normal(0, 0.01, 2) - x_r[:2]
        y = rebuild.update(x_r, np.hypot(*rel), np.arctan2(rel[1], rel[0]))[None, :]
        step = ctrl.step(x_r, Unicycle, y, np.zeros(2))
        if k >= 110:
            accel.append(np.linalg.norm(step.x_pred[0, 2:] - step.x_post[0, 2:]) / cfg.ts)
    return float(np.median(accel)), float(ctrl.beliefs.C[0, 2, 2])


def test_stabilized_forgetting_reaches_the_controllers_belief():
    """Config.stabilized_forgetting: the human who stopped keeps the constant-velocity
    model (A_vv 0.99 against 0.74 under (15)), and his predicted acceleration is less
    than half of (15)'s (0.017 against 0.045 m/s^2 median on this seed)."""
    plain, plain_avv = _standing_walker(Config())
    stable, stable_avv = _standing_walker(Config(stabilized_forgetting=True))
    assert plain_avv < 0.9
    assert abs(stable_avv - 1.0) < 0.03
    assert stable < 0.5 * plain, (stable, plain)
