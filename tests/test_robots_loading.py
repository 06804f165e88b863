"""A robot from an MJCF path, outside the package: loading, entry points, broken models."""

import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest
from checks import skid_bot_copy

from sea_mujoco import suite
from sea_mujoco.config import Config
from sea_mujoco.errors import ModelError
from sea_mujoco.experiments.filter import SafetyFilter, goal_policy
from sea_mujoco.robots.base import Holonomic, resolve_robot
from sea_mujoco.world.scene import World

FIXTURE = Path(__file__).parent / "fixtures" / "omni_bot"
HUMAN = np.array([[5.0, 0.0, 0.0, 0.0]])


@pytest.fixture
def bot(tmp_path):
    """A copy of the fixture robot in a folder of its own (relative assets travel with it)."""
    folder = tmp_path / "omni_bot"
    shutil.copytree(FIXTURE, folder)
    return folder / "omni_bot.xml"


def test_a_robot_outside_the_package_loads_from_its_path(bot):
    w = World(str(bot), 1, Config())
    assert isinstance(w.robot, Holonomic) and w.robot.description.root == "chassis"
    assert w.decimation == 10  # 0.1 s control period / the model's own 0.01 s
    assert w.robot.v_max == 1.5  # its own limit, not the config's 2.0
    assert w.model.camera("chase").id >= 0  # added: the model has none
    assert w.model.sensor_noise[w.model.sensor("human0_rel").id] == pytest.approx(0.01)
    # its collision geom is on contype bit 0 (menagerie), and still touches humans
    w.reset(np.array([0.0, 0.0, 0.0]), np.array([[0.5, 0.0, 0.0, 0.0]]))
    w.step(np.zeros(3), np.array([[0.5, 0.0, 0.0, 0.0]]))
    assert w.in_contact().all()


def test_suite_load_takes_a_path_and_sea_runs_the_crossing(bot):
    env = SafetyFilter(suite.load(str(bot), "crossing", task_kwargs={"random": 3}), "sea")
    ts = env.reset()
    for _ in range(30):
        ts = env.step(goal_policy(ts.observation, env.cfg, env.task.robot))
    assert env.action_spec().shape == (3,)
    assert ts.observation["robot_state"].shape == (5,)
    assert np.linalg.norm(ts.observation["robot_state"][2:4]) > 0.1  # it drives
    assert ts.observation["collision"][0] == 0.0


def test_entry_points_register_robots(monkeypatch, bot, tmp_path):
    """A third-party distribution's entry points (a path and a class), found by
    importlib.metadata on sys.path like an installed package's."""
    pkg = tmp_path / "site"
    (pkg / "ext_robots").mkdir(parents=True)
    (pkg / "ext_robots" / "__init__.py").write_text(f"MJCF = {str(bot)!r}\n")
    info = pkg / "ext_robots-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ext-robots\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[sea_mujoco.robots]\next_omni = ext_robots:MJCF\n"
        "ext_class = sea_mujoco.robots.base:Holonomic\n"
    )
    monkeypatch.syspath_prepend(str(pkg))
    found = resolve_robot("ext_omni")
    assert found.cls is Holonomic and found.description.xml == bot.resolve()
    assert found.description.name == "ext_omni"
    assert resolve_robot("ext_class").cls is Holonomic
    assert isinstance(World("ext_omni", 1, Config()).robot, Holonomic)
    assert resolve_robot("sea_mujoco.robots.base:Holonomic").cls is Holonomic
    with pytest.raises(ValueError, match=r"unknown robot 'nope'.*ext_class.*ext_omni"):
        resolve_robot("nope")


