"""Safety index synthesis: choose the approach index's parameters and certify them.

The certificate checks, on sampled states of an envelope, the condition of
Sec. III-A under the robot's bounds: wherever phi >= 0, some u in the box
(and within the speed limit) gives phi_dot <= -eta. For the approach index
the rows are linear in u, so the best u is a corner of the box:

    feasible  <=>  min over the corners of L u  <=  S.

The envelope covers the robot's speed and heading, the human's relative
position, its speed up to `v_h_max` (3 m/s by default: what recorded walkers
reach) and its acceleration up to `a_h_max`, and margins up to `margin_max`.
Parts of it have no safe control at all (a human who accelerates harder than
the robot can, or a fast human closing on a robot at rest that faces the
wrong way): the certificate reports the feasible fraction per bin of human
speed and acceleration, and apart for the states where some manoeuvre of the
box keeps the human off over the horizon and those where none does
(`escapable`), so that the envelope says where safety can and cannot be
promised. Two adversarial families are checked on grids of their own:
the robot at rest with the human abeam and closing at top speed, and a
head-on approach with both at top speed.

`synthesize` searches a grid of (lookahead, horizon, tau_min), and for a robot
whose state holds its curvature (a car) also the path it is judged on
(`Config.approach_arc`: the straight line or the arc), in two stages. The
certificate keeps the candidates whose feasible fraction is within `tolerance`
of the best (the candidates differ by under 1%) and, of those, the ones most
feasible on the stress families. The
certificate alone cannot tell a sound index from one that looks away from a
close human (a large tau_0 judges the gap 1 s ahead, not now), so the second
stage runs each kept candidate in closed loop on the paper scenario and a
head-on walker (SSA and SEA, two noise seeds) and keeps those that hold d_min
in both (where none of them does, the other candidates are tried in order of
their certificate, as feasible on the stress families, until one does; where
none at all does, the four closest to d_min in both also run the suite's crossing,
random and head-on tasks (`suite_check`, ten seeds), and the one with the largest
smallest distance over all its runs wins); the fastest to the
goal wins, ties going to the least active (`_fastest`). The robot enters through its
vectorised f, g and reference point (see `dynamics.unicycle_reference`); a
Robot instance also brings its own input box, limit rows and speed limit, and
the closed-loop stage of a holonomic base or a car runs in its own MuJoCo world
(the paper's vehicle runs physics-free).
"""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path
from typing import Any

import numpy as np

from sea_mujoco.config import CONTACT_DISTANCE, Config
from sea_mujoco.control.approach import approach_rows, arc_wheelbase
from sea_mujoco.control.evasion import clearances, manoeuvres
from sea_mujoco.control.safety import go_backups


@dataclasses.dataclass(frozen=True)
class Envelope:
    """The states a certificate covers. Units: m, m/s, m/s^2.

    The robot's speed range is the config's [-v_max, v_max]; every heading and
    bearing is covered.
    """

    v_h_max: float = 3.0  # human speed
    a_h_max: float = 0.5  # human acceleration: Config.human_accel_max, where the rows saturate it
    d_max: float = 15.0  # farthest human considered (m); the nearest is in contact
    margin_max: float = 1.0  # SSA / SEA margin m inside phi (m)

    def __post_init__(self) -> None:
        for name in ("v_h_max", "a_h_max", "d_max", "margin_max"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value >= 0):
                raise ValueError(f"envelope {name} must be a finite number >= 0, got {value!r}")
        if self.d_max <= CONTACT_DISTANCE:
            raise ValueError(f"envelope d_max must be > {CONTACT_DISTANCE} m, got {self.d_max}")


@dataclasses.dataclass
class States:
    """N sampled states: robot x_R (N, 4), humans x_H (N, 4), their rates (N, 4), margins (N,)."""

    x_r: np.ndarray
    x_h: np.ndarray
    x_h_dot: np.ndarray
    margin: np.ndarray

    def __len__(self) -> int:
        return self.x_r.shape[0]

    def subset(self, index: np.ndarray) -> States:
        """The states at `index` (integer indices or a boolean mask)."""
        return States(self.x_r[index], self.x_h[index], self.x_h_dot[index], self.margin[index])


