"""What every domain shares: the Physics, the Task and the factory of each scenario.

Domain = robot, task = scenario (`sea_mujoco.world.scenarios`). A domain module calls
`make_suite(robot_name)` once; that registers one factory per scenario, so the
domains differ in one word.
"""

from __future__ import annotations

import collections
import math

import numpy as np
from dm_control import mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_control.suite import base
from dm_control.utils import containers
from dm_env import specs

from sea_mujoco.config import CONTACT_DISTANCE, Config
from sea_mujoco.experiments.metrics import GOAL_TOLERANCE  # the episode ends there as a success
from sea_mujoco.robots.base import ResolvedRobot, resolve_robot
from sea_mujoco.robots.description import RobotDescription
from sea_mujoco.world.scenarios import N_HUMANS, SCENARIOS
from sea_mujoco.world.scene import (
    ContactMonitor,
    MocapHumans,
    RangeBearingSensors,
    build_world,
    decimation_for,
)


class Physics(mujoco.Physics):
    """Physics with accessors named after what they mean."""

    def robot_xy(self) -> np.ndarray:
        """Robot position [x, y] (m), world frame, from its `base_pos` sensor."""
        return self.named.data.sensordata["base_pos"][:2].copy()

    def human_xy(self) -> np.ndarray:
        """(K, 2) human positions from the mocap bodies (ground truth, for evaluation)."""
        return self.data.mocap_pos[:, :2].copy()

    def human_distances(self) -> np.ndarray:
        """(K,) true robot-human distances (m)."""
        return np.linalg.norm(self.human_xy() - self.robot_xy(), axis=1)


def get_model_and_assets(
    robot, n_humans: int, cfg: Config | None = None
) -> tuple[Physics, RobotDescription]:
    """The compiled world of `robot` (a name, class or MJCF path) with `n_humans` humans,
    as a Physics, and the robot's description (root body named)."""
    model, desc = build_world(robot, n_humans, cfg)
    return Physics.from_model(wrapper.MjModel(model)), desc