def test_the_model_declaring_no_noise_warns_and_takes_the_configs(bot):
    toml = bot.with_suffix(".toml")
    toml.write_text(toml.read_text().replace("sensor_noise = 0.01\n", ""))
    with pytest.warns(UserWarning, match="declares no human sensor noise"):
        w = World(str(bot), 1, Config(human_sensor_noise=0.02))
    assert w.model.sensor_noise[w.model.sensor("human0_rel").id] == pytest.approx(0.02)


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("toml", 'kind = "holonomic"', 'kind = "holonomic"\nroot = "base"'), "root body 'base'"),
        (("xml", 'file="hull.obj"', 'file="gone.obj"'), "gone.obj"),
        (("toml", 'yaw = "spin"', 'yaw = "twist"'), "no actuator named 'twist'"),
        (("xml", 'timestep="0.01"', 'timestep="0.5"'), r"decimation < 1"),
        (("toml", 'kind = "holonomic"\n', ""), "cannot tell the kind"),
        (("toml", "[limits]", "[limits]\ntop_speed = 2"), "unknown limit 'top_speed'"),
        (("xml", 'contype="1" conaffinity="1"', 'contype="0" conaffinity="0"'), "no collision"),
        (("xml", '<geom name="hull_visual"', "<geom typo='1' name=\"hull_visual\""), "line 15"),
    ],
)
def test_each_broken_model_is_a_model_error_naming_the_problem(bot, change, message):
    which, old, new = change
    _edit(bot if which == "xml" else bot.with_suffix(".toml"), old, new)
    with pytest.raises(ModelError, match=message):
        World(str(bot), 1, Config())


def test_the_readme_steps_with_a_robot_not_in_models(bot, tmp_path, capsys):
    """`Bring your own robot`: run, then a video with its added chase camera, by path."""
    from sea_mujoco.cli import main

    out = tmp_path / "run"
    assert main(["run", "--robot", str(bot), "--scenario", "crossing", "--out", str(out)]) == 0
    assert (out / "metrics_sea.json").is_file()
    video = tmp_path / "bot.mp4"
    args = ["video", "--robot", str(bot), "--scenario", "crossing", "--camera", "chase"]
    args += ["--width", "160", "--height", "120", "--duration", "0.5", "--out", str(video)]
    assert main(args) == 0
    assert video.stat().st_size > 1000


def _on_position_servos(bot: Path) -> Path:
    """Menagerie's TidyBot pattern: world-frame slides on stiff position servos, named
    x, y, yaw in the description."""
    _edit(
        bot,
        '<velocity name="move_x" joint="x" kv="3000"/>',
        '<position name="move_x" joint="x" kp="1000000" kv="50000"/>',
    )
    _edit(
        bot,
        '<velocity name="move_y" joint="y" kv="3000"/>',
        '<position name="move_y" joint="y" kp="1000000" kv="50000"/>',
    )
    _edit(
        bot,
        '<velocity name="spin" joint="heading" kv="300"/>',
        '<position name="spin" joint="heading" kp="50000" kv="1000"/>',
    )
    toml = bot.with_suffix(".toml")
    toml.write_text(
        toml.read_text().replace('vx = "move_x"\nvy = "move_y"', 'x = "move_x"\ny = "move_y"')
    )
    return bot


def test_a_base_on_position_servos_runs_unedited(bot):
    """The targets move one period on per control step (`Holonomic.apply`)."""
    w = World(str(_on_position_servos(bot)), 1, Config())
    assert w.robot.position_servos
    w.reset(np.array([-5.0, -5.0, 0.0]), HUMAN)
    rates = []
    for _ in range(10):
        x0 = w.robot_state()
        w.step(np.array([1.0, -0.5, 0.4]), HUMAN)
        x1 = w.robot_state()
        rates.append([*(x1[2:4] - x0[2:4]) / w.ts, (x1[4] - x0[4]) / w.ts])
    # the mean velocity over a period lags half a period: 0.87 of the acceleration
    np.testing.assert_allclose(np.median(rates, axis=0), [1.0, -0.5, 0.4], rtol=0.15)
    assert np.all(np.abs(w.data.ctrl[:2] - w.data.qpos[:2]) < 0.2)  # targets stay close


def test_a_base_on_position_servos_drives_on_the_physics_rate_loop(bot):
    """The suite's loop reads the state every physics step (the QP at each one): the
    velocity is still the mean over the last period, so the base drives as its
    velocity-servo twin (head_on seed 0: at the goal in 26.8 s, 4.36 m clear; when
    the velocity came from the last two reads it crept 1.4 m and was walked into)."""
    from sea_mujoco.experiments.filter import run_filtered_episode

    r = run_filtered_episode(str(_on_position_servos(bot)), "head_on", "sea", "goal", 0)
    assert r["collision_events"] == 0 and r["reached_goal"] and r["min_distance"] > 3.0
    assert r["feasible_fraction"] >= 0.99 and r["path_length"] > 14.0


