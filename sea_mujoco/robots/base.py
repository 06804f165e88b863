"""Robot adapters: what the controller and the world need of a robot model.

A robot is an MJCF plus a short description (`sea_mujoco.robots.description`).
Its kinematic class gives the planar state x_R read from sensors the world adds
(`ROBOT_SENSORS` on the site `sensor_site` at the reference point), the
control-affine dynamics f, g (2), the input bounds, the extra QP rows of its own
limits, and `apply(data, x_r, u, ts)`, called once per control step, which turns
u into ctrl (the servo gains live in the MJCF). Four classes:

- unicycle: x = [x, y, v, theta], u = [v_dot, theta_dot] (42); actuators
  `forward` (velocity along the heading), `turn` (yaw rate), optional `lateral`.
- diff_drive: the same x, u and f, g; actuators `left`, `right` (wheel velocity
  servos); wheel radius and track are read from the wheel bodies.
- holonomic: x = [x, y, vx, vy, psi], u = [ax, ay, psi_dot] in the world frame;
  actuators `vx`, `vy` (world-frame velocity servos) and `yaw` (yaw rate), or
  `x`, `y`, `yaw` position servos, or `wheels`: omni wheels' velocity servos.
- bicycle: x = [x, y, v, theta, delta] at the rear axle, u = [v_dot, delta_dot];
  actuators `drive` (driven wheel velocity servos) and `steer` (steering position
  servos). Its rows keep |delta| <= steer_max, which is the turn-rate limit
  |theta_dot| <= |v| tan(steer_max) / L, and, with lateral_accel_max, the lateral
  acceleration v^2 tan|delta| / L under it; the box bounds the steering rate.

Speed limits belong to each robot (description [limits], else the config's).
Robots are found by `resolve_robot`: a registered name, an entry point of the
group `sea_mujoco.robots`, `module:Class`, or a path to an MJCF.
"""

from __future__ import annotations

import abc
import importlib
import math
import warnings
from importlib import metadata
from pathlib import Path
from typing import ClassVar, NamedTuple

import mujoco
import numpy as np

from sea_mujoco.config import Config
from sea_mujoco.errors import ConfigError, ModelError
from sea_mujoco.robots.description import (
    HORIZONTAL_AXIS,
    LATERAL_AXIS,
    RobotDescription,
    axis_in_root,
    describe,
    in_subtree,
    names_a_wheel,
    roller_joints,
    spec_wheels,
)
from sea_mujoco.robots.dynamics import (
    bicycle_f,
    bicycle_g,
    bicycle_lateral_limits,
    bicycle_reference,
    holonomic_f,
    holonomic_g,
    holonomic_reference,
    unicycle_f,
    unicycle_g,
    unicycle_reference,
)

_PACKAGE = Path(__file__).resolve().parent.parent
MODELS_DIR = _PACKAGE / "models"
if not MODELS_DIR.is_dir():  # running from a source checkout without installing
    MODELS_DIR = _PACKAGE.parent / "models"

#: The sensors the world adds on `sensor_site` (name, type): position, heading
#: (the site's x axis), velocity in the site frame, and in the world frame.
ROBOT_SENSORS = (
    ("base_pos", mujoco.mjtSensor.mjSENS_FRAMEPOS),
    ("base_heading", mujoco.mjtSensor.mjSENS_FRAMEXAXIS),
    ("base_vel", mujoco.mjtSensor.mjSENS_VELOCIMETER),
    ("base_linvel", mujoco.mjtSensor.mjSENS_FRAMELINVEL),
)
#: The entry-point group third-party packages register robots in.
ENTRY_POINT_GROUP = "sea_mujoco.robots"


def _sensor_adr(model: mujoco.MjModel, name: str) -> int:
    try:
        return int(model.sensor_adr[model.sensor(name).id])
    except KeyError:
        raise ModelError(f"the model has no sensor named {name!r}") from None


def _actuator(model: mujoco.MjModel, name: str, robot: str) -> int:
    try:
        return int(model.actuator(name).id)
    except KeyError:
        names = sorted(model.actuator(i).name for i in range(model.nu))
        raise ModelError(
            f"robot {robot!r} has no actuator named {name!r} for its drive; its actuators are "
            f"{names} (name them in the [drive] table of its description)"
        ) from None


def _require_servo(model: mujoco.MjModel, actuator: int, robot: str) -> None:
    """Raises ModelError when a drive actuator has no bias term: a force actuator (a
    `<motor>`, or a `<general>` without bias), whose ctrl is a force or torque. Every
    class writes speed or position targets to its drive (the actuator loop lives in
    the MJCF), so a torque motor there would be driven with speeds silently."""
    if model.actuator_biastype[actuator] != mujoco.mjtBias.mjBIAS_NONE:
        return
    name = model.actuator(actuator).name
    raise ModelError(
        f"robot {robot!r}: its drive actuator {name!r} is a force actuator (a <motor>, or "
        "a <general> without bias: its ctrl is a force or torque), but the controller "
        "writes speed or position targets to its drive; add a servo on the same joint "
        "or tendon (<velocity kv=...> or <position kp=...>, e.g. in an overlay MJCF that "
        "includes the model, as README 'Bring your own robot' does for Stretch) and "
        "name it in the [drive] table of the robot's description"
    )


def _joint_qpos(model: mujoco.MjModel, name: str) -> int:
    try:
        return int(model.jnt_qposadr[model.joint(name).id])
    except KeyError:
        raise ModelError(f"the model has no joint named {name!r}") from None


