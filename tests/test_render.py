import os
import subprocess
import sys

import imageio_ffmpeg
import mujoco
import numpy as np
import pytest

from sea_mujoco.config import Config
from sea_mujoco.control.safety import gamma_ellipse, ssa_equivalent_radius
from sea_mujoco.errors import RenderError
from sea_mujoco.viz.render import add_overlays, make_renderer, make_video, record_run, render_frames


def _read(path):
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    frames = [
        np.frombuffer(f, np.uint8).reshape(meta["size"][1], meta["size"][0], 3) for f in reader
    ]
    return meta, frames


def test_short_clip_has_the_size_and_frames_asked_for(tmp_path, capsys):
    path = make_video(tmp_path / "a.mp4", Config(), duration=1.5, width=160, height=96, fps=10)
    meta, frames = _read(path)
    assert meta["size"] == (160, 96) and meta["codec"].startswith("h264")
    assert len(frames) == 15
    assert all(f.std() > 5.0 for f in frames)  # not blank
    assert capsys.readouterr().err == ""  # no progress bar off a terminal


def test_compare_is_two_runs_side_by_side(tmp_path):
    path = make_video(tmp_path / "c.mp4", Config(), compare=True, duration=1.0, width=96, height=64)
    meta, frames = _read(path)
    assert meta["size"] == (192, 64) and len(frames) == 10
    left, right = frames[-1][:, :96], frames[-1][:, 96:]
    assert not np.array_equal(left, right)  # SSA and SEA draw different uncertainty


def _ring(geoms, robot, cfg):
    """The line segments that start on the d_min circle around the robot."""
    return [
        g
        for g in geoms
        if g.type == mujoco.mjtGeom.mjGEOM_LINE
        and abs(np.linalg.norm(g.pos[:2] - robot[:2]) - cfg.d_min) < 1e-4
    ]


def _overlay_geoms(algorithm, k):
    cfg = Config()
    world, log, states, scen = record_run("unicycle", "crossing", algorithm, 0, cfg, duration=25)
    renderer = make_renderer(world.model, 64, 64)
    data = mujoco.MjData(world.model)
    mujoco.mj_setState(world.model, data, states[k], mujoco.mjtState.mjSTATE_INTEGRATION)
    mujoco.mj_forward(world.model, data)
    renderer.update_scene(data, camera="top")
    before = renderer.scene.ngeom
    add_overlays(renderer.scene, log, k, cfg, scen.goal)
    geoms = [renderer.scene.geoms[i] for i in range(before, renderer.scene.ngeom)]
    return cfg, log, geoms


@pytest.mark.parametrize("k", [5, 200])
def test_sea_uncertainty_ellipse_has_the_radius_of_gamma(k):
    cfg, log, geoms = _overlay_geoms("sea", k)
    ellipses = [g for g in geoms if g.type == mujoco.mjtGeom.mjGEOM_ELLIPSOID]
    assert len(ellipses) == 1
    radii, _ = gamma_ellipse(log.X_pred[k, 0, :2, :2])
    np.testing.assert_allclose(ellipses[0].size[:2], np.maximum(radii, 0.05), rtol=1e-5)
    np.testing.assert_allclose(ellipses[0].pos[:2], log.x_pred[k, 0, :2], atol=1e-6)
    ring = _ring(geoms, log.robot[k], cfg)
    assert len(ring) == 48  # the d_min circle
    lines = [g for g in geoms if g.type == mujoco.mjtGeom.mjGEOM_LINE]
    assert len(lines) > len(ring)  # and the trails (k > 0)


def test_sea_region_shrinks_and_ssa_region_is_constant():
    _, log, early = _overlay_geoms("sea", 5)
    _, _, late = _overlay_geoms("sea", 200)
    size = [
        next(g.size[0] for g in gs if g.type == mujoco.mjtGeom.mjGEOM_ELLIPSOID)
        for gs in (early, late)
    ]
    assert size[0] > 3 * size[1]
    for k in (5, 200):
        cfg, _, geoms = _overlay_geoms("ssa", k)
        (circle,) = [g for g in geoms if g.type == mujoco.mjtGeom.mjGEOM_ELLIPSOID]
        assert circle.size[0] == pytest.approx(max(ssa_equivalent_radius(cfg), 0.05))


def test_active_constraint_turns_the_d_min_circle_red():
    cfg, log, _ = _overlay_geoms("ssa", 0)
    k_active = int(np.argmax(log.active[:, 0]))
    assert log.active[k_active, 0]
    _, _, geoms = _overlay_geoms("ssa", k_active)
    ring = _ring(geoms, log.robot[k_active], cfg)
    assert ring and all(g.rgba[0] > 0.9 and g.rgba[1] < 0.2 for g in ring)
    _, _, calm = _overlay_geoms("ssa", 0)  # far from the human: not active, green
    assert all(g.rgba[1] > 0.7 for g in _ring(calm, log.robot[0], cfg))


