"""Episode logs, the paper's metrics, and the physics-free paper scenario.

A log holds one row per control step k. `EpisodeLog.save` writes it as `.npz`
(arrays named as the fields below, plus `config_json` and `meta_json`), the
documented format that `sea-mujoco plot` reads.
"""

from __future__ import annotations

import dataclasses
import json
import time
import zipfile
import zlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sea_mujoco.config import CONTACT_DISTANCE, Config
from sea_mujoco.control.baseline import robot_baseline
from sea_mujoco.control.controller import ControlStep, SafetyController
from sea_mujoco.control.qp import INFEASIBLE
from sea_mujoco.experiments.metrics import collision_events, feasibility, goal_reached
from sea_mujoco.files import atomic_path
from sea_mujoco.robots.dynamics import unicycle_f, unicycle_g, unicycle_reference, unicycle_step
from sea_mujoco.world.humans import HumanMotion, paper_human
from sea_mujoco.world.sensing import HumanStateRebuilder, noisy_range_bearing, rebuild_states

#: Start, goal and human goal of the paper's scenario (Sec. VI-C; "(0.5)" is (0, 5)).
PAPER_START = (-5.0, -5.0, 0.0, np.pi / 2)
PAPER_GOAL = (0.0, 5.0)
PAPER_HUMAN_GOAL = (-5.0, 5.0)
#: Steps of the paper's run (Fig. 5 shows k up to 302).
PAPER_STEPS = 300


#: What numpy raises on a truncated, corrupt or non-.npz file.
_UNREADABLE = (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error)


@dataclasses.dataclass
class EpisodeLog:
    """Arrays per control step k (K humans). Units: m, s, rad; margins in m (approach
    index) or m^2/s (the paper's)."""

    t: np.ndarray  # (T,) s
    robot: np.ndarray  # (T, 4) robot state [x, y, v, theta] at k
    humans: np.ndarray  # (T, K, 4) true human states
    measured: np.ndarray  # (T, K, 4) rebuilt human states (NaN if not seen)
    u_ref: np.ndarray  # (T, 2)
    u: np.ndarray  # (T, 2) applied safe control
    distance: np.ndarray  # (T, K) true robot-human distance
    margin: np.ndarray  # (T, K) lambda_SSA / lambda_SEA(k) (NaN when unknown)
    phi: np.ndarray  # (T, K) safety index at the estimate
    active: np.ndarray  # (T, K) bool: the row was active
    x_pred: np.ndarray  # (T, K, 4) x_hat(k+1|k)
    X_pred: np.ndarray  # (T, K, 4, 4) X(k+1|k)
    error: np.ndarray  # (T, K, 4) a-priori error y(k) - x_hat(k|k-1)
    sigma: np.ndarray  # (T, K, 4) sqrt(diag X(k|k-1)) matching `error`
    qp_ok: np.ndarray  # (T,) bool: the QP answer satisfies every row
    violation: np.ndarray  # (T,) max row violation of u
    feasible: np.ndarray  # (T,) bool: the QP was feasible (a projection, not the fallback)
    qp_fallback: np.ndarray  # (T,) bool: the QP's certificate failed; an exact method answered
    intervention: np.ndarray  # (T,) |u - clip(u_ref)|, the filter's own change
    contact: np.ndarray  # (T, K) bool: robot in contact with human j during step k
    controller_us: np.ndarray  # (T,) wall time of the controller step, microseconds
    algorithm: str = "sea"
    meta: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def steps(self) -> int:
        """Number of control steps."""
        return int(self.t.size)

    def save(self, path: str | Path, cfg: Config | None = None) -> Path:
        """Write the log as .npz; returns the path."""
        arrays = {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if f.name not in ("algorithm", "meta")
        }
        meta = dict(self.meta, algorithm=self.algorithm)
        config_json = json.dumps(cfg.to_dict() if cfg else {})
        with atomic_path(path) as tmp, open(tmp, "wb") as f:
            np.savez_compressed(f, meta_json=json.dumps(meta), config_json=config_json, **arrays)
        return Path(path)

    @classmethod
    def load(cls, path: str | Path) -> EpisodeLog:
        """Read a log written by `save`.

        Raises:
            FileNotFoundError: no such file.
            ValueError: the file is not a readable episode log (truncated, not .npz,
                or arrays missing); the message names the file.
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"episode log {str(path)!r} does not exist")
        names = [f.name for f in dataclasses.fields(cls) if f.name not in ("algorithm", "meta")]
        try:
            with np.load(path, allow_pickle=False) as data:
                missing = [n for n in [*names, "meta_json"] if n not in data]
                arrays = {n: data[n] for n in names if n not in missing}
                meta = {} if missing else json.loads(str(data["meta_json"]))
        except _UNREADABLE as exc:
            raise ValueError(
                f"{path} is not a readable episode log (.npz written by run or reproduce): {exc}"
            ) from None
        if missing:
            raise ValueError(f"{path} is not an episode log: missing arrays {missing}")
        return cls(**arrays, algorithm=meta.pop("algorithm"), meta=meta)


def saved_config(path: str | Path) -> Config | None:
    """The config stored in an episode log's `config_json`, or None if it holds none.

    Raises:
        ValueError: the file is not a readable log, or its config is invalid.
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            values = json.loads(str(data["config_json"])) if "config_json" in data else {}
    except _UNREADABLE as exc:
        raise ValueError(f"{path} is not a readable episode log: {exc}") from None
    if not values:
        return None
    values["q"] = tuple(tuple(row) for row in values.get("q", Config.q))
    try:
        return Config.from_mapping(values)
    except ValueError as exc:
        raise ValueError(f"the config stored in {path} is not valid: {exc}") from None


