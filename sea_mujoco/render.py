"""Offscreen rendering of episodes, with the belief drawn into the MuJoCo scene.

Overlays are extra geoms appended to `renderer.scene` after `update_scene`
(not paint on the image): each human's Gamma(k) (22) as a translucent ellipse
(SEA) or the constant SSA-equivalent circle, the d_min circle around the robot
(red while a safety row is active), the trails of robot and humans, and the
goal. MP4 (H.264) goes through the ffmpeg that imageio-ffmpeg ships; frames are
piped to it, so encoding runs in its own process beside the rendering.
"""

from __future__ import annotations

import os
import queue
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

import mujoco
import numpy as np

from sea_mujoco.config import Config
from sea_mujoco.episode import EpisodeLog
from sea_mujoco.errors import RenderError
from sea_mujoco.files import atomic_path
from sea_mujoco.safety import gamma_ellipse, ssa_equivalent_radius

ROBOT_RGBA = np.array([0.2, 0.4, 0.9, 0.9], dtype=np.float32)
HUMAN_RGBA = np.array([0.9, 0.3, 0.2, 0.9], dtype=np.float32)
GAMMA_RGBA = np.array([0.9, 0.3, 0.2, 0.25], dtype=np.float32)
SAFE_RGBA = np.array([0.2, 0.8, 0.3, 0.9], dtype=np.float32)
ACTIVE_RGBA = np.array([0.95, 0.1, 0.1, 0.9], dtype=np.float32)
RING_SEGMENTS = 48
GOAL_RGBA = np.array([0.1, 0.9, 0.2, 0.8], dtype=np.float32)
TRAIL_LENGTH = 150  # steps of trail drawn
TRAIL_STRIDE = 3  # steps per trail segment
#: x264 preset: "ultrafast" keeps the encoder off the CPU the renderer needs
#: (video_fps_ratio 0.76-0.81 with "veryfast", 0.9+ with this; files ~2x larger).
PRESET = "ultrafast"


def make_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """A `mujoco.Renderer` without shadows, or a `RenderError` that names MUJOCO_GL.

    The model's offscreen buffer is enlarged to the requested size first.
    """
    if width < 16 or height < 16:
        raise RenderError(f"width and height must be >= 16 pixels, got {width}x{height}")
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    try:
        renderer = mujoco.Renderer(model, height=height, width=width, max_geom=20000)
    except Exception as exc:  # the GL back-ends raise a variety of errors
        backend = os.environ.get("MUJOCO_GL", "(unset)")
        raise RenderError(
            f"offscreen rendering could not start with MUJOCO_GL={backend}: {exc}. "
            "Set the environment variable MUJOCO_GL to a back-end this machine has "
            "(egl for headless GPUs or Mesa, osmesa for software, glfw with a display)."
        ) from None
    # The shadow map splits the translucent overlays in two; the scene reads
    # better (and renders faster in software) without it.
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
    return renderer


def _add_geom(scene: mujoco.MjvScene, kind: int, size, pos, rgba, mat=None) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    mat = np.eye(3).ravel() if mat is None else np.asarray(mat, dtype=float).ravel()
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom],
        kind,
        np.asarray(size, dtype=float),
        np.asarray(pos, dtype=float),
        mat,
        np.asarray(rgba, dtype=np.float32),
    )
    geom = scene.geoms[scene.ngeom]
    geom.emission, geom.specular, geom.shininess = 0.6, 0.0, 0.0  # flat, evenly lit
    scene.ngeom += 1


