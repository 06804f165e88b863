import mujoco
import numpy as np
import pytest

from sea_mujoco.config import Config
from sea_mujoco.errors import ConfigError, ModelError
from sea_mujoco.robots.base import ROBOTS, Robot, Unicycle, register_robot, robot_class
from sea_mujoco.robots.dynamics import unicycle_step
from sea_mujoco.world.scene import World, build_model


def _random_controls(seed, n):
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [np.clip(rng.normal(0, 0.5, n), -1, 1), np.clip(rng.normal(0, 0.8, n), -2, 2)]
    )


def test_mujoco_unicycle_follows_eq42():
    """Same u sequence, 10 s: the MuJoCo unicycle stays within 10 cm / 0.05 rad of RK4 on (42)."""
    w = World("unicycle", 1)
    w.reset(np.array([-5.0, -5.0, np.pi / 2]), np.array([[5.0, 5.0, 0.0, 0.0]]))
    x_np = w.robot_state()
    for u in _random_controls(0, 100):
        w.step(u, np.array([[5.0, 5.0, 0.0, 0.0]]))
        x_np = unicycle_step(x_np, u, w.ts)
        x = w.robot_state()
        assert np.linalg.norm(x[:2] - x_np[:2]) < 0.1
        assert abs(x[2] - x_np[2]) < 0.1 and abs(x[3] - x_np[3]) < 0.05


def test_diff_drive_tracks_commanded_accelerations_and_turn_rates():
    """On wheel contacts: median errors below 0.25 m/s^2 (v_dot) and 0.15 rad/s (theta_dot)."""
    w = World("diff_drive", 1)
    w.reset(np.array([0.0, 0.0, 0.0]), np.array([[8.0, 8.0, 0.0, 0.0]]))
    errs = []
    for u in _random_controls(1, 100):
        x0 = w.robot_state()
        w.step(u, np.array([[8.0, 8.0, 0.0, 0.0]]))
        x1 = w.robot_state()
        errs.append([(x1[2] - x0[2]) / w.ts - u[0], (x1[3] - x0[3]) / w.ts - u[1]])
    errs = np.abs(np.array(errs))
    assert np.median(errs[:, 0]) < 0.25 and np.median(errs[:, 1]) < 0.15
    assert all(x.number == 0 for x in w.data.warning)
    # it stays on the floor, upright
    assert abs(w.data.qpos[2] - 0.1) < 0.02


@pytest.mark.parametrize("delta", [0.3, -0.5, 1e-9])
def test_the_car_turns_every_wheel_about_the_bicycles_centre(delta):
    """The turning centre of the bicycle at the rear axle is (0, R), R = L / tan(delta)
    (root frame). Each front wheel must point at right angles to the line from it to
    the centre, each rear wheel run at its distance from the centre over R; and the
    state reads the bicycle's delta back from the steering angles."""
    w = World("car", 1)
    r, m, d = w.robot, w.model, w.data
    L = r.wheelbase  # noqa: N806
    R = L / np.tan(delta)  # noqa: N806
    r.apply(d, np.array([0.0, 0.0, 1.0, 0.0, delta]), np.zeros(2), w.ts)
    mujoco.mj_kinematics(m, d)
    for act in r.actuators["steer"]:
        x, y = d.xpos[m.jnt_bodyid[m.actuator_trnid[act][0]]][:2] - d.xpos[m.body("base").id][:2]
        assert d.ctrl[act] == pytest.approx(np.arctan(x / (R - y)))  # its axle through it
        d.qpos[m.jnt_qposadr[m.actuator_trnid[act][0]]] = d.ctrl[act]
    for act in r.actuators["drive"]:
        y = d.xpos[m.jnt_bodyid[m.actuator_trnid[act][0]]][1] - d.xpos[m.body("base").id][1]
        assert d.ctrl[act] * r.radius == pytest.approx(abs(R - y) / abs(R))
    left, right = (abs(d.ctrl[a]) for a in r.actuators["steer"])  # the inner wheel steers more
    assert (left - right) * np.sign(delta) > (0.05 if abs(delta) > 0.1 else -1e-12)
    mujoco.mj_forward(m, d)
    assert r.state(d)[4] == pytest.approx(delta, abs=1e-9)


def test_a_car_that_would_turn_about_a_point_within_its_wheels_is_a_model_error(tmp_path):
    import shutil

    from sea_mujoco.robots.base import MODELS_DIR

    shutil.copytree(MODELS_DIR / "car", tmp_path / "car")
    toml = tmp_path / "car" / "car.toml"
    toml.write_text(toml.read_text().replace("steer_max = 0.5 ", "steer_max = 1.2 "))
    # L = 0.4 m, wheels 0.2 m off the centre line: full lock must stay under atan(2)
    with pytest.raises(ModelError, match=r"steer_max = 1.2 rad .* expected steer_max < 1.107"):
        World(str(tmp_path / "car" / "car.xml"), 1)


def test_diff_drive_geometry_is_read_from_the_model():
    w = World("diff_drive", 1)
    assert w.robot.radius == pytest.approx(0.1) and w.robot.half_track == pytest.approx(0.21)


#: The shipped diff drive with its speed from its wheels and kv 10 wheel servos: the
#: variant measured in the README (g realised within 5% in one period).
ODOMETRY = (
    ('kv="20"', 'kv="10"'),
    ("<custom>", '<custom><text name="sea_robot" data="speed = \'wheels\'"/>'),
)


