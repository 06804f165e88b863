"""The certificate of the approach index, and the parameters it chose for each robot."""

import dataclasses
import json

import numpy as np
import pytest

from sea_mujoco.config import Config
from sea_mujoco.control.qp import is_feasible_2d
from sea_mujoco.control.synthesis import (
    SET_OFF_SPEED,
    Envelope,
    adversarial_states,
    certify,
    feasibility_map,
    sample_states,
    setting_off_states,
    synthesize,
)
from sea_mujoco.robots.base import MODELS_DIR, Unicycle
from sea_mujoco.robots.defaults import robot_config


@pytest.mark.parametrize("robot", ["unicycle", "diff_drive"])
def test_the_committed_certificate_is_the_default_and_reproduces(robot):
    """The robot runs under its certificate's parameters (robots.defaults), and the
    Config defaults are the unicycle's."""
    cert = json.loads((MODELS_DIR / robot / "safety_index.json").read_text())
    cfg = robot_config(robot)
    for name, value in cert["parameters"].items():
        assert getattr(cfg, name) == value, name
        if robot == "unicycle":
            assert getattr(Config(), name) == value, name
    states = sample_states(cfg, Envelope(**cert["envelope"]), cert["samples"], cert["seed"])
    active, feasible = certify(cfg, states, Unicycle)
    assert feasible[active].mean() == pytest.approx(cert["feasible_fraction"], abs=1e-12)
    assert cert["feasible_fraction"] >= 0.99
    assert all(f["feasible_fraction"] == 1.0 for f in cert["adversarial"].values())


@pytest.mark.parametrize("robot", ["unicycle", "diff_drive", "car"])
def test_the_committed_index_holds_d_min_in_closed_loop(robot):
    """The synthesis's closed-loop stage: the paper run and a walker head-on. (The car's
    held it from its Ackermann drive on: head-on 3.23 m, 2.80 m before it; the diff
    drive's once its chassis rested on its caster: head-on 3.12 m, 2.85 m before.)"""
    cert = json.loads((MODELS_DIR / robot / "safety_index.json").read_text())
    loop = cert["closed_loop"]
    assert loop["holds_d_min"] and loop["head_on_min_distance"] >= robot_config(robot).d_min
    assert loop["head_on_collision_events"] == 0


def test_corner_test_agrees_with_an_exact_2d_feasibility_check():
    """Linear rows: the box corners decide; checked against qp.is_feasible_2d with the
    speed-limit rows, on 3,000 sampled states: feasible where the rows of the velocity
    held fit, or else those of the braking backup, or of a go backup (its window
    from `go_start`), or it is inactive. A human accelerating at up to 3 m/s^2, so that
    each backup is needed."""
    cfg = Config()
    states = sample_states(cfg, Envelope(a_h_max=3.0), 3000, seed=1)
    active, feasible = certify(cfg, states, Unicycle)
    from sea_mujoco.control.approach import approach_rows

    p, v, J_p, J_v = Unicycle.reference(states.x_r, cfg.lookahead)
    g = np.broadcast_to(Unicycle.g(states.x_r), (3000, 4, 2))
    a_g = cfg.approach_go
    tau_g = cfg.approach_go_tau  # the go backups' window: `approach.go_start`
    held, braking, forward, reverse = (
        approach_rows(p, v, J_p, J_v, Unicycle.f(states.x_r), g, states.x_h, states.x_h_dot,
                      states.margin, cfg.d_min, cfg.lookahead, cfg.horizon, cfg.tau_min,
                      cfg.approach_eta, brake=brake, x_r=states.x_r, go=go, v_max=cfg.v_max,
                      go_tau=tau_g if go else 0.0)
        for brake, go in ((0.0, 0.0), (cfg.approach_brake, 0.0), (0.0, a_g), (0.0, -a_g))
    )  # fmt: skip

    def fits(rows, i):
        speed = states.x_r[i, 2]
        L = np.array([rows.L[i], [1.0, 0.0], [-1.0, 0.0]])
        S = np.array([rows.S[i], (cfg.v_max - speed) / cfg.ts, (cfg.v_max + speed) / cfg.ts])
        return rows.phi[i] < 0 or is_feasible_2d(L, S, cfg.u_min, cfg.u_max, tol=1e-9)

    assert cfg.approach_brake > 0 and a_g > 0
    only = {"braking": 0, "go": 0}
    for i in np.nonzero(active)[0]:
        line = fits(held, i) or fits(braking, i)
        assert (line or fits(forward, i) or fits(reverse, i)) == feasible[i], i
        only["braking"] += fits(braking, i) and not fits(held, i)
        only["go"] += feasible[i] and not line
    assert only["braking"] > 10 and only["go"] > 10, only