def _add_line(scene: mujoco.MjvScene, start, end, rgba, width: float = 3.0) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        geom,
        mujoco.mjtGeom.mjGEOM_LINE,
        np.zeros(3),
        np.zeros(3),
        np.eye(3).ravel(),
        np.asarray(rgba, np.float32),
    )
    mujoco.mjv_connector(
        geom, mujoco.mjtGeom.mjGEOM_LINE, width, np.asarray(start, float), np.asarray(end, float)
    )
    scene.ngeom += 1


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def add_overlays(
    scene: mujoco.MjvScene, log: EpisodeLog, k: int, cfg: Config, goal: Sequence[float]
) -> None:
    """Append the overlays of step k of `log` to `scene` (see the module docstring)."""
    robot = log.robot[k]
    active = bool(log.active[k].any())
    # d_min circle around the robot, red while a safety row is active. A ring of
    # lines: a filled translucent disk this size cost ~15% of the frame rate.
    ring = np.linspace(0.0, 2.0 * np.pi, RING_SEGMENTS + 1)
    xy = robot[:2] + cfg.d_min * np.column_stack([np.cos(ring), np.sin(ring)])
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        _add_line(scene, [*a, 0.03], [*b, 0.03], ACTIVE_RGBA if active else SAFE_RGBA, 4.0)
    # goal
    _add_geom(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, [0.25, 0.02, 0], [*goal[:2], 0.02], GOAL_RGBA)
    # uncertainty of each human's prediction
    for j in range(log.humans.shape[1]):
        pred = log.x_pred[k, j]
        if not np.all(np.isfinite(pred)):
            continue
        if log.algorithm == "ssa":
            radii, angle = np.full(2, ssa_equivalent_radius(cfg)), 0.0
        else:
            radii, angle = gamma_ellipse(log.X_pred[k, j, :2, :2])
        _add_geom(
            scene,
            mujoco.mjtGeom.mjGEOM_ELLIPSOID,
            [max(radii[0], 0.05), max(radii[1], 0.05), 0.01],
            [pred[0], pred[1], 0.03],
            GAMMA_RGBA,
            _rot_z(angle),
        )
    # trails, as line segments (cheap to draw) every TRAIL_STRIDE steps
    start = max(0, k - TRAIL_LENGTH)
    paths = [(log.robot[:, :2], ROBOT_RGBA)]
    paths += [(log.humans[:, j, :2], HUMAN_RGBA) for j in range(log.humans.shape[1])]
    for xy, rgba in paths:
        points = list(range(start, k, TRAIL_STRIDE)) + [k]
        for a, b in zip(points[:-1], points[1:], strict=True):
            _add_line(scene, [*xy[a], 0.05], [*xy[b], 0.05], rgba)


class StateRecorder:
    """Records the physics state of each step (for rendering after the run)."""

    def __init__(self) -> None:
        self.states: list[np.ndarray] = []

    def __call__(self, k: int, world, step) -> None:
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(world.model, spec))
        mujoco.mj_getState(world.model, world.data, state, spec)
        self.states.append(state)


def render_frames(
    world,
    states: Sequence[np.ndarray],
    log: EpisodeLog,
    cfg: Config,
    goal: Sequence[float],
    camera: str,
    width: int,
    height: int,
    overlays: bool = True,
) -> Callable[[int], np.ndarray]:
    """A function k -> RGB frame (height, width, 3) of step k of a recorded run."""
    model = world.model
    try:
        model.camera(camera)
    except KeyError:
        names = [model.camera(i).name for i in range(model.ncam)]
        raise RenderError(f"unknown camera {camera!r}; the model has {names}") from None
    renderer = make_renderer(model, width, height)
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION

    def frame(k: int) -> np.ndarray:
        mujoco.mj_setState(model, data, states[k], spec)
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera=camera)
        if overlays:
            add_overlays(renderer.scene, log, k, cfg, goal)
        return renderer.render()

    return frame