def _human(d, bearing, speed, heading, accel, accel_dir) -> tuple[np.ndarray, np.ndarray]:
    d, bearing, speed, heading, accel, accel_dir = np.broadcast_arrays(
        d, bearing, speed, heading, accel, accel_dir
    )
    x_h = np.column_stack(
        [d * np.cos(bearing), d * np.sin(bearing), speed * np.cos(heading), speed * np.sin(heading)]
    )
    rate = np.column_stack(
        [x_h[:, 2:], accel * np.cos(accel_dir), accel * np.sin(accel_dir)]
    )  # x_H_dot = [velocity, acceleration]
    return x_h, rate


def _is_instance(robot) -> bool:
    """A robot object with its own limits (a Robot instance), not a class or bare dynamics."""
    return not isinstance(robot, type) and hasattr(robot, "limit_box")


def _robot_states(robot, speed, heading, rng=None) -> np.ndarray:
    """(N, n_x) robot states at the origin (`Robot.planar_states`; the paper's vehicle
    for a class or bare dynamics)."""
    if _is_instance(robot):
        return robot.planar_states(speed, heading, rng)
    x = np.zeros((np.size(speed), 4))
    x[:, 2], x[:, 3] = speed, heading
    return x


def sample_states(cfg: Config, envelope: Envelope, n: int, seed: int, robot=None) -> States:
    """n states drawn uniformly from the envelope (robot at the origin), seeded.

    Human speed and acceleration are uniform over discs (speed ~ sqrt(U) v_h_max).
    The robot moves at up to its own v_max (a Robot instance; else the config's)
    along a uniform heading; its class draws its other states last
    (`Robot.planar_states`).
    """
    rng = np.random.default_rng(seed)
    v_max = robot.v_max if _is_instance(robot) else cfg.v_max
    speed = rng.uniform(-v_max, v_max, n)
    heading = rng.uniform(-np.pi, np.pi, n)
    x_h, rate = _human(
        rng.uniform(CONTACT_DISTANCE, envelope.d_max, n),
        rng.uniform(-np.pi, np.pi, n),
        envelope.v_h_max * np.sqrt(rng.uniform(0, 1, n)),
        rng.uniform(-np.pi, np.pi, n),
        envelope.a_h_max * np.sqrt(rng.uniform(0, 1, n)),
        rng.uniform(-np.pi, np.pi, n),
    )
    margin = rng.uniform(0.0, envelope.margin_max, n)
    return States(_robot_states(robot, speed, heading, rng), x_h, rate, margin)


def adversarial_states(cfg: Config, envelope: Envelope, robot=None) -> dict[str, States]:
    """The stress families, on grids (no acceleration; margin 0.3 m).

    - "abeam_at_rest": v = 0, the human at +-90 deg bearing, 0.6-15 m away,
      walking straight at the robot at v_h_max, headings of the robot in
      steps of 15 deg around "abeam";
    - "head_on_top_speed": v = v_max toward a human at v_h_max walking back,
      lateral offsets -2..2 m, distances 0.6-15 m.
    """
    d = np.linspace(CONTACT_DISTANCE, envelope.d_max, 60)
    out = {}
    side, tilt, dist = np.meshgrid([-1.0, 1.0], np.radians(np.arange(-30, 31, 15)), d)
    side, tilt, dist = side.ravel(), tilt.ravel(), dist.ravel()
    bearing = side * np.pi / 2 + tilt  # heading 0, human abeam (+- tilt)
    x_r = _robot_states(robot, np.zeros(dist.size), np.zeros(dist.size))
    x_h, rate = _human(dist, bearing, envelope.v_h_max, bearing + np.pi, 0.0, 0.0)
    out["abeam_at_rest"] = States(x_r, x_h, rate, np.full(dist.size, 0.3))
    offset, dist = np.meshgrid(np.linspace(-2.0, 2.0, 21), d)
    offset, dist = offset.ravel(), dist.ravel()
    v_max = robot.v_max if _is_instance(robot) else cfg.v_max
    x_r = _robot_states(robot, np.full(dist.size, v_max), np.zeros(dist.size))
    x_h = np.column_stack(
        [dist, offset, np.full(dist.size, -envelope.v_h_max), np.zeros(dist.size)]
    )
    rate = np.column_stack([x_h[:, 2:], np.zeros((dist.size, 2))])
    out["head_on_top_speed"] = States(x_r, x_h, rate, np.full(dist.size, 0.3))
    return out


#: The speed (m/s) of a human who has just set off (`setting_off_states`): a human
#: standing still has an estimated velocity of noise, and at w = 0 exactly the closest
#: approach is judged at tau_0, at any small closing speed at T.
SET_OFF_SPEED = 0.05