class Robot(abc.ABC):
    """A robot in a compiled model; subclasses are the kinematic classes.

    Args:
        model: the compiled world (`world.scene.build_model`).
        description: the robot's description (default: the class's `xml`, described).
        cfg: the config whose a_max, omega_max, v_max apply where the description
            names no limit of its own.
    """

    name: ClassVar[str] = ""
    xml: ClassVar[Path | None] = None
    kind: ClassVar[str]
    n_x: ClassVar[int] = 4
    n_u: ClassVar[int] = 2
    #: Names of the entries of x and u (for reports).
    state_names: ClassVar[tuple[str, ...]] = ("x", "y", "v", "theta")
    input_names: tuple[str, ...] = ("v_dot", "theta_dot")
    #: Per input: whether `apply` integrates it onto a state over the period (v_dot
    #: onto the speed target v + v_dot T_s), or uses it as it is (a yaw-rate servo);
    #: the loop holds the integrated ones at the rate of the period (tasks/hri.py).
    integrated_inputs: ClassVar[tuple[bool, ...]] = (True, False)
    #: The wheelbase L (m) of a robot whose state x = [x, y, v, theta, delta] holds its
    #: path's curvature tan(delta) / L (the bicycle), for `Config.approach_arc`; 0: none.
    arc_wheelbase: float = 0.0
    #: Drive roles: required, then optional.
    roles: ClassVar[tuple[str, ...]] = ()
    optional_roles: ClassVar[tuple[str, ...]] = ()

    def __init__(
        self,
        model: mujoco.MjModel,
        description: RobotDescription | None = None,
        cfg: Config | None = None,
    ) -> None:
        self.model = model
        self.description = description or describe_class(type(self))
        cfg = cfg or Config()
        self.ts = float(cfg.ts)  # the control period T_s (s)
        limits = self.description.limits
        self.v_max = float(limits.get("v_max", cfg.v_max))
        self.a_max = float(limits.get("a_max", cfg.a_max))
        self.omega_max = float(limits.get("omega_max", cfg.omega_max))
        self._cfg_q = cfg.Q
        self._pos, self._heading, self._vel, self._linvel = (
            _sensor_adr(model, n) for n, _ in ROBOT_SENSORS
        )
        self._theta: float | None = None
        drive = self.description.drive
        who = self.description.name
        self.actuators: dict[str, int | list[int]] = {}
        for role in (*self.roles, *self.optional_roles):
            names = drive.get(role, role)
            if role in self.optional_roles and role not in drive and not _has_actuator(model, role):
                continue
            if isinstance(names, list):
                self.actuators[role] = [_actuator(model, n, who) for n in names]
            else:
                self.actuators[role] = _actuator(model, names, who)
            for a in _as_list(self.actuators[role]):
                _require_servo(model, a, who)

    # --- state ---------------------------------------------------------------
    def reset(self) -> None:
        """Forget the heading history (the heading is unwrapped across steps)."""
        self._theta = None

    def _yaw(self, data: mujoco.MjData) -> float:
        s = data.sensordata
        raw = math.atan2(s[self._heading + 1], s[self._heading])
        theta = (
            raw
            if self._theta is None
            else self._theta + math.remainder(raw - self._theta, 2 * math.pi)
        )
        self._theta = theta
        return theta

    def state(self, data: mujoco.MjData) -> np.ndarray:
        """x_R = [x, y, v, theta] (m, m, m/s, rad) from the sensors; theta is unwrapped."""
        s = data.sensordata
        return np.array([s[self._pos], s[self._pos + 1], s[self._vel], self._yaw(data)])

    @staticmethod
    def pose(x: np.ndarray) -> np.ndarray:
        """[x, y, yaw] of the sensor frame for state x (what sensing needs)."""
        return np.array([x[0], x[1], x[3]])

    # --- dynamics and limits --------------------------------------------------
    @staticmethod
    def f(x: np.ndarray) -> np.ndarray:
        """Drift of (42)."""
        return unicycle_f(x)

    @staticmethod
    def g(x: np.ndarray) -> np.ndarray:
        """Input matrix of (42)."""
        return unicycle_g(x)

    reference = staticmethod(unicycle_reference)

    @property
    def u_min(self) -> np.ndarray:
        """Lower bound of u = [v_dot, theta_dot]."""
        return -np.array([self.a_max, self.omega_max])

    @property
    def u_max(self) -> np.ndarray:
        """Upper bound of u."""
        return np.array([self.a_max, self.omega_max])

    @property
    def weight(self) -> np.ndarray:
        """Q of the QP (16): the config's."""
        return self._cfg_q

    #: Rows of `limit_rows`.
    n_limit_rows: ClassVar[int] = 2

    def limit_rows(self, x: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
        """The robot's own state-dependent rows L u <= S: |v + v_dot ts| <= v_max.

        Every class's rows bound one input each (L is constant, rows +-e_i); x may be
        one state (S: (r,)) or N states (S: (N, r)).
        """
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:  # one state: the controller's step, in floats
            v = float(x[2])
            S = np.array([(self.v_max - v) / ts, (self.v_max + v) / ts])  # noqa: N806
        else:
            v = x[..., 2]
            S = np.stack([(self.v_max - v) / ts, (self.v_max + v) / ts], axis=-1)  # noqa: N806
        return _SPEED_ROWS, S

    def limit_box(self, x: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
        """The input box met with `limit_rows`, per state: (lo, hi), each (N, n_u)."""
        L, S = self.limit_rows(np.atleast_2d(x), ts)  # noqa: N806
        shape = (S.shape[0], L.shape[1])
        lo = np.broadcast_to(self.u_min, shape).copy()
        hi = np.broadcast_to(self.u_max, shape).copy()
        for j in range(L.shape[0]):
            i = int(np.argmax(L[j] != 0.0))  # the one input row j bounds
            c = float(L[j, i])
            if c > 0:
                np.minimum(hi[:, i], S[:, j] / c, out=hi[:, i])
            else:
                np.maximum(lo[:, i], S[:, j] / c, out=lo[:, i])
        return lo, hi

    def planar_states(
        self, speed: np.ndarray, heading: np.ndarray, rng: np.random.Generator | None = None
    ) -> np.ndarray:
        """(N, n_x) states at the origin moving at `speed` along `heading` (m/s, rad).

        The states' other entries (a holonomic base's yaw, a car's steering angle)
        are drawn from `rng` over their range, or set to rest values (yaw = heading,
        straight wheels) when rng is None. The unicycle draws nothing.
        """
        x = np.zeros((np.size(speed), 4))
        x[:, 2], x[:, 3] = speed, heading
        return x

    # --- MuJoCo --------------------------------------------------------------
    @classmethod
    def extra_sensors(cls, spec: mujoco.MjSpec, description: RobotDescription) -> list:
        """Sensors beyond ROBOT_SENSORS the world adds: (name, type, objtype, objname)."""
        return []

    def set_pose(self, data: mujoco.MjData, x: float, y: float, theta: float) -> None:
        """Place the robot at rest with its reference point at (x, y) and heading theta.

        The rest of the robot (an arm, a torso, their servos' ctrl) stands as the model's
        `home` keyframe (else its first one) has it, when it has one; the base's own
        keyframe pose is replaced (menagerie's are for their own floors).
        """
        model = self.model
        key = home_key(model)
        if key is not None:
            data.qpos[:] = model.key_qpos[key]
            data.ctrl[:] = model.key_ctrl[key]
        root = model.body(self.description.root).id
        off = np.array(self.description.reference[:2])
        c, s = math.cos(theta), math.sin(theta)
        bx, by = x - (c * off[0] - s * off[1]), y - (s * off[0] + c * off[1])
        adr, n = int(model.body_jntadr[root]), int(model.body_jntnum[root])
        joints = range(adr, adr + n) if adr >= 0 else range(0)
        types = [int(model.jnt_type[j]) for j in joints]
        if types and types[0] == mujoco.mjtJoint.mjJNT_FREE:
            q = int(model.jnt_qposadr[adr])
            z = float(model.body_pos[root][2])
            data.qpos[q : q + 7] = (bx, by, z, math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2))
        else:
            for j in joints:
                q, axis = int(model.jnt_qposadr[j]), model.jnt_axis[j]
                if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
                    data.qpos[q] = bx if abs(axis[0]) > 0.5 else by
                elif model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE and abs(axis[2]) > 0.5:
                    data.qpos[q] = theta
        data.qvel[:] = 0.0
        self.reset()

    @abc.abstractmethod
    def apply(self, data: mujoco.MjData, x_r: np.ndarray, u: np.ndarray, ts: float) -> None:
        """Write ctrl for u held over one control period ts (called once per control step)."""


#: L of the speed rows |v + v_dot ts| <= v_max (read-only: shared by every call).
_SPEED_ROWS = np.array([[1.0, 0.0], [-1.0, 0.0]])
_SPEED_ROWS.flags.writeable = False


def home_key(model: mujoco.MjModel) -> int | None:
    """The keyframe a robot starts from: `home`, else the first, else None."""
    if not model.nkey:
        return None
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    return key if key >= 0 else 0


def _has_actuator(model: mujoco.MjModel, name: str) -> bool:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name) >= 0


class Unicycle(Robot):
    """The paper's vehicle: velocity servos on the forward speed and the yaw rate.

    The shipped model (models/unicycle) has planar joints and a `lateral` servo
    that holds the side slip at zero; a menagerie base with `forward` / `turn`
    actuators (Stretch's tendons) is driven the same way.
    """

    name = "unicycle"
    xml = MODELS_DIR / "unicycle" / "unicycle.xml"
    kind = "unicycle"
    roles = ("forward", "turn")
    optional_roles = ("lateral",)

    def apply(self, data: mujoco.MjData, x_r: np.ndarray, u: np.ndarray, ts: float) -> None:
        a = self.actuators
        data.ctrl[a["forward"]] = x_r[2] + u[0] * ts  # speed target after one period
        if "lateral" in a:
            data.ctrl[a["lateral"]] = 0.0  # no side slip
        data.ctrl[a["turn"]] = u[1]


def _wheel(
    model: mujoco.MjModel, actuator: int, data: mujoco.MjData | None = None
) -> tuple[int, float]:
    """(body, radius) of the wheel an actuator drives: its joint's body, and the largest
    radial extent about the joint's axis of the collision geoms on it and on the bodies
    below it (an omni wheel's rollers), at qpos0 (`_wheel_radius`; `data` after
    mj_kinematics at qpos0, else computed here)."""
    if model.actuator_trntype[actuator] != mujoco.mjtTrn.mjTRN_JOINT:
        raise ModelError(
            f"actuator {model.actuator(actuator).name!r} drives no joint: a wheel actuator "
            "must act on the wheel's hinge"
        )
    joint = int(model.actuator_trnid[actuator][0])
    body = int(model.jnt_bodyid[joint])
    if data is None:
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
    sizes = [
        _wheel_radius(model, data, g, joint)
        for g in range(model.ngeom)
        if in_subtree(model, int(model.geom_bodyid[g]), body)
        and model.geom_contype[g] | model.geom_conaffinity[g]
    ]
    if not sizes:
        raise ModelError(f"the wheel body {model.body(body).name!r} has no collision geom")
    return body, max(sizes)