WHEEL_BOT = Path(__file__).parent / "fixtures" / "wheel_bot"


@pytest.fixture
def wheel_bot(tmp_path):
    """A copy of the menagerie-like wheeled base (TIAGo's and Stretch 3's structure)."""
    folder = tmp_path / "wheel_bot"
    shutil.copytree(WHEEL_BOT, folder)
    return folder / "wheel_bot.xml"


def _robot_pairs(w: World) -> set[tuple[str, str]]:
    m, d = w.model, w.data
    out = set()
    for c in d.contact[: d.ncon]:
        a, b = (m.body(m.geom_bodyid[g]).name for g in (c.geom1, c.geom2))
        out.add((a, b))
    return out


def test_the_humans_bit_leaves_the_robots_own_contacts_as_they_were(wheel_bot):
    """TIAGo's parts are contype 0 / conaffinity 1: none touches another. The humans'
    bit in both contype and conaffinity made its casters grind on its hull (it crept
    at 0.1 m/s of a 0.49 m/s wheel speed); in conaffinity alone humans still touch it."""
    w = World(str(wheel_bot), 1, Config(human_sensor_noise=0.01))
    w.reset(np.array([0.0, 0.0, 0.0]), np.array([[0.3, 0.0, 0.0, 0.0]]))
    w.step(np.zeros(2), np.array([[0.3, 0.0, 0.0, 0.0]]))
    robot = {"base_link", "wheel_left_link", "wheel_right_link", "caster_roller", "arm"}
    pairs = _robot_pairs(w)
    assert not [p for p in pairs if set(p) <= robot]  # no self-contact (the caster in the hull)
    assert ("world", "caster_roller") in pairs or ("caster_roller", "world") in pairs
    assert w.in_contact().all()


def test_a_wheeled_base_with_its_own_names_needs_no_description(wheel_bot):
    """The kind from two actuators on wheel hinges, left the one at +y; the radius of a
    mesh wheel from its vertices (its size[0] is the half width, 0.02 m); the gear and
    the ctrlrange from the actuators: v_max = 10 / 2 * 0.1 = 0.5 m/s."""
    with pytest.warns(UserWarning, match="declares no human sensor noise"):
        w = World(str(wheel_bot), 1, Config())
    r = w.robot
    assert r.description.kind == "diff_drive" and r.description.source.startswith("inferred")
    assert r.actuators == {"left": 0, "right": 1}
    assert r.radius == pytest.approx(0.1, abs=1e-3) and r.half_track == pytest.approx(0.2)
    assert r.gear == {0: 2.0, 1: 2.0} and r.sense == {0: 1.0, 1: 1.0}  # per actuator
    assert r.v_max == pytest.approx(0.5, abs=1e-3) and r.omega_max == 2.0  # 2.5 capped by cfg
    w.reset(np.array([0.0, 0.0, 0.0]), HUMAN)
    for _ in range(20):
        w.step(np.array([0.5, 0.0]), HUMAN)
    x = w.robot_state()
    assert x[2] == pytest.approx(0.5, abs=0.05) and abs(x[3]) < 0.05  # tracks, straight
    for _ in range(10):
        w.step(np.array([-1.0, 1.0]), HUMAN)  # brake and turn left
    assert w.robot_state()[3] > 0.5


def test_a_wheel_that_turns_about_minus_y_is_driven_backwards(wheel_bot):
    """Stretch 2's wheels turn about -y: the sign comes from the axis, not the user."""
    old = 'axis="0 0 1"/>\n        <geom name="wheel_'
    wheel_bot.write_text(wheel_bot.read_text().replace(old, old.replace("0 0 1", "0 0 -1")))
    w = World(str(wheel_bot), 1, Config(human_sensor_noise=0.01))
    assert w.robot.sense == {0: -1.0, 1: -1.0}
    w.reset(np.array([0.0, 0.0, 0.0]), HUMAN)
    for _ in range(20):
        w.step(np.array([0.5, 0.0]), HUMAN)
    assert w.robot_state()[0] > 0.3