def setting_off_states(cfg: Config, envelope: Envelope, robot=None) -> States:
    """A family the choice does not use, reported beside the stress families: the
    robot at rest and a human who stood still and sets off straight at it.

    The human is 0.6-15 m away (60 distances) on every bearing (15 deg steps),
    walking at `SET_OFF_SPEED` toward the robot and accelerating toward it at
    a_h_max; margin 0.3 m. This is where most of the diff drive's and the car's
    SSA misses in the suite come from (issue 8: in the diff drive's overtaking,
    2,391 of 2,431 infeasible QPs fit with the human's predicted acceleration left
    out, every one with the robot under 0.3 m/s): the
    robot's acceleration has no authority across its heading, and a human abeam
    accelerating at a weighs tau* a_h on phi_dot against the l omega_max that the
    look-ahead point can move sideways.
    """
    d = np.linspace(CONTACT_DISTANCE, envelope.d_max, 60)
    bearing, dist = np.meshgrid(np.radians(np.arange(-180, 180, 15)), d)
    bearing, dist = bearing.ravel(), dist.ravel()
    toward = bearing + np.pi
    x_r = _robot_states(robot, np.zeros(dist.size), np.zeros(dist.size))
    x_h, rate = _human(dist, bearing, SET_OFF_SPEED, toward, envelope.a_h_max, toward)
    return States(x_r, x_h, rate, np.full(dist.size, 0.3))


def certify(cfg: Config, states: States, robot) -> tuple[np.ndarray, np.ndarray]:
    """(active, feasible), each (N,) bool, of the approach index of `cfg` on `states`.

    `robot` gives vectorised f(x) (N, n), g(x) and reference(x, l); a Robot
    instance also its input box and limit rows (`Robot.limit_box`), else the
    config's a_max, omega_max and v_max apply (the paper's vehicle). active:
    phi >= 0 for the velocity held. feasible: some u in the box meets the rows of
    the velocity held, or, with `cfg.approach_brake` > 0, those of the braking
    backup, or, with `cfg.approach_arc_backup` and a robot whose state holds its
    curvature, those of the arc, or, with `cfg.approach_go` > 0 and a robot with a
    heading, those of the go backups, whose window starts at `approach.go_start`
    (the controller's order, `SafetyController._approach`); True where phi < 0 too
    (nothing to satisfy).
    """
    active, feasible = _certify_backup(cfg, states, robot, 0.0)
    if cfg.approach_brake > 0.0:
        feasible = feasible | _certify_backup(cfg, states, robot, cfg.approach_brake)[1]
    if cfg.approach_arc_backup and not cfg.approach_arc and arc_wheelbase(robot) > 0.0:
        along = dataclasses.replace(cfg, approach_arc=True)  # the arc's backups
        feasible = feasible | certify(along, states, robot)[1]
    for go, v_max in go_backups(cfg, robot):
        feasible = feasible | _certify_backup(cfg, states, robot, 0.0, go, v_max)[1]
    return active, feasible


def _certify_backup(
    cfg: Config, states: States, robot, brake: float, go: float = 0.0, v_max: float = np.inf
) -> tuple[np.ndarray, ...]:
    """`certify` for one backup manoeuvre (brake 0 and go 0: the velocity held)."""
    x = states.x_r
    n = len(states)
    p_ref, v_ref, J_p, J_v = robot.reference(x, cfg.lookahead)
    f = robot.f(x)
    g0 = np.asarray(robot.g(x))
    g = np.broadcast_to(g0, (n, x.shape[1], g0.shape[-1]))
    rows = approach_rows(
        p_ref,
        v_ref,
        J_p,
        J_v,
        f,
        g,
        states.x_h,
        states.x_h_dot,
        states.margin,
        cfg.d_min,
        cfg.lookahead,
        cfg.horizon,
        cfg.tau_min,
        cfg.approach_eta,
        brake=brake,
        x_r=x,
        arc=arc_wheelbase(robot) if cfg.approach_arc else 0.0,
        go=go,
        v_max=v_max,
        go_tau=cfg.approach_go_tau,  # read by the go backups' rows only
    )
    active = rows.phi >= 0.0
    lo, hi = _boxed(cfg, robot).limit_box(x, cfg.ts)  # the box met with the robot's rows
    best = np.minimum(rows.L * lo, rows.L * hi).sum(axis=1)  # min of L u over it
    feasible = ~active | (best <= rows.S + 1e-9)
    return active, feasible


