import numpy as np
import pytest

from sea_mujoco.errors import ConfigError, TrackError
from sea_mujoco.world.humans import ReactiveHuman, TrackHuman, WaypointHuman, min_jerk, paper_human


def test_min_jerk_profile():
    s, ds = min_jerk(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(s, [0.0, 0.5, 1.0])
    np.testing.assert_allclose(ds, [0.0, 1.875, 0.0])
    h = 1e-6
    fd = (min_jerk(0.3 + h)[0] - min_jerk(0.3 - h)[0]) / (2 * h)
    assert fd == pytest.approx(min_jerk(0.3)[1], rel=1e-6)


def test_paper_human_overshoots_and_settles():
    h = paper_human()
    np.testing.assert_allclose(h.state(0.0)[:2], [0.0, -3.0])
    np.testing.assert_allclose(h.state(100.0), [-5.0, 5.0, 0.0, 0.0])
    path = np.array([h.state(t)[:2] for t in np.arange(0, 20, 0.05)])
    beyond = path[:, 1].max() - 5.0
    assert 0.4 < beyond < 0.7  # went past (-5, 5) along its direction
    # velocity is the derivative of position
    t, dt = 6.0, 1e-5
    fd = (h.state(t + dt)[:2] - h.state(t - dt)[:2]) / (2 * dt)
    np.testing.assert_allclose(h.state(t)[2:], fd, rtol=1e-5)


def test_reactive_human_reaches_its_goal_and_steps_around_the_robot():
    h = ReactiveHuman((0.0, 0.0), (8.0, 0.0), speed=1.0, dt=0.1)
    robot = np.array([4.0, 0.05])
    states = [h.state(0.1 * k, robot) for k in range(200)]
    closest = min(np.linalg.norm(s[:2] - robot) for s in states)
    assert closest > 0.6  # never walks through the robot
    np.testing.assert_allclose(states[-1][:2], [8.0, 0.0], atol=0.1)
    plain = ReactiveHuman((0.0, 0.0), (8.0, 0.0), avoid_strength=0.0)
    assert min(np.linalg.norm(plain.state(0.1 * k, robot)[:2] - robot) for k in range(200)) < 0.1
    with pytest.raises(ConfigError):
        ReactiveHuman((0, 0), (1, 1), speed=0.0)


def test_track_replay_interpolates(tmp_path):
    path = tmp_path / "h.csv"
    path.write_text("t,x,y\n0,0,0\n1,1,0\n3,1,2\n")
    h = TrackHuman(path)
    np.testing.assert_allclose(h.state(0.5), [0.5, 0.0, 1.0, 0.0])
    np.testing.assert_allclose(h.state(2.0), [1.0, 1.0, 0.0, 1.0])
    np.testing.assert_allclose(h.state(9.0), [1.0, 2.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,x,y\n0,0,0\n", "at least 2 samples"),
        ("0,0\n1,1\n", "expected 3 columns"),
        ("0,0,a\n1,1,1\n", "not numbers"),
        ("0,0,0\n0,1,1\n", "increase strictly"),
        ("0,0,nan\n1,1,1\n", "finite"),
    ],
)
def test_bad_tracks_give_clear_errors(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(TrackError, match=message):
        TrackHuman(path)


def test_missing_track_file(tmp_path):
    with pytest.raises(TrackError, match="does not exist"):
        TrackHuman(tmp_path / "none.csv")


def test_waypoint_validation():
    with pytest.raises(ConfigError, match="waypoints"):
        WaypointHuman([(0, 0)], [])
    with pytest.raises(ConfigError, match="durations"):
        WaypointHuman([(0, 0), (1, 1)], [-1.0])


def test_human_radius_is_the_collision_cylinder_of_the_model():
    import mujoco

    from sea_mujoco.config import HUMAN_RADIUS
    from sea_mujoco.world.scene import HUMAN_XML

    model = mujoco.MjModel.from_xml_path(str(HUMAN_XML))
    assert model.geom("body_collision").size[0] == HUMAN_RADIUS
