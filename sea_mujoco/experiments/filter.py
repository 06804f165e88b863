"""`SafetyFilter`: SSA or SEA wrapped around any policy of a suite environment.

The agent's action is the reference u_ref; the filter runs the controller on
the environment's own sensed observations (robot state, noisy range-bearing
per human, visibility mask) and steps the environment with the safe u. With
the filter, the environment and a policy (`goal_policy` is the baseline
(43-44)) this is the project's one episode loop (`episode.run_episode`).

Rates: sensing, the human-state rebuild and the belief run once per
environment step (the sensor period T_s). The safe-set QP runs at the start of
the period and, with `cfg.qp_rate == "physics"` (the default), again at every
later physics step of the period with the robot's current state and the
latest prediction (`SafetyController.replan`, called by the task's physics
hook). With "control" u is held over the period.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import dm_env
import numpy as np

from sea_mujoco.config import ALGORITHMS, Config
from sea_mujoco.control.baseline import robot_baseline
from sea_mujoco.control.comparators import make_controller
from sea_mujoco.control.controller import UNFILTERED, ControlStep
from sea_mujoco.control.qp import INFEASIBLE
from sea_mujoco.errors import ConfigError
from sea_mujoco.experiments.episode import metrics, run_episode
from sea_mujoco.experiments.metrics import json_safe
from sea_mujoco.world.sensing import HumanStateRebuilder, rebuild_states

#: Policies by name: the baseline law (43-44) and a uniform random u.
POLICIES = ("goal", "random")


class SafetyFilter(dm_env.Environment):
    """Wraps an environment of `tasks.hri` (`sea_mujoco.suite.load`, or an experiment's).

    Args:
        env: the environment.
        filter: "sea", "ssa", "none" (a pass-through, to measure the filter's effect), or a
            comparator of `sea_mujoco.control.comparators` ("pf", "sm", "zbf", "sss"; a
            controller without `replan` holds its u over the period).
        cfg: the controller's config (defaults to the task's).

    After each step, `diagnostics` holds, for the period just simulated:
    `margin` (K,) (m for the approach index, m^2/s for the paper's), `phi` (K,)
    per human, `active` (K,) bool (at the sensor sample), `qp_status` (of the
    first QP of the period), `feasible` (bool: every QP of the period found its
    safe set non-empty, a projection unless `evasive`; True when no row is
    active), `qp_solves` (QPs in the period: 1, or the physics steps with
    qp_rate "physics"), `qp_fallback` (a QP's certificate failed and an exact
    method answered), `braking` (a QP of the period enforced the braking
    backup's rows, `Config.approach_brake`), `arc` (a QP of the period enforced
    the arc backup's rows, `Config.approach_arc_backup`), `joint` (a QP of the period
    enforced the joint index's rows, `Config.approach_joint`), `evasive` (a step of the period
    applied the evasive manoeuvre, `Config.evasion`), `violation` (largest row
    violation over the period), `slack` (min_j S_j - L_j u at the sample;
    negative means violated), `intervention` (mean |u - clip(u_ref)| over the
    period's QPs), `distance` (closest true distance at the end, m),
    `controller_us` (wall time of the belief update and every QP of the
    period), `u_ref`, `u` (at the sample), the prediction of each human `x_pred`
    (K, 4) and `X_pred` (K, 4, 4) (for overlays). `last_step` is the sample's
    `ControlStep` and `last_measured` (K, 4) the rebuilt human states the belief
    got (NaN rows: unseen), kept out of `diagnostics` (NaN breaks Gymnasium's
    determinism check of `info`).
    """

    def __init__(self, env, filter: str = "sea", cfg: Config | None = None) -> None:  # noqa: A002
        if filter not in ALGORITHMS:
            raise ConfigError(f"filter must be one of {ALGORITHMS}, got {filter!r}")
        self.env, self.filter = env, filter
        self.cfg = cfg or env.task.cfg
        self.diagnostics: dict[str, Any] = {}
        self._obs = None

    def reset(self) -> dm_env.TimeStep:
        ts = self.env.reset()
        task = self.env.task
        self._ctrl = make_controller(self.cfg, task.n_humans, self.filter, task.human_goals)
        cfg = self.cfg
        self._rebuild = [  # each with its sensor's noise, to tell a manoeuvre from it
            HumanStateRebuilder(cfg.ts, cfg.velocity_smoothing, noise, cfg.manoeuvre_false_alarm)
            for noise in task.sensors.noise
        ]
        # A controller without `replan` (a comparator) runs at the control rate; the
        # diagnostics' qp_solves (1 per period) shows it.
        physics_rate = self.cfg.qp_rate == "physics" and self.filter != "none"
        task.replan = self._replan if physics_rate and hasattr(self._ctrl, "replan") else None
        self._obs = ts.observation
        self.diagnostics = {}
        return ts

    def _replan(self, x_r: np.ndarray, elapsed: float) -> np.ndarray:
        """The QP at a later physics step of the period, `elapsed` s after the sample."""
        t0 = time.perf_counter()
        step = self._ctrl.replan(x_r, self.env.task.robot, self._u_ref, elapsed)
        self._wall += time.perf_counter() - t0
        self._period.append(step)
        return step.u

    def step(self, action) -> dm_env.TimeStep:
        if self._obs is None:
            return self.reset()
        obs = self._obs
        x_r = obs["robot_state"]
        readings = [
            tuple(rb) if seen else None
            for rb, seen in zip(obs["human_range_bearing"], obs["human_visible"], strict=True)
        ]
        measured = rebuild_states(self._rebuild, self.env.task.robot.pose(x_r), readings)
        self._u_ref = np.asarray(action, float)
        t0 = time.perf_counter()
        step = self._ctrl.step(x_r, self.env.task.robot, measured, self._u_ref)
        self._wall = time.perf_counter() - t0
        self._period: list[ControlStep] = [step]
        ts = self.env.step(step.u)
        self._obs = None if ts.last() else ts.observation
        self.last_step, self.last_measured = step, measured
        self.diagnostics = self._summary(step)
        return ts

    def _summary(self, step: ControlStep) -> dict[str, Any]:
        rows, period = step.safe_set, self._period
        k = self.env.task.n_humans
        return {
            "margin": rows.margin if rows else np.full(k, np.nan),
            "phi": rows.phi if rows else np.full(k, np.nan),
            "active": rows.active if rows else np.zeros(k, bool),
            "qp_status": step.status,
            "feasible": all(s.status != INFEASIBLE for s in period),
            "qp_solves": len(period),
            "qp_fallback": any(s.fallback for s in period),
            "braking": any(s.braking for s in period),
            "arc": any(s.arc for s in period),
            "joint": any(s.joint for s in period),
            "go": any(s.go for s in period),
            "evasive": any(s.evasive for s in period),
            "violation": max(s.violation for s in period),
            "intervention": float(np.mean([s.intervention for s in period])),
            "slack": float(np.min(rows.S - rows.L @ step.u)) if rows else float("inf"),
            "distance": float(self.env.physics.human_distances().min()),
            "controller_us": self._wall * 1e6 if step.status != UNFILTERED else 0.0,
            "u_ref": step.u_ref,
            "u": step.u,
            "x_pred": step.x_pred,
            "X_pred": step.X_pred,
        }

    def action_spec(self):
        return self.env.action_spec()

    def observation_spec(self):
        return self.env.observation_spec()

    def reward_spec(self):
        return self.env.reward_spec()

    def discount_spec(self):
        return self.env.discount_spec()

    @property
    def physics(self):
        """The wrapped environment's physics."""
        return self.env.physics

    @property
    def task(self):
        """The wrapped environment's task."""
        return self.env.task

    def close(self) -> None:
        self.env.close()


def goal_policy(observation, cfg: Config, robot=None) -> np.ndarray:
    """The baseline law (43-44) from an observation: drives to the goal, ignoring humans.

    robot: the task's robot (its class's baseline and pose); None: the paper's vehicle.
    """
    x_r = observation["robot_state"]
    yaw = x_r[3] if robot is None else robot.pose(x_r)[2]
    c, s = math.cos(yaw), math.sin(yaw)
    g = observation["goal_relative"]
    goal = x_r[:2] + np.array([c * g[0] - s * g[1], s * g[0] + c * g[1]])
    return robot_baseline(robot, x_r, goal, cfg.k_v, cfg.k_theta)


def random_policy(rng: np.random.Generator, cfg: Config, robot=None) -> np.ndarray:
    """A uniform random u within the robot's bounds (None: the config's)."""
    if robot is None:
        return rng.uniform(cfg.u_min, cfg.u_max)
    return rng.uniform(robot.u_min, robot.u_max)


def make_policy(name: str, cfg: Config, seed: int, env=None) -> Callable[[Any], np.ndarray]:
    """observation -> u_ref for a policy of POLICIES ("random" is seeded by `seed`).

    env: the environment whose task's robot (bound at its reset) gives the class's
    baseline and bounds; None: the paper's vehicle.

    Raises:
        ConfigError: an unknown policy name.
    """

    def robot():
        return None if env is None else env.task.robot

    if name == "goal":
        return lambda obs: goal_policy(obs, cfg, robot())
    if name == "random":
        rng = np.random.default_rng(seed)
        return lambda obs: random_policy(rng, cfg, robot())
    raise ConfigError(f"policy must be one of {POLICIES}, got {name!r}")


def run_filtered_episode(
    domain: str,
    task: str,
    filter: str,  # noqa: A002
    policy: str,
    seed: int,
    cfg: Config | None = None,
) -> dict[str, float | int | bool | None]:
    """One episode of `sea_mujoco.suite` with the filter, through `episode.run_episode`.

    Returns the episode's metrics (`episode.metrics`: active_steps,
    feasible_fraction, collision_events, at_fault_collision_events,
    reached_goal, time_to_goal in s or None, min_distance in m over every
    physics step, smoothness, ...) plus: return, collisions (1 if the episode
    ended in a collision; it ends there), mean_qp_us and max_qp_us (controller
    wall time per sensor period, us), qp_solves, steps.
    """
    from sea_mujoco import suite

    if policy not in POLICIES:
        raise ConfigError(f"policy must be one of {POLICIES}, got {policy!r}")
    env = SafetyFilter(suite.load(domain, task, task_kwargs={"random": seed, "cfg": cfg}), filter)
    log = run_episode(env, make_policy(policy, env.cfg, seed, env))
    return episode_summary(log, env.cfg)


def episode_summary(log, cfg: Config) -> dict[str, float | int | bool | None]:
    """The suite's row of one episode log (see `run_filtered_episode`)."""
    m = metrics(log, cfg)
    qp = log.controller_us
    return json_safe(
        {
            **m,
            "return": log.meta["return"],
            "collisions": int(log.meta["end"] == "collision"),
            "mean_qp_us": float(np.mean(qp)) if qp.size else 0.0,
            "max_qp_us": float(np.max(qp)) if qp.size else 0.0,
        }
    )
