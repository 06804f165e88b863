"""Offscreen rendering of episodes, with the belief drawn into the MuJoCo scene.

Overlays are extra geoms appended to `renderer.scene` after `update_scene`
(not paint on the image): each human's Gamma(k) (22) as a translucent ellipse
(SEA) or the constant SSA-equivalent circle, with an outline ring of the region
the human's body may cover (so SSA's small circle stays visible around the
body), the d_min circle around the robot (red while a safety row is active),
the trails of robot and humans, and the goal. `Overlays` holds what is drawn;
it comes from an episode log (`Overlays.from_log`) or from a live
`SafetyFilter` (`Overlays.from_filter`), and `render(physics, overlays=...)`
draws a suite environment's `env.physics`.

Cameras: the model's own (`top`, `chase`) and two computed ones that frame the
robot, every human and the goal: `auto` (top-down, the default) and
`showcase` (perspective, where the bodies are recognisable).

Text (algorithm, t, k, legend) and the live `--panel` are drawn on the image
by `sea_mujoco.viz.annotate`. MP4 (H.264) goes through the ffmpeg that
imageio-ffmpeg ships; frames are piped to it, so encoding runs in its own
process beside the rendering.
"""

from __future__ import annotations

import dataclasses
import os
import queue
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

import mujoco
import numpy as np

from sea_mujoco.config import HUMAN_RADIUS, Config
from sea_mujoco.control.safety import gamma_ellipse, ssa_equivalent_radius
from sea_mujoco.errors import RenderError
from sea_mujoco.experiments.episode import EpisodeLog
from sea_mujoco.files import atomic_path

ROBOT_RGBA = np.array([0.2, 0.4, 0.9, 0.9], dtype=np.float32)
HUMAN_RGBA = np.array([0.9, 0.3, 0.2, 0.9], dtype=np.float32)
GAMMA_RGBA = np.array([0.9, 0.3, 0.2, 0.25], dtype=np.float32)
SAFE_RGBA = np.array([0.2, 0.8, 0.3, 0.9], dtype=np.float32)
ACTIVE_RGBA = np.array([0.95, 0.1, 0.1, 0.9], dtype=np.float32)
RING_SEGMENTS = 48
GOAL_RGBA = np.array([0.1, 0.9, 0.2, 0.8], dtype=np.float32)
REGION_RGBA = np.array([0.95, 0.55, 0.45, 0.9], dtype=np.float32)
#: Computed cameras that frame the robot, the humans and the goal.
FRAMING = ("auto", "showcase")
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


@dataclasses.dataclass
class Overlays:
    """What the overlays of one frame draw (world frame, m).

    Attributes:
        robot_xy: (2,) robot position.
        d_min: radius of the ring around the robot.
        active: a safety row is active (the ring turns red).
        goal: (2,) the robot's goal, or None.
        regions: per human with a prediction: (centre (2,), semi-axes (2,), angle rad).
        trails: polylines (N, 2) with their RGBA colour.
        landmarks: further points (2,) the computed cameras keep in view.
    """

    robot_xy: np.ndarray
    d_min: float
    active: bool = False
    goal: np.ndarray | None = None
    regions: list[tuple[np.ndarray, np.ndarray, float]] = dataclasses.field(default_factory=list)
    trails: list[tuple[np.ndarray, np.ndarray]] = dataclasses.field(default_factory=list)
    landmarks: list[np.ndarray] = dataclasses.field(default_factory=list)

    @classmethod
    def from_log(cls, log: EpisodeLog, k: int, cfg: Config, goal: Sequence[float]) -> Overlays:
        """The overlays of step k of a recorded run."""
        start = max(0, k - TRAIL_LENGTH)
        points = list(range(start, k, TRAIL_STRIDE)) + [k]
        trails = [(log.robot[points, :2], ROBOT_RGBA)]
        trails += [(log.humans[points, j, :2], HUMAN_RGBA) for j in range(log.humans.shape[1])]
        return cls(
            robot_xy=log.robot[k, :2],
            d_min=cfg.d_min,
            active=bool(log.active[k].any()),
            goal=np.asarray(goal[:2], dtype=float),
            regions=_regions(log.algorithm, log.x_pred[k], log.X_pred[k], cfg),
            trails=trails,
        )

    @classmethod
    def from_filter(cls, env) -> Overlays:
        """The overlays of a live `filter.SafetyFilter` after its last step (no trails)."""
        physics, cfg, diag = env.physics, env.cfg, env.diagnostics
        regions = []
        if "x_pred" in diag:
            regions = _regions(env.filter, diag["x_pred"], diag["X_pred"], cfg)
        scenario = env.task.scenario
        goal = np.asarray(scenario.goal, dtype=float)
        return cls(
            robot_xy=physics.robot_xy(),
            d_min=cfg.d_min,
            active=bool(np.any(diag.get("active", False))),
            goal=goal,
            regions=regions,
            landmarks=[np.asarray(scenario.start[:2]), goal, *scenario.human_goals],
        )