def write_video(
    path: str | Path,
    frames: Callable[[int], np.ndarray],
    n_frames: int,
    fps: float,
    size: tuple[int, int],
    progress: bool | None = None,
) -> Path:
    """Encode frames(0..n_frames-1) to an H.264 MP4 at `fps`; returns the path.

    The file is written atomically (`files.atomic_path`): an error while
    rendering or encoding leaves no file. The progress bar shows on a terminal
    only (`progress=None`).

    Raises:
        RenderError: an odd size (H.264 4:2:0 needs even sides), or encoding failed.
    """
    width, height = size
    if width % 2 or height % 2:
        raise RenderError(f"H.264 needs an even frame size, got {width}x{height}")
    show = sys.stderr.isatty() if progress is None else progress
    with atomic_path(path) as tmp:
        _encode(tmp, frames, n_frames, fps, size, show, Path(path).name)
    return Path(path)


def _encode(tmp: Path, frames, n_frames: int, fps: float, size, show: bool, name: str) -> None:
    import imageio_ffmpeg
    from tqdm import tqdm

    writer = imageio_ffmpeg.write_frames(
        str(tmp),
        size,
        fps=fps,
        codec="libx264",
        pix_fmt_in="rgb24",
        pix_fmt_out="yuv420p",
        macro_block_size=1,
        ffmpeg_log_level="error",
        output_params=["-preset", PRESET],
    )
    writer.send(None)
    # Encode while the next frame renders: a writer thread feeds ffmpeg's pipe.
    frames_q: queue.Queue = queue.Queue(maxsize=4)
    failure: list[BaseException] = []

    def feed() -> None:
        try:
            while (image := frames_q.get()) is not None:
                writer.send(image)
        except BaseException as exc:  # surfaced in the main thread below
            failure.append(exc)
            while frames_q.get() is not None:  # drain so the producer never blocks
                pass

    thread = threading.Thread(target=feed, daemon=True)
    thread.start()
    try:
        for k in tqdm(range(n_frames), disable=not show, desc=f"rendering {name}", unit="frame"):
            frames_q.put(np.ascontiguousarray(frames(k)))
            if failure:
                break
    finally:
        frames_q.put(None)
        thread.join()
        writer.close()
    if failure:
        raise RenderError(f"encoding {name} failed: {failure[0]}")


def record_run(robot: str, scenario: str, algorithm: str, seed: int, cfg: Config, duration=None):
    """`episode.run_scenario` with the physics state of every step recorded.

    Returns:
        (world, log, states, scenario).
    """
    from sea_mujoco.episode import run_scenario

    recorder = StateRecorder()
    world, log, scen = run_scenario(robot, scenario, algorithm, seed, cfg, duration, recorder)
    return world, log, recorder.states, scen


def make_video(
    out: str | Path,
    cfg: Config,
    robot: str = "unicycle",
    scenario: str = "crossing",
    algorithm: str = "sea",
    camera: str = "top",
    width: int = 640,
    height: int = 480,
    fps: float = 10.0,
    seed: int = 0,
    compare: bool = False,
    duration: float | None = None,
    progress: bool | None = None,
    still: str | Path | None = None,
) -> Path:
    """Render one run (or SSA | SEA side by side with `compare`) to an MP4; one frame per step.

    With `compare`, both runs share the scenario and the noise seed and each
    half is `width` wide, so the video is 2 * width wide. `still` also saves
    the middle frame as a PNG.
    """
    if fps <= 0:
        raise RenderError(f"fps must be > 0, got {fps}")
    algos = ("ssa", "sea") if compare else (algorithm,)
    parts = []
    for algo in algos:
        world, log, states, scen = record_run(robot, scenario, algo, seed, cfg, duration)
        frames = render_frames(world, states, log, cfg, scen.goal, camera, width, height)
        parts.append((frames, log.steps))
    n = max(steps for _, steps in parts)

    middle: list[np.ndarray] = []

    def frame(k: int) -> np.ndarray:
        image = np.hstack([f(min(k, steps - 1)) for f, steps in parts])
        if still is not None and k == n // 2:
            middle.append(image)
        return image

    path = write_video(out, frame, n, fps, (width * len(parts), height), progress)
    if still is not None:
        import imageio.v3 as iio

        with atomic_path(still) as tmp:
            iio.imwrite(tmp, middle[0])
    return path
