"""What every domain shares: the Physics, the Task and the factory of each scenario.

Domain = robot, task = scenario (`sea_mujoco.world.scenarios`). A domain module calls
`make_suite(robot_name)` once; that registers one factory per scenario, so the
domains differ in one word.

This environment is the project's one episode loop (with `experiments.filter.SafetyFilter`
and a policy around it). It is multi-rate: one environment step is one sensor period
T_s (`cfg.ts`: observation, belief); inside it, every physics step the task moves the
humans to the end of that physics step, asks `replan` (when set, the safety filter's QP
at the robot's current state) for u, and calls the robot's `apply` with one contract:
`apply(data, x_period, u_held, T_s)`, x_period the robot state at the start of the
period and u_held the control held over the period from there. An input the robot
integrates onto a state (`Robot.integrated_inputs`: v_dot onto v, the car's
delta_dot onto delta, the holonomic base's accelerations onto its velocity) is held
as the rate that reaches, at the period's end, what "the rate applied so far, then
the latest rate for the rest of the period" reaches (so an adapter's target
x(k) + u T_s means "the latest u from now on" at any rate); any other input (a yaw
rate) is the latest u's. With u held over the period, u_held is u. `apply` is a
function of its arguments: called again with the same ones it writes the same ctrl.
Contacts are checked after every physics step.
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
from sea_mujoco.robots.defaults import robot_config
from sea_mujoco.robots.description import RobotDescription
from sea_mujoco.world.scenarios import ALL_SCENARIOS, N_HUMANS, SCENARIOS, Scenario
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

    #: Set by the task: called around each physics step, (before, after)(physics).
    physics_step_hooks: tuple | None = None

    def step(self, nstep: int = 1) -> None:
        """nstep physics steps, each between the task's hooks (humans, u, contacts)."""
        if self.physics_step_hooks is None:
            super().step(nstep)
            return
        before, after = self.physics_step_hooks
        for _ in range(nstep):
            before(self)
            super().step(1)
            after(self)


def get_model_and_assets(
    robot, n_humans: int, cfg: Config | None = None
) -> tuple[Physics, RobotDescription]:
    """The compiled world of `robot` (a name, class or MJCF path) with `n_humans` humans,
    as a Physics, and the robot's description (root body named)."""
    model, desc = build_world(robot, n_humans, cfg)
    return Physics.from_model(wrapper.MjModel(model)), desc