def _wheel_radius(model: mujoco.MjModel, data: mujoco.MjData, geom: int, joint: int) -> float:
    """A collision geom's radial extent (m) about its joint's axis (data after
    mj_kinematics): a mesh's farthest vertex from the axis (its size[0] is a half
    extent, e.g. its width), else its centre's distance from the axis plus size[0] (a
    wheel's own cylinder or sphere: its radius; a roller: its centre's circle plus its
    radius)."""
    axis, anchor = data.xaxis[joint], data.xanchor[joint]
    if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = int(model.geom_dataid[geom])
        adr, n = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
        rot = data.geom_xmat[geom].reshape(3, 3)
        points = model.mesh_vert[adr : adr + n] @ rot.T + data.geom_xpos[geom]
        extra = 0.0
    else:
        points, extra = data.geom_xpos[geom][None, :], float(model.geom_size[geom][0])
    rel = points - anchor
    return float(np.max(np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1))) + extra


def _is_wheel(model: mujoco.MjModel, actuator: int) -> bool:
    """An actuator on a hinge that `names_a_wheel` (the compiled model's `spec_wheels`)."""
    if model.actuator_trntype[actuator] != mujoco.mjtTrn.mjTRN_JOINT:
        return False
    joint = int(model.actuator_trnid[actuator][0])
    if model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_HINGE:
        return False
    return names_a_wheel(model.actuator(actuator).name, model.joint(joint).name)


def wheel_actuators(model: mujoco.MjModel) -> list[str]:
    """Names of the actuators on wheel hinges (`_is_wheel`), in model order."""
    return [model.actuator(a).name for a in range(model.nu) if _is_wheel(model, a)]


class DiffDrive(Robot):
    """Two velocity-servoed wheels (and casters) on floor contacts (models/diff_drive).

    Wheel radius r (a primitive's size, a mesh's farthest vertex from the axis, or
    the description's [limits] wheel_radius), half track b/2 (the wheels' lateral
    distance in the root body's frame at qpos0), each wheel's sense (its axis along
    +-y of the root body) and its actuator's gear are read from the model. The speed
    target v + v_dot T_s and the yaw rate theta_dot map to wheel speeds
    (v -+ theta_dot b/2) / r. Without a [drive] table the wheels are `left_wheel` and
    `right_wheel`, else the actuators on wheel hinges (`wheel_actuators`), left those
    at +y: one per side, or several (a skid-steered base, each side driven alike; b/2
    from the sides' mean lateral positions). Without v_max / omega_max of its own,
    the wheel actuators' ctrlrange caps them: v_max <= r w_max, omega_max <= r w_max
    / (b/2).

    A skid-steered base turns by scrubbing its wheels sideways, which velocity servos
    (a P loop, torque kv (target - spin)) pay for with a spin error: menagerie's
    Clearpath Jackal (four wheels, kv 1) turns at 0.03 rad/s for the kinematic
    differential of 1 rad/s, at 0.32 / 0.92 / 2.1 rad/s for that of 2 / 4 / 8: a
    dead band, then a gain. With `turn = "identified"` (the default, "auto", for a
    base with several wheels per side) the adapter measures that map once, at
    construction, in a scratch copy of the world (`identify_turn`: the turn at rest
    for the differentials 0.5, 1, 2 and 4 omega_max, each held 1.5 s), fits
    theta_dot = G (c - D) for c > D, and asks c = theta_dot / G + D s(theta_dot),
    s the sign ramped over |theta_dot| < TURN_RAMP; omega_max is capped at what the
    wheels' top differential then reaches. "kinematic": c = theta_dot.

    The speed v of the state is the chassis' (the velocimeter on the reference point),
    or with `speed = "wheels"` in the description the wheels' odometry,
    r (omega_l + omega_r) / 2 from a `jointvel` on each wheel's hinge. The chassis'
    is the default: on TIAGo (menagerie) the crossing was 0.93-0.95 feasible on
    odometry against 1.000. A chassis that balances on its axle rocks, and its
    velocimeter with it: models/diff_drive did until its battery moved behind the
    axle (the speed target then realised 0.20-0.27 T_s of the commanded v_dot in one
    period; now 0.99 T_s).
    """

    name = "diff_drive"
    xml = MODELS_DIR / "diff_drive" / "diff_drive.xml"
    kind = "diff_drive"
    roles = ("left", "right")

    def __init__(self, model, description=None, cfg=None) -> None:
        desc = description or describe_class(type(self))
        if not desc.drive:
            desc = _with_drive(desc, _wheel_drive(model, desc))
        super().__init__(model, desc, cfg)
        #: The wheel actuators of each side: one, or several (a skid-steered base).
        self.wheels = {side: _as_list(self.actuators[side]) for side in ("left", "right")}
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        root = model.body(desc.root).id if desc.root else int(model.body_rootid[1])
        # per wheel actuator (id): its sense (+1 when positive spin drives forward), gear
        self.radius, self.gear, self.sense, lateral = 0.0, {}, {}, {}
        for side in ("left", "right"):
            for act in self.wheels[side]:
                body, r = _wheel(model, act, data)
                self.radius = float(desc.limits.get("wheel_radius", max(self.radius, r)))
                joint = int(model.actuator_trnid[act][0])
                axis = axis_in_root(model, data, root, joint)
                if abs(axis[1]) < LATERAL_AXIS:
                    raise ModelError(
                        f"robot {desc.name!r}: the {side} wheel's joint "
                        f"{model.joint(joint).name!r} turns about {np.round(axis, 3).tolist()} "
                        "in the root body's frame; a wheel must turn about its lateral axis (+-y)"
                    )
                self.sense[act] = 1.0 if axis[1] > 0 else -1.0  # +y: positive spin drives forward
                self.gear[act] = float(model.actuator_gear[act][0])
                lateral[act] = _lateral(data, root, body)
        # b/2: half the distance between the sides' mean lateral positions
        self.half_track = 0.5 * abs(
            np.mean([lateral[a] for a in self.wheels["left"]])
            - np.mean([lateral[a] for a in self.wheels["right"]])
        )
        if self.half_track <= 0.0:
            raise ModelError(f"robot {desc.name!r}: its wheels have no track (same y)")
        wheels = [*self.wheels["left"], *self.wheels["right"]]
        # odometry: each wheel's jointvel sensor and its sense, in one order
        self._wheel_speed = np.array(
            [
                _sensor_adr(model, WHEEL_SPEED.format(actuator=model.actuator(a).name))
                for a in wheels
            ]
        )
        self._wheel_sense = np.array([self.sense[a] for a in wheels])
        if all(model.actuator_ctrllimited[a] for a in wheels):
            spin = min(
                float(np.max(np.abs(model.actuator_ctrlrange[a]))) / abs(self.gear[a])
                for a in wheels
            )  # the wheels' top joint speed (rad/s)
            if "v_max" not in desc.limits:
                self.v_max = min(self.v_max, spin * self.radius)
            if "omega_max" not in desc.limits:
                self.omega_max = min(self.omega_max, spin * self.radius / self.half_track)
        else:
            spin = math.inf
        skid = max(len(w) for w in self.wheels.values()) > 1
        #: (G, D): the identified turn map of a skid-steered base; None: kinematic.
        self.turn_map: tuple[float, float] | None = None
        if desc.turn == "identified" or (desc.turn == "auto" and skid):
            top = spin * self.radius / self.half_track  # the wheels' top differential
            self.turn_map = identify_turn(self, model, top)
            if self.turn_map is not None and "omega_max" not in desc.limits and top < math.inf:
                gain, dead = self.turn_map
                self.omega_max = min(self.omega_max, gain * (top - dead))

    @classmethod
    def extra_sensors(cls, spec: mujoco.MjSpec, description: RobotDescription) -> list:
        """A jointvel per wheel actuator, `WHEEL_SPEED` (rad/s): those the [drive] table
        names, else every actuator on a wheel hinge (`spec_wheels`; `_wheel_drive`
        picks its sides from them once the model is compiled)."""
        drive = description.drive
        if drive:
            wheels = [a for role in cls.roles for a in _as_list(drive.get(role, role))]
        else:
            wheels = spec_wheels(spec)
        return _joint_sensors(spec, description, wheels, WHEEL_SPEED, JOINTVEL)

    def state(self, data: mujoco.MjData) -> np.ndarray:
        """x_R = [x, y, v, theta]; v (m/s): the chassis' or the wheels' odometry (`speed`),
        r times the mean forward spin of the wheels."""
        if self.description.speed == "chassis":
            return super().state(data)
        s = data.sensordata
        spin = float(np.mean(self._wheel_sense * s[self._wheel_speed]))
        return np.array([s[self._pos], s[self._pos + 1], self.radius * spin, self._yaw(data)])

    def apply(self, data: mujoco.MjData, x_r: np.ndarray, u: np.ndarray, ts: float) -> None:
        v = x_r[2] + u[0] * ts
        turn = float(u[1])
        if self.turn_map is not None:
            gain, dead = self.turn_map
            turn = turn / gain + dead * _turn_sense(turn)
        self.drive(data, v, turn)

    def drive(self, data: mujoco.MjData, v: float, differential: float) -> None:
        """Write the wheel speeds (v -+ c b/2) / r for a forward speed v (m/s) and a
        kinematic differential c (rad/s), each wheel's sense and gear applied."""
        spin = differential * self.half_track
        for side, speed in (("left", v - spin), ("right", v + spin)):
            for a in self.wheels[side]:
                data.ctrl[a] = speed / self.radius * self.sense[a] * self.gear[a]


