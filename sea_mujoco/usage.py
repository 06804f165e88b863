"""Usage checks of the command line, run before any command does work.

Each check raises `UsageError` (exit code 2) with one line that names the flag
and the value, or returns the value to use. `check(args)` runs the checks that
apply to the parsed arguments of any subcommand.
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from sea_mujoco.config import Config
from sea_mujoco.errors import SeaMujocoError
from sea_mujoco.viz import gl

#: Subcommands whose --out is a folder (the others write one file). `sweep`
#: (DESIGN.md: `sweep EXPERIMENT.toml --out DIR`) is listed for when it lands.
OUT_FOLDERS = ("run", "reproduce", "plot", "sweep", "interactive")
#: Subcommands that render with MuJoCo's OpenGL context.
RENDERING = ("video",)
#: File suffixes the encoders accept.
VIDEO_SUFFIXES = (".mp4", ".mov", ".mkv")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
#: Optional packages a subcommand needs: (module, extra of pyproject.toml).
NEEDS = {"bench": ("daqp", "bench")}
#: The smallest frame side (pixels) the renderer accepts.
MIN_SIZE = 16


class UsageError(SeaMujocoError, ValueError):
    """A command-line value that cannot work; the message names the flag."""


def writable_folder(path: str | Path, flag: str = "--out") -> Path:
    """Create the folder if missing and check that a file can be written in it."""
    path = Path(path)
    problem = _folder_problem(path)
    if problem:
        raise UsageError(f"{flag} {str(path)!r}: {problem}")
    return path


def writable_file(
    path: str | Path, flag: str = "--out", suffixes: tuple[str, ...] | None = None
) -> Path:
    """Check that `path` can be written: not a folder, an accepted suffix, a writable folder."""
    path = Path(path)
    if path.is_dir():
        raise UsageError(f"{flag} {str(path)!r} is a folder; give a file name")
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise UsageError(f"{flag} {str(path)!r}: the file must end in one of {', '.join(suffixes)}")
    problem = _folder_problem(path.parent)
    if problem:
        raise UsageError(f"{flag} {str(path)!r}: its folder {str(path.parent)!r} {problem}")
    return path


def _folder_problem(path: Path) -> str | None:
    """Why no file can be written in folder `path` (created if missing), or None."""
    if path.exists() and not path.is_dir():
        return "is a file, not a folder"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"cannot be created: {exc.strerror or exc}"
    try:
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        return f"is not writable: {exc.strerror or exc}"
    return None


def positive_finite(value: float, flag: str) -> float:
    """`value` if it is a finite number > 0."""
    if not math.isfinite(value) or value <= 0.0:
        raise UsageError(f"{flag} must be a finite number > 0, got {value!r}")
    return value


def even_size(value: int, flag: str) -> int:
    """A frame side in pixels, >= MIN_SIZE, rounded down to even (H.264 with 4:2:0 needs it)."""
    if value < MIN_SIZE:
        raise UsageError(f"{flag} must be >= {MIN_SIZE} pixels, got {value}")
    if value % 2:
        note(f"{flag} {value} rounded to {value - 1}: H.264 frames need even sizes")
        return value - 1
    return value


def duration(value: float, flag: str, limit: float, ts: float) -> float:
    """A simulated duration (s): finite, at least one control step, at most `limit`."""
    positive_finite(value, flag)
    if value > limit:
        raise UsageError(
            f"{flag} {value:g} s is longer than the scenario's time limit of {limit:g} s"
        )
    if value < ts:
        raise UsageError(f"{flag} {value:g} s is shorter than one control step (ts = {ts:g} s)")
    return value


def optional(module: str, extra: str, command: str) -> None:
    """Check that an optional package imports; name the pip extra that installs it."""
    try:
        importlib.import_module(module)
    except ImportError:
        raise UsageError(
            f'{command} needs the optional package {module!r}: pip install "sea_mujoco[{extra}]"'
        ) from None


def backend(rendering: bool) -> None:
    """The MUJOCO_GL back-end can load (and, when rendering, has what it needs)."""
    try:
        gl.check_backend(display_needed=rendering)
    except SeaMujocoError as exc:
        raise UsageError(str(exc)) from None


def note(message: str) -> None:
    """One line on stderr about a value that was adjusted."""
    print(f"sea-mujoco: note: {message}", file=sys.stderr)


def check(args: argparse.Namespace) -> None:
    """Every usage check that applies to `args` (any subcommand); adjusts sizes in place.

    Order: environment and packages, config, values, then the outputs (checking
    an output creates its folder, so it comes last).
    """
    from sea_mujoco.cli import load_config

    command = args.command
    backend(command in RENDERING)
    if command in NEEDS:
        optional(*NEEDS[command], command)
    cfg = load_config(getattr(args, "config", None))
    robot = getattr(args, "robot", None)
    if hasattr(args, "track"):  # the experiment flags: the experiment is checked whole
        exp = _experiment(args)
        cfg, robot = exp.cfg(), exp.robot
        _check_timing(args, exp, cfg)
    if command == "video":
        _check_video(args, robot)
    out = getattr(args, "out", None)
    if out is not None:
        if command in OUT_FOLDERS:
            writable_folder(out)
        else:
            writable_file(out, suffixes=VIDEO_SUFFIXES if command == "video" else None)
    if getattr(args, "still", None) is not None:
        writable_file(args.still, "--still", IMAGE_SUFFIXES)


def _experiment(args: argparse.Namespace):
    """The experiment of the flags, or a UsageError naming the flag or key."""
    from sea_mujoco.cli import experiment_from_args
    from sea_mujoco.world.scenarios import ALL_SCENARIOS

    if args.scenario is not None and args.scenario not in ALL_SCENARIOS:
        raise UsageError(
            f"--scenario {args.scenario!r} is unknown; valid ones are {sorted(ALL_SCENARIOS)}"
        )
    if getattr(args, "duration", None) is not None:
        positive_finite(args.duration, "--duration")
    try:
        return experiment_from_args(args)
    except SeaMujocoError as exc:
        raise UsageError(str(exc)) from None


def _check_timing(args: argparse.Namespace, exp, cfg: Config) -> None:
    """--duration (if any) and T_s fit in the scenario's time limit (any duration when
    the experiment brings its own humans)."""
    from sea_mujoco.world.scenarios import ALL_SCENARIOS

    limit = ALL_SCENARIOS[exp.scenario](np.random.RandomState(exp.seeds[0])).time_limit
    if exp.humans:
        limit = math.inf
    if getattr(args, "duration", None) is not None:
        duration(args.duration, "--duration", limit, cfg.ts)
    elif exp.duration is None and cfg.ts >= limit:
        raise UsageError(f"ts = {cfg.ts:g} s is not shorter than the scenario ({limit:g} s)")


def _check_video(args: argparse.Namespace, robot: str | None) -> None:
    """Frame size, frame rate and a camera the robot's world has."""
    from sea_mujoco.viz.render import camera_names
    from sea_mujoco.world.scene import build_model

    args.width = even_size(args.width, "--width")
    args.height = even_size(args.height, "--height")
    positive_finite(args.fps, "--fps")
    cameras = camera_names(build_model(robot or "unicycle", 1))
    if args.camera not in cameras:
        raise UsageError(f"--camera {args.camera!r} is unknown; valid ones are {cameras}")
