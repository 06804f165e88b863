import os
import subprocess
import sys

import imageio_ffmpeg
import mujoco
import numpy as np
import pytest

from sea_mujoco.config import Config
from sea_mujoco.errors import RenderError
from sea_mujoco.render import add_overlays, make_renderer, make_video, record_run, render_frames
from sea_mujoco.safety import gamma_ellipse, ssa_equivalent_radius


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
