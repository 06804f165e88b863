"""`SafetyFilter`: SSA or SEA wrapped around any policy of a suite environment.

The agent's action is the reference u_ref; the filter runs the controller on
the environment's own sensed observations (robot state, noisy range-bearing
per human, visibility mask) and steps the environment with the safe u.
"""

from __future__ import annotations

import math
import time
from typing import Any

import dm_env
import numpy as np

from sea_mujoco.config import ALGORITHMS, Config
from sea_mujoco.control.baseline import robot_baseline
from sea_mujoco.control.controller import UNFILTERED, SafetyController
from sea_mujoco.control.qp import INFEASIBLE
from sea_mujoco.errors import ConfigError
from sea_mujoco.experiments.metrics import GOAL_TOLERANCE, collision_events, feasibility, json_safe
from sea_mujoco.world.sensing import HumanStateRebuilder, rebuild_states


class SafetyFilter(dm_env.Environment):
    """Wraps a `sea_mujoco.suite` environment.

    Args:
        env: an environment from `sea_mujoco.suite.load`.
        filter: "sea", "ssa", or "none" (a pass-through, to measure the filter's effect).
        cfg: the controller's config (defaults to the task's).

    After each step, `diagnostics` holds: `margin` (K,) (m for the approach
    index, m^2/s for the paper's), `phi` (K,) per human, `active` (K,) bool,
    `qp_status`, `feasible` (bool: the QP was a projection; True when no row is
    active), `qp_fallback` (the QP's certificate failed and an exact method
    answered), `violation` (largest row violation of u), `slack` (min_j S_j -
    L_j u; negative means violated), `intervention` (|u - clip(u_ref)|),
    `distance` (closest true distance, m), `controller_us`, `u_ref`, `u`, and the
    prediction of each human `x_pred` (K, 4) and `X_pred` (K, 4, 4) (for overlays).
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
        self._ctrl = SafetyController(self.cfg, task.n_humans, self.filter, task.human_goals)
        self._rebuild = [
            HumanStateRebuilder(self.cfg.ts, self.cfg.velocity_smoothing)
            for _ in range(task.n_humans)
        ]
        self._obs = ts.observation
        self.diagnostics = {}
        return ts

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
        t0 = time.perf_counter()
        step = self._ctrl.step(x_r, self.env.task.robot, measured, np.asarray(action, float))
        controller_us = (time.perf_counter() - t0) * 1e6
        ts = self.env.step(step.u)
        self._obs = None if ts.last() else ts.observation
        rows = step.safe_set
        k = self.env.task.n_humans
        self.diagnostics = {
            "margin": rows.margin if rows else np.full(k, np.nan),
            "phi": rows.phi if rows else np.full(k, np.nan),
            "active": rows.active if rows else np.zeros(k, bool),
            "qp_status": step.status,
            "feasible": step.status != INFEASIBLE,
            "qp_fallback": step.fallback,
            "violation": step.violation,
            "intervention": step.intervention,
            "slack": float(np.min(rows.S - rows.L @ step.u)) if rows else float("inf"),
            "distance": float(self.env.physics.human_distances().min()),
            "controller_us": controller_us if step.status != UNFILTERED else 0.0,
            "u_ref": step.u_ref,
            "u": step.u,
            "x_pred": step.x_pred,
            "X_pred": step.X_pred,
        }
        return ts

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


def run_filtered_episode(
    domain: str,
    task: str,
    filter: str,  # noqa: A002
    policy: str,
    seed: int,
    cfg: Config | None = None,
) -> dict[str, float | int | bool | None]:
    """One episode of `sea_mujoco.suite` with the filter; returns its summary.

    Keys: return, collisions (1 if the episode ended in a collision; it ends
    there), the keys of `sea_mujoco.experiments.metrics` (active_steps, feasible_fraction,
    collision_events, at_fault_collision_events, reached_goal, time_to_goal in s
    or None, min_distance in m), mean_intervention, mean_qp_us, max_qp_us, steps.
    """
    from sea_mujoco import suite

    if policy not in ("goal", "random"):
        raise ConfigError(f"policy must be 'goal' or 'random', got {policy!r}")
    env = SafetyFilter(suite.load(domain, task, task_kwargs={"random": seed, "cfg": cfg}), filter)
    cfg = env.cfg
    rng = np.random.default_rng(seed)
    ts = env.reset()
    total, closest, qp, active, feasible, fix = 0.0, np.inf, [], [], [], []
    obs = ts.observation
    while not ts.last():
        x_r = obs["robot_state"]
        robot = env.task.robot
        if policy == "goal":
            action = goal_policy(obs, cfg, robot)
        else:
            action = random_policy(rng, cfg, robot)
        ts = env.step(action)
        d = env.diagnostics
        total += ts.reward or 0.0
        closest = min(closest, d["distance"])
        qp.append(d["controller_us"])
        active.append(bool(d["active"].any()))
        feasible.append(d["feasible"])
        fix.append(d["intervention"])
        obs = ts.observation
    collided = bool(obs["collision"][0])
    physics = env.physics
    touching = np.zeros((1, env.task.n_humans), dtype=bool)
    if collided:  # the episode ends at the first contact: one event, judged at its step
        distances = physics.human_distances()
        touching[0] = distances <= distances.min() + 1e-9
    humans = physics.human_xy()[None]
    events, at_fault = collision_events(touching, x_r[None], humans)
    active_steps, feasible_fraction = feasibility(np.array(active), np.array(feasible))
    reached = not collided and env.task.goal_distance < GOAL_TOLERANCE
    return json_safe(
        {
            "return": total,
            "collisions": int(collided),
            "active_steps": active_steps,
            "feasible_fraction": feasible_fraction,
            "collision_events": events,
            "at_fault_collision_events": at_fault,
            "reached_goal": bool(reached),
            "time_to_goal": len(qp) * cfg.ts if reached else None,
            "min_distance": float(closest),
            "mean_intervention": float(np.mean(fix)) if fix else 0.0,
            "mean_qp_us": float(np.mean(qp)) if qp else 0.0,
            "max_qp_us": float(np.max(qp)) if qp else 0.0,
            "steps": len(qp),
        }
    )
