"""The one episode loop (`run_episode`), its log and the paper's metrics.

The loop is a policy around `filter.SafetyFilter` around an environment of
`tasks.hri` (dm_control); every command (run, compare, reproduce, video,
suite run, interactive, and sweeps) goes through it. A log holds one row per
sensor period k (T_s). `EpisodeLog.save` writes it as `.npz` (arrays named as
the fields below, plus `config_json` and `meta_json`), the documented format
that `sea-mujoco plot` reads.
"""

from __future__ import annotations

import dataclasses
import json
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sea_mujoco.config import CONTACT_DISTANCE, Config
from sea_mujoco.control.controller import ControlStep
from sea_mujoco.control.qp import INFEASIBLE
from sea_mujoco.experiments import metrics as m
from sea_mujoco.files import atomic_path

#: What numpy raises on a truncated, corrupt or non-.npz file.
_UNREADABLE = (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error)


@dataclasses.dataclass
class EpisodeLog:
    """Arrays per control step k (K humans). Units: m, s, rad; margins in m (approach
    index) or m^2/s (the paper's)."""

    t: np.ndarray  # (T,) s
    robot: np.ndarray  # (T, n_x) robot state at k (the paper's vehicle: [x, y, v, theta])
    velocity: np.ndarray  # (T, 2) the robot's planar velocity at k (m/s, world frame)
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
    braking: np.ndarray  # (T,) bool: a QP of period k enforced the braking backup's rows
    arc: np.ndarray  # (T,) bool: a QP of period k enforced the arc backup's rows
    joint: np.ndarray  # (T,) bool: a QP of period k enforced the joint index's rows
    go: np.ndarray  # (T,) bool: a QP of period k enforced a go backup's rows
    evasive: np.ndarray  # (T,) bool: a step of period k applied the evasive manoeuvre
    intervention: np.ndarray  # (T,) |u - clip(u_ref)|, the filter's own change
    contact: np.ndarray  # (T, K) bool: robot in contact with human j during step k
    controller_us: np.ndarray  # (T,) wall time of the controller in period k (belief + QPs), us
    qp_solves: np.ndarray  # (T,) QPs solved in period k (1, or its physics steps)
    period_min_distance: np.ndarray  # (T,) closest distance over period k's physics steps (m)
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
                arrays = {n: data[n] for n in names if n in data}
                for flag in ("braking", "arc", "joint", "go", "evasive"):  # logs from before it
                    if flag not in arrays and "t" in arrays:
                        arrays[flag] = np.zeros(arrays["t"].shape, dtype=bool)
                missing = [n for n in [*names, "meta_json"] if n not in arrays and n not in data]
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
    """Collects one row per sensor period and builds an `EpisodeLog`."""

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
        diagnostics: dict[str, Any],
        contact: np.ndarray,
        period_min_distance: float,
        velocity: np.ndarray,
    ) -> None:
        """Record period k: the states at its start, what the filter did in it (the
        sample's `ControlStep` and the period's `SafetyFilter.diagnostics`) and the
        humans touched during it; `velocity` is the robot's planar velocity (m/s)."""
        K = humans.shape[0]
        sigma = self._last_sigma if self._last_sigma is not None else np.full((K, 4), np.nan)
        rows = step.safe_set
        self.rows.append(
            dict(
                t=t,
                robot=np.array(x_r, dtype=float),
                velocity=np.array(velocity, dtype=float),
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
                qp_ok=diagnostics["violation"] == 0.0,
                violation=diagnostics["violation"],
                feasible=bool(diagnostics["feasible"]) and step.status != INFEASIBLE,
                qp_fallback=bool(diagnostics["qp_fallback"]),
                braking=bool(diagnostics["braking"]),
                arc=bool(diagnostics["arc"]),
                joint=bool(diagnostics["joint"]),
                go=bool(diagnostics["go"]),
                evasive=bool(diagnostics["evasive"]),
                intervention=diagnostics["intervention"],
                contact=np.asarray(contact, dtype=bool).copy(),
                controller_us=diagnostics["controller_us"],
                qp_solves=diagnostics["qp_solves"],
                period_min_distance=period_min_distance,
            )
        )
        self._last_sigma = np.sqrt(np.maximum(np.diagonal(step.X_pred, axis1=1, axis2=2), 0.0))

    def log(self, algorithm: str, **meta: Any) -> EpisodeLog:
        """The log of the steps recorded so far."""
        cols = {k: np.array([r[k] for r in self.rows]) for k in self.rows[0]}
        return EpisodeLog(**cols, algorithm=algorithm, meta=meta)