def test_adversarial_families_are_feasible_and_slow_robots_are_flagged():
    cfg = Config()
    for name, family in adversarial_states(cfg, Envelope()).items():
        active, feasible = certify(cfg, family, Unicycle)
        assert active.sum() > 100 and feasible[active].all(), name
    # a human who accelerates at 3x the robot's a_max: the envelope says it cannot be
    # promised. Measured (20,000 states): 0.924 feasible on the line held and braking,
    # 0.985 with the go backups judged from tau_0 (1.000 at a_h 0.5), 0.987 from
    # `go_start` (the default); 0.939 at a_h 5, 0.850 at 10
    states = sample_states(cfg, Envelope(a_h_max=3.0), 20_000, seed=2)
    active, feasible = certify(dataclasses.replace(cfg, approach_go=0.0), states, Unicycle)
    assert feasible[active].mean() < 0.95
    active, feasible = certify(cfg, states, Unicycle)
    assert feasible[active].mean() < 0.99


def test_the_go_backups_judged_from_tau_g_clear_the_car_set_off_at():
    """`Config.approach_go_tau`: driven off from rest, the go path has moved only
    a_g tau_0^2 / 2 = 3 cm by the car's tau_0 = 0.25 s, so judged from there its row
    weighs the throttle by tau_0 (n.e) and asks more than a_max of the car at rest
    beside a walker setting off at it (from the suite's random/goal SSA: a <= -1.05
    m/s^2 of its +-1). Judged from tau_g = 1 s, measured: the setting-off family
    0.679 -> 0.816 feasible (305 active states), 20,000 sampled states (seed 0)
    0.9976 -> 0.9988 (7 more states, none lost); the line, braking and the arc keep
    their tau_0."""
    from sea_mujoco.world.scene import World

    cfg = robot_config("car")
    robot = World("car", 1, cfg).robot
    assert cfg.tau_min == 0.25 and cfg.approach_go_tau == 1.0
    at_tau_0 = dataclasses.replace(cfg, approach_go_tau=0.0)  # max(tau_0, 0): tau_0
    envelope = Envelope(a_h_max=cfg.human_accel_max)
    for states, rise in (
        (setting_off_states(cfg, envelope, robot), 0.1),
        (sample_states(cfg, Envelope(), 20_000, 0, robot), 0.0005),
    ):
        active, before = certify(at_tau_0, states, robot)
        assert np.array_equal(active, certify(cfg, states, robot)[0])  # the line decides
        after = certify(cfg, states, robot)[1]
        assert not (active & before & ~after).any()  # measured: none lost
        assert after[active].mean() > before[active].mean() + rise
    line = dataclasses.replace(cfg, approach_go=0.0)  # without the go backups
    assert np.array_equal(
        certify(line, states, robot)[1],
        certify(dataclasses.replace(line, approach_go_tau=0.0), states, robot)[1],
    )


def test_a_human_setting_off_toward_a_robot_at_rest():
    """The family the choice does not use: where a unicycle's rows fail in it, and why.

    At rest, its acceleration has no authority across its heading, and the look-ahead
    point moves sideways at l omega_max = 0.2 m/s only, against tau* a_h = 2.5 m/s on
    phi_dot: on the line, held and braking, a human setting off from 60-105 deg leaves
    no safe control, one from ahead or behind does, and every such set fits with his
    acceleration left out. The go backups (accelerating along the heading, away from
    his line) fit in every state of the family. A holonomic base accelerates
    sideways: every state of the family is feasible."""
    assert certify(Config(), setting_off_states(Config(), Envelope()), Unicycle)[1].all()
    cfg = Config(approach_go=0.0)  # the line alone
    family = setting_off_states(cfg, Envelope())
    assert len(family) == 24 * 60
    toward = -family.x_h[:, :2] / np.linalg.norm(family.x_h[:, :2], axis=1, keepdims=True)
    np.testing.assert_allclose(family.x_h[:, 2:], SET_OFF_SPEED * toward, atol=1e-12)
    np.testing.assert_allclose(family.x_h_dot[:, 2:], Envelope().a_h_max * toward, atol=1e-12)
    assert not family.x_r[:, 2].any()  # at rest
    active, feasible = certify(cfg, family, Unicycle)
    bearing = np.degrees(np.abs(np.arctan2(family.x_h[:, 1], family.x_h[:, 0])))
    abeam = active & (bearing > 55) & (bearing < 100)
    assert abeam.sum() >= 50 and not feasible[abeam].any()
    assert feasible[active & ((bearing < 50) | (bearing > 110))].all()
    still = np.column_stack([family.x_h_dot[:, :2], np.zeros((len(family), 2))])
    assert certify(cfg, dataclasses.replace(family, x_h_dot=still), Unicycle)[1].all()
    from sea_mujoco.world.scene import World

    holonomic = robot_config("holonomic")
    base = World("holonomic", 1, holonomic).robot
    active, feasible = certify(holonomic, setting_off_states(holonomic, Envelope(), base), base)
    assert active.sum() >= 300 and feasible.all()


