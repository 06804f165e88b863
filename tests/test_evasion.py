"""The evasive manoeuvre (control.evasion, SafetyController._evade).

The rollout is checked against the unicycle's closed-form circle and its speed
limit; the controller's use of it against a walker of `scripts/fast_walkers.py`
(episode 66) who cuts in on the robot at its top speed: without the manoeuvre SSA
drove into him (1 at-fault collision event, the fast-walker table of
docs/feasibility_log.md).
"""

from pathlib import Path

import numpy as np
import pytest

from sea_mujoco.config import CONTACT_DISTANCE, Config
from sea_mujoco.control.controller import SafetyController
from sea_mujoco.control.evasion import clearance, manoeuvres
from sea_mujoco.control.qp import INFEASIBLE, SOLVED
from sea_mujoco.errors import ConfigError
from sea_mujoco.experiments.episode import metrics
from sea_mujoco.experiments.experiment import Experiment
from sea_mujoco.robots.dynamics import unicycle_f, unicycle_g, unicycle_reference
from sea_mujoco.world.scene import World


class PaperVehicle:  # (42) without limit rows: the rollout keeps to the box only
    f = staticmethod(unicycle_f)
    g = staticmethod(unicycle_g)
    reference = staticmethod(unicycle_reference)


def test_manoeuvres_are_every_input_at_a_bound_or_zero():
    U = manoeuvres(np.array([-1.0, -2.0]), np.array([1.0, 2.0]))  # noqa: N806
    assert U.shape == (9, 2)
    assert {tuple(u) for u in U} == {(a, w) for a in (-1, 0, 1) for w in (-2, 0, 2)}
    U = manoeuvres(np.array([0.5, -1.0, -3.0]), np.array([1.0, 1.0, -2.0]))  # noqa: N806
    assert U.shape == (27, 3)
    assert set(U[:, 0]) == {0.5, 1.0} and set(U[:, 2]) == {-3.0, -2.0}  # 0 clipped into the box


@pytest.mark.parametrize("rate", [2.0, -1.0, 0.5])
def test_clearance_follows_the_unicycles_circle(rate):
    """a = 0, theta_dot = w held: the reference point runs on a circle of radius v / w."""
    x, look, dt, horizon = np.array([1.0, -0.5, 1.5, 0.3]), 0.1, 0.1, 5.0
    humans = np.array([[3.0, 1.0, 0.0, 0.0], [-2.0, 2.0, 0.8, -0.4]])
    got = clearance(PaperVehicle, x, np.array([[0.0, rate]]), humans, horizon, dt, look)
    t = dt * np.arange(1, 51)
    th, radius = x[3] + rate * t, x[2] / rate
    p = np.column_stack(
        [x[0] + radius * (np.sin(th) - np.sin(x[3])), x[1] - radius * (np.cos(th) - np.cos(x[3]))]
    ) + look * np.column_stack([np.cos(th), np.sin(th)])
    h = humans[None, :, :2] + humans[None, :, 2:] * t[:, None, None]
    exact = np.linalg.norm(p[:, None] - h, axis=-1).min()
    assert got[0] == pytest.approx(exact, abs=5e-3)  # the midpoint rule: 1.8 mm at w = 2


def test_clearance_keeps_the_robots_speed_limit_and_sees_no_human_as_inf():
    robot = World("unicycle", 1).robot
    x = np.array([0.0, 0.0, robot.v_max, 0.0])  # at top speed, a standing human 12 m ahead
    human = np.array([[12.0, 0.5, 0.0, 0.0]])
    faster, held = clearance(robot, x, np.array([[robot.a_max, 0.0], [0.0, 0.0]]), human, 5, 0.1, 0)
    assert held == pytest.approx(np.hypot(2.0, 0.5), abs=1e-9)  # 10 m in 5 s, then the window ends
    assert faster == pytest.approx(held, abs=1e-12)  # v_max caps the acceleration held
    loose = clearance(PaperVehicle, x, np.array([[robot.a_max, 0.0]]), human, 5, 0.1, 0)
    assert loose[0] < 0.6  # ... which the bare vehicle does not know: it reaches the human
    assert np.isinf(clearance(robot, x, np.zeros((3, 2)), np.empty((0, 4)), 5, 0.1, 0)).all()


TWO_AHEAD = [[2.02, -0.03, -0.17, -0.46], [2.18, 1.43, -1.57, 0.73]]