def test_the_rest_of_the_robot_starts_at_its_home_keyframe(wheel_bot):
    """The arm at the keyframe's 0.5 rad and its servo's ctrl there; the base where the
    task puts it, on this floor (the keyframe's z = -0.5 is for another)."""
    w = World(str(wheel_bot), 1, Config(human_sensor_noise=0.01))
    w.reset(np.array([1.0, 2.0, 0.3]), HUMAN)
    m, d = w.model, w.data
    assert d.qpos[m.jnt_qposadr[m.joint("arm_joint").id]] == pytest.approx(0.5)
    assert d.ctrl[m.actuator("arm_position").id] == pytest.approx(0.5)
    assert d.qpos[:3] == pytest.approx([1.0, 2.0, 0.0])


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        # a wheel on a vertical axis: cannot drive the base forward
        (
            '<body name="wheel_left_link" pos="0 0.2 0.1" quat="1 -1 0 0">',
            '<body name="wheel_left_link" pos="0 0.2 0.1">',
            r"turns about \[0.0, 0.0, 1.0\]",
        ),
        # one wheel actuator: not two
        (
            '<velocity name="wheel_right_joint_vel" joint="wheel_right_joint"',
            '<velocity name="arm_velocity" joint="arm_joint"',
            r"wheel actuators \['wheel_left_joint_vel'\] \(expected as many at \+y as at -y",
        ),
        # a base welded to the world (Google's robot): no joint on the root body
        ('<joint name="reference" type="free"/>', "", "root body 'base_link' has no joint"),
        # a torque motor on a wheel (menagerie's Stretch drives its base so): ctrl in N m
        (
            '<velocity name="wheel_left_joint_vel" joint="wheel_left_joint" gear="2" kv="20"',
            '<motor name="wheel_left_joint_vel" joint="wheel_left_joint" gear="2"',
            r"drive actuator 'wheel_left_joint_vel' is a force actuator",
        ),
    ],
)
def test_a_wheeled_base_that_cannot_drive_is_a_model_error(wheel_bot, old, new, message):
    if "wheel_right_joint_vel" in old:
        wheel_bot.with_suffix(".toml").write_text('kind = "diff_drive"\n')
    if "free" in old:  # the keyframe's qpos was for the free joint
        _edit(wheel_bot, '<key name="home" qpos="0 0 -0.5 1 0 0 0  0 0  0  1 0 0 0  0.5"', "<key")
    _edit(wheel_bot, old, new)
    with pytest.raises(ModelError, match=message):
        World(str(wheel_bot), 1, Config(human_sensor_noise=0.01))


def test_three_wheel_actuators_are_a_generic_robot_driven_by_them(tmp_path):
    """Three wheel actuators (`wheel1_speed`... as the soccer kit's) on vertical axes,
    which no omni base has: the generic class, its actuators the wheels, with no
    description."""
    from sea_mujoco.robots.description import describe

    wheels = "".join(
        f'<body name="w{i}" pos="{x} {y} 0.03"><joint name="wheel{i}_speed"/>'
        f'<geom type="sphere" size="0.02" mass="0.1"/></body>'
        for i, (x, y) in enumerate([(0.05, 0.0), (-0.03, 0.04), (-0.03, -0.04)], 1)
    )
    acts = "".join(
        f'<velocity name="wheel{i}_speed" joint="wheel{i}_speed" ctrlrange="-16 16"/>'
        for i in (1, 2, 3)
    )
    xml = tmp_path / "tri.xml"
    xml.write_text(
        f'<mujoco><worldbody><body name="b"><freejoint/><geom type="cylinder" size="0.08 0.03"/>'
        f'{wheels}<body name="k"><joint name="kick" type="slide"/><geom size="0.01"/></body>'
        f'</body></worldbody><actuator>{acts}<position name="kicker" joint="kick"/>'
        "</actuator></mujoco>"
    )
    d = describe(xml)
    assert d.kind == "generic"
    assert d.drive == {"actuators": ["wheel1_speed", "wheel2_speed", "wheel3_speed"]}
    # the same wheels on torque motors: the generic class commands servo targets too
    xml.write_text(xml.read_text().replace("<velocity ", "<motor "))
    with pytest.raises(ModelError, match=r"drive actuator 'wheel1_speed' is a force actuator"):
        World(str(xml), 1, Config(human_sensor_noise=0.01))


