import numpy as np
import pytest

from sea_mujoco.config import Config
from sea_mujoco.errors import ConfigError
from sea_mujoco.experiments.episode import metrics
from sea_mujoco.experiments.experiment import run_paper
from sea_mujoco.world.scene import World
from sea_mujoco.world.sensing import HumanStateRebuilder, range_bearing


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