def test_unknown_camera_names_the_valid_ones():
    cfg = Config()
    world, log, states, scen = record_run("unicycle", "crossing", "sea", 0, cfg, duration=0.5)
    with pytest.raises(RenderError, match=r"unknown camera 'side'.*top.*chase"):
        render_frames(world, states, log, cfg, scen.goal, "side", 64, 64)


def test_a_back_end_that_cannot_start_names_the_variable(tmp_path):
    env = dict(os.environ, MUJOCO_GL="glfw", DISPLAY="")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "sea_mujoco",
            "video",
            "--duration",
            "0.2",
            "--out",
            str(tmp_path / "x.mp4"),
        ],
        env=env,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert (
        "MUJOCO_GL=glfw" in proc.stderr and "Set the environment variable MUJOCO_GL" in proc.stderr
    )
    assert "Traceback" not in proc.stderr


def test_suite_physics_renders_with_the_filter_overlays():
    from sea_mujoco import suite
    from sea_mujoco.experiments.filter import SafetyFilter, goal_policy
    from sea_mujoco.viz.render import Overlays, render

    env = SafetyFilter(suite.load("unicycle", "crossing", task_kwargs={"random": 0}), "sea")
    ts = env.reset()
    for _ in range(5):
        ts = env.step(goal_policy(ts.observation, env.cfg))
    overlays = Overlays.from_filter(env)
    assert len(overlays.regions) == 1  # the human's Gamma(k)
    np.testing.assert_allclose(overlays.regions[0][0], env.diagnostics["x_pred"][0, :2])
    plain = render(env.physics, None, "auto", 96, 64)
    drawn = render(env.physics, overlays, "auto", 96, 64)
    assert plain.shape == drawn.shape == (64, 96, 3)
    # the d_min ring (green, or red while a row is active) and the goal
    green = (drawn[..., 1] > 150) & (drawn[..., 0] < 120)
    red = (drawn[..., 0] > 150) & (drawn[..., 1] < 100)
    plain_green = (plain[..., 1] > 150) & (plain[..., 0] < 120)
    plain_red = (plain[..., 0] > 150) & (plain[..., 1] < 100)
    assert green.sum() + red.sum() > plain_green.sum() + plain_red.sum() + 20


def test_panel_adds_its_width(tmp_path):
    path = make_video(tmp_path / "p.mp4", Config(), duration=0.5, width=160, height=120, panel=True)
    meta, frames = _read(path)
    assert meta["size"] == (160 + 240, 120) and len(frames) == 5


def test_labels_touch_only_the_header_and_the_legend():
    from sea_mujoco.viz.annotate import FrameLabels

    cfg = Config()
    world, log, states, scen = record_run("unicycle", "crossing", "sea", 0, cfg, duration=1.0)
    args = (world, states, log, cfg, scen.goal, "auto", 320, 240)
    plain = render_frames(*args, labels=False)(5)
    labelled = render_frames(*args, labels=True)(5)
    labels = FrameLabels(log, 320, 240)
    assert labels.header_text(5).startswith("SEA   t =   0.5 s   k =   5")
    header = slice(0, labels.header_h)
    legend_top = 240 - labels.legend.shape[0]
    assert not np.array_equal(plain[header], labelled[header])
    assert not np.array_equal(plain[legend_top:, :40], labelled[legend_top:, :40])
    np.testing.assert_array_equal(
        plain[labels.header_h : legend_top], labelled[labels.header_h : legend_top]
    )


def test_auto_camera_keeps_every_point_in_view():
    from sea_mujoco.viz.render import framing_camera

    points = np.array([[-5.0, -5.0], [0.0, 5.0], [-5.0, 8.1]])
    cam = framing_camera(points, 4 / 3, 45.0)
    half_h = cam.distance * np.tan(np.radians(22.5))
    assert np.all(np.abs(points[:, 1] - cam.lookat[1]) <= half_h)
    assert np.all(np.abs(points[:, 0] - cam.lookat[0]) <= half_h * 4 / 3)


def test_progress_covers_the_simulation_and_the_rendering(tmp_path, capsys):
    make_video(tmp_path / "a.mp4", Config(), duration=0.3, width=64, height=48, progress=True)
    err = capsys.readouterr().err
    assert "simulating sea" in err and "3/3" in err
    assert "rendering a.mp4" in err