def test_a_skid_steered_base_is_a_diff_drive_with_its_wheels_by_side():
    """Four wheel actuators, all turning about the lateral axis (TIAGo Dual's layout): a
    diff drive whose sides are the wheels at +y and at -y, each side driven alike."""
    xml = Path(__file__).parent / "fixtures" / "skid_bot" / "skid_bot.xml"
    with pytest.warns(UserWarning, match="declares no human sensor noise"):
        w = World(str(xml), 1, Config())
    r, m = w.robot, w.model
    assert r.description.kind == "diff_drive"
    names = {side: sorted(m.actuator(a).name for a in r.wheels[side]) for side in r.wheels}
    assert names == {
        "left": ["wheel_fl_vel", "wheel_rl_vel"],
        "right": ["wheel_fr_vel", "wheel_rr_vel"],
    }
    assert r.radius == pytest.approx(0.08) and r.half_track == pytest.approx(0.25)
    assert r.v_max == Config().v_max  # no ctrlrange: the config's
    w.reset(np.array([0.0, 0.0, 0.0]), HUMAN)
    for _ in range(20):
        w.step(np.array([0.5, 0.0]), HUMAN)
    x = w.robot_state()
    # measured: 0.86 m/s of the 1.0 commanded (kv 5 servos), straight to 1e-3 rad
    assert 0.75 < x[2] < 1.05 and abs(x[3]) < 0.01
    for _ in range(10):
        w.step(np.array([0.0, 1.0]), HUMAN)  # turn left: the wheels scrub sideways
    assert w.robot_state()[3] > 0.15
    left, right = (w.data.ctrl[r.wheels[s]] for s in ("left", "right"))
    assert left[0] == left[1] and right[0] == right[1] and right[0] > left[0]


def test_a_skid_steered_base_turns_through_its_identified_map(tmp_path):
    """Its four wheels scrub: the kinematic differential c turns it at G (c - D), G = 0.26,
    D = 0.17 rad/s (measured). The identified map asks c = theta_dot / G + D s, so
    1 rad/s held 1 s turns it 0.9-1.0 rad/s over the last 0.5 s (kinematic: 0.2-0.3);
    a two-wheel diff drive keeps the kinematic differential."""
    identified = World(str(skid_bot_copy(tmp_path / "a", "")), 1, Config())
    kinematic = World(str(skid_bot_copy(tmp_path / "b", 'turn = "kinematic"\n')), 1, Config())
    gain, dead = identified.robot.turn_map
    assert 0.2 < gain < 0.35 and 0.05 < dead < 0.3
    assert kinematic.robot.turn_map is None
    assert World("diff_drive", 1, Config()).robot.turn_map is None
    rates = []
    for w in (identified, kinematic):
        w.reset(np.array([0.0, 0.0, 0.0]), HUMAN)
        thetas = []
        for _ in range(10):
            w.step(np.array([0.0, 1.0]), HUMAN)
            thetas.append(w.robot_state()[3])
        rates.append((thetas[-1] - thetas[4]) / (5 * w.ts))
    assert 0.85 < rates[0] < 1.1 and 0.15 < rates[1] < 0.35
    # the map is the one written out here: theta_dot / G + D on each wheel's target
    w = identified
    w.robot.apply(w.data, np.zeros(4), np.array([0.0, 1.0]), w.ts)
    right = w.data.ctrl[w.robot.wheels["right"][0]]
    assert right == pytest.approx((1.0 / gain + dead) * w.robot.half_track / w.robot.radius)