class HriTask(base.Task):
    """Reach the goal among humans.

    Action: the robot class's u (unicycle and diff_drive [v_dot, theta_dot]),
    bounded by the robot's own limits. Observations (fixed shapes, new arrays
    each step): `robot_state` (the class's x_R, unicycle [x, y, v, theta]);
    `goal_relative` (goal in the robot frame);
    `human_range_bearing` (K, 2) noisy (d_rel, theta_rel), zero where unseen;
    `human_visible` (K,) 1/0; `collision` (1,) 1 once the robot touched a human.
    Reward: progress toward the goal in the step (m). A collision ends the
    episode (discount 0); reaching the goal ends it with discount 1.
    """

    def __init__(self, robot, scenario: str, cfg: Config | None = None, random=None):
        if scenario not in SCENARIOS:
            raise ValueError(f"unknown task {scenario!r}; valid tasks are {sorted(SCENARIOS)}")
        self.cfg = cfg or Config()
        resolved = resolve_robot(robot)
        self.robot_cls = resolved.cls
        self.description = resolved.description  # its root is named once the world is built
        self.scenario_name = scenario
        self.n_humans = N_HUMANS[scenario]
        self.robot = None  # the adapter, bound to the physics at the first episode
        super().__init__(random=random)

    def _bind(self, physics: Physics) -> None:
        model = physics.model.ptr
        if self.robot is None or self.robot.model is not model:
            self.robot = self.robot_cls(model, self.description, self.cfg)
            self.sensors = RangeBearingSensors(model, self.n_humans, self.cfg)
            self.contacts = ContactMonitor(model, self.n_humans, self.description.root)
            self.mocap = MocapHumans(model, self.n_humans)

    def initialize_episode(self, physics: Physics) -> None:
        """Draw the scenario from `self.random` and place robot and humans."""
        self._bind(physics)
        self.scenario = SCENARIOS[self.scenario_name](self.random)
        self.human_goals = self.scenario.human_goals
        data = physics.data.ptr
        self.robot.set_pose(data, *self.scenario.start)
        xy = self.scenario.start[:2]
        self.mocap.write(data, np.array([h.state(0.0, xy) for h in self.scenario.humans]))
        physics.forward()
        self.goal_distance = self._distance_to_goal(physics)
        self._progress = 0.0
        self._collided = False

    def _distance_to_goal(self, physics: Physics) -> float:
        return float(np.linalg.norm(self.scenario.goal - physics.robot_xy()))

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        """The robot's u within its bounds (unicycle: [v_dot (m/s^2), theta_dot (rad/s)])."""
        self._bind(physics)
        r = self.robot
        name = "u_v_dot_theta_dot" if r.kind in ("unicycle", "diff_drive") else f"u_{r.kind}"
        return specs.BoundedArray((r.n_u,), np.float64, r.u_min, r.u_max, name=name)

    def observation_spec(self, physics: Physics) -> collections.OrderedDict:
        """Shapes of the observations (see the class docstring)."""
        k = self.n_humans
        spec = collections.OrderedDict()
        self._bind(physics)
        spec["robot_state"] = specs.Array((self.robot.n_x,), np.float64, name="robot_state")
        spec["goal_relative"] = specs.Array((2,), np.float64, name="goal_relative")
        spec["human_range_bearing"] = specs.Array((k, 2), np.float64, name="human_range_bearing")
        spec["human_visible"] = specs.Array((k,), np.float64, name="human_visible")
        spec["collision"] = specs.Array((1,), np.float64, name="collision")
        return spec

    def before_step(self, action, physics: Physics) -> None:
        """Move the humans to the current time and turn u into ctrl."""
        u = np.asarray(action, dtype=float)
        n = self.robot.n_u
        if u.shape != (n,) or not np.all(np.isfinite(u)):
            raise ValueError(f"action must be {n} finite numbers (the robot's u), got {action!r}")
        u = np.clip(u, self.robot.u_min, self.robot.u_max)
        data = physics.data.ptr
        x_r = self.robot.state(data)
        t = float(data.time)
        self.mocap.write(data, np.array([h.state(t, x_r[:2]) for h in self.scenario.humans]))
        self.robot.apply(data, x_r, u, self.cfg.ts)

    def after_step(self, physics: Physics) -> None:
        """Progress and collisions (MuJoCo contacts, or bodies overlapping)."""
        distance = self._distance_to_goal(physics)
        self._progress = self.goal_distance - distance
        self.goal_distance = distance
        touching = self.contacts.touching(physics.data.ptr).any()
        overlap = physics.human_distances().min() < CONTACT_DISTANCE
        self._collided = self._collided or bool(touching or overlap)

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        """The robot's own state and its noisy measurements (see the class docstring)."""
        data = physics.data.ptr
        x_r = self.robot.state(data)
        yaw = self.robot.pose(x_r)[2]
        c, s = math.cos(yaw), math.sin(yaw)
        dg = self.scenario.goal - x_r[:2]
        readings = self.sensors.measure(data, self.random)
        rb = np.zeros((self.n_humans, 2))
        seen = np.zeros(self.n_humans)
        for j, r in enumerate(readings):
            if r is not None:
                rb[j], seen[j] = r, 1.0
        obs = collections.OrderedDict()
        obs["robot_state"] = x_r
        obs["goal_relative"] = np.array([c * dg[0] + s * dg[1], -s * dg[0] + c * dg[1]])
        obs["human_range_bearing"] = rb
        obs["human_visible"] = seen
        obs["collision"] = np.array([float(self._collided)])
        return obs

    def get_reward(self, physics: Physics) -> float:
        """Progress toward the goal during the last step (m)."""
        return float(self._progress)

    def get_termination(self, physics: Physics):
        """0.0 (failure) on collision, 1.0 (success) at the goal, else None."""
        if self._collided:
            return 0.0
        if self.goal_distance < GOAL_TOLERANCE:
            return 1.0
        return None


def make_environment(
    robot: str,
    scenario: str,
    time_limit: float | None = None,
    random=None,
    environment_kwargs: dict | None = None,
    cfg: Config | None = None,
) -> control.Environment:
    """A control.Environment of `scenario` for `robot`; control period cfg.ts, and
    physics steps per control step from the model's own timestep."""
    resolved = robot if isinstance(robot, ResolvedRobot) else resolve_robot(robot)
    task = HriTask(resolved, scenario, cfg, random=random)
    physics, task.description = get_model_and_assets(resolved, task.n_humans, task.cfg)
    decimation = decimation_for(physics.model.ptr, task.cfg.ts, task.description.name)
    physics.model.opt.timestep = task.cfg.ts / decimation
    if time_limit is None:
        time_limit = SCENARIOS[scenario](np.random.RandomState(0)).time_limit
    kwargs = dict(environment_kwargs or {})
    kwargs.setdefault("n_sub_steps", decimation)
    return control.Environment(physics, task, time_limit=time_limit, **kwargs)


def make_suite(robot) -> containers.TaggedTasks:
    """The suite of one domain: a factory per scenario, tagged like dm_control."""
    suite = containers.TaggedTasks()
    for name in SCENARIOS:
        tags = ("benchmarking",) if name != "random" else ("hard",)

        def factory(time_limit=None, random=None, environment_kwargs=None, cfg=None, _name=name):
            return make_environment(robot, _name, time_limit, random, environment_kwargs, cfg)

        factory.__name__ = name
        factory.__doc__ = f"{SCENARIOS[name].__doc__} ({robot})"
        suite.add(*tags)(factory)
    return suite