@pytest.mark.parametrize(
    "y_h, changes, status, leaves_the_set",
    [
        # 2.5 m ahead, walking at the robot at 2 m/s: safe controls exist, but the
        # backup's path runs through the human
        ([[2.5, 0.05, -2.0, 0.0]], {}, SOLVED, False),
        # two humans 2 m ahead, one crossing: no control keeps both phi_j falling
        (TWO_AHEAD, {}, INFEASIBLE, True),
        # the joint index's rows fit (only the larger phi must fall), but their
        # answer held runs into the other human; the manoeuvre leaves that set
        (TWO_AHEAD, {"approach_joint": True}, SOLVED, True),
    ],
)
def test_the_controller_evades_where_its_answer_runs_into_a_human(
    y_h, changes, status, leaves_the_set
):
    """The robot at 2 m/s (it cannot brake in time): the QP's answer held is predicted to
    end in contact, the evasive one is not, and the step says so."""
    cfg = Config().updated(changes)
    x_r, y_h = np.array([0.0, 0.0, 2.0, 0.0]), np.array(y_h)
    ctrl = SafetyController(cfg, len(y_h), "ssa")
    off = SafetyController(cfg.updated({"evasion": False}), len(y_h), "ssa")
    for _ in range(3):  # a few samples: the belief learns the humans' velocities
        step = ctrl.step(x_r, PaperVehicle, y_h, np.zeros(2))
        plain = off.step(x_r, PaperVehicle, y_h, np.zeros(2))
    assert step.status == plain.status == status
    assert step.joint == plain.joint == (len(y_h) > 1 and status == SOLVED)
    assert step.evasive and not plain.evasive
    U = np.array([plain.u, step.u])  # noqa: N806
    d = clearance(PaperVehicle, x_r, U, step.x_post, cfg.horizon, cfg.ts, cfg.lookahead)
    assert d[0] < CONTACT_DISTANCE + cfg.lookahead < d[1]
    assert np.isin(step.u, [-1.0, 0.0, 1.0, -2.0, 2.0]).all()  # a manoeuvre of the box
    assert (step.violation > 0) == leaves_the_set  # in the first case the turn is also safe


def test_the_manoeuvre_applied_keeps_the_speed_limit_and_needs_an_active_row():
    """A walker crossing 3 m ahead at 2 m/s, the robot at 1.95 m/s: the best manoeuvre
    speeds up and turns (a = 1), and what is applied meets the speed row v + a T_s <=
    v_max (a = 0.5). Applied unclipped and kept, it ran a SEA robot away at 5.7 m/s in
    `fast_walkers.py` episode 87 (its QP infeasible on the speed rows alone)."""
    robot, cfg = World("unicycle", 1).robot, Config()
    ctrl = SafetyController(cfg, 1, "ssa")
    x_r, y_h = np.array([0.0, 0.0, 1.95, 0.0]), np.array([[3.0, -3.0, 0.0, 2.0]])
    for _ in range(3):
        step = ctrl.step(x_r, robot, y_h, np.array([1.0, 0.0]))
    assert step.evasive and step.u == pytest.approx([0.5, 2.0], abs=1e-12)
    # above v_max with no human near: the speed rows alone are infeasible; no manoeuvre
    ctrl = SafetyController(cfg, 1, "ssa")
    for _ in range(3):
        step = ctrl.step(np.array([0.0, 0.0, 2.3, 0.0]), robot, [[-15.0, 0, 0, 0]], np.ones(2))
    assert step.status == INFEASIBLE and not step.safe_set.active.any()
    assert not step.evasive and step.u[0] == pytest.approx(-1.0)


#: `scripts/fast_walkers.py`, episode 66 (its robot start, goal and walkers).
CUT_IN = dict(
    scenario="paper",
    start=(-6.044395540956158, 3.5306207024359493, 5.754528017299572),
    goal=(6.044395540956158, -3.5306207024359493),
    human_goals="unknown",
    humans=(
        {
            "kind": "waypoints",
            "points": [
                [2.606039769016835, -7.570342066950504],
                [-2.187228427432901, 4.700961449593988],
                [-0.4049890379490577, 4.443940300465751],
                [7.96038756886697, -0.5306272752884276],
                [0.8417311729785357, 5.722509413287481],
            ],
            "durations": [
                10.428785138415911,
                1.8746812060465068,
                6.94932907157684,
                11.151516636357856,
            ],
            "start_time": 1.2761539178780363,
        },
        {
            "kind": "waypoints",
            "points": [
                [1.3584003692863256, 2.5725384844091863],
                [5.229821530863763, 2.880128493875226],
                [-0.5591375178875868, -5.52933695838435],
                [-0.2314763208773325, -4.529010355658361],
                [0.4016735200151924, -2.9068293630914095],
            ],
            "durations": [2.6810126688876963, 7.411249064836067, 1.0, 1.1419922738268726],
            "start_time": 0.21767156711392743,
        },
    ),
)