def test_a_skid_steered_base_that_cannot_turn_is_named(tmp_path):
    """Servos too weak to scrub (kv 0.02): no map to identify; it is driven by the
    kinematic differential, as before, with a warning that gives the measurements."""
    with pytest.warns(UserWarning, match=r"do not turn it at rest.*turn = \"kinematic\""):
        w = World(str(skid_bot_copy(tmp_path, "", kv="0.02")), 1, Config())
    assert w.robot.turn_map is None
    with pytest.raises(ModelError, match=r"turn must be one of \('auto', 'kinematic'"):
        World(str(skid_bot_copy(tmp_path, 'turn = "pivot"\n')), 1, Config())


OMNI = Path(__file__).parent / "fixtures" / "omni_wheel_bot" / "omni_wheel_bot.xml"


def test_omni_wheels_are_a_holonomic_base_driven_through_their_geometry():
    """Three omni wheels (two rows of free rollers each) at 120 degrees, 0.2 m out, radius
    0.06 m, each axle along its radius: a holonomic base with no description. Each
    wheel's row of d ctrl / d [vx, vy, psi_dot] is [d_x, d_y, (z x p) . d] / r with
    d = a x z: for the wheel at angle alpha, [sin alpha, -cos alpha, -0.2] / 0.06."""
    w = World(str(OMNI), 1, Config())
    r = w.robot
    assert isinstance(r, Holonomic) and r.omni and r.description.kind == "holonomic"
    assert r.description.drive == {"wheels": ["wheel_1_vel", "wheel_2_vel", "wheel_3_vel"]}
    alpha = np.radians([0.0, 120.0, 240.0])
    expected = np.column_stack([np.sin(alpha), -np.cos(alpha), np.full(3, -0.2)]) / 0.06
    np.testing.assert_allclose(r.wheel_map, expected, rtol=1e-5, atol=1e-6)  # the XML: 6 digits
    # the wheels' ctrlrange (40 rad/s) caps |vx|, |vy| <= v_max in the world frame, in
    # any heading: a speed of 2^0.5 v_max along any wheel's rolling direction
    assert r.v_max == pytest.approx(40 * 0.06 / np.sqrt(2.0))
    assert w.decimation == 50  # its own 0.002 s timestep


@pytest.mark.parametrize(
    "twist", [(0.5, 0.0, 0.0), (0.0, 0.5, 0.0), (0.0, 0.0, 1.0), (0.3, -0.3, 0.5)]
)
def test_the_omni_wheel_map_realises_a_body_twist_in_mujoco(twist):
    """Wheel speeds from `wheel_map`, held for 1 s on the rollers' contacts: the chassis
    moves at the twist within 3 cm/s and 0.1 rad/s (measured: 0.504, 0.491, 0.992 ...)."""
    w = World(str(OMNI), 1, Config())
    w.reset(np.array([0.0, 0.0, 0.0]), HUMAN)
    r, d = w.robot, w.data
    d.ctrl[r.actuators["wheels"]] = r.wheel_map @ np.array(twist)
    for _ in range(10 * w.decimation):
        mujoco.mj_step(w.model, d)
    x = r.state(d)
    c, s = np.cos(x[4]), np.sin(x[4])
    body = np.array([c * x[2] + s * x[3], c * x[3] - s * x[2]])
    np.testing.assert_allclose(body, twist[:2], atol=0.03)
    assert d.qvel[5] == pytest.approx(twist[2], abs=0.1)  # the free joint's yaw rate


def test_sea_keeps_the_omni_wheel_base_clear_head_on():
    """The closed loop on the rollers' contacts (QP at every physics step, 500 Hz)."""
    from sea_mujoco.experiments.filter import run_filtered_episode

    r = run_filtered_episode(str(OMNI), "head_on", "sea", "goal", 0)
    assert r["collision_events"] == 0 and r["min_distance"] > 3.0
    assert r["feasible_fraction"] >= 0.98 and r["reached_goal"]