#: Yaw rate (rad/s) over which a skid-steered base's dead band D ramps in.
TURN_RAMP = 0.2
#: Turn maps this close to the kinematic one (|G - 1|, |D| / omega_max) are left out.
_KINEMATIC_TURN = 0.15


def _turn_sense(rate: float) -> float:
    """sign(rate), ramped linearly over |rate| < TURN_RAMP (0 at rest)."""
    return min(max(rate / TURN_RAMP, -1.0), 1.0)


def identify_turn(
    robot: DiffDrive, model: mujoco.MjModel, top: float
) -> tuple[float, float] | None:
    """The turn map (G, D) of a diff drive, theta_dot = G (c - D) for c > D (rad/s), c
    the kinematic wheel differential; None when it is within _KINEMATIC_TURN of G = 1,
    D = 0.

    Measured at rest in a scratch MjData, the robot 500 m from the model's origin (the
    humans' mocap bodies stand where the model puts them): the mean yaw rate over the
    last 0.5 s of each differential c in (0.5, 1, 2, 4) omega_max (at most 0.95 of
    `top`, the wheels' top differential), held 1.5 s; a line through the points that
    turn (> 0.05 c). Fewer than two, or a line that falls: a warning, and None.
    """
    data = mujoco.MjData(model)
    root = model.body(robot.description.root).id
    dt = float(model.opt.timestep)
    hold, tail = round(1.5 / dt), round(0.5 / dt)
    points, measured = [], []
    for c in sorted({min(k * robot.omega_max, 0.95 * top) for k in (0.5, 1.0, 2.0, 4.0)}):
        mujoco.mj_resetData(model, data)
        robot.set_pose(data, 500.0, 500.0, 0.0)
        robot.drive(data, 0.0, c)
        yaw = []
        for i in range(hold):
            mujoco.mj_step(model, data)
            if i >= hold - tail - 1:
                yaw.append(math.atan2(data.xmat[root][3], data.xmat[root][0]))
        turned = float(np.sum(np.remainder(np.diff(yaw) + math.pi, 2 * math.pi) - math.pi))
        rate = turned / (dt * (len(yaw) - 1))
        measured.append((c, rate))
        if rate > 0.05 * c:
            points.append((c, rate))
    robot.reset()
    gain = offset = 0.0
    if len(points) >= 2:
        c, rate = np.array(points).T
        gain, offset = np.polyfit(c, rate, 1)
    if gain <= 0.0:
        warnings.warn(
            f"robot {robot.description.name!r} (diff_drive): its wheels do not turn it at "
            "rest as they should; measured (differential, yaw rate) "
            f"{np.round(measured, 3).tolist()} rad/s; driven by the kinematic "
            'differential (set turn = "kinematic" to silence this)',
            stacklevel=3,
        )
        return None
    dead = -offset / gain
    if abs(gain - 1.0) < _KINEMATIC_TURN and abs(dead) < _KINEMATIC_TURN * robot.omega_max:
        return None
    return float(gain), float(max(dead, 0.0))


def _lateral(data: mujoco.MjData, root: int, body: int) -> float:
    """y (m) of `body` in the frame of body `root` (data after mj_kinematics)."""
    return float((data.xmat[root].reshape(3, 3).T @ (data.xpos[body] - data.xpos[root]))[1])


def _wheel_drive(model: mujoco.MjModel, desc: RobotDescription) -> dict[str, str | list[str]]:
    """{left, right}: `left_wheel` / `right_wheel` when the model has them, else its wheel
    actuators (`wheel_actuators`) by side: those at +y of the root body at qpos0 are
    the left ones (one per side, or several: a skid-steered base)."""
    if _has_actuator(model, "left_wheel") and _has_actuator(model, "right_wheel"):
        return {"left": "left_wheel", "right": "right_wheel"}
    wheels = wheel_actuators(model)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    root = model.body(desc.root).id if desc.root else None

    def lateral(name: str) -> float:
        body = _joint_body(model, model.actuator(name).id)
        return _lateral(data, root if root is not None else int(model.body_rootid[body]), body)

    left = [w for w in wheels if lateral(w) > 0.0]
    right = [w for w in wheels if lateral(w) < 0.0]
    if len(wheels) < 2 or len(left) != len(right) or len(left) + len(right) != len(wheels):
        raise ModelError(
            f"robot {desc.name!r} (diff_drive): cannot tell its wheels; found wheel "
            f"actuators {wheels} (expected as many at +y as at -y of the root body); "
            "name them in [drive] left = ..., right = ..."
        )
    if len(left) == 1:
        return {"left": left[0], "right": right[0]}
    return {"left": left, "right": right}