class HriTask(base.Task):
    """Reach the goal among humans.

    Action: the robot class's u at the start of the sensor period (unicycle and
    diff_drive [v_dot, theta_dot]), bounded by the robot's own limits; `replan`,
    when set, gives u at each later physics step of the period from the robot's
    current state. Observations (fixed shapes, new arrays each step, sensed at
    T_s): `robot_state` (the class's x_R, unicycle [x, y, v, theta]);
    `goal_relative` (goal in the robot frame);
    `human_range_bearing` (K, 2) noisy (d_rel, theta_rel), zero where unseen;
    `human_visible` (K,) 1/0; `collision` (1,) 1 once the robot touched a human.
    Reward: progress toward the goal in the step (m). With `terminate`, a
    collision ends the episode (discount 0) and reaching the goal ends it with
    discount 1; without, only the time limit ends it.

    Args:
        robot: a registered robot name, a Robot subclass, an MJCF path, `module:Class`
            or a `ResolvedRobot` (`robots.base.resolve_robot`).
        scenario: a scenario name (`world.scenarios.ALL_SCENARIOS`) or a function
            random -> `Scenario` (an experiment's); then `n_humans` is required.
        n_humans: the number of humans (default: the named scenario's).

    After each step: `touching` (K,) bool, the humans touched during the period;
    `human_states` (K, 4) the true states written last; `period_min_distance` the
    smallest robot-human distance over the period's physics steps (m);
    `physics_steps` the physics steps taken in the episode.
    """

    def __init__(
        self,
        robot,
        scenario,
        cfg: Config | None = None,
        random=None,
        n_humans: int | None = None,
        terminate: bool = True,
    ):
        if isinstance(scenario, str):
            if scenario not in ALL_SCENARIOS:
                raise ValueError(
                    f"unknown task {scenario!r}; valid tasks are {sorted(ALL_SCENARIOS)}"
                )
            self.scenario_name, self._draw = scenario, ALL_SCENARIOS[scenario]
            n_humans = N_HUMANS.get(scenario, 1) if n_humans is None else n_humans
        else:
            if n_humans is None:
                raise ValueError("a scenario function needs n_humans")
            self.scenario_name, self._draw = getattr(scenario, "__name__", "custom"), scenario
        resolved = resolve_robot(robot)
        self.cfg = cfg or robot_config(resolved)  # the robot's defaults (robots.defaults)
        self.robot_cls = resolved.cls
        self.description = resolved.description  # its root is named once the world is built
        self.n_humans = int(n_humans)
        self.terminate = bool(terminate)
        self.robot = None  # the adapter, bound to the physics at the first episode
        #: The safety filter's QP at a later physics step of a period: (x_r, elapsed s
        #: since the sample) -> u (None: u held over T_s).
        self.replan = None
        super().__init__(random=random)
        # The sensor noise has its own stream, seeded like the scenario's: a seed gives
        # the same scenario and the same noise to every algorithm.
        if isinstance(random, (int, np.integer)) and not isinstance(random, bool):
            self.noise_random = np.random.default_rng(int(random))
        else:
            self.noise_random = np.random.default_rng(self.random.randint(2**31 - 1))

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
        scenario: Scenario = self._draw(self.random)
        if len(scenario.humans) != self.n_humans:
            raise ValueError(
                f"the scenario has {len(scenario.humans)} humans, the task {self.n_humans}"
            )
        self.scenario = scenario
        self.human_goals = scenario.human_goals
        data = physics.data.ptr
        self.robot.set_pose(data, *scenario.start)
        xy = np.asarray(scenario.start[:2], dtype=float)
        self.human_states = np.array([h.state(0.0, xy) for h in scenario.humans])
        self.mocap.write(data, self.human_states)
        physics.forward()
        physics.physics_step_hooks = (self._before_physics_step, self._after_physics_step)
        self.goal_distance = self._distance_to_goal(physics)
        self._progress = 0.0
        self._collided = False
        self.touching = np.zeros(self.n_humans, dtype=bool)
        self.period_min_distance = float(physics.human_distances().min())
        self.physics_steps = 0
        self._u = np.zeros(self.robot.n_u)
        self._integrated = np.asarray(self.robot.integrated_inputs, dtype=bool)
        self._x_period = self.robot.state(data)
        self._substep = 0
        self._rate_sum = np.zeros(self.robot.n_u)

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
        """Hold u = action from the start of the period; the hooks do the rest."""
        u = np.asarray(action, dtype=float)
        n = self.robot.n_u
        if u.shape != (n,) or not np.all(np.isfinite(u)):
            raise ValueError(f"action must be {n} finite numbers (the robot's u), got {action!r}")
        self._u = np.clip(u, self.robot.u_min, self.robot.u_max)
        self._x_period = self.robot.state(physics.data.ptr)
        self._substep = 0
        self._rate_sum = np.zeros(n)  # integral of each input over the period so far
        self.touching = np.zeros(self.n_humans, dtype=bool)
        self.period_min_distance = np.inf

    def _before_physics_step(self, physics: Physics) -> None:
        """Humans to the end of this physics step, u (replanned), then `apply` (module doc)."""
        data = physics.data.ptr
        x_r = self.robot.state(data)
        dt = float(physics.model.opt.timestep)
        if self._substep > 0 and self.replan is not None:
            u = self.replan(x_r, self._substep * dt)
            self._u = np.clip(u, self.robot.u_min, self.robot.u_max)
        t = float(data.time) + dt
        self.human_states = np.array([h.state(t, x_r[:2]) for h in self.scenario.humans])
        self.mocap.write(data, self.human_states)
        # Held over the period from x_period: each integrated input as applied so far,
        # then u from now on; the others as the latest u (module docstring).
        ts, elapsed = self.cfg.ts, self._substep * dt
        held = (self._rate_sum + self._u * max(ts - elapsed, 0.0)) / ts
        self.robot.apply(data, self._x_period, np.where(self._integrated, held, self._u), ts)
        self._rate_sum += self._u * dt
        self._substep += 1

    def _after_physics_step(self, physics: Physics) -> None:
        """Contacts (MuJoCo's, or bodies overlapping) and the closest distance."""
        d = physics.human_distances()
        self.touching |= self.contacts.touching(physics.data.ptr) | (d < CONTACT_DISTANCE)
        self.period_min_distance = min(self.period_min_distance, float(d.min()))
        self.physics_steps += 1

    def after_step(self, physics: Physics) -> None:
        """Progress and collisions of the period."""
        distance = self._distance_to_goal(physics)
        self._progress = self.goal_distance - distance
        self.goal_distance = distance
        self._collided = self._collided or bool(self.touching.any())

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        """The robot's own state and its noisy measurements (see the class docstring)."""
        data = physics.data.ptr
        x_r = self.robot.state(data)
        yaw = self.robot.pose(x_r)[2]
        c, s = math.cos(yaw), math.sin(yaw)
        dg = self.scenario.goal - x_r[:2]
        readings = self.sensors.measure(data, self.noise_random)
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
        """With `terminate`: 0.0 (failure) on collision, 1.0 (success) at the goal; else None."""
        if not self.terminate:
            return None
        if self._collided:
            return 0.0
        if self.goal_distance < GOAL_TOLERANCE:
            return 1.0
        return None


def make_environment(
    robot,
    scenario,
    time_limit: float | None = None,
    random=None,
    environment_kwargs: dict | None = None,
    cfg: Config | None = None,
    n_humans: int | None = None,
    terminate: bool = True,
) -> control.Environment:
    """A control.Environment of `scenario` (a name or a function, as `HriTask`) for
    `robot`; one environment step is the sensor period cfg.ts, of the physics steps
    the model's own timestep gives (`decimation_for`; the timestep is then set to
    T_s / decimation exactly). The episode lasts `time_limit` seconds (default: the
    scenario's), rounded to whole periods."""
    resolved = robot if isinstance(robot, ResolvedRobot) else resolve_robot(robot)
    task = HriTask(resolved, scenario, cfg, random=random, n_humans=n_humans, terminate=terminate)
    physics, task.description = get_model_and_assets(resolved, task.n_humans, task.cfg)
    decimation = decimation_for(physics.model.ptr, task.cfg.ts, task.description.name)
    physics.model.opt.timestep = task.cfg.ts / decimation
    if time_limit is None:
        time_limit = task._draw(np.random.RandomState(0)).time_limit
    steps = max(1, round(time_limit / task.cfg.ts))
    kwargs = dict(environment_kwargs or {})
    kwargs.setdefault("n_sub_steps", decimation)
    # (steps - 0.5) periods: dm_control ends at the first step count >= the limit / period.
    limit = (steps - 0.5) * task.cfg.ts
    return control.Environment(physics, task, time_limit=limit, **kwargs)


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