def test_omni_wheels_that_cannot_drive_every_direction_are_a_model_error(tmp_path):
    """Three wheels whose axles are all along x roll along y only: rank 2."""
    wheels = "".join(
        f'<body name="w{i}" pos="{x} {y} 0"><joint name="wheel{i}" axis="1 0 0"/>'
        f'<geom type="sphere" size="0.05" mass="0.1"/></body>'
        for i, (x, y) in enumerate([(0.2, 0.0), (-0.1, 0.17), (-0.1, -0.17)], 1)
    )
    acts = "".join(f'<velocity name="wheel{i}_vel" joint="wheel{i}"/>' for i in (1, 2, 3))
    xml = tmp_path / "rail.xml"
    xml.write_text(
        '<mujoco><worldbody><body name="b" pos="0 0 0.05"><freejoint/>'
        f'<geom type="cylinder" size="0.25 0.03"/>{wheels}</body></worldbody>'
        f'<actuator>{acts}</actuator><custom><numeric name="human_sensor_noise" data="0.01"/>'
        "</custom></mujoco>"
    )
    with pytest.raises(ModelError, match="cannot drive it in every planar direction"):
        World(str(xml), 1, Config())
    # an omni wheel named in [drive] that turns about a vertical axis
    xml.with_suffix(".toml").write_text(
        'kind = "holonomic"\n[drive]\nwheels = ["wheel1_vel", "wheel2_vel", "wheel3_vel"]\n'
    )
    xml.write_text(
        xml.read_text().replace('<joint name="wheel1" axis="1 0 0"/>', '<joint name="wheel1"/>')
    )
    with pytest.raises(ModelError, match="must turn about a horizontal axis"):
        World(str(xml), 1, Config())


def test_mecanum_wheels_are_omni_wheels_whose_rollers_turn_at_45_degrees(tmp_path):
    """Four wheels on lateral axles (a skid-steered layout) with free rollers at 45
    degrees: a holonomic base, not a diff drive; each wheel's row is the textbook
    mecanum inverse kinematics, omega = (vx - psi_dot p_y +- (vy + psi_dot p_x)) / r,
    the sign that of its rollers' axis."""
    wheels, acts, corners = "", "", [(0.2, 0.15, 1), (0.2, -0.15, -1), (-0.2, 0.15, -1)]
    corners.append((-0.2, -0.15, 1))
    for i, (x, y, sign) in enumerate(corners):
        rollers = "".join(
            f'<body pos="0 0 {z}"><joint name="roller{i}{k}" axis="1 {sign} 0"/>'
            '<geom type="sphere" size="0.02" mass="0.01"/></body>'
            for k, z in enumerate((-0.04, 0.04))
        )
        hub = '<geom type="cylinder" size="0.03 0.01" contype="0" conaffinity="0" mass="0.2"/>'
        wheels += (
            f'<body pos="{x} {y} 0"><joint name="wheel{i}" axis="0 1 0"/>{hub}{rollers}</body>'
        )
        acts += f'<velocity name="wheel{i}_vel" joint="wheel{i}" kv="1"/>'
    xml = tmp_path / "mecanum.xml"
    xml.write_text(
        '<mujoco><worldbody><body name="b" pos="0 0 0.06"><freejoint/>'
        f'<geom type="box" size="0.25 0.2 0.02"/>{wheels}</body></worldbody>'
        f'<actuator>{acts}</actuator><custom><numeric name="human_sensor_noise" data="0.01"/>'
        "</custom></mujoco>"
    )
    w = World(str(xml), 1, Config())
    assert isinstance(w.robot, Holonomic) and w.robot.omni
    expected = [[1.0, sign, x * sign - y] for x, y, sign in corners]
    np.testing.assert_allclose(w.robot.wheel_map, np.array(expected) / 0.06, atol=1e-9)


def test_the_omni_wheel_base_is_certified_with_its_own_box_and_speed_limit():
    """Synthesis per robot: the certificate of the approach index (the config's
    parameters) on states sampled for this robot's v_max (2.4 / 2^0.5 m/s from its
    wheels) and on the two stress families. Measured: 1.000 on all three (1405, 600
    and 1260 active states)."""
    from sea_mujoco.control.synthesis import (
        Envelope,
        adversarial_states,
        certify,
        sample_states,
    )

    cfg = Config()
    robot = World(str(OMNI), 1, cfg).robot
    families = {"sampled": sample_states(cfg, Envelope(), 5000, 0, robot)}
    families.update(adversarial_states(cfg, Envelope(), robot))
    for name, states in families.items():
        active, feasible = certify(cfg, states, robot)
        assert active.sum() > 500 and feasible[active].mean() >= 0.99, name