def test_synthesize_picks_from_its_grid_and_reports(tmp_path):
    cfg = Config()
    grid = {"lookahead": (0.1, 0.3), "horizon": (5.0,), "tau_min": (0.5, 1.0)}
    result = synthesize(cfg, Unicycle, Envelope(), samples=5000, seed=0, grid=grid)
    assert result["samples"] == 5000 and len(result["candidates"]) == 4
    assert set(result["parameters"]) == {
        "lookahead", "horizon", "tau_min", "approach_eta", "approach_brake", "approach_go",
        "approach_go_tau",
    }  # fmt: skip
    kept = [c for c in result["candidates"] if "closed_loop" in c]
    assert kept and all(c["closed_loop"]["min_distance"] > 0 for c in kept)
    # tau_0 = 1 s judges the gap 1 s ahead and lets the robot close in: it is not chosen
    assert result["parameters"]["tau_min"] == 0.5 and result["closed_loop"]["holds_d_min"]
    for split in (result["escapable"], *result["adversarial"].values()):  # the two parts
        n, k = split["active"], split["escapable"]  # make up the certificate
        assert 0 < k <= n
        whole = split["escapable_feasible_fraction"] * k
        whole += split["inescapable_feasible_fraction"] * (n - k)
        ff = (
            result["feasible_fraction"]
            if split is result["escapable"]
            else split["feasible_fraction"]
        )
        assert whole / n == pytest.approx(ff, abs=1e-12)
    assert result["escapable"]["active"] == round(result["active_fraction"] * 5000)
    png = feasibility_map(dataclasses.replace(cfg, **result["parameters"]), Unicycle,
                          Envelope(), tmp_path / "map.png")  # fmt: skip
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_envelope_rejects_bad_values():
    with pytest.raises(ValueError, match="v_h_max"):
        Envelope(v_h_max=float("nan"))
    with pytest.raises(ValueError, match="d_max"):
        Envelope(d_max=0.5)


def test_where_no_candidate_holds_d_min_the_suite_breaks_the_tie(monkeypatch):
    """No candidate is sound: of the `wider` closest to d_min in the paper and head-on
    runs, the one whose smallest distance over those runs and the suite's is largest."""
    from sea_mujoco.control import synthesis as syn

    # l = 0.3 comes closest in the two scenarios, but lets the robot close in the suite
    paper = {0.1: 2.90, 0.2: 2.85, 0.3: 2.95}
    suite = {0.1: 2.80, 0.2: 2.84, 0.3: 1.36}
    calls = []

    def closed_loop(cfg, seeds=(0, 1), robot=None):
        d = paper[cfg.lookahead] - (0.05 if cfg.tau_min == 1.0 else 0.0)
        return {"min_distance": d, "holds_d_min": False, "mean_time_to_goal": 30.0,
                "head_on_min_distance": d + 0.1, "head_on_collision_events": 0}  # fmt: skip

    def suite_runs(cfg, seeds=(0, 1, 2), robot=None):
        calls.append((cfg.lookahead, cfg.tau_min))
        return {"suite_min_distance": suite[cfg.lookahead], "suite_collision_events": 0}

    monkeypatch.setattr(syn, "closed_loop_check", closed_loop)
    monkeypatch.setattr(syn, "suite_check", suite_runs)
    grid = {"lookahead": (0.1, 0.2, 0.3), "horizon": (5.0,), "tau_min": (0.5, 1.0)}
    result = synthesize(Config(), Unicycle, Envelope(), samples=3000, seed=0, grid=grid, wider=3)
    # the three closest in the two scenarios: 0.3 / 0.5, 0.3 / 1.0, 0.1 / 0.5
    assert sorted(calls) == [(0.1, 0.5), (0.3, 0.5), (0.3, 1.0)]
    assert result["parameters"]["lookahead"] == 0.1 and result["parameters"]["tau_min"] == 0.5
    assert result["closed_loop"]["suite_min_distance"] == 2.80