def _regions(algorithm: str, x_pred: np.ndarray, X_pred: np.ndarray, cfg: Config):  # noqa: N803
    """(centre, semi-axes, angle) of each human's Gamma(k) (SEA) or SSA circle."""
    if algorithm == "none":
        return []
    out = []
    for pred, cov in zip(x_pred, X_pred, strict=True):
        if not np.all(np.isfinite(pred)):
            continue
        if algorithm == "ssa":
            radii, angle = np.full(2, ssa_equivalent_radius(cfg)), 0.0
        else:
            radii, angle = gamma_ellipse(cov[:2, :2])
        out.append((pred[:2], radii, angle))
    return out


def _ring(scene, centre, radii, angle, z, rgba, width, segments=RING_SEGMENTS) -> None:
    t = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    local = np.column_stack([radii[0] * np.cos(t), radii[1] * np.sin(t)])
    xy = centre + local @ _rot_z(angle)[:2, :2].T
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        _add_line(scene, [*a, z], [*b, z], rgba, width)


def draw_overlays(scene: mujoco.MjvScene, overlays: Overlays) -> None:
    """Append the geoms of `overlays` to `scene` (after `update_scene`)."""
    # d_min circle around the robot, red while a safety row is active. A ring of
    # lines: a filled translucent disk this size cost ~15% of the frame rate.
    rgba = ACTIVE_RGBA if overlays.active else SAFE_RGBA
    _ring(scene, overlays.robot_xy, np.full(2, overlays.d_min), 0.0, 0.03, rgba, 4.0)
    if overlays.goal is not None:
        size, pos = [0.25, 0.02, 0], [*overlays.goal, 0.02]
        _add_geom(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, size, pos, GOAL_RGBA)
    for centre, radii, angle in overlays.regions:
        _add_geom(
            scene,
            mujoco.mjtGeom.mjGEOM_ELLIPSOID,
            [max(radii[0], 0.05), max(radii[1], 0.05), 0.01],
            [centre[0], centre[1], 0.03],
            GAMMA_RGBA,
            _rot_z(angle),
        )
        # Where the body may be: Gamma(k) grown by the body's radius, outlined
        # on the floor so that a small region (SSA's) shows around the body.
        _ring(scene, centre, radii + HUMAN_RADIUS, angle, 0.04, REGION_RGBA, 3.0, 32)
    # trails, as line segments (cheap to draw)
    for xy, rgba in overlays.trails:
        for a, b in zip(xy[:-1], xy[1:], strict=True):
            _add_line(scene, [*a, 0.05], [*b, 0.05], rgba)


def add_overlays(
    scene: mujoco.MjvScene, log: EpisodeLog, k: int, cfg: Config, goal: Sequence[float]
) -> None:
    """Append the overlays of step k of `log` to `scene` (see the module docstring)."""
    draw_overlays(scene, Overlays.from_log(log, k, cfg, goal))


def framing_camera(
    points: np.ndarray, aspect: float, fovy: float, style: str = "auto", margin: float = 1.5
) -> mujoco.MjvCamera:
    """A free camera that keeps every point (N, 2) in view.

    Args:
        points: world xy (m) to keep in view.
        aspect: width / height of the image.
        fovy: vertical field of view (degrees).
        style: "auto" (straight down, x right, y up) or "showcase" (perspective
            from the south-west, 30 degrees down).
        margin: free border around the points (m).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    lo, hi = points.min(axis=0) - margin, points.max(axis=0) + margin
    centre, half = (lo + hi) / 2.0, (hi - lo) / 2.0
    tan = np.tan(np.radians(fovy) / 2.0)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    if style == "auto":
        cam.lookat[:] = [centre[0], centre[1], 0.0]
        cam.distance = max(half[1], half[0] / aspect) / tan
        cam.azimuth, cam.elevation = 90.0, -90.0
    else:
        # Seen 30 degrees down, ground depth shrinks by sin(30) = 0.5 on the image.
        r = max(float(half.max()), 3.0)
        cam.lookat[:] = [centre[0], centre[1], 0.5]
        cam.distance = max(r / aspect, 0.5 * r + 1.0) / tan
        cam.azimuth, cam.elevation = 60.0, -30.0
    return cam


def camera_names(model: mujoco.MjModel) -> list[str]:
    """The cameras `render_frames` accepts: the computed ones, then the model's."""
    return [*FRAMING, *(model.camera(i).name for i in range(model.ncam))]


