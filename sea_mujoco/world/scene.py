"""The MuJoCo world: a robot, K mocap humans and their range-bearing sensors.

The scene is assembled with `mujoco.MjSpec`: the arena and the robot's MJCF
are included, each human's MJCF is attached with the prefix `human{j}_`, and
one `framepos` sensor per human (`human{j}_rel`, the human's torso site in the
robot's `sensor_site` frame) is added with the `noise` declared by the robot's
MJCF (custom numeric `human_sensor_noise`).

The world is the only writer of mocap; the controller reads measurements only.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from sea_mujoco.config import Config
from sea_mujoco.errors import ConfigError, ModelError
from sea_mujoco.robots.base import MODELS_DIR, Robot, robot_class
from sea_mujoco.world.sensing import noisy_range_bearing

ARENA_XML = MODELS_DIR / "arena.xml"
HUMAN_XML = MODELS_DIR / "human" / "human.xml"


def build_model(robot: str | type[Robot], n_humans: int) -> mujoco.MjModel:
    """Compile the arena + robot + n_humans humans with their sensors.

    Raises:
        ModelError: a model file is missing or malformed.
    """
    cls = robot_class(robot)
    for path in (ARENA_XML, cls.xml, HUMAN_XML):
        if not Path(path).is_file():
            raise ModelError(f"model file {str(path)!r} does not exist")
    scene = (
        f'<mujoco model="{cls.name} world"><include file="{ARENA_XML}"/>'
        f'<include file="{cls.xml}"/></mujoco>'
    )
    try:
        spec = mujoco.MjSpec.from_string(scene)
        try:
            noise = float(spec.numeric("human_sensor_noise").data[0])
        except (AttributeError, TypeError, IndexError):
            noise = 0.0
        for j in range(n_humans):
            spec.attach(
                mujoco.MjSpec.from_file(str(HUMAN_XML)),
                prefix=f"human{j}_",
                frame=spec.worldbody.add_frame(),
            )
            spec.add_sensor(
                name=f"human{j}_rel",
                type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                objtype=mujoco.mjtObj.mjOBJ_SITE,
                objname=f"human{j}_torso_site",
                reftype=mujoco.mjtObj.mjOBJ_SITE,
                refname="sensor_site",
                noise=noise,
            )
        return spec.compile()
    except ValueError as exc:
        raise ModelError(f"could not build the {cls.name} world: {exc}") from None


class World:
    """A compiled scene with its data, robot adapter and sensors: a plant primitive for
    tests of the robots and the sensors. No command runs episodes on it: the one
    episode loop is `experiments.episode.run_episode` on the dm_control task.

    Args:
        robot: a registered robot name or Robot subclass.
        n_humans: number of mocap humans K >= 1.
        cfg: the config (T_s, sensor range and field of view).
        decimation: physics steps per control step; None takes the robot's
            default (1 for the unicycle: control every physics step).
        seed: seed of the sensor noise.
    """

    def __init__(
        self,
        robot: str | type[Robot] = "unicycle",
        n_humans: int = 1,
        cfg: Config | None = None,
        decimation: int | None = None,
        seed: int = 0,
    ) -> None:
        if int(n_humans) != n_humans or n_humans < 1:
            raise ConfigError(f"n_humans must be an integer >= 1, got {n_humans!r}")
        cls = robot_class(robot)
        decimation = cls.default_decimation if decimation is None else decimation
        if int(decimation) != decimation or decimation < 1:
            raise ConfigError(f"decimation must be an integer >= 1, got {decimation!r}")
        self.cfg = cfg or Config()
        self.n_humans, self.decimation = int(n_humans), int(decimation)
        self.model = build_model(cls, self.n_humans)
        self.model.opt.timestep = self.cfg.ts / self.decimation
        self.data = mujoco.MjData(self.model)
        self.robot = cls(self.model)
        self.rng = np.random.default_rng(seed)
        self.sensors = RangeBearingSensors(self.model, self.n_humans, self.cfg)
        self.contacts = ContactMonitor(self.model, self.n_humans)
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
        """x_R = [x, y, v, theta] from the robot's sensors."""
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
        for i in range(self.decimation):
            self.robot.apply(self.data, x_r, u, self.ts)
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

    Noise is drawn per component of the relative position with the sensor's
    `noise` attribute as standard deviation (m); a human beyond
    `cfg.sensor_range` or outside +-`cfg.sensor_half_fov` is not seen (None).
    """

    def __init__(self, model: mujoco.MjModel, n_humans: int, cfg: Config) -> None:
        self.cfg = cfg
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
        for adr, sigma in zip(self.adr, self.noise, strict=True):
            reading = noisy_range_bearing(
                s[adr], s[adr + 1], sigma, rng, cfg.sensor_range, cfg.sensor_half_fov
            )
            out.append(reading)
        return out


class ContactMonitor:
    """Whether the robot (body `base` and its children) touches each human."""

    def __init__(self, model: mujoco.MjModel, n_humans: int) -> None:
        self.robot = _geoms_of(model, model.body("base").id)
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
