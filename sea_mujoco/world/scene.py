"""The MuJoCo world: a robot, K mocap humans and their range-bearing sensors.

The scene is assembled with `mujoco.MjSpec`: the arena is the root, the robot's
MJCF is read with `MjSpec.from_file` (so its relative assets resolve from its own
folder and errors keep its file and line) and attached, and its options (the
physics timestep among them) are kept. The world then adds what the controller
needs of any robot (`add_robot_parts`): the site `sensor_site` at the reference
point, the robot-state sensors (`robots.base.ROBOT_SENSORS` and the class's own),
a tracking camera `chase` when the model has none, one `framepos` sensor per
human (`human{j}_rel`, the human's torso site in the `sensor_site` frame) with the
robot's declared noise (else the config's `human_sensor_noise`, with a warning),
and contact between the humans and the robot's collision geoms, chosen by geom
group (`collision_group`, menagerie's 3), whatever their contype bits.

The control period is the config's T_s; the decimation (physics steps per
control step) comes from the model's own timestep.

The world is the only writer of mocap; the controller reads measurements only.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import warnings

import mujoco
import numpy as np

from sea_mujoco.config import Config
from sea_mujoco.errors import ConfigError, ModelError
from sea_mujoco.robots.base import (
    MODELS_DIR,
    ROBOT_SENSORS,
    ResolvedRobot,
    Robot,
    resolve_robot,
    warn_noise,
)
from sea_mujoco.robots.defaults import robot_config
from sea_mujoco.robots.description import RobotDescription, read_spec, require_root_joint
from sea_mujoco.world.sensing import noisy_range_bearing

ARENA_XML = MODELS_DIR / "arena.xml"
HUMAN_XML = MODELS_DIR / "human" / "human.xml"
#: The contact bit (contype and conaffinity) humans use: the world sets it in the
#: conaffinity of the robot's collision geoms, so humans touch the robot whatever
#: its own bits are (menagerie robots use bit 0, like the floor), and nothing else;
#: the robot's own contacts (self, floor) are left as its bits say.
HUMAN_BIT = 1 << 20


def _root_body(spec: mujoco.MjSpec, desc: RobotDescription) -> mujoco.MjsBody:
    bodies = [b.name for b in spec.worldbody.bodies]
    if desc.root is None:
        if not bodies:
            raise ModelError(f"the robot model {desc.xml} has no body in its worldbody")
        return spec.worldbody.bodies[0]
    body = spec.body(desc.root)
    if body is None:
        raise ModelError(
            f"root body {desc.root!r} not found in {desc.xml}; its top-level bodies are "
            f"{bodies} (set root in the robot's description)"
        )
    return body


def _subtree_geoms(body: mujoco.MjsBody) -> list:
    out = list(body.geoms)
    for child in body.bodies:
        out.extend(_subtree_geoms(child))
    return out


def add_robot_parts(
    spec: mujoco.MjSpec, robot: ResolvedRobot, cfg: Config
) -> tuple[RobotDescription, float]:
    """Add the reference site, the robot-state sensors and a camera to a robot's spec.

    Returns:
        (description with its root body named, human sensor noise in m). The
        robot's collision geoms get the humans' contact bit `HUMAN_BIT`.
    Raises:
        ModelError: no root body, or no collision geom on the robot.
    """
    desc = robot.description
    root = _root_body(spec, desc)
    desc = dataclasses.replace(desc, root=root.name)
    require_root_joint(root, f"robot {desc.name!r} ({desc.xml})")
    if spec.site("sensor_site") is None:
        root.add_site(name="sensor_site", pos=list(desc.reference))
    for name, kind in ROBOT_SENSORS:
        if spec.sensor(name) is None:
            spec.add_sensor(
                name=name, type=kind, objtype=mujoco.mjtObj.mjOBJ_SITE, objname="sensor_site"
            )
    for name, kind, objtype, objname in robot.cls.extra_sensors(spec, desc):
        spec.add_sensor(name=name, type=kind, objtype=objtype, objname=objname)
    if spec.camera("chase") is None:
        root.add_camera(
            name="chase",
            mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
            pos=[-5.0, 0.0, 3.0],
            xyaxes=[0.0, -1.0, 0.0, 0.35, 0.0, 0.94],
            fovy=60.0,
        )
    geoms = [g for g in _subtree_geoms(root) if g.contype | g.conaffinity]
    grouped = [g for g in geoms if g.group == desc.collision_group]
    geoms = grouped or geoms
    if not geoms:
        raise ModelError(
            f"robot {desc.name!r} ({desc.xml}) has no collision geom: humans would pass through it"
        )
    # The humans' bit in conaffinity only: a human (contype = conaffinity = HUMAN_BIT)
    # touches these geoms, and the robot's geoms touch each other (and the floor)
    # exactly as their own bits say (menagerie's contype 0 parts stay apart).
    for g in geoms:
        g.conaffinity = int(g.conaffinity) | HUMAN_BIT
    noise = desc.sensor_noise
    if noise is None:
        noise = cfg.human_sensor_noise
        warn_noise(desc, noise)
    return desc, float(noise)


def build_world(
    robot: str | type[Robot] | ResolvedRobot, n_humans: int, cfg: Config | None = None
) -> tuple[mujoco.MjModel, RobotDescription]:
    """Compile the arena + robot + n_humans humans with their sensors.

    Returns:
        (model, the robot's description with its root body named).
    Raises:
        ModelError: a model file is missing or malformed (MuJoCo's message, with the
            file and line), or the robot lacks a part the world needs.
    """
    resolved = resolve_robot(robot)
    cfg = cfg or robot_config(resolved)
    for path in (ARENA_XML, HUMAN_XML):
        if not path.is_file():
            raise ModelError(f"model file {str(path)!r} does not exist")
    name = resolved.description.name
    robot_spec = read_spec(resolved.description.xml, name)
    try:
        desc, noise = add_robot_parts(robot_spec, resolved, cfg)
        spec = mujoco.MjSpec.from_file(str(ARENA_XML))
        spec.modelname = f"{name} world"
        spec.option = robot_spec.option  # the robot's physics (its timestep among them)
        with _quiet_attach():
            spec.attach(robot_spec, prefix="", frame=spec.worldbody.add_frame())
            for j in range(n_humans):
                human = mujoco.MjSpec.from_file(str(HUMAN_XML))
                for g in human.geoms:
                    if g.contype | g.conaffinity:
                        g.contype, g.conaffinity = HUMAN_BIT, HUMAN_BIT
                spec.attach(human, prefix=f"human{j}_", frame=spec.worldbody.add_frame())
                spec.add_sensor(
                    name=f"human{j}_rel",
                    type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                    objtype=mujoco.mjtObj.mjOBJ_SITE,
                    objname=f"human{j}_torso_site",
                    reftype=mujoco.mjtObj.mjOBJ_SITE,
                    refname="sensor_site",
                    noise=noise,
                )
            return spec.compile(), desc
    except ValueError as exc:
        raise ModelError(
            f"could not build the {name} world ({desc_path(resolved)}): {exc}"
        ) from None


_EMPTY_PREFIX = "Attaching a spec with an empty prefix"


@contextlib.contextmanager
def _quiet_attach():
    """Without MuJoCo's notice about the empty prefix the robot and arena are
    attached with (their names are kept as written); other warnings pass."""
    previous = mujoco.get_mju_user_warning()

    def handler(message: str) -> None:
        if not message.startswith(_EMPTY_PREFIX):
            warnings.warn(f"MuJoCo: {message}", stacklevel=2)

    mujoco.set_mju_user_warning(handler)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=_EMPTY_PREFIX)
            yield
    finally:
        mujoco.set_mju_user_warning(previous)


def desc_path(robot: ResolvedRobot) -> str:
    """The robot's MJCF path, for messages."""
    return str(robot.description.xml)


def build_model(
    robot: str | type[Robot] | ResolvedRobot, n_humans: int, cfg: Config | None = None
) -> mujoco.MjModel:
    """The compiled world of `build_world`, without the description."""
    return build_world(robot, n_humans, cfg)[0]


def decimation_for(model: mujoco.MjModel, ts: float, name: str = "robot") -> int:
    """Physics steps per control period T_s from the model's own timestep.

    Raises:
        ModelError: the timestep is longer than T_s (decimation < 1).
    """
    dt = float(model.opt.timestep)
    n = int(round(ts / dt))
    if n < 1:
        raise ModelError(
            f"the {name} model's timestep {dt} s is longer than the control period "
            f"T_s = {ts} s (decimation < 1); lower <option timestep> or raise ts"
        )
    return n


class World:
    """A compiled scene with its data, robot adapter and sensors: a plant primitive for
    tests of the robots and the sensors. No command runs episodes on it: the one
    episode loop is `experiments.episode.run_episode` on the dm_control task.

    Args:
        robot: a registered robot name, a Robot subclass, `module:Class`, or a
            path to an MJCF (`robots.base.resolve_robot`).
        n_humans: number of mocap humans K >= 1.
        cfg: the config (T_s, sensor range and field of view, fallback limits).
        decimation: physics steps per control step; None derives it from the
            model's own timestep (`decimation_for`).
        seed: seed of the sensor noise.
    """

    def __init__(
        self,
        robot: str | type[Robot] | ResolvedRobot = "unicycle",
        n_humans: int = 1,
        cfg: Config | None = None,
        decimation: int | None = None,
        seed: int = 0,
    ) -> None:
        if int(n_humans) != n_humans or n_humans < 1:
            raise ConfigError(f"n_humans must be an integer >= 1, got {n_humans!r}")
        if decimation is not None and (int(decimation) != decimation or decimation < 1):
            raise ConfigError(f"decimation must be an integer >= 1, got {decimation!r}")
        resolved = resolve_robot(robot)
        self.cfg = cfg or robot_config(resolved)
        self.n_humans = int(n_humans)
        self.model, desc = build_world(resolved, self.n_humans, self.cfg)
        if decimation is None:
            decimation = decimation_for(self.model, self.cfg.ts, desc.name)
        self.decimation = int(decimation)
        self.model.opt.timestep = self.cfg.ts / self.decimation
        self.data = mujoco.MjData(self.model)
        self.robot = resolved.cls(self.model, desc, self.cfg)
        self.rng = np.random.default_rng(seed)
        self.sensors = RangeBearingSensors(self.model, self.n_humans, self.cfg)
        self.contacts = ContactMonitor(self.model, self.n_humans, desc.root)
        self.mocap = MocapHumans(self.model, self.n_humans)

    @property
    def ts(self) -> float:
        """Control period T_s = decimation * timestep (s)."""
        return self.cfg.ts

    def reset(self, start: np.ndarray, humans: np.ndarray, seed: int | None = None) -> None:
        """Robot at rest at start = [x, y, theta]; humans at their states (K, 4)."""
        mujoco.mj_resetData(self.model, self.data)
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.robot.set_pose(self.data, *start)
        self.set_humans(humans)
        mujoco.mj_forward(self.model, self.data)

    def set_humans(self, humans: np.ndarray) -> None:
        """Write the humans' positions (and headings, from their velocities) to mocap."""
        self.mocap.write(self.data, humans)

    def robot_state(self) -> np.ndarray:
        """x_R from the robot's sensors (its class's state)."""
        return self.robot.state(self.data)

    def measure(self) -> list[tuple[float, float] | None]:
        """Noisy (d_rel, theta_rel) per human, None when out of view (`RangeBearingSensors`)."""
        return self.sensors.measure(self.data, self.rng)

    def step(self, u: np.ndarray, humans: np.ndarray) -> None:
        """Apply u for one control period; humans move on linearly from `humans` meanwhile."""
        humans = np.asarray(humans, dtype=float)
        x_r = self.robot_state()
        dt = self.model.opt.timestep
        # mj_step2 then mj_step1: the sensors always describe the current state
        # (after reset, mj_forward has run step 1).
        self.robot.apply(self.data, x_r, u, self.ts)  # once per control step
        for i in range(self.decimation):
            mujoco.mj_step2(self.model, self.data)
            moved = humans.copy()
            moved[:, :2] += humans[:, 2:] * ((i + 1) * dt)
            self.set_humans(moved)
            mujoco.mj_step1(self.model, self.data)

    def in_contact(self) -> np.ndarray:
        """(K,) bool: the robot touches human j (MuJoCo contacts)."""
        return self.contacts.touching(self.data)


class MocapHumans:
    """Writes human states to the mocap bodies `human{j}_body`."""

    def __init__(self, model: mujoco.MjModel, n_humans: int) -> None:
        self.ids = [
            int(model.body_mocapid[model.body(f"human{j}_body").id]) for j in range(n_humans)
        ]

    def write(self, data: mujoco.MjData, humans: np.ndarray) -> None:
        """Positions from [x, y], headings from [x_dot, y_dot] when the human moves."""
        for m, h in zip(self.ids, np.asarray(humans, dtype=float), strict=True):
            data.mocap_pos[m] = (h[0], h[1], 0.0)
            if h[2] ** 2 + h[3] ** 2 > 1e-6:
                yaw = math.atan2(h[3], h[2])
                data.mocap_quat[m] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


class RangeBearingSensors:
    """Reads the `human{j}_rel` framepos sensors as noisy range and bearing.

    The sensor gives the human's position in the frame of `sensor_site`, which
    pitches and rolls with a chassis on wheels. The reading is levelled first
    with the site's attitude (what an IMU gives): rotated into the world frame,
    then into the horizontal frame of the site's heading. Read as it is, the x and
    y of a tilted frame mix in the human's height above the site (a 1 m torso
    under 0.1 rad of pitch: 0.1 m). Noise is then drawn per horizontal component
    with the sensor's `noise` attribute as standard deviation (m); a human beyond
    `cfg.sensor_range` or outside +-`cfg.sensor_half_fov` is not seen (None).
    """

    def __init__(self, model: mujoco.MjModel, n_humans: int, cfg: Config) -> None:
        self.cfg = cfg
        try:
            self.site = int(model.site("sensor_site").id)
        except KeyError:
            raise ModelError("the model has no site named 'sensor_site'") from None
        self.adr, self.noise = [], []
        for j in range(n_humans):
            try:
                sensor = model.sensor(f"human{j}_rel")
            except KeyError:
                raise ModelError(f"the model has no sensor named 'human{j}_rel'") from None
            self.adr.append(int(model.sensor_adr[sensor.id]))
            self.noise.append(float(model.sensor_noise[sensor.id]))

    def measure(self, data: mujoco.MjData, rng) -> list[tuple[float, float] | None]:
        """(d_rel, theta_rel) or None per human; `rng` has `.normal` (Generator or RandomState)."""
        out: list[tuple[float, float] | None] = []
        s = data.sensordata
        cfg = self.cfg
        R = data.site_xmat[self.site].reshape(3, 3)  # noqa: N806 - site frame -> world
        # The site's z axis off the vertical by more than 1e-12 rad: else (a planar
        # base) it reads as it is, bit for bit.
        tilted = math.hypot(R[0, 2], R[1, 2]) > 1e-12
        if tilted:  # the site's heading: its x axis, horizontal part
            norm = math.hypot(R[0, 0], R[1, 0])
            c, n = R[0, 0] / norm, R[1, 0] / norm
        for adr, sigma in zip(self.adr, self.noise, strict=True):
            x, y = s[adr], s[adr + 1]
            if tilted:
                w = R @ s[adr : adr + 3]  # the human relative to the site, world axes
                x, y = c * w[0] + n * w[1], c * w[1] - n * w[0]
            out.append(noisy_range_bearing(x, y, sigma, rng, cfg.sensor_range, cfg.sensor_half_fov))
        return out


class ContactMonitor:
    """Whether the robot (its root body and the bodies below) touches each human."""

    def __init__(self, model: mujoco.MjModel, n_humans: int, root: str = "base") -> None:
        try:
            body = model.body(root).id
        except KeyError:
            raise ModelError(f"the model has no root body named {root!r}") from None
        self.robot = _geoms_of(model, body)
        self.humans = [_geoms_of(model, model.body(f"human{j}_body").id) for j in range(n_humans)]
        self._is_robot = np.zeros(model.ngeom, dtype=bool)
        self._is_robot[list(self.robot)] = True
        self._human_of = np.full(model.ngeom, -1)  # geom -> human j, or -1
        for j, geoms in enumerate(self.humans):
            self._human_of[list(geoms)] = j

    def touching(self, data: mujoco.MjData) -> np.ndarray:
        """(K,) bool from the current contacts (vectorised: run every physics step)."""
        touching = np.zeros(len(self.humans), dtype=bool)
        if data.ncon:
            g = data.contact.geom[: data.ncon]
            h0, h1 = self._human_of[g[:, 0]], self._human_of[g[:, 1]]
            r0, r1 = self._is_robot[g[:, 0]], self._is_robot[g[:, 1]]
            touching[h1[r0 & (h1 >= 0)]] = True
            touching[h0[r1 & (h0 >= 0)]] = True
        return touching


def _geoms_of(model: mujoco.MjModel, body: int) -> set[int]:
    """Geoms of a body and its descendants."""
    bodies = {body}
    for b in range(model.nbody):
        parent = b
        while parent not in bodies and parent != 0:
            parent = int(model.body_parentid[parent])
        if parent in bodies:
            bodies.add(b)
    return {g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in bodies}