def _camera(model: mujoco.MjModel, camera: str, points: np.ndarray, width: int, height: int):
    """The camera argument of `Renderer.update_scene` for a camera name."""
    if camera in FRAMING:
        return framing_camera(points, width / height, float(model.vis.global_.fovy), camera)
    try:
        model.camera(camera)
    except KeyError:
        names = camera_names(model)
        raise RenderError(f"unknown camera {camera!r}; valid ones are {names}") from None
    return camera


def render(
    physics,
    overlays: Overlays | None = None,
    camera: str = "auto",
    width: int = 640,
    height: int = 480,
    renderer: mujoco.Renderer | None = None,
) -> np.ndarray:
    """An RGB image (height, width, 3) of a suite environment's `physics`, with overlays.

    `auto` and `showcase` frame the robot, the humans and the overlays' landmarks
    (the episode's start, goal and human goals: a steady view).
    Pass a `renderer` (from `make_renderer`) to reuse its GL context across calls.
    """
    model, data = physics.model.ptr, physics.data.ptr
    points = [physics.robot_xy(), *physics.human_xy()]
    if overlays is not None:
        points += overlays.landmarks
    cam = _camera(model, camera, np.array(points), width, height)
    renderer = renderer or make_renderer(model, width, height)
    renderer.update_scene(data, camera=cam)
    if overlays is not None:
        draw_overlays(renderer.scene, overlays)
    return renderer.render()


class StateRecorder:
    """Records the physics state of each step (for rendering after the run)."""

    def __init__(self) -> None:
        self.states: list[np.ndarray] = []

    def __call__(self, k: int, env) -> None:
        """`episode.run_episode`'s on_step: the physics state before period k."""
        model, data = env.physics.model.ptr, env.physics.data.ptr
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(model, spec))
        mujoco.mj_getState(model, data, state, spec)
        self.states.append(state)


@dataclasses.dataclass
class RecordedWorld:
    """The compiled model of a recorded run (what the renderer needs of its world)."""

    model: mujoco.MjModel


def run_points(log: EpisodeLog, goal: Sequence[float]) -> np.ndarray:
    """Every robot and human position of a run and its goal, (N, 2) m: what to frame."""
    return np.vstack([log.robot[:, :2], log.humans[:, :, :2].reshape(-1, 2), [goal[:2]]])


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
    labels: bool = True,
    title: str | None = None,
    frame_points: np.ndarray | None = None,
) -> Callable[[int], np.ndarray]:
    """A function k -> RGB frame (height, width, 3) of step k of a recorded run.

    Args:
        camera: "auto", "showcase" or a camera of the model (`camera_names`).
        overlays: draw the belief, the d_min ring, trails and goal into the scene.
        labels: draw the header (title, t, k) and the legend (`annotate.FrameLabels`).
        title: the header's title (default: the algorithm).
        frame_points: (N, 2) world points the computed cameras keep in view
            (default: the run's, `run_points`).
    """
    from sea_mujoco.viz.annotate import FrameLabels

    model = world.model
    points = run_points(log, goal) if frame_points is None else frame_points
    cam = _camera(model, camera, points, width, height)
    renderer = make_renderer(model, width, height)
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    text = FrameLabels(log, width, height, title) if labels else None

    def frame(k: int) -> np.ndarray:
        mujoco.mj_setState(model, data, states[k], spec)
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera=cam)
        if overlays:
            add_overlays(renderer.scene, log, k, cfg, goal)
        image = renderer.render()
        return text.draw(image, k) if text is not None else image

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


def record_run(
    robot: str = "unicycle",
    scenario: str = "crossing",
    algorithm: str = "sea",
    seed: int = 0,
    cfg: Config | None = None,
    duration: float | None = None,
    progress: bool = False,
    experiment=None,
):
    """One episode of the one loop (`Experiment.run`) with the physics state of every step
    recorded: the `experiment`'s, or robot, scenario and duration under `cfg`.

    `progress` shows a bar over the simulated steps.

    Returns:
        (world, log, states, scenario): world a `RecordedWorld`, scenario the episode's.
    """
    from tqdm import tqdm

    from sea_mujoco.experiments.experiment import Experiment

    if experiment is None:
        experiment = Experiment(
            robot=robot,
            scenario=scenario,
            duration=duration,
            config=cfg.to_dict() if cfg else {},
        )
    elif duration is not None:
        experiment = experiment.replace(duration=duration)
    recorder = StateRecorder()
    on_step = recorder
    bar = None
    if progress:
        ts = experiment.cfg().ts
        seconds = experiment.draw(np.random.RandomState(seed)).time_limit
        bar = tqdm(total=round(seconds / ts), desc=f"simulating {algorithm}", unit="step")

        def on_step(k, env) -> None:
            recorder(k, env)
            bar.update()

    try:
        env, log = experiment.run(algorithm, seed, on_step)
    finally:
        if bar is not None:
            bar.close()
    world = RecordedWorld(env.physics.model.ptr)
    return world, log, recorder.states, env.task.scenario


