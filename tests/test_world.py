import numpy as np
import pytest

from sea_mujoco.config import Config
from sea_mujoco.errors import ConfigError, MeasurementError
from sea_mujoco.experiments.episode import metrics
from sea_mujoco.experiments.experiment import run_paper
from sea_mujoco.world.scene import World
from sea_mujoco.world.sensing import HumanStateRebuilder, departure_variance, range_bearing


def test_sensor_noise_comes_from_the_mjcf_and_is_seeded():
    w = World("unicycle", 3, seed=4)
    assert w.model.nmocap == 3
    for j in range(3):
        assert w.model.sensor_noise[w.model.sensor(f"human{j}_rel").id] == pytest.approx(0.01)
    humans = np.array([[2.0, 1.0, 0, 0], [-3.0, 2.0, 0, 0], [0.5, -4.0, 0, 0]])
    w.reset(np.array([0.0, 0.0, 0.3]), humans, seed=4)
    a = [w.measure() for _ in range(3)]
    w.reset(np.array([0.0, 0.0, 0.3]), humans, seed=4)
    b = [w.measure() for _ in range(3)]
    assert a == b


def test_measurements_are_unbiased_range_bearing_with_the_declared_noise():
    w = World("unicycle", 1, seed=0)
    x_r = np.array([1.0, -2.0, 0.0, 0.7])
    human = np.array([4.0, 1.5])
    w.reset(np.array([x_r[0], x_r[1], x_r[3]]), np.array([[*human, 0.0, 0.0]]))
    d_true, b_true = range_bearing(x_r, human)
    samples = np.array([w.measure()[0] for _ in range(4000)])
    assert samples[:, 0].mean() == pytest.approx(d_true, abs=1e-3)
    assert samples[:, 1].mean() == pytest.approx(b_true, abs=1e-3)
    assert samples[:, 0].std() == pytest.approx(0.01, rel=0.1)  # radial std = sigma
    assert samples[:, 1].std() * d_true == pytest.approx(0.01, rel=0.1)


def test_a_tilted_chassis_reads_the_human_levelled():
    """The diff drive pitched by 0.15 rad about its axle and rolled by 0.05 rad (as it
    rocks when it brakes): with the sensor noise off, the reading is the human's exact
    planar range and bearing from the site; the tilted frame's own x and y are off by
    6 cm."""
    import mujoco

    w = World("diff_drive", 1)
    w.sensors.noise = [0.0]
    w.reset(np.array([0.0, 0.0, 0.4]), np.array([[4.0, 2.0, 0.0, 0.0]]))
    free = int(np.flatnonzero(w.model.jnt_type == mujoco.mjtJoint.mjJNT_FREE)[0])
    q = w.model.jnt_qposadr[free] + 3
    quat = np.empty(4)
    mujoco.mju_euler2Quat(quat, np.array([0.05, 0.15, 0.4]), "xyz")
    w.data.qpos[q : q + 4] = quat
    mujoco.mj_forward(w.model, w.data)
    site = w.data.site("sensor_site")
    x_axis = site.xmat.reshape(3, 3)[:, 0]  # the heading the robot's state reads
    pose = np.array([*site.xpos[:2], np.arctan2(x_axis[1], x_axis[0])])
    human = w.data.site("human0_torso_site").xpos[:2]
    d, b = w.measure()[0]
    assert (d, b) == pytest.approx(range_bearing(pose, human), abs=1e-9)
    raw = w.data.sensor("human0_rel").data[:2]
    assert np.hypot(*(raw - d * np.array([np.cos(b), np.sin(b)]))) > 0.05  # read as they are


def test_range_and_field_of_view_limit_what_is_seen():
    cfg = Config(sensor_range=5.0, sensor_half_fov=np.pi / 2)
    w = World("unicycle", 3, cfg)
    humans = np.array([[3.0, 0.0, 0, 0], [-3.0, 0.0, 0, 0], [7.0, 0.0, 0, 0]])  # ahead, behind, far
    w.reset(np.array([0.0, 0.0, 0.0]), humans)
    seen = w.measure()
    assert seen[0] is not None and seen[1] is None and seen[2] is None


def test_rebuilt_human_state_has_position_and_velocity():
    r = HumanStateRebuilder(0.1)
    x_r = np.array([0.0, 0.0, 0.0, np.pi / 2])
    first = r.update(x_r, 2.0, 0.0)  # first sighting: taken as standing
    np.testing.assert_allclose(first, [0.0, 2.0, 0.0, 0.0], atol=1e-12)
    x = r.update(x_r, 2.0, np.arctan2(0.05, 2.0))
    np.testing.assert_allclose(x[:2], [-0.05, 2.0], atol=1e-3)
    np.testing.assert_allclose(x[2:], [-0.5, 0.0], atol=0.02)
    assert np.all(np.isnan(r.update(x_r, None, None)))
    assert np.all(np.isnan(r.update(x_r, float("nan"), 0.0)))


def _sight(rebuilder, positions):
    """Feed world positions (N, 2) to a rebuilder from a robot at rest at the origin;
    returns the (N, 4) rebuilt states."""
    pose = np.zeros(3)
    return np.array([rebuilder.update(pose, *range_bearing(pose, p)) for p in positions])


