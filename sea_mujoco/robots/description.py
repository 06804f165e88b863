"""A robot as data: its MJCF plus, at most, a few lines of description.

The description is TOML, either in a file beside the model (`<stem>.toml` next to
`<stem>.xml`) or in the MJCF itself as `<custom><text name="sea_robot" data="..."/>`.
Every key is optional where the model lets it be inferred::

    kind = "diff_drive"      # unicycle | diff_drive | holonomic | bicycle | generic
    root = "base"            # the robot's root body (default: the first body of the worldbody)
    reference = [0, 0, 0]    # the reference point (m) in the root body's frame
    sensor_noise = 0.01      # std (m) of each human's measured position (else the config's)
    collision_group = 3      # the geom group of the robot's collision geoms
    speed = "chassis"        # diff_drive: the state's v from the chassis, or "wheels" (odometry)
    turn = "auto"            # diff_drive: "kinematic", or "identified" (skid-steered: the default)

    [drive]                  # actuators by role (see each kind in `sea_mujoco.robots.base`)
    left = "left_wheel"      # holonomic on omni wheels: wheels = ["w1", "w2", "w3"]
    right = "right_wheel"

    [limits]                 # this robot's own limits (else the config's a_max, omega_max, v_max)
    v_max = 0.3              # m/s

A model without a description gets its kind from its actuator names and its wheels'
axes (`infer_kind`); one whose kind cannot be told but whose [drive] lists
`actuators` is "generic".
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from sea_mujoco.errors import ModelError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - python 3.10
    import tomli as tomllib

KINDS = ("unicycle", "diff_drive", "holonomic", "bicycle", "generic")
#: Keys of [limits], all > 0: speeds m/s, accelerations m/s^2, angles rad, rates rad/s, lengths m.
LIMITS = (
    "v_max", "a_max", "omega_max", "steer_max", "steer_rate_max", "lateral_accel_max", "wheelbase",
    "wheel_radius",
)  # fmt: skip
_KEYS = (
    "kind", "root", "reference", "sensor_noise", "collision_group", "speed", "turn", "drive",
    "limits", "name",
)  # fmt: skip
#: Where a diff drive's speed v comes from: the chassis' velocimeter, or the wheels' odometry.
SPEEDS = ("chassis", "wheels")
#: How a diff drive maps its yaw rate to wheel speeds: the kinematic differential, or
#: the turn map identified in its world ("auto": identified for a skid-steered base).
TURNS = ("auto", "kinematic", "identified")
#: Name of the MJCF custom text that may hold the description.
CUSTOM_TEXT = "sea_robot"


@dataclasses.dataclass(frozen=True)
class RobotDescription:
    """What the world and the robot adapter need to know beyond the MJCF.

    Attributes:
        name: the robot's name (default: the file's stem, or the model's name).
        xml: path of the robot's MJCF.
        kind: kinematic class, one of KINDS.
        root: root body name, or None for the first body of the worldbody.
        reference: reference point in the root body's frame (m).
        sensor_noise: std (m) of the human measurements, or None (the config's, with a warning).
        collision_group: geom group of the robot's collision geoms (menagerie: 3).
        speed: a diff drive's speed v of the state: "chassis" (a velocimeter on the
            reference point) or "wheels" (odometry, r (omega_l + omega_r) / 2).
        turn: how a diff drive maps its yaw rate to wheel speeds (TURNS; `DiffDrive`).
        drive: actuator (or joint) names by role.
        limits: this robot's limits (keys of LIMITS).
        source: where the description came from (for messages).
    """

    name: str
    xml: Path
    kind: str
    root: str | None = None
    reference: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sensor_noise: float | None = None
    collision_group: int = 3
    speed: str = "chassis"
    turn: str = "auto"
    drive: dict[str, Any] = dataclasses.field(default_factory=dict)
    limits: dict[str, float] = dataclasses.field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        where = f" ({self.source})" if self.source else ""
        if self.kind not in KINDS:
            raise ModelError(f"robot kind must be one of {KINDS}, got {self.kind!r}{where}")
        if self.speed not in SPEEDS:
            raise ModelError(f"speed must be one of {SPEEDS}, got {self.speed!r}{where}")
        if self.turn not in TURNS:
            raise ModelError(f"turn must be one of {TURNS}, got {self.turn!r}{where}")
        ref = tuple(float(v) for v in self.reference)
        if len(ref) != 3:
            raise ModelError(f"reference must be 3 numbers (m), got {self.reference!r}{where}")
        object.__setattr__(self, "reference", ref)
        if self.sensor_noise is not None and not float(self.sensor_noise) >= 0.0:
            raise ModelError(f"sensor_noise must be >= 0 m, got {self.sensor_noise!r}{where}")
        for key, value in self.limits.items():
            if key not in LIMITS:
                raise ModelError(f"unknown limit {key!r}{where}; valid limits are {LIMITS}")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise ModelError(f"limit {key} must be a number > 0, got {value!r}{where}")


def _parse(text: str, source: str) -> dict[str, Any]:
    try:
        values = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"the robot description {source} is not valid TOML: {exc}") from None
    unknown = sorted(set(values) - set(_KEYS))
    if unknown:
        raise ModelError(
            f"unknown key(s) {unknown} in the robot description {source}; valid keys are "
            f"{sorted(_KEYS)}"
        )
    return values


def read_spec(xml: Path, name: str | None = None) -> mujoco.MjSpec:
    """The robot's MJCF as an MjSpec (relative assets resolve from its own folder).

    Raises:
        ModelError: the file is missing or malformed (the message keeps MuJoCo's line).
    """
    if not xml.is_file():
        raise ModelError(f"model file {str(xml)!r} does not exist")
    try:
        return mujoco.MjSpec.from_file(str(xml))
    except ValueError as exc:
        raise ModelError(
            f"could not build the {name or xml.stem} world: could not read {xml}: {exc}"
        ) from None


def names_a_wheel(actuator: str, joint: str) -> bool:
    """Whether an actuator on a hinge drives a wheel: its or its joint's name says
    `wheel` (menagerie: TIAGo's `wheel_left_joint_vel`, Stretch 3's `left_wheel_vel`,
    the soccer kit's `wheel1_speed`)."""
    return "wheel" in f"{actuator} {joint}".lower()


def spec_wheels(spec: mujoco.MjSpec) -> list[str]:
    """Names of the actuators on wheel hinges (`names_a_wheel`) of a spec, in its order."""
    out = []
    for a in spec.actuators:
        if a.trntype != mujoco.mjtTrn.mjTRN_JOINT:
            continue
        joint = spec.joint(a.target)
        if joint is None or joint.type != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        if names_a_wheel(a.name, a.target):
            out.append(a.name)
    return out


def infer_kind(spec: mujoco.MjSpec) -> str | None:
    """The kind named by the actuators, or None.

    `forward` + `turn`: unicycle; `left_wheel` + `right_wheel`: diff_drive; `vx`, `vy`,
    `yaw`: holonomic; `steer` + `drive`: bicycle. Else by the wheel actuators
    (`spec_wheels`): two are a diff_drive, and so are more when they all turn about
    the lateral axis and have no rollers (a skid-steered base, as TIAGo Dual's four);
    three or more that all turn about horizontal axes, not all lateral or each with
    joints below it (free rollers: mecanum wheels), are omni wheels: a holonomic base
    driven by them (the soccer kit's); else a generic robot driven by them.
    """
    names = {a.name for a in spec.actuators}
    if {"vx", "vy", "yaw"} <= names:
        return "holonomic"
    if {"left_wheel", "right_wheel"} <= names:
        return "diff_drive"
    if {"forward", "turn"} <= names:
        return "unicycle"
    if any(n.startswith("steer") for n in names) and any(n.startswith("drive") for n in names):
        return "bicycle"
    wheels = spec_wheels(spec)
    if len(wheels) == 2:
        return "diff_drive"
    if len(wheels) >= 3:
        found = _wheel_axes(spec, wheels)
        if found is None:
            return "generic"  # the world's build reports the model's error with its line
        axes, rollers = found
        if not rollers and np.all(np.abs(axes[:, 1]) >= LATERAL_AXIS):
            return "diff_drive"  # a skid-steered base turns them all about its lateral axis
        if np.all(np.abs(axes[:, 2]) <= HORIZONTAL_AXIS):
            return "holonomic"  # omni wheels (mecanum: lateral axles, rollers at 45 degrees)
        return "generic"
    return None


#: |y| of a wheel's unit axis in the root body's frame from which it is lateral.
LATERAL_AXIS = 0.9
#: |z| of a wheel's unit axis up to which it is horizontal (a wheel that can roll).
HORIZONTAL_AXIS = 0.2


def axis_in_root(model: mujoco.MjModel, data: mujoco.MjData, root: int, joint: int) -> np.ndarray:
    """The unit axis of `joint` in the frame of body `root` (data after mj_kinematics)."""
    return data.xmat[root].reshape(3, 3).T @ data.xaxis[joint]


def in_subtree(model: mujoco.MjModel, body: int, top: int) -> bool:
    """Whether `body` is `top` or below it in the compiled model's body tree."""
    while body > top:
        body = int(model.body_parentid[body])
    return body == top


def roller_joints(model: mujoco.MjModel, joint: int) -> list[int]:
    """The hinges below a wheel's `joint` in the body tree: its free rollers (an omni or
    mecanum wheel's), or none (a plain wheel)."""
    wheel = int(model.jnt_bodyid[joint])
    return [
        j
        for j in range(model.njnt)
        if j != joint
        and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
        and in_subtree(model, int(model.jnt_bodyid[j]), wheel)
    ]


def _wheel_axes(spec: mujoco.MjSpec, wheels: list[str]) -> tuple[np.ndarray, bool] | None:
    """((n, 3), rollers): each wheel actuator's hinge axis in the frame of the first body
    of the worldbody at qpos0 (the spec compiled alone), and whether every wheel has
    free rollers (`roller_joints`); None if the spec does not compile."""
    try:
        model = spec.copy().compile()
    except ValueError:
        return None
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    root = int(model.body_rootid[1]) if model.nbody > 1 else 0
    joints = [int(model.actuator_trnid[model.actuator(n).id][0]) for n in wheels]
    rollers = all(roller_joints(model, j) for j in joints)
    return np.array([axis_in_root(model, data, root, j) for j in joints]), rollers


def require_root_joint(root: mujoco.MjsBody, who: str) -> None:
    """Raises ModelError, naming `who`, when the root body has no joint: its base is
    welded to the world (Google's robot in menagerie)."""
    if not root.joints:
        raise ModelError(
            f"{who}: its root body {root.name!r} has no joint, so its base is welded "
            "to the world and cannot drive; a mobile base needs a free joint or planar "
            "(slide x, slide y, hinge z) joints on its root body"
        )


def describe(xml: str | Path, kind: str | None = None, name: str | None = None) -> RobotDescription:
    """The description of the robot in `xml`: `<stem>.toml` beside it, else the MJCF's
    custom text `sea_robot`, else inferred (`infer_kind`).

    Args:
        kind: the kind to use when the description names none (a registered class's).
        name: the robot's name when the description names none.
    Raises:
        ModelError: the model or its description is missing, malformed, or names no kind.
    """
    xml = Path(xml).expanduser().resolve()
    spec = read_spec(xml, name)
    beside = xml.with_suffix(".toml")
    values: dict[str, Any] = {}
    source = f"inferred from {xml.name}"
    if beside.is_file():
        source = str(beside)
        values = _parse(beside.read_text(), source)
    else:
        texts = [t for t in spec.texts if t.name == CUSTOM_TEXT]
        if texts:
            source = f"<custom><text name={CUSTOM_TEXT!r}> of {xml}"
            values = _parse(texts[0].data, source)
    kind = values.pop("kind", None) or kind or infer_kind(spec)
    drive = values.get("drive", {})
    names = {a.name for a in spec.actuators}
    wheels = spec_wheels(spec) if not drive else []
    if len(wheels) >= 3 and kind == "generic":
        values["drive"] = {"actuators": wheels}  # the generic class drives them
    elif len(wheels) >= 3 and kind == "holonomic" and not {"vx", "vy", "yaw"} <= names:
        values["drive"] = {"wheels": wheels}  # omni wheels
    if kind is None and "actuators" in values.get("drive", {}):
        kind = "generic"  # no known class: a model identified from MuJoCo's derivatives
    if kind is None:
        root = spec.body(values["root"]) if values.get("root") else None
        if root is None and spec.worldbody.bodies:
            root = spec.worldbody.bodies[0]
        if root is not None:
            require_root_joint(root, xml.name)
        raise ModelError(
            f"cannot tell the kind of robot in {xml}: write {beside.name} beside it with "
            f"kind = one of {KINDS} and its [drive] actuators (generic: "
            "actuators = [...], the ones the controller commands)"
        )
    values.setdefault("name", name or xml.stem)
    if "sensor_noise" not in values:
        try:
            values["sensor_noise"] = float(spec.numeric("human_sensor_noise").data[0])
        except (AttributeError, TypeError, IndexError):
            pass
    return RobotDescription(xml=xml, kind=kind, source=source, **values)