class _Vehicle:
    """The paper's vehicle (a class or bare dynamics) in the config's box: a in
    [-a_max, a_max] and no speed past v_max (the speed-limit rows), |omega| <= omega_max."""

    def __init__(self, cfg: Config, dynamics) -> None:
        self.f, self.g, self.reference = dynamics.f, dynamics.g, dynamics.reference
        self.u_min = np.array([-cfg.a_max, -cfg.omega_max])
        self.u_max = np.array([cfg.a_max, cfg.omega_max])
        self._v_max = cfg.v_max

    def limit_box(self, x: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
        v = x[:, 2]
        lo = np.column_stack([np.maximum(self.u_min[0], -(self._v_max + v) / ts),
                              np.full(v.shape, self.u_min[1])])  # fmt: skip
        hi = np.column_stack([np.minimum(self.u_max[0], (self._v_max - v) / ts),
                              np.full(v.shape, self.u_max[1])])  # fmt: skip
        return lo, hi


def _boxed(cfg: Config, robot):
    """The robot with its input box and limit rows: a Robot instance as it is, else
    the paper's vehicle under the config's bounds."""
    return robot if _is_instance(robot) else _Vehicle(cfg, robot)


#: The switching manoeuvres of `escapable`: how many, and the numbers of equal parts
#: of the window their inputs are held over (drawn in turn).
ESCAPE_SEQUENCES = 600
ESCAPE_PARTS = (2, 5, 10)


def escape_manoeuvres(lo: np.ndarray, hi: np.ndarray, seed: int = 0) -> list[np.ndarray]:
    """The manoeuvre families of `escapable`, each (C, S, m): the 3^m of
    `evasion.manoeuvres` held over the window, then `ESCAPE_SEQUENCES` sequences of
    them drawn at random (seeded), switching among them at equal parts of it."""
    base = manoeuvres(lo, hi)
    rng = np.random.default_rng(seed)
    count = -(-ESCAPE_SEQUENCES // len(ESCAPE_PARTS))
    return [base[:, None, :]] + [base[rng.integers(0, len(base), (count, s))] for s in ESCAPE_PARTS]


def escapable(
    cfg: Config, states: States, robot, among: np.ndarray | None = None, rows: int = 200_000
) -> np.ndarray:
    """(N,) bool: whether a safe control exists at all, judged by whole manoeuvres.

    A state is escapable where some manoeuvre (`escape_manoeuvres`: every input at
    a bound or 0, held or switched among, clipped into the robot's box each period)
    keeps the robot's base (its reference point at l = 0) from the human walking on
    at its velocity over the index's horizon T: never nearer than d_min + m, or than
    it is now where it is nearer already, at t = T_s, ..., T. Where none does, no
    index can promise phi_dot <= -eta there for long, whatever its form: the
    certificate counts those states apart (`synthesize`'s `escapable`). The family
    is finite, so a state it calls inescapable may still have an escape
    (`tests/test_escape.py` measures how often against a denser search); the
    human's acceleration is left out, which makes more states escapable, not fewer.
    `among` (an (N,) bool mask) rolls out only those states, the others are False
    (the certificate asks it of the active ones); `rows` bounds the states times
    manoeuvres rolled out at once.
    """
    take = np.ones(len(states), dtype=bool) if among is None else np.asarray(among, dtype=bool)
    part, out = states.subset(take), np.zeros(len(states), dtype=bool)
    out[take] = _escapes(
        cfg, _boxed(cfg, robot), part.x_r, part.x_h[:, None], part.margin[:, None], rows
    )
    return out


def can_escape(cfg: Config, robot, x_r: np.ndarray, humans: np.ndarray, margin: np.ndarray) -> bool:
    """`escapable` for one state of the robot, x_r (n,), among K humans (K, 4) [x, y,
    vx, vy] (world frame) with their margins (K,) m: whether one manoeuvre keeps
    every human off at once. True where K is 0."""
    x = np.asarray(x_r, dtype=float)
    humans, margin = np.asarray(humans, dtype=float), np.asarray(margin, dtype=float)
    if (
        x.ndim != 1
        or humans.ndim != 2
        or humans.shape[1] != 4
        or margin.shape != humans[:, 0].shape
    ):
        raise ValueError(
            f"can_escape expects x_r (n,), humans (K, 4) and margin (K,), got {x.shape}, "
            f"{humans.shape} and {margin.shape}"
        )
    if not (np.isfinite(x).all() and np.isfinite(humans).all() and np.isfinite(margin).all()):
        raise ValueError("can_escape got a non-finite robot state, human state or margin")
    if len(humans) == 0:
        return True
    return bool(_escapes(cfg, _boxed(cfg, robot), x[None], humans[None], margin[None])[0])


def _escapes(cfg, boxed, x_r, humans, margin, rows: int = 200_000) -> np.ndarray:
    """(B,) bool: `escapable` for states x_r (B, n) among humans (B, K, 4), margins (B, K)."""
    now = np.linalg.norm(boxed.reference(x_r, 0.0)[0][:, None] - humans[..., :2], axis=-1)
    need = np.minimum(cfg.d_min + margin, now) - 1e-9  # (B, K)
    out = np.zeros(x_r.shape[0], dtype=bool)
    for U in escape_manoeuvres(boxed.u_min, boxed.u_max):  # noqa: N806
        left = np.flatnonzero(~out)  # only the states no family has cleared yet
        step = max(1, rows // U.shape[0])
        for i in range(0, left.size, step):
            part = left[i : i + step]
            least = clearances(boxed, x_r[part], U, humans[part], cfg.horizon, cfg.ts, 0.0)
            out[part] = (least >= need[part, None]).all(axis=2).any(axis=1)
    return out


def _fraction(active: np.ndarray, feasible: np.ndarray) -> float:
    return float(feasible[active].mean()) if active.any() else 1.0


def breakdown(states: States, active: np.ndarray, feasible: np.ndarray) -> list[dict[str, Any]]:
    """Feasible fraction of the active states per bin of human speed and acceleration."""
    speed = np.hypot(states.x_h[:, 2], states.x_h[:, 3])
    accel = np.hypot(states.x_h_dot[:, 2], states.x_h_dot[:, 3])
    top_v, top_a = max(speed.max(), 1e-9), max(accel.max(), 1e-9)
    rows = []
    for i, j in itertools.product(range(3), range(3)):
        v_lo, v_hi = top_v * i / 3, top_v * (i + 1) / 3
        a_lo, a_hi = top_a * j / 3, top_a * (j + 1) / 3
        sel = active & (speed >= v_lo) & (speed <= v_hi) & (accel >= a_lo) & (accel <= a_hi)
        rows.append(
            {
                "human_speed": [round(v_lo, 3), round(v_hi, 3)],
                "human_accel": [round(a_lo, 3), round(a_hi, 3)],
                "active": int(sel.sum()),
                "feasible_fraction": _fraction(sel, feasible),
            }
        )
    return rows


#: The candidates `synthesize` tries.
GRID = {
    "lookahead": (0.1, 0.2, 0.3),
    "horizon": (3.0, 4.0, 5.0),
    "tau_min": (0.25, 0.5, 1.0),
}


def closed_loop_check(cfg: Config, seeds: tuple[int, ...] = (0, 1), robot=None) -> dict[str, Any]:
    """The paper scenario and a walker head-on, each under SSA and SEA, in closed loop.

    Run in the one loop (`experiment.Experiment`) on the robot's MuJoCo world: the
    unicycle when `robot` is None, else the Robot instance's own model. The
    head-on runs check the same claim on a second encounter: a look-ahead of
    0.3 m held d_min in the paper's crossing and let SSA collide head-on with
    the car (3 events, 2 at fault, in 3 seeds); tau_0 = 1 s held it on the diff
    drive and let SSA within 2.41 m head-on (1.55 m in the suite).

    Returns:
        {"min_distance": m over the paper runs, "holds_d_min": bool,
        "mean_time_to_goal": s (a paper run that misses the goal counts as its full
        30 s), "head_on_min_distance": m, "head_on_collision_events": count}.
    """
    from sea_mujoco.experiments.episode import metrics
    from sea_mujoco.experiments.experiment import Experiment

    spec = _robot_spec(robot)
    runs = {"paper": [], "head_on": []}
    for scenario, algorithm, seed in itertools.product(runs, ("ssa", "sea"), seeds):
        exp = Experiment(robot=spec, scenario=scenario, config=cfg.to_dict())
        runs[scenario].append(metrics(exp.run(algorithm, seed)[1], cfg))
    paper, head_on = runs["paper"], runs["head_on"]
    dist = min(m["min_distance"] for m in paper)
    times = [m["time_to_goal"] if m["reached_goal"] else m["steps"] * cfg.ts for m in paper]
    return {
        "min_distance": float(dist),
        "holds_d_min": bool(dist >= cfg.d_min),
        "mean_time_to_goal": float(np.mean(times)),
        "head_on_min_distance": float(min(m["min_distance"] for m in head_on)),
        "head_on_collision_events": int(sum(m["collision_events"] for m in head_on)),
    }


def _robot_spec(robot) -> str:
    """The robot of a closed-loop run: the unicycle for None, a registered robot by its
    name, any other by its MJCF."""
    from sea_mujoco.robots.base import ROBOTS

    if robot is None:
        return "unicycle"
    name = robot.description.name
    return name if ROBOTS.get(name) is type(robot) else str(robot.description.xml)


#: The suite cells of `suite_check`: (task, policy); each under SSA and SEA.
#: The head-on task is there because the car's tau_0 = 1 s won on the other two by
#: 0.02 m and then collided there (seed 18 of 20; README, "The car's certificate").
SUITE_CELLS = (("crossing", "goal"), ("random", "goal"), ("head_on", "goal"))


def suite_check(
    cfg: Config, seeds: tuple[int, ...] = tuple(range(10)), robot=None
) -> dict[str, Any]:
    """The smallest distance in the suite's crossing, random and head-on tasks (goal
    policy, `SUITE_CELLS`), each under SSA and SEA over `seeds`, on the robot's MuJoCo
    world.

    `synthesize` runs it where no candidate holds d_min in `closed_loop_check`: on the
    diff drive, l = 0.3 m came closest to d_min there (2.95 m in the paper run, 3.10 m
    head-on) and let SSA within 1.36 m in the suite's crossing over 20 seeds (on seeds
    6, 12, 14 and 19; over seeds 0-2 it kept 2.85 m, as much as l = 0.1 m).

    Returns:
        {"suite_min_distance": m, "suite_collision_events": count}.
    """
    from sea_mujoco.experiments.filter import run_filtered_episode

    spec = _robot_spec(robot)
    runs = [
        run_filtered_episode(spec, task, algorithm, policy, seed, cfg)
        for (task, policy), algorithm, seed in itertools.product(SUITE_CELLS, ("ssa", "sea"), seeds)
    ]
    return {
        "suite_min_distance": float(min(m["min_distance"] for m in runs)),
        "suite_collision_events": int(sum(m["collision_events"] for m in runs)),
    }


def synthesize(
    cfg: Config,
    robot,
    envelope: Envelope | None = None,
    samples: int = 100_000,
    seed: int = 0,
    grid: dict[str, tuple[float, ...]] | None = None,
    tolerance: float = 0.005,
    progress=None,
    wider: int = 4,
) -> dict[str, Any]:
    """Choose the approach index's parameters for `robot` under `cfg`'s bounds; certify.

    Args:
        progress: called with a line of text after each closed-loop check of each
            stage (the kept candidates, the fallback candidates, the suite checks),
            e.g. "closed-loop check 3/9"; the CLI prints it.
        wider: where no candidate holds d_min in `closed_loop_check`, this many of
            those closest to it also run `suite_check`; the one with the fewest
            collision events there, then the largest smallest distance over all its
            runs, wins.
    Returns:
        A JSON-ready dict: `samples`, `feasible_fraction` (of the active sampled
        states, chosen parameters), `active_fraction`, `parameters`,
        `envelope`, `bounds`, `escapable` (the active states with an escape,
        `escapable`, and the feasible fraction with and without one), `breakdown`
        (per human speed / acceleration bin), `adversarial` (feasible fraction per
        stress family, split the same way), `closed_loop`,
        `candidates` (every candidate's certificate and closed-loop figures).
    """
    envelope = envelope or Envelope()
    grid = grid or GRID
    if arc_wheelbase(robot) > 0.0 and "approach_arc" not in grid:
        grid = {**grid, "approach_arc": (False, True)}  # the line or the arc it drives
    states = sample_states(cfg, envelope, samples, seed, robot)
    candidates = []
    for values in itertools.product(*grid.values()):
        params = dict(zip(grid, values, strict=True))
        if params["tau_min"] > params["horizon"]:
            continue
        trial = dataclasses.replace(cfg, **params)
        active, feasible = certify(trial, states, robot)
        candidates.append(
            {
                "parameters": params,
                "feasible_fraction": _fraction(active, feasible),
                "active_fraction": float(active.mean()),
            }
        )
    top = max(c["feasible_fraction"] for c in candidates)
    near = [c for c in candidates if c["feasible_fraction"] >= top - tolerance]

    def trial_cfg(c: dict[str, Any]) -> Config:
        return dataclasses.replace(cfg, **c["parameters"])

    def stress(c: dict[str, Any]) -> float:  # the worst feasible fraction of the families
        trial = trial_cfg(c)
        families = adversarial_states(trial, envelope, robot).values()
        c["adversarial_feasible_fraction"] = min(
            _fraction(*certify(trial, f, robot)) for f in families
        )
        return c["adversarial_feasible_fraction"]

    for c in near:
        stress(c)
    best_adversarial = max(c["adversarial_feasible_fraction"] for c in near)
    near = [c for c in near if c["adversarial_feasible_fraction"] >= best_adversarial]
    instance = robot if _is_instance(robot) else None

    def check(c: dict[str, Any]) -> bool:
        c["closed_loop"] = closed_loop_check(trial_cfg(c), robot=instance)
        return _sound(c["closed_loop"], cfg.d_min)

    sound = []
    for i, c in enumerate(near):
        if check(c):
            sound.append(c)
        if progress is not None:
            progress(f"closed-loop check {i + 1}/{len(near)}")
    if not sound:  # the next most feasible candidates, as feasible on the stress
        # families, until one is sound in closed loop
        rest = [c for c in candidates if "closed_loop" not in c]
        for i, c in enumerate(sorted(rest, key=lambda c: -c["feasible_fraction"])):
            if stress(c) < best_adversarial:
                continue
            ok = check(c)
            if progress is not None:
                verdict = "sound" if ok else "not sound"
                progress(f"fallback {i + 1}/{len(rest)} {c['parameters']}: {verdict}")
            if ok:
                sound.append(c)
                break
    if sound:
        best = _fastest(sound)
    else:  # none is sound in closed loop: of the `wider` closest to d_min in both, the
        # one that keeps the largest distance over those runs and the suite's too
        tried = [c for c in candidates if "closed_loop" in c]
        tried.sort(key=lambda c: -_closest(c["closed_loop"]))
        for i, c in enumerate(tried[:wider]):
            c["closed_loop"].update(suite_check(trial_cfg(c), robot=instance))
            if progress is not None:
                progress(f"suite check {i + 1}/{min(wider, len(tried))}")
        best = max(
            tried[:wider],
            key=lambda c: (
                -c["closed_loop"]["suite_collision_events"],
                min(_closest(c["closed_loop"]), c["closed_loop"]["suite_min_distance"]),
            ),
        )
    chosen = dataclasses.replace(cfg, **best["parameters"])
    active, feasible = certify(chosen, states, robot)
    adversarial = {}
    for name, family in adversarial_states(chosen, envelope, robot).items():
        a, f = certify(chosen, family, robot)
        adversarial[name] = {
            "states": len(family),
            "active": int(a.sum()),
            "feasible_fraction": _fraction(a, f),
            **_escape_split(chosen, family, robot, a, f),
        }
    return {
        "samples": samples,
        "seed": seed,
        "feasible_fraction": _fraction(active, feasible),
        "active_fraction": float(active.mean()),
        "parameters": {
            **best["parameters"],
            "approach_eta": cfg.approach_eta,
            "approach_brake": cfg.approach_brake,
            "approach_go": cfg.approach_go,
            "approach_go_tau": cfg.approach_go_tau,
            **({"approach_arc_backup": cfg.approach_arc_backup} if "approach_arc" in grid else {}),
        },
        "envelope": dataclasses.asdict(envelope),
        "bounds": _bounds(cfg, robot),
        "escapable": {
            "active": int(active.sum()),
            **_escape_split(chosen, states, robot, active, feasible),
        },
        "breakdown": breakdown(states, active, feasible),
        "adversarial": adversarial,
        "closed_loop": best["closed_loop"],
        "candidates": candidates,
    }


def _sound(loop: dict[str, Any], d_min: float) -> bool:
    """Whether a candidate's `closed_loop_check` figures hold d_min (m) in the paper run
    and head-on."""
    return loop["holds_d_min"] and loop["head_on_min_distance"] >= d_min


def _fastest(sound: list[dict[str, Any]]) -> dict[str, Any]:
    """Of the sound candidates, the fastest to the goal in closed loop, ties going to the
    least active."""
    return min(sound, key=lambda c: (c["closed_loop"]["mean_time_to_goal"], c["active_fraction"]))


def _escape_split(cfg: Config, states: States, robot, active, feasible) -> dict[str, Any]:
    """The certificate split by `escapable`: how many active states have an escape, and
    the feasible fraction of those with one and of those without."""
    esc = escapable(cfg, states, robot, among=active)
    return {
        "escapable": int((active & esc).sum()),
        "escapable_feasible_fraction": _fraction(active & esc, feasible),
        "inescapable_feasible_fraction": _fraction(active & ~esc, feasible),
    }


def _closest(loop: dict[str, Any]) -> float:
    """The smallest distance of `closed_loop_check`'s runs (the paper's and head-on) (m)."""
    return min(loop["min_distance"], loop["head_on_min_distance"])


def _bounds(cfg: Config, robot) -> dict[str, Any]:
    """The bounds the certificate used: the robot's own (an instance), else the config's."""
    if _is_instance(robot):
        return {
            "u_min": robot.u_min.tolist(),
            "u_max": robot.u_max.tolist(),
            "v_max": robot.v_max,
            "ts": cfg.ts,
            "d_min": cfg.d_min,
            **{
                k: getattr(robot, k)
                for k in ("steer_max", "wheelbase", "lateral_accel_max")
                if np.isfinite(getattr(robot, k, np.nan))
            },
        }
    return {
        "a_max": cfg.a_max,
        "omega_max": cfg.omega_max,
        "v_max": cfg.v_max,
        "ts": cfg.ts,
        "d_min": cfg.d_min,
    }


def feasibility_map(cfg: Config, robot, envelope: Envelope, path: str | Path) -> Path:
    """A PNG of where the index is inactive, feasible or infeasible around the robot.

    Panels: the robot at the origin heading +x at rest and at v_max; the human
    at each grid point walking straight at it at v_h_max / 2 and at v_h_max.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    xs = np.linspace(-envelope.d_max, envelope.d_max, 121)
    gx, gy = np.meshgrid(xs, xs)
    gx, gy = gx.ravel(), gy.ravel()
    keep = np.hypot(gx, gy) >= CONTACT_DISTANCE
    fig, axes = plt.subplots(2, 2, figsize=(9, 8.6), constrained_layout=True)
    cmap = ListedColormap(["#e8e8e8", "#7fbf7b", "#d6604d"])
    for (i, v), (j, v_h) in itertools.product(
        enumerate((0.0, cfg.v_max)), enumerate((envelope.v_h_max / 2, envelope.v_h_max))
    ):
        x_r = _robot_states(robot, np.full(gx.size, v), np.zeros(gx.size))
        toward = np.arctan2(-gy, -gx)
        x_h, rate = _human(np.hypot(gx, gy), np.arctan2(gy, gx), v_h, toward, 0.0, 0.0)
        states = States(x_r, x_h, rate, np.full(gx.size, 0.3))
        active, feasible = certify(cfg, states, robot)
        code = np.where(~active, 0, np.where(feasible, 1, 2)).astype(float)
        code[~keep] = np.nan
        ax = axes[i, j]
        ax.imshow(
            code.reshape(xs.size, xs.size),
            origin="lower",
            extent=(xs[0], xs[-1], xs[0], xs[-1]),
            cmap=cmap,
            vmin=0,
            vmax=2,
            interpolation="nearest",
        )
        ax.annotate("", xy=(1.5, 0), xytext=(0, 0), arrowprops={"arrowstyle": "->", "lw": 2})
        share = _fraction(active[keep], feasible[keep])
        ax.set_title(f"robot v = {v:.1f} m/s, human {v_h:.1f} m/s toward it\nfeasible {share:.1%}")
        ax.set_xlabel("human x (m, robot frame)")
        ax.set_ylabel("human y (m)")
    handles = [plt.Rectangle((0, 0), 1, 1, color=cmap(k)) for k in range(3)]
    fig.legend(
        handles, ["phi < 0 (inactive)", "feasible", "infeasible"], loc="lower center", ncol=3
    )
    fig.suptitle(
        f"approach index: l = {cfg.lookahead} m, T = {cfg.horizon} s, tau_0 = {cfg.tau_min} s "
        f"(a_max {cfg.a_max}, omega_max {cfg.omega_max}, v_max {cfg.v_max})"
    )
    from sea_mujoco.files import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=80)
    plt.close(fig)
    return Path(path)