class Holonomic(Robot):
    """An omnidirectional base: world-frame planar joints, or omni wheels on contacts.

    Velocity servos `vx`, `vy`, `yaw` (the shipped model), or position servos named
    in the description as `x`, `y`, `yaw` (menagerie's Stanford TidyBot base): then
    each control step moves the targets one period on, by (v + a T_s) T_s and
    psi_dot T_s, from the last targets (from the joint positions, read from
    `jointpos` sensors, after a reset or when the joint lags by 0.2 or more).

    Or velocity servos on omni (or mecanum) wheels, `[drive] wheels = [...]` (inferred
    from three or more wheel actuators on horizontal, not all lateral, axes): the
    target velocity v + a T_s, turned into the body frame, and psi_dot map to wheel
    speeds through each wheel's geometry (`omni_wheel_map`). Without v_max / omega_max
    of their own, the wheels' ctrlrange caps them.
    """

    name = "holonomic"
    xml = MODELS_DIR / "holonomic" / "holonomic.xml"
    kind = "holonomic"
    n_x, n_u = 5, 3
    state_names = ("x", "y", "vx", "vy", "psi")
    input_names = ("ax", "ay", "psi_dot")
    roles = ("vx", "vy", "yaw")
    n_limit_rows = 4
    integrated_inputs = (True, True, False)  # position servos: all three (see __init__)

    def __init__(self, model, description=None, cfg=None) -> None:
        desc = description or describe_class(type(self))
        self.position_servos = _position_drive(desc)
        self.omni = "wheels" in desc.drive
        if self.position_servos:
            self.roles = ("x", "y", "yaw")
            self.integrated_inputs = (True, True, True)
        elif self.omni:
            self.roles = ("wheels",)
        super().__init__(model, desc, cfg)
        if self.omni:
            wheels = _as_list(self.actuators["wheels"])
            self.actuators["wheels"] = wheels
            #: d ctrl / d [vx, vy, psi_dot] (body frame, at the reference point), (n, 3).
            self.wheel_map = omni_wheel_map(model, self.description, wheels)
            if all(model.actuator_ctrllimited[a] for a in wheels):
                spin = np.array([np.max(np.abs(model.actuator_ctrlrange[a])) for a in wheels])
                W = np.abs(self.wheel_map)  # noqa: N806
                if "v_max" not in desc.limits:  # |vx|, |vy| <= v_max (world): |v| <= 2^0.5 v_max
                    planar = np.sqrt(2.0) * np.linalg.norm(W[:, :2], axis=1)
                    self.v_max = min(self.v_max, float(np.min(spin / planar)))
                if "omega_max" not in desc.limits and W[:, 2].max() > 0:
                    turn = spin[W[:, 2] > 0] / W[W[:, 2] > 0, 2]
                    self.omega_max = min(self.omega_max, float(turn.min()))
        self._period: tuple[np.ndarray, np.ndarray] | None = None  # (x(k), the targets' base)
        if self.position_servos:
            self._joint_pos = [_sensor_adr(model, f"drive_{r}_pos") for r in self.roles]
        self._samples: list[tuple[float, np.ndarray]] = []  # (t, [x, y]) over the last period

    def reset(self) -> None:
        super().reset()
        self._samples = []
        self._period = None

    @classmethod
    def extra_sensors(cls, spec: mujoco.MjSpec, description: RobotDescription) -> list:
        """With position servos: one `jointpos` per driven joint (`drive_{x,y,yaw}_pos`)."""
        if not _position_drive(description):
            return []
        out = []
        for role in ("x", "y", "yaw"):
            act = spec.actuator(description.drive.get(role, role))
            if act is None:
                raise ModelError(
                    f"robot {description.name!r} has no actuator named "
                    f"{description.drive.get(role, role)!r} for its drive"
                )
            out.append(
                (
                    f"drive_{role}_pos",
                    mujoco.mjtSensor.mjSENS_JOINTPOS,
                    mujoco.mjtObj.mjOBJ_JOINT,
                    act.target,
                )
            )
        return out

    def state(self, data: mujoco.MjData) -> np.ndarray:
        """x_R = [x, y, vx, vy, psi] (m, m/s world frame, rad unwrapped).

        With position servos the velocity is the mean over the last control period
        T_s (the displacement since the newest read at least T_s old, or since the
        first read after a reset), however often the state is read (the loop reads
        it every physics step): a stiff position servo reaches each target early
        and waits, so the velocity at any one instant is not the one it moves at.
        """
        s = data.sensordata
        p, w = self._pos, self._linvel
        xy = np.array([s[p], s[p + 1]])
        v = np.array([s[w], s[w + 1]])
        if self.position_servos:
            t = float(data.time)
            if not self._samples or self._samples[-1][0] != t:
                self._samples.append((t, xy))
                while len(self._samples) > 1 and self._samples[1][0] <= t - self.ts + 1e-9:
                    self._samples.pop(0)  # the first stays the newest read >= T_s old
            t0, p0 = self._samples[0]
            v = (xy - p0) / (t - t0) if t > t0 else np.zeros(2)  # at rest after set_pose
        return np.array([xy[0], xy[1], v[0], v[1], self._yaw(data)])

    @staticmethod
    def pose(x: np.ndarray) -> np.ndarray:
        return np.array([x[0], x[1], x[4]])

    f = staticmethod(holonomic_f)
    g = staticmethod(holonomic_g)
    reference = staticmethod(holonomic_reference)

    @property
    def u_min(self) -> np.ndarray:
        """[-a_max, -a_max, -omega_max]: each planar axis and the yaw rate."""
        return -self.u_max

    @property
    def u_max(self) -> np.ndarray:
        return np.array([self.a_max, self.a_max, self.omega_max])

    @property
    def weight(self) -> np.ndarray:
        """diag(q_a, q_a, q_w) from the config's Q: both planar axes weigh like v_dot."""
        q = self._cfg_q
        return np.diag([q[0, 0], q[0, 0], q[1, 1]])

    def limit_rows(self, x: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
        """|vx + ax ts| <= v_max and |vy + ay ts| <= v_max (four rows)."""
        L = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0]])  # noqa: N806
        x = np.asarray(x, dtype=float)
        vx, vy, m = x[..., 2], x[..., 3], self.v_max
        S = np.stack([(m - vx) / ts, (m + vx) / ts, (m - vy) / ts, (m + vy) / ts], axis=-1)
        return L, S

    def planar_states(self, speed, heading, rng=None) -> np.ndarray:
        """[0, 0, speed e_heading, psi]; psi uniform (rng) or = heading."""
        x = np.zeros((np.size(speed), 5))
        x[:, 2], x[:, 3] = speed * np.cos(heading), speed * np.sin(heading)
        x[:, 4] = heading if rng is None else rng.uniform(-np.pi, np.pi, np.size(speed))
        return x

    def apply(self, data: mujoco.MjData, x_r: np.ndarray, u: np.ndarray, ts: float) -> None:
        a = self.actuators
        vx, vy = x_r[2] + u[0] * ts, x_r[3] + u[1] * ts
        if self.position_servos:  # targets one period ahead of the last ones
            if self._period is None or not np.array_equal(self._period[0], x_r):
                base = np.empty(3)  # a new period: its base, kept for the period's calls
                for i, role in enumerate(self.roles):
                    q = data.sensordata[self._joint_pos[i]]
                    last = data.ctrl[a[role]]
                    # from the last target while the joint follows it (no wind-up when blocked)
                    base[i] = last if self._samples and abs(last - q) < 0.2 else q
                self._period = (np.array(x_r, dtype=float), base)
            for i, step in enumerate((vx * ts, vy * ts, u[2] * ts)):
                data.ctrl[a[self.roles[i]]] = self._period[1][i] + step
            return
        if self.omni:  # the target velocity in the body frame, to wheel speeds
            # the body turns under wheel speeds held for the period: at the mid-period
            # yaw, the period's mean world velocity is the target's (to first order)
            psi = x_r[4] + 0.5 * u[2] * ts
            c, s = math.cos(psi), math.sin(psi)
            data.ctrl[a["wheels"]] = self.wheel_map @ (c * vx + s * vy, c * vy - s * vx, u[2])
            return
        data.ctrl[a["vx"]] = vx
        data.ctrl[a["vy"]] = vy
        data.ctrl[a["yaw"]] = u[2]


def omni_wheel_map(model: mujoco.MjModel, desc: RobotDescription, wheels: list[int]) -> np.ndarray:
    """(n, 3): each omni wheel's ctrl per unit body-frame twist [vx, vy, psi_dot] of the
    reference point (m/s, rad/s), from the model at qpos0.

    A wheel of radius r on a horizontal axis a rolls along d = a x z; its free rollers
    let its contact slip across their own axis e (the lowest roller's, horizontal; d
    when it has no roller joints: an ideal omni wheel; 45 degrees off d on a mecanum
    wheel), so it rolls without slip along e when e . v_c = omega r e . d, v_c = v +
    psi_dot z x p its centre's velocity (p from the reference point). Times the
    actuator's gear.

    Raises:
        ModelError: a wheel's axis is not horizontal, its rollers do not let it roll,
            or the wheels cannot drive every planar direction and the yaw.
    """
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    body0 = _joint_body(model, wheels[0])
    root = model.body(desc.root).id if desc.root else int(model.body_rootid[body0])
    rot = data.xmat[root].reshape(3, 3)
    rows = []
    for act in wheels:
        _, radius = _wheel(model, act, data)
        radius = float(desc.limits.get("wheel_radius", radius))
        joint = int(model.actuator_trnid[act][0])
        axis = axis_in_root(model, data, root, joint)
        name = model.joint(joint).name
        if abs(axis[2]) > HORIZONTAL_AXIS:
            raise ModelError(
                f"robot {desc.name!r}: the omni wheel joint {name!r} turns about "
                f"{np.round(axis, 3).tolist()} in the root body's frame; a wheel must turn "
                "about a horizontal axis"
            )
        d = np.cross(axis, (0.0, 0.0, 1.0))
        d /= np.linalg.norm(d)
        rollers = roller_joints(model, joint)
        e = d
        if rollers:
            low = min(rollers, key=lambda j: data.xanchor[j][2])
            e = rot.T @ data.xaxis[low]
            e = np.array([e[0], e[1], 0.0]) / max(np.linalg.norm(e[:2]), 1e-12)
        if abs(e @ d) < 0.3:
            raise ModelError(
                f"robot {desc.name!r}: the rollers of the omni wheel {name!r} turn about "
                f"{np.round(e, 3).tolist()}, across its rolling direction "
                f"{np.round(d, 3).tolist()}: the wheel cannot roll"
            )
        p = rot.T @ (data.xanchor[joint] - data.xpos[root]) - np.asarray(desc.reference)
        row = np.array([e[0], e[1], e[1] * p[0] - e[0] * p[1]]) / (radius * (e @ d))
        rows.append(row * float(model.actuator_gear[act][0]))
    W = np.array(rows)  # noqa: N806
    if np.linalg.matrix_rank(W, tol=1e-6 * np.abs(W).max()) < 3:
        names = [model.actuator(a).name for a in wheels]
        raise ModelError(
            f"robot {desc.name!r}: its omni wheels {names} cannot drive it in every planar "
            "direction and yaw (their rolling directions and lever arms have rank < 3)"
        )
    return W


