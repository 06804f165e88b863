"""Episode logs, the paper's metrics, and the physics-free paper scenario.

A log holds one row per control step k. `EpisodeLog.save` writes it as `.npz`
(arrays named as the fields below, plus `config_json` and `meta_json`), the
documented format that `sea-mujoco plot` reads.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sea_mujoco.baseline import baseline_control
from sea_mujoco.config import Config
from sea_mujoco.controller import ControlStep, SafetyController
from sea_mujoco.dynamics import unicycle_f, unicycle_g, unicycle_step
from sea_mujoco.humans import HumanMotion, paper_human
from sea_mujoco.sensing import HumanStateRebuilder, range_bearing

#: Start, goal and human goal of the paper's scenario (Sec. VI-C; "(0.5)" is (0, 5)).
PAPER_START = (-5.0, -5.0, 0.0, np.pi / 2)
PAPER_GOAL = (0.0, 5.0)
PAPER_HUMAN_GOAL = (-5.0, 5.0)
#: Steps of the paper's run (Fig. 5 shows k up to 302).
PAPER_STEPS = 300
#: Robot-human distance (m) at which their bodies touch (0.3 m robot, 0.3 m human).
CONTACT_DISTANCE = 0.6


@dataclasses.dataclass
class EpisodeLog:
    """Arrays per control step k (K humans). Units: m, s, rad, m^2/s."""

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
    controller_us: np.ndarray  # (T,) wall time of the controller step, microseconds
    algorithm: str = "sea"
    meta: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def steps(self) -> int:
        """Number of control steps."""
        return int(self.t.size)

    def save(self, path: str | Path, cfg: Config | None = None) -> Path:
        """Write the log as .npz; returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if f.name not in ("algorithm", "meta")
        }
        meta = dict(self.meta, algorithm=self.algorithm)
        config_json = json.dumps(cfg.to_dict() if cfg else {})
        np.savez_compressed(path, meta_json=json.dumps(meta), config_json=config_json, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> EpisodeLog:
        """Read a log written by `save`."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"episode log {str(path)!r} does not exist")
        with np.load(path, allow_pickle=False) as data:
            names = [f.name for f in dataclasses.fields(cls) if f.name not in ("algorithm", "meta")]
            missing = [n for n in names if n not in data]
            if missing:
                raise ValueError(f"{path} is not an episode log: missing arrays {missing}")
            meta = json.loads(str(data["meta_json"]))
            return cls(**{n: data[n] for n in names}, algorithm=meta.pop("algorithm"), meta=meta)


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
                controller_us=controller_us,
            )
        )
        self._last_sigma = np.sqrt(np.maximum(np.diagonal(step.X_pred, axis1=1, axis2=2), 0.0))

    def log(self, algorithm: str, **meta: Any) -> EpisodeLog:
        """The log of the steps recorded so far."""
        cols = {k: np.array([r[k] for r in self.rows]) for k in self.rows[0]}
        return EpisodeLog(**cols, algorithm=algorithm, meta=meta)


def metrics(log: EpisodeLog, cfg: Config) -> dict[str, float | int]:
    """The paper's comparison figures for one run (keys of DESIGN.md's metrics.json).

    - min_distance (m), collisions (steps with d < CONTACT_DISTANCE),
      d_min_violations (steps with d < d_min);
    - sigma3_coverage: fraction of a-priori errors within +-3 sigma (all humans,
      all 4 components, where both exist);
    - velocity_total_variation: sum_k |v(k+1) - v(k)| (m/s);
    - accel_sign_changes: sign changes of v_dot, ignoring |v_dot| < 1% of a_max;
    - mean_distance_k_lt_150: mean closest distance over k < 150 (m);
    - first_accel_step: first k with v_dot >= 10% of a_max (-1 if never);
    - steps; mean_margin_first_50 and mean_margin_last_50: the largest
      margin over humans, averaged over those steps (m^2/s).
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
    return {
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


class _Unicycle:
    f = staticmethod(unicycle_f)
    g = staticmethod(unicycle_g)


def run_numeric(
    cfg: Config,
    algorithm: str,
    seed: int = 0,
    steps: int = PAPER_STEPS,
    humans: Sequence[HumanMotion] | None = None,
    human_goals: Sequence[Sequence[float]] | None = None,
    start: Sequence[float] = PAPER_START,
    goal: Sequence[float] = PAPER_GOAL,
    range_noise: float = 0.01,
    bearing_noise: float = 0.002,
) -> EpisodeLog:
    """The paper's scenario without physics: (42) integrated with RK4 over T_s.

    Noise on range (m) and bearing (rad) is Gaussian from `seed`.
    """
    rng = np.random.default_rng(seed)
    humans = list(humans) if humans is not None else [paper_human()]
    goals = human_goals if human_goals is not None else [PAPER_HUMAN_GOAL] * len(humans)
    ctrl = SafetyController(cfg, len(humans), algorithm, goals)
    rebuild = [HumanStateRebuilder(cfg.ts) for _ in humans]
    x_r = np.array(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    rec = Recorder()
    for k in range(steps):
        t = k * cfg.ts
        truth = np.array([h.state(t, x_r[:2]) for h in humans])
        measured = np.empty((len(humans), 4))
        for j, h in enumerate(truth):
            d, b = range_bearing(x_r, h[:2])
            d += rng.normal(0.0, range_noise)
            b += rng.normal(0.0, bearing_noise)
            measured[j] = rebuild[j].update(x_r, d, b)
        u_ref = baseline_control(x_r, goal, cfg.k_v, cfg.k_theta)
        t0 = time.perf_counter()
        step = ctrl.step(x_r, _Unicycle, measured, u_ref)
        rec.add(t, x_r, truth, measured, step, (time.perf_counter() - t0) * 1e6)
        x_r = unicycle_step(x_r, step.u, cfg.ts)
    return rec.log(algorithm, seed=seed, goal=list(goal), world="numeric")