def _odometry_drive(tmp_path):
    from sea_mujoco.robots.base import DiffDrive

    xml = DiffDrive.xml.read_text()
    for old, new in ODOMETRY:
        assert old in xml
        xml = xml.replace(old, new)
    path = tmp_path / "odometry_drive.xml"  # no assets: it reads from anywhere
    path.write_text(xml)
    return path


def test_diff_drive_speed_is_its_wheels_odometry(tmp_path):
    """With speed = 'wheels', v of the state is r (omega_l + omega_r) / 2 of the wheel
    joints, not the chassis' velocimeter (which also reads the rocking)."""
    w = World(str(_odometry_drive(tmp_path)), 1)
    assert w.robot.description.speed == "wheels"
    human = np.array([[8.0, 8.0, 0.0, 0.0]])
    w.reset(np.array([0.0, 0.0, 0.0]), human)
    for _ in range(10):
        w.step(np.array([0.8, 0.5]), human)  # to 0.8 m/s, turning
    mujoco.mj_forward(w.model, w.data)  # sensors at the current qvel
    m, r = w.model, w.robot
    dofs = [m.jnt_dofadr[m.actuator_trnid[r.actuators[s]][0]] for s in ("left", "right")]
    odometry = r.radius * 0.5 * (w.data.qvel[dofs[0]] + w.data.qvel[dofs[1]])
    assert odometry == pytest.approx(0.8, abs=0.05)
    assert r.state(w.data)[2] == pytest.approx(odometry, abs=1e-12)
    chassis = w.data.sensordata[r._vel]
    assert chassis != pytest.approx(odometry, abs=1e-6)


def test_a_diff_drive_on_tendons_is_a_model_error(tmp_path):
    """Odometry needs a wheel hinge per drive actuator: a tendon drive is named."""
    from sea_mujoco.robots.base import DiffDrive

    xml = (
        DiffDrive.xml.read_text()
        .replace(
            '<velocity name="left_wheel" joint="left_wheel"',
            '<velocity name="left_wheel" tendon="left_drive"',
        )
        .replace(
            "<actuator>",
            '<tendon><fixed name="left_drive"><joint joint="left_wheel" coef="1"/></fixed></tendon>'
            "<actuator>",
        )
    )
    path = tmp_path / "tendon_drive.xml"
    path.write_text(xml)

    class TendonDrive(DiffDrive):
        name = "tendon_drive"
        xml = path

    with pytest.raises(ModelError, match=r"'left_wheel' drives no joint"):
        World(TendonDrive, 1)


def test_unknown_robot_lists_the_valid_ones():
    with pytest.raises(ConfigError, match=r"unknown robot 'tank'.*diff_drive.*unicycle"):
        robot_class("tank")


def test_a_malformed_or_missing_robot_model_is_a_model_error(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body name='base'><geom size='0.1'/></body></worldbody>")

    class Bad(Unicycle):
        name = "bad"
        xml = bad

    with pytest.raises(ModelError, match="could not build the bad world"):
        build_model(Bad, 1)

    class Missing(Unicycle):
        name = "missing"
        xml = tmp_path / "nope.xml"

    with pytest.raises(ModelError, match="does not exist"):
        build_model(Missing, 1)


def test_the_world_adds_the_sensors_and_a_robot_without_its_drive_is_a_model_error(tmp_path):
    xml = tmp_path / "plain.xml"
    xml.write_text(
        "<mujoco><worldbody><body name='base' pos='0 0 0.2'><joint name='slide_x' type='slide'/>"
        "<geom size='0.1'/><site name='sensor_site'/></body></worldbody></mujoco>"
    )

    class Plain(Unicycle):
        name = "plain"
        xml = tmp_path / "plain.xml"

    with pytest.warns(UserWarning, match="declares no human sensor noise"):
        model = build_model(Plain, 1)
    for name in ("base_pos", "base_heading", "base_vel", "base_linvel"):
        assert model.sensor(name).id >= 0
    with pytest.raises(ModelError, match="no actuator named 'forward' for its drive"):
        Plain(model)


def test_register_a_new_robot():
    @register_robot
    class Tank(Unicycle):
        name = "tank_test"

    try:
        assert robot_class("tank_test") is Tank
        assert isinstance(World("tank_test", 1).robot, Robot)
    finally:
        ROBOTS.pop("tank_test")
    with pytest.raises(ConfigError):
        register_robot(int)


def test_heading_is_unwrapped_across_pi():
    w = World("unicycle", 1, Config())
    w.reset(np.array([0.0, 0.0, 3.0]), np.array([[5.0, 5.0, 0.0, 0.0]]))
    thetas = []
    for _ in range(20):
        w.step(np.array([0.0, 2.0]), np.array([[5.0, 5.0, 0.0, 0.0]]))
        thetas.append(w.robot_state()[3])
    assert np.all(np.diff(thetas) > 0) and thetas[-1] > np.pi + 1
    assert mujoco.mj_name2id(w.model, mujoco.mjtObj.mjOBJ_SENSOR, "human0_rel") >= 0


def test_a_speed_source_that_is_not_known_is_a_model_error(tmp_path):
    from sea_mujoco.robots.description import RobotDescription

    with pytest.raises(
        ModelError, match=r"speed must be one of \('chassis', 'wheels'\), got 'gps'"
    ):
        RobotDescription(name="r", xml=tmp_path / "r.xml", kind="diff_drive", speed="gps")
    assert World("diff_drive", 1).robot.description.speed == "chassis"  # the default
