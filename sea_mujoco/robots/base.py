"""Robot adapters: what the controller and the world need of a robot model.

Each robot gives its planar state x_R = [x, y, v, theta] read from its MuJoCo
sensors, its control-affine dynamics f, g (2), its bounds (from the config),
and `apply(data, x_r, u)`, which turns u = [v_dot, theta_dot] into ctrl. Both
robots here are kinematically the paper's unicycle (42), so they share f and
g; the controller code is the same for both.

A robot model must provide a site `sensor_site` at its reference point with the
sensors `base_pos` (framepos), `base_heading` (framexaxis) and `base_vel`
(velocimeter) on it. New robots register with `register_robot`.
"""

from __future__ import annotations

import abc
import math
from pathlib import Path
from typing import ClassVar

import mujoco
import numpy as np

from sea_mujoco.errors import ConfigError, ModelError
from sea_mujoco.robots.dynamics import unicycle_f, unicycle_g, unicycle_reference

_PACKAGE = Path(__file__).resolve().parent.parent
MODELS_DIR = _PACKAGE / "models"
if not MODELS_DIR.is_dir():  # running from a source checkout without installing
    MODELS_DIR = _PACKAGE.parent / "models"

ROBOT_SENSORS = ("base_pos", "base_heading", "base_vel")


def _sensor_adr(model: mujoco.MjModel, name: str) -> int:
    try:
        return int(model.sensor_adr[model.sensor(name).id])
    except KeyError:
        raise ModelError(f"the model has no sensor named {name!r}") from None


class Robot(abc.ABC):
    """A robot in a compiled model. Subclasses set `name`, `xml` and implement `apply`."""

    name: ClassVar[str]
    xml: ClassVar[Path]
    #: Physics steps per control step by default (1 = control every physics step).
    default_decimation: ClassVar[int] = 1

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self._pos, self._heading, self._vel = (_sensor_adr(model, n) for n in ROBOT_SENSORS)
        self._theta: float | None = None

    def reset(self) -> None:
        """Forget the heading history (the heading is unwrapped across steps)."""
        self._theta = None

    def state(self, data: mujoco.MjData) -> np.ndarray:
        """x_R = [x, y, v, theta] (m, m, m/s, rad) from the sensors; theta is unwrapped."""
        s = data.sensordata
        raw = math.atan2(s[self._heading + 1], s[self._heading])
        if self._theta is None:
            theta = raw
        else:
            theta = self._theta + math.remainder(raw - self._theta, 2.0 * math.pi)
        self._theta = theta
        return np.array([s[self._pos], s[self._pos + 1], s[self._vel], theta])

    @staticmethod
    def f(x: np.ndarray) -> np.ndarray:
        """Drift of (42)."""
        return unicycle_f(x)

    @staticmethod
    def g(x: np.ndarray) -> np.ndarray:
        """Input matrix of (42)."""
        return unicycle_g(x)

    reference = staticmethod(unicycle_reference)

    @abc.abstractmethod
    def set_pose(self, data: mujoco.MjData, x: float, y: float, theta: float) -> None:
        """Place the robot at rest at (x, y) with heading theta."""

    @abc.abstractmethod
    def apply(self, data: mujoco.MjData, x_r: np.ndarray, u: np.ndarray, ts: float) -> None:
        """Write ctrl for u = [v_dot, theta_dot] held over one control period ts."""


def _joint_qpos(model: mujoco.MjModel, name: str) -> int:
    try:
        return int(model.jnt_qposadr[model.joint(name).id])
    except KeyError:
        raise ModelError(f"the model has no joint named {name!r}") from None


def _actuator(model: mujoco.MjModel, name: str) -> int:
    try:
        return int(model.actuator(name).id)
    except KeyError:
        raise ModelError(f"the model has no actuator named {name!r}") from None


class Unicycle(Robot):
    """The paper's vehicle: planar joints and stiff velocity servos (models/unicycle)."""

    name = "unicycle"
    xml = MODELS_DIR / "unicycle" / "unicycle.xml"

    def __init__(self, model: mujoco.MjModel) -> None:
        super().__init__(model)
        self._q = [_joint_qpos(model, n) for n in ("slide_x", "slide_y", "yaw")]
        self._forward, self._lateral, self._turn = (
            _actuator(model, n) for n in ("forward", "lateral", "turn")
        )

    def set_pose(self, data: mujoco.MjData, x: float, y: float, theta: float) -> None:
        data.qpos[self._q] = (x, y, theta)
        data.qvel[:] = 0.0
        self.reset()

    def apply(self, data: mujoco.MjData, x_r: np.ndarray, u: np.ndarray, ts: float) -> None:
        data.ctrl[self._forward] = x_r[2] + u[0] * ts  # speed target after one period
        data.ctrl[self._lateral] = 0.0  # no side slip
        data.ctrl[self._turn] = u[1]


class DiffDrive(Robot):
    """Two velocity-servoed wheels and a caster on floor contacts (models/diff_drive).

    Wheel radius r and half track b/2 are read from the model. The speed target
    v + v_dot T_s and the yaw rate theta_dot map to wheel speeds
    (v -+ theta_dot b/2) / r.
    """

    name = "diff_drive"
    xml = MODELS_DIR / "diff_drive" / "diff_drive.xml"
    default_decimation = 25  # 4 ms physics for the contacts, 0.1 s control

    def __init__(self, model: mujoco.MjModel) -> None:
        super().__init__(model)
        self._left, self._right = _actuator(model, "left_wheel"), _actuator(model, "right_wheel")
        self._root = _joint_qpos(model, "root")
        try:
            wheel = model.geom("left_wheel_collision")
            left, right = model.body("left_wheel"), model.body("right_wheel")
        except KeyError:
            raise ModelError(
                "diff_drive needs bodies left_wheel, right_wheel and their geoms"
            ) from None
        self.radius = float(model.geom_size[wheel.id][0])
        self.half_track = 0.5 * float(abs(model.body_pos[left.id][1] - model.body_pos[right.id][1]))
        self._z0 = float(model.body_pos[model.body("base").id][2])

    def set_pose(self, data: mujoco.MjData, x: float, y: float, theta: float) -> None:
        q = self._root
        data.qpos[q : q + 7] = (x, y, self._z0, math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2))
        data.qvel[:] = 0.0
        self.reset()

    def apply(self, data: mujoco.MjData, x_r: np.ndarray, u: np.ndarray, ts: float) -> None:
        v = x_r[2] + u[0] * ts
        spin = u[1] * self.half_track
        data.ctrl[self._left] = (v - spin) / self.radius
        data.ctrl[self._right] = (v + spin) / self.radius


ROBOTS: dict[str, type[Robot]] = {"unicycle": Unicycle, "diff_drive": DiffDrive}


def register_robot(cls: type[Robot]) -> type[Robot]:
    """Make a Robot subclass available by its `name` (usable as a class decorator)."""
    if not (isinstance(cls, type) and issubclass(cls, Robot)):
        raise ConfigError(f"{cls!r} is not a Robot subclass")
    ROBOTS[cls.name] = cls
    return cls


def robot_class(name: str | type[Robot]) -> type[Robot]:
    """The Robot class for a registered name (or the class itself)."""
    if isinstance(name, type) and issubclass(name, Robot):
        return name
    try:
        return ROBOTS[name]
    except KeyError:
        raise ConfigError(f"unknown robot {name!r}; valid robots are {sorted(ROBOTS)}") from None