def test_a_walker_cutting_in_at_speed_is_evaded():
    """Measured on the low-pass velocity alone (`manoeuvre_false_alarm = 0`) and the line's
    rows (held and braking, `approach_go = 0`): without the manoeuvre, 1 at-fault event
    (0.31 m); with it, 0 (1.61 m). With the velocity's manoeuvre detection (the default)
    the rows see the walker's turn in time: 0 events without the manoeuvre (1.48 m), 0
    with it (1.71 m). With the go backups (the default) and neither, the one period
    whose line rows leave no safe control takes a go backup's: 0 events (1.32 m)."""
    out = {}
    for detect in (0.0, 1e-3):
        for evasion in (False, True):
            config = {"evasion": evasion, "manoeuvre_false_alarm": detect, "approach_go": 0.0}
            exp = Experiment(**CUT_IN, config=config)
            out[detect, evasion] = metrics(exp.run("ssa", 66)[1], exp.cfg())
    before = out[0.0, False]
    assert before["at_fault_collision_events"] == 1 and before["evasive_steps"] == 0
    for m in (out[0.0, True], out[1e-3, True]):
        assert m["collision_events"] == 0 and m["evasive_steps"] > 0
        assert m["min_distance"] > 1.0 and m["reached_goal"]
    assert out[1e-3, False]["collision_events"] == 0 and out[1e-3, False]["min_distance"] > 1.0
    exp = Experiment(**CUT_IN, config={"evasion": False, "manoeuvre_false_alarm": 0.0})
    going = metrics(exp.run("ssa", 66)[1], exp.cfg())
    assert going["collision_events"] == 0 and going["go_steps"] > 0
    assert going["min_distance"] > 1.0 and going["evasive_steps"] == 0


def test_evasion_is_a_flag():
    with pytest.raises(ConfigError, match="evasion must be true or false, got 1"):
        Config(evasion=1)


def _tracks_episode(episode: int, a: float, algorithm: str, noise: str = ""):
    """(log, metrics) of `fast_walkers.py --tracks` episode `episode` from its two CSV
    tracks in tests/data/tracks (e{episode}{noise}_{j}.csv; noise "n12": written with
    --track-noise 0.12): the robot crosses the 7 m circle from angle a."""
    tracks = Path(__file__).parent / "data" / "tracks"
    exp = Experiment(
        scenario="paper",
        humans=tuple(
            {"kind": "track", "file": str(tracks / f"e{episode}{noise}_{j}.csv")} for j in range(2)
        ),
        start=(7 * np.cos(a), 7 * np.sin(a), a + np.pi),
        goal=(-7 * np.cos(a), -7 * np.sin(a)),
        human_goals="unknown",
    )
    log = exp.run(algorithm, episode)[1]
    return log, metrics(log, exp.cfg())


def test_the_manoeuvre_is_kept_while_it_stays_clear():
    """`fast_walkers.py --tracks`, episode 222 (its two CSV tracks in tests/data/tracks):
    a walker turns toward the robot 3.8 m away. Choosing the best manoeuvre afresh each
    step flipped the turn's side 3 times and SEA met him at 0.28 m (1 at-fault event,
    as without the manoeuvre); kept while it stays clear of contact, the turn keeps its
    side and SEA passes at 0.72 m (measured)."""
    log, m = _tracks_episode(222, 2.6928101942927087, "sea")
    assert m["collision_events"] == 0 and m["evasive_steps"] > 0
    turns = log.u[log.evasive, 1]
    flips = np.sum(np.sign(turns[1:]) * np.sign(turns[:-1]) < 0)
    assert flips == 0, turns