def video_frames(
    runs: Sequence[tuple],
    cfg: Config,
    camera: str = "auto",
    width: int = 640,
    height: int = 480,
    labels: bool = True,
    panel: bool = False,
) -> tuple[Callable[[int], np.ndarray], int, tuple[int, int]]:
    """The frames of one or more recorded runs side by side, and an optional live panel.

    Args:
        runs: (world, log, states, scenario) of each run (`record_run`).
        camera: as in `render_frames`; computed cameras frame every run alike.
        labels: titled panels, t, k and the legend on each part.
        panel: a side panel (`annotate.Panel`) of every run's distance, margin and
            QP feasibility, max(240, height / 2) pixels wide (even).
    Returns:
        (frame function k -> RGB image, number of frames, (width, height) of a frame).
    """
    from sea_mujoco.viz.annotate import Panel

    points = np.vstack([run_points(log, scen.goal) for _, log, _, scen in runs])
    parts = []
    for world, log, states, scen in runs:
        title = log.algorithm.upper() if len(runs) == 1 else _TITLES.get(log.algorithm)
        frames = render_frames(
            world,
            states,
            log,
            cfg,
            scen.goal,
            camera,
            width,
            height,
            labels=labels,
            title=title,
            frame_points=points,
        )
        parts.append((frames, log.steps))
    n = max(steps for _, steps in parts)
    side = None
    if panel:
        panel_w = max(240, (height // 2) // 2 * 2)
        side = Panel([(log.algorithm, log) for _, log, _, _ in runs], cfg, panel_w, height)

    def frame(k: int) -> np.ndarray:
        images = [f(min(k, steps - 1)) for f, steps in parts]
        if side is not None:
            images.append(side.frame(k))
        return images[0] if len(images) == 1 else np.hstack(images)

    total_w = width * len(parts) + (side.width if side is not None else 0)
    return frame, n, (total_w, height)


#: Panel titles of `--compare`.
_TITLES = {
    "ssa": "SSA (constant margin)",
    "sea": "SEA (learned margin)",
    "none": "no safety filter",
}


def make_video(
    out: str | Path,
    cfg: Config,
    robot: str = "unicycle",
    scenario: str = "crossing",
    algorithm: str = "sea",
    camera: str = "auto",
    width: int = 640,
    height: int = 480,
    fps: float = 10.0,
    seed: int = 0,
    compare: bool = False,
    duration: float | None = None,
    progress: bool | None = None,
    still: str | Path | None = None,
    labels: bool = True,
    panel: bool = False,
    experiment=None,
) -> Path:
    """Render one run (or SSA | SEA side by side with `compare`) to an MP4; one frame per step.

    With `compare`, both runs share the scenario and the noise seed and each
    half is `width` wide, so the video is 2 * width wide (plus the panel's
    width with `panel`). An `experiment` (`experiments.experiment.Experiment`)
    replaces robot, scenario and duration. `still` also saves the middle frame
    as a PNG. Both files are written atomically. The progress bars (simulation, then
    rendering) show on a terminal only (`progress=None`).
    """
    if fps <= 0:
        raise RenderError(f"fps must be > 0, got {fps}")
    show = sys.stderr.isatty() if progress is None else progress
    algos = ("ssa", "sea") if compare else (algorithm,)
    runs = [record_run(robot, scenario, a, seed, cfg, duration, show, experiment) for a in algos]
    frames, n, size = video_frames(runs, cfg, camera, width, height, labels, panel)
    middle: list[np.ndarray] = []

    def frame(k: int) -> np.ndarray:
        image = frames(k)
        if still is not None and k == n // 2:
            middle.append(image)
        return image

    path = write_video(out, frame, n, fps, size, show)
    if still is not None:
        import imageio.v3 as iio

        with atomic_path(still) as tmp:
            iio.imwrite(tmp, middle[0])
    return path