class Recorder:
    """Collects one row per step and builds an `EpisodeLog`."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []
        self._last_sigma: np.ndarray | None = None

    def add(
        self,
        t: float,
        x_r: np.ndarray,
        humans: np.ndarray,
        measured: np.ndarray,
        step: ControlStep,
        controller_us: float = float("nan"),
    ) -> None:
        """Record step k: true states, measurements and what the controller did."""
        K = humans.shape[0]
        sigma = self._last_sigma if self._last_sigma is not None else np.full((K, 4), np.nan)
        rows = step.safe_set
        self.rows.append(
            dict(
                t=t,
                robot=np.array(x_r, dtype=float),
                humans=np.array(humans, dtype=float),
                measured=np.array(measured, dtype=float),
                u_ref=step.u_ref,
                u=step.u,
                distance=np.linalg.norm(humans[:, :2] - x_r[:2], axis=1),
                margin=rows.margin if rows else np.full(K, np.nan),
                phi=rows.phi if rows else np.full(K, np.nan),
                active=rows.active if rows else np.zeros(K, dtype=bool),
                x_pred=step.x_pred,
                X_pred=step.X_pred,
                error=step.error,
                sigma=sigma,
                qp_ok=step.violation == 0.0,
                violation=step.violation,
                feasible=step.status != INFEASIBLE,
                qp_fallback=step.fallback,
                intervention=step.intervention,
                contact=np.zeros(K, dtype=bool),
                controller_us=controller_us,
            )
        )
        self._last_sigma = np.sqrt(np.maximum(np.diagonal(step.X_pred, axis1=1, axis2=2), 0.0))

    def mark_contact(self, contact: np.ndarray) -> None:
        """Record which humans the robot touched during the last recorded step."""
        self.rows[-1]["contact"] = np.asarray(contact, dtype=bool)

    def log(self, algorithm: str, **meta: Any) -> EpisodeLog:
        """The log of the steps recorded so far."""
        cols = {k: np.array([r[k] for r in self.rows]) for k in self.rows[0]}
        return EpisodeLog(**cols, algorithm=algorithm, meta=meta)


def metrics(log: EpisodeLog, cfg: Config) -> dict[str, Any]:
    """The paper's comparison figures for one run (keys of DESIGN.md's metrics.json).

    - the safety and feasibility keys of `sea_mujoco.experiments.metrics`: active_steps,
      feasible_fraction, collision_events, at_fault_collision_events,
      reached_goal, time_to_goal (s or None);

    - min_distance (m), collisions (steps with d < CONTACT_DISTANCE),
      d_min_violations (steps with d < d_min);
    - sigma3_coverage: fraction of a-priori errors within +-3 sigma (all humans,
      all 4 components, where both exist);
    - velocity_total_variation: sum_k |v(k+1) - v(k)| (m/s);
    - accel_sign_changes: sign changes of v_dot, ignoring |v_dot| < 1% of a_max;
    - mean_distance_k_lt_150: mean closest distance over k < 150 (m);
    - first_accel_step: first k with v_dot >= 10% of a_max (-1 if never);
    - steps; mean_margin_first_50 and mean_margin_last_50: the largest
      margin over humans, averaged over those steps (m, or m^2/s for the paper's index).
    """
    closest = log.distance.min(axis=1)
    e, s = log.error, log.sigma
    ok = np.isfinite(e) & np.isfinite(s)
    coverage = float(np.mean(np.abs(e[ok]) <= 3.0 * s[ok])) if ok.any() else float("nan")
    v = log.robot[:, 2]
    a = log.u[:, 0]
    signs = np.sign(a[np.abs(a) >= 0.01 * cfg.a_max])
    accel = np.nonzero(a >= 0.1 * cfg.a_max)[0]
    known = np.isfinite(log.margin)
    margin = np.where(known.any(axis=1), np.where(known, log.margin, -np.inf).max(axis=1), np.nan)
    active_steps, feasible_fraction = feasibility(log.active, log.feasible)
    events, at_fault = collision_events(log.contact, log.robot, log.humans)
    reached, time_to_goal = goal_reached(log.robot, np.asarray(log.meta["goal"]), cfg.ts)
    return {
        "active_steps": active_steps,
        "feasible_fraction": feasible_fraction,
        "collision_events": events,
        "at_fault_collision_events": at_fault,
        "reached_goal": reached,
        "time_to_goal": time_to_goal,
        "mean_intervention": float(log.intervention.mean()),
        "qp_fallbacks": int(log.qp_fallback.sum()),
        "min_distance": float(closest.min()),
        "collisions": int(np.sum(closest < CONTACT_DISTANCE)),
        "d_min_violations": int(np.sum(closest < cfg.d_min)),
        "sigma3_coverage": coverage,
        "velocity_total_variation": float(np.abs(np.diff(v)).sum()),
        "accel_sign_changes": int(np.sum(signs[1:] != signs[:-1])),
        "mean_distance_k_lt_150": float(closest[:150].mean()),
        "first_accel_step": int(accel[0]) if accel.size else -1,
        "steps": log.steps,
        "mean_margin_first_50": _nanmean(margin[:50]),
        "mean_margin_last_50": _nanmean(margin[-50:]),
        "qp_infeasible_steps": int(np.sum(~log.qp_ok)),
    }


def _nanmean(a: np.ndarray) -> float:
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else float("nan")


class NumericPlant:
    """The paper's vehicle (42) integrated with RK4, and exact human positions.

    It offers the same interface as `world.World`: reset, set_humans,
    robot_state, measure, step, in_contact. Measurements follow the MuJoCo
    sensors (`sensing.noisy_range_bearing`): noise of std `noise` (m) per
    component of each human's position in the robot frame, then the config's
    range and field of view.
    """

    def __init__(self, cfg: Config, n_humans: int, noise: float = 0.01, seed: int = 0) -> None:
        self.cfg, self.n_humans, self.noise = cfg, n_humans, noise
        self.rng = np.random.default_rng(seed)
        self.robot = self  # f and g below
        self._x = np.zeros(4)
        self._humans = np.zeros((n_humans, 4))

    f = staticmethod(unicycle_f)
    g = staticmethod(unicycle_g)
    reference = staticmethod(unicycle_reference)

    @staticmethod
    def pose(x: np.ndarray) -> np.ndarray:
        """[x, y, theta] of x_R."""
        return np.array([x[0], x[1], x[3]])

    def reset(self, start: Sequence[float], humans: np.ndarray, seed: int | None = None) -> None:
        """Robot at rest at start = [x, y, theta]."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self._x = np.array([start[0], start[1], 0.0, start[2]], dtype=float)
        self.set_humans(humans)

    def set_humans(self, humans: np.ndarray) -> None:
        """Set the true human states (K, 4)."""
        self._humans = np.array(humans, dtype=float)

    def robot_state(self) -> np.ndarray:
        """x_R, exact."""
        return self._x.copy()

    def measure(self) -> list[tuple[float, float] | None]:
        """Noisy (d_rel, theta_rel) per human, None when out of view."""
        c, s = np.cos(self._x[3]), np.sin(self._x[3])
        cfg = self.cfg
        out = []
        for h in self._humans:
            dx, dy = h[0] - self._x[0], h[1] - self._x[1]
            out.append(
                noisy_range_bearing(
                    c * dx + s * dy,
                    -s * dx + c * dy,
                    self.noise,
                    self.rng,
                    cfg.sensor_range,
                    cfg.sensor_half_fov,
                )
            )
        return out

    def step(self, u: np.ndarray, humans: np.ndarray) -> None:
        """Integrate (42) over T_s with u held."""
        self._x = unicycle_step(self._x, u, self.cfg.ts)

    def in_contact(self) -> np.ndarray:
        """(K,) bool: the bodies overlap (distance below CONTACT_DISTANCE)."""
        d = np.linalg.norm(self._humans[:, :2] - self._x[:2], axis=1)
        return d < CONTACT_DISTANCE


def run_episode(
    plant,
    cfg: Config,
    algorithm: str,
    humans: Sequence[HumanMotion],
    human_goals: Sequence[Sequence[float]] | None = None,
    start: Sequence[float] = (PAPER_START[0], PAPER_START[1], PAPER_START[3]),
    goal: Sequence[float] = PAPER_GOAL,
    steps: int = PAPER_STEPS,
    seed: int | None = None,
    on_step=None,
) -> EpisodeLog:
    """Run the closed loop on a plant (`NumericPlant` or `world.World`).

    Every control step: humans move (their sources write the plant), the
    robot senses, the belief learns, the safe set and the QP give u, u is
    applied. `on_step(k, plant, step)` is called once u is decided and before
    the plant advances, so the plant's state matches row k of the log.

    Args:
        start: robot pose [x, y, theta]; goal: [G_x, G_y].
        seed: reseeds the plant's sensor noise when given.
    """
    goals = human_goals if human_goals is not None else [PAPER_HUMAN_GOAL] * len(humans)
    ctrl = SafetyController(cfg, len(humans), algorithm, goals)
    rebuild = [HumanStateRebuilder(cfg.ts, cfg.velocity_smoothing) for _ in humans]
    goal = np.asarray(goal, dtype=float)
    xy = np.asarray(start[:2], dtype=float)
    plant.reset(start, np.array([h.state(0.0, xy) for h in humans]), seed=seed)
    rec = Recorder()
    contacts = 0
    for k in range(steps):
        t = k * cfg.ts
        x_r = plant.robot_state()
        truth = np.array([h.state(t, x_r[:2]) for h in humans])
        plant.set_humans(truth)
        measured = rebuild_states(rebuild, plant.robot.pose(x_r), plant.measure())
        u_ref = robot_baseline(plant.robot, x_r, goal, cfg.k_v, cfg.k_theta)
        t0 = time.perf_counter()
        step = ctrl.step(x_r, plant.robot, measured, u_ref)
        rec.add(t, x_r, truth, measured, step, (time.perf_counter() - t0) * 1e6)
        if on_step is not None:
            on_step(k, plant, step)
        plant.step(step.u, truth)
        touching = plant.in_contact()
        rec.mark_contact(touching)
        contacts += int(touching.any())
    return rec.log(algorithm, seed=seed, goal=list(goal), contacts=contacts)


def run_numeric(
    cfg: Config,
    algorithm: str,
    seed: int = 0,
    steps: int = PAPER_STEPS,
    humans: Sequence[HumanMotion] | None = None,
    human_goals: Sequence[Sequence[float]] | None = None,
    noise: float = 0.01,
) -> EpisodeLog:
    """The paper's scenario without physics (`NumericPlant`)."""
    humans = list(humans) if humans is not None else [paper_human()]
    plant = NumericPlant(cfg, len(humans), noise=noise)
    log = run_episode(plant, cfg, algorithm, humans, human_goals, steps=steps, seed=seed)
    log.meta["world"] = "numeric"
    return log


def run_scenario(
    robot: str,
    scenario: str,
    algorithm: str,
    seed: int,
    cfg: Config,
    duration: float | None = None,
    on_step=None,
):
    """A scenario of `sea_mujoco.world.scenarios`, drawn from `seed`, run in the MuJoCo world.

    Returns:
        (world, log, scenario). The run lasts the scenario's time limit, or
        `duration` seconds when shorter.
    Raises:
        ConfigError: an unknown scenario, listing the valid ones.
    """
    from sea_mujoco.errors import ConfigError
    from sea_mujoco.world.scenarios import SCENARIOS
    from sea_mujoco.world.scene import World

    if scenario not in SCENARIOS:
        raise ConfigError(f"unknown scenario {scenario!r}; valid ones are {sorted(SCENARIOS)}")
    scen = SCENARIOS[scenario](np.random.RandomState(seed))
    world = World(robot, len(scen.humans), cfg, seed=seed)
    seconds = scen.time_limit if duration is None else min(duration, scen.time_limit)
    log = run_episode(
        world,
        cfg,
        algorithm,
        scen.humans,
        scen.human_goals,
        start=scen.start,
        goal=scen.goal,
        steps=max(1, int(round(seconds / cfg.ts))),
        seed=seed,
        on_step=on_step,
    )
    log.meta.update(robot=robot, scenario=scenario)
    return world, log, scen