def test_the_kept_manoeuvre_is_not_handed_back_to_the_qp_for_a_step():
    """`fast_walkers.py --tracks`, episode 342 (tests/data/tracks): a walker at 2-2.5 m/s
    comes at the robot nearly head-on. Where the kept manoeuvre gave way to the QP's
    answer whenever that was predicted clear, the two alternated (measured: a full
    left turn, 4 periods of the rows' right turns, a full right turn, the rows' left
    turn, ...) and SSA drove into him at 1.5 m/s (1 at-fault event; 0.54 m with the
    velocity's manoeuvre detection); kept while it is clear and no closer than the
    QP's answer, the robot turns left throughout and passes (0.63 m, measured)."""
    log, m = _tracks_episode(342, 1.1258622973144028, "ssa")
    assert m["collision_events"] == 0 and m["evasive_steps"] > 0 and m["reached_goal"]
    assert (log.u[log.evasive, 1] > 0).all()


def test_a_walker_passing_within_contact_before_tau_0_is_evaded():
    """A walker crossing 0.62 m ahead at 2.5 m/s, the robot at 1 m/s toward his path:
    their closest approach comes 0.26 s ahead, before the rows' window opens at tau_0 =
    0.5 s, where they see 1.05 m and growing (no contact predicted). The trigger judges
    the approach from now on (`_passes_within_reach`), and the step evades."""
    from sea_mujoco.control.approach import closest_approach

    cfg = Config()
    reach = CONTACT_DISTANCE + cfg.lookahead
    x_r, y_h = np.array([0.0, 0.0, 1.0, 0.0]), np.array([[1.0, 0.62, -2.5, 0.0]])
    p_ref, v_ref = unicycle_reference(x_r[None], cfg.lookahead)[:2]
    r, w = p_ref - y_h[:, :2], v_ref - y_h[:, 2:]
    window = closest_approach(r, w, cfg.horizon, cfg.tau_min)
    now = closest_approach(r, w, cfg.horizon, 0.0)
    assert window.d_c[0] == pytest.approx(np.hypot(0.85, 0.62)) and window.d_c[0] > reach
    assert now.d_c[0] == pytest.approx(0.62) and now.tau[0] == pytest.approx(0.9 / 3.5)
    ctrl = SafetyController(cfg, 1, "ssa")
    off = SafetyController(cfg.updated({"evasion": False}), 1, "ssa")
    for _ in range(3):  # the belief learns the walker's velocity
        step = ctrl.step(x_r, PaperVehicle, y_h, np.zeros(2))
        plain = off.step(x_r, PaperVehicle, y_h, np.zeros(2))
    assert step.safe_set.active[0] and step.status == plain.status == SOLVED
    assert step.evasive and not plain.evasive
    U = np.array([plain.u, step.u])  # noqa: N806
    d = clearance(PaperVehicle, x_r, U, step.x_post, cfg.horizon, cfg.ts, cfg.lookahead)
    assert d[0] < reach < d[1]


def test_a_jerky_walker_closing_before_tau_0_is_evaded_in_closed_loop():
    """`fast_walkers.py --tracks --track-noise 0.12` episode 102 (tests/data/tracks): the
    walkers' samples carry 12 cm of noise, so their slopes change by a median 2.5 m/s^2
    (what recorded walkers do, shared/DESIGN.md). A walker jumps to 2.5 m/s and closes
    on the robot at 3.6 m/s; the rows saw 1.09 m at tau_0 and SSA met him at 0.57 m
    (1 at-fault event). With the trigger judging the approach from now on it passes at
    more than contact (measured)."""
    log, m = _tracks_episode(102, 6.251837027679854, "ssa", "n12")
    assert m["collision_events"] == 0 and m["evasive_steps"] > 0


def test_sea_keeps_clear_of_a_jerky_walker_whose_row_it_meets_for_a_second():
    """`fast_walkers.py --tracks --track-noise 0.12` episode 506 (tests/data/tracks), SEA's
    one contact in 600 such episodes: walker 1 comes at the robot at 1.9-2.4 m/s, his
    slope changing every 0.4 s. His row is active with phi at 2-3.5 m for 10 feasible
    periods (4.9 -> 2.0 m) while the robot keeps 1.5 m/s; the QP's answer held is
    predicted to pass him at 1.4-2.0 m, so the evasion (at a predicted 0.7 m) starts only
    at 1.6 m, a period after the last manoeuvre that clears his true path. It was a red
    line (a strict xfail: contact at 0.30 m, at fault) until the go backups: 4 periods
    take their rows, and the robot keeps 1.70 m (measured)."""
    _, m = _tracks_episode(506, 4.214117861908882, "sea", "n12")
    assert m["collision_events"] == 0 and m["go_steps"] > 0, m["min_distance"]