def test_a_car_is_also_judged_on_its_arc(monkeypatch):
    """For a robot whose state holds its curvature the grid gains `approach_arc`:
    each (l, T, tau_0) is certified on the line and on the arc, and the arc's
    certificate is the higher one on the car (0.941 -> 0.992 on 100,000 states)."""
    from sea_mujoco.control import synthesis as syn
    from sea_mujoco.world.scene import World

    def closed_loop(cfg, seeds=(0, 1), robot=None):
        return {"min_distance": 3.2, "holds_d_min": True, "mean_time_to_goal": 20.0,
                "head_on_min_distance": 3.1, "head_on_collision_events": 0}  # fmt: skip

    monkeypatch.setattr(syn, "closed_loop_check", closed_loop)
    line = robot_config("car", {"approach_arc_backup": False})  # the line alone, against the arc
    car = World("car", 1, line).robot
    grid = {"lookahead": (0.1,), "horizon": (5.0,), "tau_min": (0.25,)}
    result = synthesize(line, car, Envelope(), samples=5000, seed=0, grid=grid)
    by_path = {c["parameters"]["approach_arc"]: c for c in result["candidates"]}
    assert set(by_path) == {False, True}
    assert by_path[True]["feasible_fraction"] > by_path[False]["feasible_fraction"] + 0.02
    # a unicycle's grid is left as it is
    plain = synthesize(Config(), Unicycle, Envelope(), samples=2000, seed=0, grid=grid)
    assert all("approach_arc" not in c["parameters"] for c in plain["candidates"])


def test_synthesize_reports_every_check_of_every_stage(monkeypatch):
    """`progress` hears of each closed-loop check: the kept candidates', then (none
    sound) the fallback candidates' one by one, then the suite checks."""
    from sea_mujoco.control import synthesis as syn

    def closed_loop(cfg, seeds=(0, 1), robot=None):
        return {"min_distance": 2.0 + cfg.lookahead, "holds_d_min": False,
                "mean_time_to_goal": 30.0, "head_on_min_distance": 2.0,
                "head_on_collision_events": 0}  # fmt: skip

    def suite_runs(cfg, seeds=(0, 1, 2), robot=None):
        return {"suite_min_distance": 2.5, "suite_collision_events": 0}

    monkeypatch.setattr(syn, "closed_loop_check", closed_loop)
    monkeypatch.setattr(syn, "suite_check", suite_runs)
    grid = {"lookahead": (0.1, 0.2, 0.3), "horizon": (5.0,), "tau_min": (0.5, 1.0)}
    lines = []
    cfg = Config(approach_go=0.0)  # without the go backups, whose grid is all 1.0
    result = synthesize(cfg, Unicycle, Envelope(), samples=3000, seed=0, grid=grid,
                        tolerance=0.0, wider=2, progress=lines.append)  # fmt: skip
    kept = [line for line in lines if line.startswith("closed-loop check")]
    fallbacks = [line for line in lines if line.startswith("fallback")]
    checked = [c for c in result["candidates"] if "closed_loop" in c]
    assert kept and kept[-1].endswith(f"{len(kept)}/{len(kept)}")
    assert fallbacks and all(line.endswith(": not sound") for line in fallbacks)
    assert len(kept) + len(fallbacks) == len(checked)
    assert lines[len(checked) :] == ["suite check 1/2", "suite check 2/2"]


@pytest.mark.parametrize("robot", ["unicycle", "diff_drive", "holonomic", "car"])
def test_the_committed_choice_is_the_last_rule_applied_to_its_candidates(robot):
    """Each shipped certificate's parameters are what `_fastest` picks from the sound
    candidates it records (`_sound`: holding d_min in the paper run and head-on): a hand edit of
    its parameters, or a change of the rule, shows up as a certificate to
    re-synthesize."""
    from sea_mujoco.control import synthesis as syn

    cert = json.loads((MODELS_DIR / robot / "safety_index.json").read_text())
    d_min = robot_config(robot).d_min
    sound = [
        c for c in cert["candidates"] if "closed_loop" in c and syn._sound(c["closed_loop"], d_min)
    ]
    chosen = syn._fastest(sound)["parameters"]
    assert {k: cert["parameters"][k] for k in chosen} == chosen