#: L of the car's rows (`Bicycle.limit_rows`): +-v_dot, +-delta_dot.
_BICYCLE_ROWS = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


class Bicycle(Robot):
    """A car-like robot (kinematic bicycle at the rear axle) on wheel contacts.

    Driven wheels (`drive`, velocity servos) and steering hinges (`steer`, position
    servos). The wheelbase L and the wheel radius come from the description's
    [limits] or from the model (the distance from the driven to the steered wheels).
    Limits: steer_max (rad) and steer_rate_max (rad/s), in [limits]; optional
    lateral_accel_max (m/s^2), the most lateral acceleration v^2 tan|delta| / L its
    rows let it carry (none by default).

    The bicycle's steering delta is a curvature kappa = tan(delta) / L, which every
    wheel is driven to share (Ackermann steering and an electronic differential): a
    wheel at (x_i, y_i) in the root body's frame (x from the driven axle, y to the
    left) is steered to atan(x_i kappa / (1 - kappa y_i)), and a driven one turns at
    v (1 - kappa y_i) / r. A wheel on the centre line (a single steered or driven
    wheel) gets the plain bicycle's delta and v / r. The state's delta is
    atan(L kappa), kappa the mean of tan(d_i) / (x_i + y_i tan(d_i)) over the steering
    angles d_i. Measured on models/car: steered in parallel with one speed for both
    rear wheels, the tyres scrub in a turn and MuJoCo's transition Jacobians through
    the contacts jump (d v / d v_dot 8.8, 7.7 and -5.3 T_s at three of five cruise
    states, the servos as shipped); with the wheels sharing one centre they are
    0.99-1.01 T_s (tests/test_robots_classes). The centre at full lock, L /
    tan(steer_max) from the driven axle's middle, must lie beyond every wheel.
    """

    name = "car"
    xml = MODELS_DIR / "car" / "car.xml"
    kind = "bicycle"
    n_x, n_u = 5, 2
    state_names = ("x", "y", "v", "theta", "delta")
    input_names = ("v_dot", "delta_dot")
    roles = ("drive", "steer")
    integrated_inputs = (True, True)  # speed target v + v_dot T_s, steering delta + delta_dot T_s
    n_limit_rows = 4

    def __init__(self, model, description=None, cfg=None) -> None:
        super().__init__(model, description, cfg)
        desc = self.description
        drive, steer = (_as_list(self.actuators[r]) for r in ("drive", "steer"))
        self.actuators["drive"], self.actuators["steer"] = drive, steer
        wheel, radius = _wheel(model, drive[0])
        self.radius = float(desc.limits.get("wheel_radius", radius))
        # each wheel's place (m) in the root body's frame at qpos0: x from the driven axle
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        root = model.body(desc.root).id if desc.root else int(model.body_rootid[wheel])
        steered = [_joint_body(model, a) for a in steer]
        self._drive_y = np.array([_lateral(data, root, _joint_body(model, a)) for a in drive])
        self._steer_x = np.array([_x_in_root(model, b) - _x_in_root(model, wheel) for b in steered])
        self._steer_y = np.array([_lateral(data, root, b) for b in steered])
        self.wheelbase = float(desc.limits.get("wheelbase", abs(self._steer_x[0])))
        if self.wheelbase <= 0.0:
            raise ModelError(f"robot {desc.name!r}: its wheelbase is 0 (name it in [limits])")
        self.arc_wheelbase = self.wheelbase
        missing = [k for k in ("steer_max", "steer_rate_max") if k not in desc.limits]
        if missing:
            raise ModelError(f"robot {desc.name!r} (bicycle) needs {missing} in its [limits]")
        self.steer_max = float(desc.limits["steer_max"])
        self.steer_rate_max = float(desc.limits["steer_rate_max"])
        widest = float(np.abs(np.r_[self._drive_y, self._steer_y]).max())
        lock = self.wheelbase / math.tan(min(max(self.steer_max, 1e-9), 1.5))  # turn radius
        if lock <= widest:
            raise ModelError(
                f"robot {desc.name!r}: at steer_max = {self.steer_max} rad it would turn "
                f"about a point {lock:.3f} m from its centre line, within its wheels "
                f"({widest:.3f} m); expected steer_max < "
                f"{math.atan(self.wheelbase / widest):.3f} rad"
            )
        self.lateral_accel_max = float(desc.limits.get("lateral_accel_max", math.inf))
        self._steer = [_sensor_adr(model, f"steer{i}_angle") for i in range(len(steer))]

    @classmethod
    def extra_sensors(cls, spec: mujoco.MjSpec, description: RobotDescription) -> list:
        """One jointpos per steering actuator's joint: `steer{i}_angle`."""
        steer = _as_list(description.drive.get("steer", "steer"))
        return _joint_sensors(spec, description, steer, "steer{i}_angle", JOINTPOS)

    def state(self, data: mujoco.MjData) -> np.ndarray:
        """x_R = [x, y, v, theta, delta]; delta (rad): the bicycle's steering of the mean
        curvature the steering angles turn the wheels about."""
        s = data.sensordata
        t = np.tan(s[self._steer])
        kappa = float(np.mean(t / (self._steer_x + self._steer_y * t)))
        delta = math.atan(self.wheelbase * kappa)
        return np.array([s[self._pos], s[self._pos + 1], s[self._vel], self._yaw(data), delta])

    def f(self, x: np.ndarray) -> np.ndarray:
        return bicycle_f(x, self.wheelbase)

    g = staticmethod(bicycle_g)

    def reference(self, x: np.ndarray, lookahead: float) -> tuple[np.ndarray, ...]:
        return bicycle_reference(x, lookahead, self.wheelbase)

    @property
    def u_min(self) -> np.ndarray:
        return -self.u_max

    @property
    def u_max(self) -> np.ndarray:
        """[a_max, steer_rate_max]."""
        return np.array([self.a_max, self.steer_rate_max])

    def limit_rows(self, x: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
        """Speed |v + v_dot ts| <= v_lim and steering |delta + delta_dot ts| <= delta_lim.

        Without lateral_accel_max, v_lim = v_max and delta_lim = steer_max: the second
        pair is the turn-rate limit |theta_dot| <= |v| tan(steer_max) / L. With it, both
        limits depend on the state (`bicycle_lateral_limits`), so that the lateral
        acceleration stays under it: the steering's authority over the reference
        point's acceleration is only l v / (L cos^2 delta) per rad/s, so a turn the car
        carries is drift its rows cannot take back within a period. A right side is
        never below minus the box's own bound: a state pushed past a limit (by the
        contacts) asks to come back at full rate, not for more than the box gives.
        """
        x = np.asarray(x, dtype=float)
        one = x.ndim == 1  # one state: the controller's step, in floats
        v, d = (float(x[2]), float(x[4])) if one else (x[..., 2], x[..., 4])
        m, s = self.v_max, self.steer_max
        if math.isfinite(self.lateral_accel_max):
            m, s = bicycle_lateral_limits(
                v, d, self.lateral_accel_max, self.wheelbase, m, s,
                self.a_max * ts, self.steer_rate_max * ts,
            )  # fmt: skip
        a, r = self.a_max, self.steer_rate_max
        S = [(m - v) / ts, (m + v) / ts, (s - d) / ts, (s + d) / ts]  # noqa: N806
        return _BICYCLE_ROWS, np.maximum(S if one else np.stack(S, axis=-1), (-a, -a, -r, -r))

    def planar_states(self, speed, heading, rng=None) -> np.ndarray:
        """[0, 0, speed, heading, delta]; delta uniform over the steering its rows
        allow at that speed (+-steer_max, or under the lateral limit: v^2 tan|delta|
        <= lateral_accel_max L) with rng, else 0."""
        x = np.zeros((np.size(speed), 5))
        x[:, 2], x[:, 3] = speed, heading
        if rng is not None:
            most = np.full(np.size(speed), self.steer_max)
            if math.isfinite(self.lateral_accel_max):
                most = bicycle_lateral_limits(
                    x[:, 2], 0.0, self.lateral_accel_max, self.wheelbase, self.v_max,
                    self.steer_max, 0.0, 0.0,
                )[1]  # fmt: skip
            x[:, 4] = most * rng.uniform(-1.0, 1.0, np.size(speed))
        return x

    def apply(self, data: mujoco.MjData, x_r: np.ndarray, u: np.ndarray, ts: float) -> None:
        a = self.actuators
        delta = float(np.clip(x_r[4] + u[1] * ts, -self.steer_max, self.steer_max))
        kappa = math.tan(delta) / self.wheelbase  # every wheel about one centre
        v = x_r[2] + u[0] * ts
        data.ctrl[a["drive"]] = v * (1.0 - kappa * self._drive_y) / self.radius
        data.ctrl[a["steer"]] = np.arctan(self._steer_x * kappa / (1.0 - kappa * self._steer_y))


class Generic(Robot):
    """A robot of no known class: a control-affine model of its reference point,
    identified from MuJoCo's own derivatives.

    State x = [x, y, vx, vy, psi] (the reference point, world frame), input u = the
    ctrl of the actuators the description lists (`[drive] actuators = [...]`, each
    with a ctrlrange). At construction the robot stands at its `home` keyframe (or
    qpos0) with psi = 0, and the one-period input Jacobian
    Gamma = d nu(k+1) / d u of its body-frame velocity nu = [v_forward, v_lateral,
    omega] is composed from `mujoco.mjd_transitionFD` over the physics steps of a
    control period. The model assumes that the actuators are servos that settle
    within a period (velocity targets) and act in the body frame:
    nu(k+1) = Gamma u, i.e. v_dot = (R(psi) Gamma_v u - v) / T_s and
    psi_dot = Gamma_omega u. The reference point is `lookahead` ahead along psi,
    so the yaw rate moves it sideways (as for the unicycle). The speed rows
    |v(k+1)| <= v_max per world axis are not axis-aligned: the certificate
    (`limit_box`) leaves them out.
    """

    name = "generic"
    kind = "generic"
    n_x = 5
    state_names = ("x", "y", "vx", "vy", "psi")
    integrated_inputs = ()  # ctrl = u: set per model in __init__
    n_limit_rows = 4

    def __init__(self, model, description=None, cfg=None) -> None:
        super().__init__(model, description, cfg)
        desc = self.description
        names = desc.drive.get("actuators")
        if not names:
            raise ModelError(
                f"robot {desc.name!r} (generic) needs [drive] actuators = [...], the "
                "actuators the controller commands"
            )
        self._act = [_actuator(model, n, desc.name) for n in _as_list(names)]
        for a in self._act:
            _require_servo(model, a, desc.name)
        self.n_u = len(self._act)
        self.input_names = tuple(model.actuator(a).name for a in self._act)
        self.integrated_inputs = (False,) * self.n_u  # ctrl = u, nothing integrated
        free = [
            n
            for n, a in zip(_as_list(names), self._act, strict=True)
            if not model.actuator_ctrllimited[a]
        ]
        if free:
            raise ModelError(f"robot {desc.name!r} (generic): actuators {free} need a ctrlrange")
        rng = model.actuator_ctrlrange[self._act]
        self._lo, self._hi = rng[:, 0].copy(), rng[:, 1].copy()
        self.gamma = self._identify()

    def _identify(self) -> np.ndarray:
        """Gamma (3, n_u) from mjd_transitionFD composed over one control period."""
        m = self.model
        d = mujoco.MjData(m)
        key = home_key(m)
        if key is not None:
            mujoco.mj_resetDataKeyframe(m, d, key)
        d.ctrl[self._act] = 0.0
        mujoco.mj_forward(m, d)
        n = 2 * m.nv + m.na
        steps = max(1, int(round(self.ts / m.opt.timestep)))
        A, B = np.zeros((n, n)), np.zeros((n, m.nu))  # noqa: N806
        B_tot = np.zeros((n, m.nu))  # noqa: N806
        for _ in range(steps):
            mujoco.mjd_transitionFD(m, d, 1e-6, True, A, B, None, None)
            B_tot = A @ B_tot + B  # noqa: N806
            mujoco.mj_step(m, d)
        H = np.zeros((3, 2 * m.nv))  # noqa: N806 - d nu / d (dq, dv), central differences
        q0, v0, eps = d.qpos.copy(), d.qvel.copy(), 1e-6
        scratch = mujoco.MjData(m)
        for i in range(2 * m.nv):
            out = []
            for sign in (1.0, -1.0):
                dq, dv = np.zeros(m.nv), np.zeros(m.nv)
                (dq if i < m.nv else dv)[i % m.nv] = sign * eps
                q = q0.copy()
                mujoco.mj_integratePos(m, q, dq, 1.0)
                scratch.qpos[:], scratch.qvel[:] = q, v0 + dv
                mujoco.mj_forward(m, scratch)
                out.append(self._body_velocity(scratch))
            H[:, i] = (out[0] - out[1]) / (2 * eps)
        return (H @ B_tot[: 2 * m.nv])[:, self._act]

    def _body_velocity(self, data: mujoco.MjData) -> np.ndarray:
        s = data.sensordata
        return np.array([s[self._vel], s[self._vel + 1], s[self._angvel + 2]])

    @classmethod
    def extra_sensors(cls, spec: mujoco.MjSpec, description: RobotDescription) -> list:
        """`base_angvel` (frameangvel of sensor_site, world frame): the yaw rate."""
        return [
            (
                "base_angvel",
                mujoco.mjtSensor.mjSENS_FRAMEANGVEL,
                mujoco.mjtObj.mjOBJ_SITE,
                "sensor_site",
            )
        ]

    @property
    def _angvel(self) -> int:
        return _sensor_adr(self.model, "base_angvel")

    def state(self, data: mujoco.MjData) -> np.ndarray:
        """x_R = [x, y, vx, vy, psi] (m, m/s world frame, rad unwrapped)."""
        s = data.sensordata
        p, w = self._pos, self._linvel
        return np.array([s[p], s[p + 1], s[w], s[w + 1], self._yaw(data)])

    @staticmethod
    def pose(x: np.ndarray) -> np.ndarray:
        return np.array([x[0], x[1], x[4]])

    def f(self, x: np.ndarray) -> np.ndarray:
        """[vx, vy, -vx / T_s, -vy / T_s, 0]: the servos settle within a period."""
        X = np.atleast_2d(np.asarray(x, dtype=float))  # noqa: N806
        out = np.zeros_like(X)
        out[:, :2] = X[:, 2:4]
        out[:, 2:4] = -X[:, 2:4] / self.ts
        return out[0] if np.ndim(x) == 1 else out

    def g(self, x: np.ndarray) -> np.ndarray:
        """(5, n_u) or (N, 5, n_u): rows R(psi) Gamma_v / T_s and Gamma_omega."""
        X = np.atleast_2d(np.asarray(x, dtype=float))  # noqa: N806
        c, s = np.cos(X[:, 4]), np.sin(X[:, 4])
        gv, gw = self.gamma[:2] / self.ts, self.gamma[2]
        out = np.zeros((X.shape[0], 5, self.n_u))
        out[:, 2] = c[:, None] * gv[0] - s[:, None] * gv[1]
        out[:, 3] = s[:, None] * gv[0] + c[:, None] * gv[1]
        out[:, 4] = gw
        return out[0] if np.ndim(x) == 1 else out

    def reference(self, x: np.ndarray, lookahead: float) -> tuple[np.ndarray, ...]:
        """p_ref = [x, y] + l e_psi, v_ref = J_p f = [vx, vy]; J_p (N, 2, 5), J_v (N, 2, 5)."""
        X = np.atleast_2d(np.asarray(x, dtype=float))  # noqa: N806
        N = X.shape[0]  # noqa: N806
        c, s = np.cos(X[:, 4]), np.sin(X[:, 4])
        J_p = np.zeros((N, 2, 5))  # noqa: N806
        J_p[:, 0, 0] = J_p[:, 1, 1] = 1.0
        J_p[:, :, 4] = lookahead * np.column_stack([-s, c])
        J_v = np.zeros((N, 2, 5))  # noqa: N806
        J_v[:, 0, 2] = J_v[:, 1, 3] = 1.0
        p = X[:, :2] + lookahead * np.column_stack([c, s])
        return p, X[:, 2:4].copy(), J_p, J_v

    @property
    def u_min(self) -> np.ndarray:
        """The actuators' ctrlrange."""
        return self._lo

    @property
    def u_max(self) -> np.ndarray:
        return self._hi

    @property
    def weight(self) -> np.ndarray:
        """Q = diag(1 / half range^2): every actuator weighs the same share of its range."""
        return np.diag(4.0 / (self._hi - self._lo) ** 2)

    def limit_rows(self, x: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
        """|vx(k+1)|, |vy(k+1)| <= v_max with v(k+1) = R(psi) Gamma_v u (four rows)."""
        psi = float(np.asarray(x)[4])
        c, s = np.cos(psi), np.sin(psi)
        gv = self.gamma[:2]
        rows = np.vstack([c * gv[0] - s * gv[1], s * gv[0] + c * gv[1]])
        L = np.vstack([rows[0], -rows[0], rows[1], -rows[1]])  # noqa: N806
        return L, np.full(4, self.v_max)

    def limit_box(self, x: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
        """The ctrl box alone (the speed rows are not axis-aligned; see the class)."""
        n = np.atleast_2d(x).shape[0]
        return np.tile(self._lo, (n, 1)), np.tile(self._hi, (n, 1))

    def planar_states(self, speed, heading, rng=None) -> np.ndarray:
        """[0, 0, speed e_heading, heading]: moving along its heading."""
        x = np.zeros((np.size(speed), 5))
        x[:, 2], x[:, 3], x[:, 4] = speed * np.cos(heading), speed * np.sin(heading), heading
        return x

    def apply(self, data: mujoco.MjData, x_r: np.ndarray, u: np.ndarray, ts: float) -> None:
        data.ctrl[self._act] = np.clip(u, self._lo, self._hi)


def _position_drive(desc: RobotDescription) -> bool:
    """The description drives a holonomic base by position servos (`x`, `y` roles)."""
    return {"x", "y"} <= set(desc.drive)


def _as_list(value) -> list:
    return list(value) if isinstance(value, (list, tuple)) else [value]


JOINTPOS, JOINTVEL = mujoco.mjtSensor.mjSENS_JOINTPOS, mujoco.mjtSensor.mjSENS_JOINTVEL
#: The jointvel sensor a diff drive's odometry reads, per hinge actuator.
WHEEL_SPEED = "wheel_speed_{actuator}"


def _joint_sensors(
    spec: mujoco.MjSpec, description: RobotDescription, actuators: list, name: str, kind
) -> list:
    """(name, kind, joint, the joint of actuator i) for each named actuator, the name
    formatted with i and the actuator's name (`{i}`, `{actuator}`).

    Raises:
        ModelError: an actuator is not in the model, or drives no joint.
    """
    out = []
    for i, act_name in enumerate(actuators):
        act = spec.actuator(act_name)
        if act is None:
            raise ModelError(
                f"robot {description.name!r} has no actuator named {act_name!r} for its drive"
            )
        if act.trntype != mujoco.mjtTrn.mjTRN_JOINT:
            raise ModelError(
                f"robot {description.name!r}: actuator {act_name!r} must drive a joint "
                f"(its wheel or steering hinge), not a {act.trntype.name}"
            )
        label = name.format(i=i, actuator=act_name)
        out.append((label, kind, mujoco.mjtObj.mjOBJ_JOINT, act.target))
    return out


def _joint_body(model: mujoco.MjModel, actuator: int) -> int:
    """The body of the joint an actuator drives."""
    return int(model.jnt_bodyid[int(model.actuator_trnid[actuator][0])])


def _x_in_root(model: mujoco.MjModel, body: int) -> float:
    """x (m) of a body in its root body's frame at qpos0, through the body tree."""
    x = 0.0
    while model.body_parentid[body] != 0:
        x += float(model.body_pos[body][0])
        body = int(model.body_parentid[body])
    return x


def _with_drive(desc: RobotDescription, drive: dict) -> RobotDescription:
    import dataclasses

    return dataclasses.replace(desc, drive=drive)


#: The class of each kind, for robots loaded from a path.
KIND_CLASSES: dict[str, type[Robot]] = {
    "unicycle": Unicycle,
    "diff_drive": DiffDrive,
    "holonomic": Holonomic,
    "bicycle": Bicycle,
    "generic": Generic,
}
ROBOTS: dict[str, type[Robot]] = {
    "unicycle": Unicycle,
    "diff_drive": DiffDrive,
    "holonomic": Holonomic,
    "car": Bicycle,
}


class ResolvedRobot(NamedTuple):
    """A robot class and its description."""

    cls: type[Robot]
    description: RobotDescription


def describe_class(cls: type[Robot]) -> RobotDescription:
    """The description of a Robot class's `xml`."""
    if cls.xml is None:
        raise ConfigError(f"robot class {cls.__name__} has no xml (give a model path instead)")
    return describe(cls.xml, cls.kind, cls.name)


def register_robot(cls: type[Robot]) -> type[Robot]:
    """Make a Robot subclass available by its `name` (usable as a class decorator)."""
    if not (isinstance(cls, type) and issubclass(cls, Robot)):
        raise ConfigError(f"{cls!r} is not a Robot subclass")
    ROBOTS[cls.name] = cls
    return cls


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def robot_class(name: str | type[Robot]) -> type[Robot]:
    """The Robot class for a registered name (or the class itself)."""
    return resolve_robot(name).cls


def resolve_robot(robot: str | Path | type[Robot] | ResolvedRobot) -> ResolvedRobot:
    """Find a robot: a Robot subclass, a registered name, an entry point of the group
    `sea_mujoco.robots` (a Robot subclass or a path to an MJCF), `module:Class`, or a
    path to an MJCF (`.xml`) with its description (`describe`).

    Raises:
        ConfigError: an unknown name, listing the valid ones.
        ModelError: the model or its description is broken.
    """
    if isinstance(robot, ResolvedRobot):
        return robot
    if isinstance(robot, type):
        if not issubclass(robot, Robot):
            raise ConfigError(f"{robot!r} is not a Robot subclass")
        return ResolvedRobot(robot, describe_class(robot))
    text = str(robot)
    if text in ROBOTS:
        return resolve_robot(ROBOTS[text])
    if text.endswith(".xml") or isinstance(robot, Path):
        desc = describe(text)
        return ResolvedRobot(KIND_CLASSES[desc.kind], desc)
    points = _entry_points()
    if text in points:
        target = points[text].load()
        if isinstance(target, (str, Path)):
            desc = describe(target, name=text)
            return ResolvedRobot(KIND_CLASSES[desc.kind], desc)
        return resolve_robot(target)
    if ":" in text:
        module, _, attr = text.partition(":")
        try:
            target = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise ConfigError(f"cannot import robot {text!r}: {exc}") from None
        return resolve_robot(target)
    valid = sorted({*ROBOTS, *points})
    raise ConfigError(
        f"unknown robot {text!r}; valid robots are {valid}, a path to an MJCF (.xml) "
        "or module:Class"
    )


def warn_noise(description: RobotDescription, noise: float) -> None:
    """Warn that a model declares no human sensor noise and the config's is used."""
    warnings.warn(
        f"robot {description.name!r} declares no human sensor noise (sensor_noise in its "
        f"description or custom numeric human_sensor_noise); using the config's "
        f"human_sensor_noise = {noise} m",
        stacklevel=3,
    )
