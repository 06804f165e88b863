import numpy as np
import pytest

from sea_mujoco.config import CONTACT_DISTANCE, HUMAN_RADIUS
from sea_mujoco.errors import ConfigError, TrackError
from sea_mujoco.world.humans import (
    InteractiveHuman,
    OrcaCrowd,
    ReactiveHuman,
    TrackHuman,
    WaypointHuman,
    min_jerk,
    orca_half_plane,
    orca_velocity,
    paper_human,
)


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


def _collides(rel_p, rel_v, radius, tau):
    """B, at rel_p from A, comes within `radius` during [0, tau] at relative velocity rel_v."""
    t = np.clip((rel_p @ rel_v) / max(rel_v @ rel_v, 1e-12), 0.0, tau)
    return np.linalg.norm(rel_p - t * rel_v) < radius - 1e-9


@pytest.mark.parametrize(
    ("p_b", "v_a", "v_b"),
    [((4.0, 0.0), (1.0, 0.0), (-1.0, 0.0)), ((3.0, 1.0), (1.2, 0.3), (-0.5, -0.2))],
)
def test_orca_half_plane_is_the_smallest_change_out_of_the_velocity_obstacle(p_b, v_a, v_b):
    """Van den Berg et al.: u is the smallest change of v_a - v_b that leaves VO^tau; each
    agent takes half. Oracle: a polar grid search for the smallest such change."""
    p_a, p_b, v_a, v_b = np.zeros(2), np.array(p_b), np.array(v_a), np.array(v_b)
    radius, tau = 0.6, 3.0
    n, b = orca_half_plane(p_a, v_a, p_b, v_b, radius, tau, 0.1)
    assert np.linalg.norm(n) == pytest.approx(1.0)
    rel_p, rel_v = p_b - p_a, v_a - v_b
    assert _collides(rel_p, rel_v, radius, tau)  # a case where avoiding is needed
    u_len = 2.0 * (b - n @ v_a)  # A's half of u, along n
    best = np.inf
    for r in np.linspace(0.0, 1.0, 2001):
        for a in np.linspace(0.0, 2 * np.pi, 721):
            if r < best and not _collides(
                rel_p, rel_v + r * np.array([np.cos(a), np.sin(a)]), radius, tau
            ):
                best = r
    assert u_len == pytest.approx(best, abs=2e-3)
    # the relative velocity after both halves grazes the obstacle's boundary
    new_rel = rel_v + u_len * n
    t = np.clip(rel_p @ new_rel / (new_rel @ new_rel), 0.0, tau)
    assert np.linalg.norm(rel_p - t * new_rel) == pytest.approx(radius, abs=1e-6)


def test_orca_velocity_is_the_projection_on_one_half_plane():
    n, b = np.array([0.0, 1.0]), 0.3  # v_y >= 0.3
    np.testing.assert_allclose(
        orca_velocity(np.array([0.5, -0.2]), [(n, b)], 2.0), [0.5, 0.3], atol=1e-6
    )
    np.testing.assert_allclose(orca_velocity(np.array([0.5, 0.8]), [], 2.0), [0.5, 0.8], atol=1e-9)


def test_two_orca_walkers_swap_places_symmetrically_without_touching():
    crowd = OrcaCrowd([(-4.0, 0.05), (4.0, -0.05)], [(4.0, 0.0), (-4.0, 0.0)], speeds=1.0)
    a, b = crowd.human(0), crowd.human(1)
    gaps, asym = [], 0.0
    for k in range(1, 300):
        sa, sb = a.state(0.05 * k, None), b.state(0.05 * k, None)  # queried between updates
        gaps.append(np.linalg.norm(sa[:2] - sb[:2]))
        asym = max(asym, float(np.abs(sa[:2] + sb[:2]).max()))
    assert min(gaps) >= 2 * HUMAN_RADIUS - 1e-3  # reciprocal: each dodges half
    assert asym < 1e-6  # the point-symmetric start stays point-symmetric
    np.testing.assert_allclose(sa[:2], [4.0, 0.0], atol=0.05)
    np.testing.assert_allclose(sb[:2], [-4.0, 0.0], atol=0.05)


def test_an_orca_walker_steps_around_the_robot():
    crowd = OrcaCrowd([(-4.0, 0.1)], [(4.0, 0.1)], speeds=1.0, robot_responsibility=1.0)
    h, robot = crowd.human(0), np.array([0.0, 0.0])
    closest = min(np.linalg.norm(h.state(0.1 * k, robot)[:2] - robot) for k in range(1, 150))
    assert closest >= CONTACT_DISTANCE - 1e-3
    with pytest.raises(ConfigError, match="robot_responsibility"):
        OrcaCrowd([(0, 0)], [(1, 1)], robot_responsibility=2.0)


def test_interactive_human_walks_with_keys_and_stands_where_dropped():
    h = InteractiveHuman((1.0, 2.0), step=0.3)
    np.testing.assert_allclose(h.state(0.0), [1.0, 2.0, 0.0, 0.0])
    h.key("right")
    h.key("right")
    np.testing.assert_allclose(h.state(1.0), [1.6, 2.0, 0.6, 0.0])
    h.grab((3.0, 2.5))
    np.testing.assert_allclose(h.state(1.5), [3.0, 2.5, 2.8, 1.0])  # the drag: (3 - 1.6) / 0.5 m/s
    np.testing.assert_allclose(h.state(2.5), [3.0, 2.5, 0.0, 0.0])  # then it stands
    h.key("up")
    h.key("stop")
    np.testing.assert_allclose(h.state(3.0)[2:], [0.0, 0.0])
    with pytest.raises(ConfigError, match="direction"):
        h.key("jump")