def run_episode(env, policy: Callable[[Any], np.ndarray], on_step=None) -> EpisodeLog:
    """The one episode loop: reset, then policy -> filter -> environment until the end.

    Args:
        env: a `filter.SafetyFilter` around an environment of `tasks.hri`.
        policy: observation -> u_ref (`filter.make_policy`; the baseline (43-44) is "goal").
        on_step: `on_step(k, env)`, called before period k is simulated (the physics
            then shows row k of the log); a renderer records states there, the
            interactive viewer syncs there. A true answer ends the episode there
            (from k = 1 on: a log has at least one period).
    Returns:
        The log; its meta holds: goal, start, human_goals (None: unknown), return
        (sum of rewards), end ("collision", "goal", "time", or "stopped" by
        on_step), contacts (periods with a contact), physics_steps.
    """
    ts = env.reset()
    task, physics = env.task, env.physics
    rec = Recorder()
    total, k, stopped = 0.0, 0, False
    while not ts.last():
        obs = ts.observation
        x_r = np.array(obs["robot_state"], dtype=float)
        humans = task.human_states.copy()
        t = float(physics.data.time)
        if on_step is not None and on_step(k, env) and k > 0:
            stopped = True
            break
        ts = env.step(policy(obs))
        total += float(ts.reward or 0.0)
        rec.add(
            t,
            x_r,
            humans,
            env.last_measured,
            env.last_step,
            env.diagnostics,
            task.touching,
            task.period_min_distance,
            task.robot.reference(x_r[None], 0.0)[1][0],  # the base's planar velocity
        )
        k += 1
    if stopped:
        end = "stopped"
    elif ts.discount == 0.0:
        end = "collision"
    elif task.terminate and task.goal_distance < m.GOAL_TOLERANCE:
        end = "goal"
    else:
        end = "time"
    log = rec.log(
        env.filter,
        goal=[float(g) for g in task.scenario.goal],
        start=[float(v) for v in task.scenario.start],
        human_goals=None if task.human_goals is None else np.asarray(task.human_goals).tolist(),
        end=end,
        contacts=int(sum(bool(r["contact"].any()) for r in rec.rows)),
        physics_steps=int(task.physics_steps),
    )
    log.meta["return"] = total
    return log


def metrics(log: EpisodeLog, cfg: Config) -> dict[str, Any]:
    """The paper's comparison figures for one run (keys of DESIGN.md's metrics.json).

    - the per-episode keys of `sea_mujoco.experiments.metrics` (defined in its
      GLOSSARY): active_steps, feasible_fraction, collision_events,
      at_fault_collision_events, success, `trajectory_metrics` (reached_goal,
      time_to_goal, path_length, freezing, intervention, phi_positive_*),
      min_distance (m, over every physics step), the `msee_calibration`
      (sigma1/2/3_coverage, nees_*), velocity_total_variation, accel_sign_changes;
    - collisions (steps with d < CONTACT_DISTANCE), d_min_violations (steps with d < d_min);
    - mean_distance_k_lt_150: mean closest distance over k < 150 (m);
    - first_accel_step: first k with v_dot >= 10% of a_max (-1 if never);
    - steps; mean_margin_first_50 and mean_margin_last_50: the largest
      margin over humans, averaged over those steps (m, or m^2/s for the paper's index).
    """
    closest = log.distance.min(axis=1)
    a = log.u[:, 0]
    accel = np.nonzero(a >= 0.1 * cfg.a_max)[0]
    known = np.isfinite(log.margin)
    margin = np.where(known.any(axis=1), np.where(known, log.margin, -np.inf).max(axis=1), np.nan)
    active_steps, feasible_fraction = m.feasibility(log.active, log.feasible)
    events, at_fault = m.collision_events(log.contact, log.robot, log.humans, log.velocity)
    motion = m.trajectory_metrics(log.robot, log.meta["goal"], cfg.ts, log.intervention, log.phi)
    if not motion["reached_goal"] and log.meta.get("end") == "goal":  # in the last period
        motion.update(reached_goal=True, time_to_goal=log.steps * cfg.ts)
    return {
        "active_steps": active_steps,
        "feasible_fraction": feasible_fraction,
        "collision_events": events,
        "at_fault_collision_events": at_fault,
        "success": m.success(motion["reached_goal"], events),
        **motion,
        "qp_fallbacks": int(log.qp_fallback.sum()),
        "braking_steps": int(log.braking.sum()),
        "arc_steps": int(log.arc.sum()),
        "joint_steps": int(log.joint.sum()),
        "go_steps": int(log.go.sum()),
        "evasive_steps": int(log.evasive.sum()),
        "min_distance": min(m.min_distance(log.distance), float(np.min(log.period_min_distance))),
        "collisions": int(np.sum(closest < CONTACT_DISTANCE)),
        "d_min_violations": int(np.sum(closest < cfg.d_min)),
        **m.msee_calibration(log.error, m.prior_covariances(log.X_pred)),
        "velocity_total_variation": m.velocity_total_variation(log.robot[:, 2]),
        "accel_sign_changes": m.accel_sign_changes(a, cfg.a_max),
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