def test_departure_variance_is_that_of_noise_through_the_low_pass():
    """Seeded white noise through the difference and the low pass (beta = 0.7): the
    departure of each new difference from the filtered velocity, per age, against
    `departure_variance` (6, 3.34, ..., 2.71 at rest)."""
    rng, b = np.random.default_rng(2), 0.7
    n = rng.normal(0.0, 1.0, (200_000, 9))
    v, spread, newest = n[:, 1] - n[:, 0], 2.0, 1.0
    for k in range(2, 9):
        raw = n[:, k] - n[:, k - 1]
        assert np.var(raw - v) == pytest.approx(departure_variance(spread, newest), rel=0.02)
        v = b * v + (1 - b) * raw
        spread = (1 - b) ** 2 + (b * newest - (1 - b)) ** 2 + b * b * (spread - newest**2)
        newest = 1 - b
    for _ in range(60):  # settled
        spread = (1 - b) ** 2 + (b * newest - (1 - b)) ** 2 + b * b * (spread - newest**2)
    assert departure_variance(spread, newest) == pytest.approx(
        1 + (2 - b) ** 2 + (1 - b) ** 3 / (1 + b), rel=1e-3
    )


def test_noise_alone_rarely_restarts_the_velocity_filter():
    """A walker at 1.2 m/s seen with 0.01 m of noise, 20,000 sightings: the output
    equals the raw difference (a restart) at about the false-alarm rate 1e-3."""
    rng = np.random.default_rng(7)
    t = np.arange(20_000) * 0.1
    p = np.c_[3.0 + 1.2 * t, 2.0 + 0.0 * t] + rng.normal(0, 0.01, (t.size, 2))
    out = _sight(HumanStateRebuilder(0.1, 0.7, 0.01, 1e-3), p)
    raw = np.diff(p, axis=0) / 0.1
    restarted = np.all(np.abs(out[1:, 2:] - raw) < 1e-9, axis=1)[1:]  # after the first
    rate = restarted.mean()
    assert 3e-4 < rate < 3e-3, rate


def test_a_turn_is_seen_within_a_period():
    """A walker at 2 m/s along +y turns to 3 m/s along -x: one period later the rebuilt
    velocity is the new one within 0.5 m/s; the low pass alone still lags by > 1.5 m/s."""
    rng = np.random.default_rng(3)
    v = np.r_[np.tile([0.0, 2.0], (20, 1)), np.tile([-3.0, 0.0], (3, 1))]
    p = np.array([4.0, -2.0]) + np.cumsum(v * 0.1, axis=0) + rng.normal(0, 0.01, v.shape)
    seen = _sight(HumanStateRebuilder(0.1, 0.7, 0.01, 1e-3), p)
    low_pass = _sight(HumanStateRebuilder(0.1, 0.7, 0.01, 0.0), p)
    np.testing.assert_allclose(seen[19, 2:], [0.0, 2.0], atol=0.3)
    assert np.hypot(*(seen[21, 2:] - [-3.0, 0.0])) < 0.5
    assert np.hypot(*(low_pass[21, 2:] - [-3.0, 0.0])) > 1.5
    with pytest.raises(MeasurementError, match="false_alarm must be in"):
        HumanStateRebuilder(0.1, 0.7, 0.01, 1.0)
    with pytest.raises(ConfigError, match="manoeuvre_false_alarm must be in"):
        Config(manoeuvre_false_alarm=-0.1)


def test_mocap_follows_the_humans_and_contacts_are_detected():
    w = World("unicycle", 1)
    w.reset(np.array([0.0, 0.0, 0.0]), np.array([[5.0, 0.0, 0.0, 0.0]]))
    assert not w.in_contact().any()
    w.set_humans(np.array([[0.4, 0.0, -1.0, 0.0]]))
    w.step(np.zeros(2), np.array([[0.4, 0.0, 0.0, 0.0]]))
    np.testing.assert_allclose(w.data.mocap_pos[0, :2], [0.4, 0.0])
    assert w.in_contact().all()


def test_bad_world_parameters():
    with pytest.raises(ConfigError, match="n_humans"):
        World("unicycle", 0)
    with pytest.raises(ConfigError, match="decimation"):
        World("unicycle", 1, decimation=0)


@pytest.mark.parametrize("robot", ["unicycle", "diff_drive"])
def test_closed_loop_on_both_robots_with_the_same_controller(robot):
    cfg = Config()
    log = run_paper(cfg, "sea", seed=1, robot=robot, duration=12.0)
    m = metrics(log, cfg)
    assert log.u.shape == (120, 2) and np.all(np.isfinite(log.u))
    assert m["collisions"] == 0 and log.meta["contacts"] == 0
    assert np.all(np.abs(log.u) <= cfg.u_max + 1e-9)


def test_sensing_takes_the_pose_not_the_fourth_state():
    """A holonomic state [x, y, vx, vy, psi]: the bearing is measured from psi."""
    from sea_mujoco.errors import MeasurementError
    from sea_mujoco.robots.base import Holonomic

    x = np.array([1.0, 2.0, 0.5, -0.3, np.pi / 2])
    pose = Holonomic.pose(x)
    d, b = range_bearing(pose, np.array([1.0, 5.0]))
    assert d == pytest.approx(3.0) and b == pytest.approx(0.0)
    r = HumanStateRebuilder(0.1)
    np.testing.assert_allclose(r.update(pose, 3.0, 0.0)[:2], [1.0, 5.0], atol=1e-12)
    with pytest.raises(MeasurementError, match="robot.pose"):
        range_bearing(x, np.array([1.0, 5.0]))
