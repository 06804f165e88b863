"""Every usage error of the CLI: exit code 2, one line naming the flag, no traceback,
no partial output. Run in-process through `cli.main` (the checks read the
environment at call time), so each case costs no import."""

import os
import subprocess
import sys

import imageio_ffmpeg
import numpy as np
import pytest

from sea_mujoco import Config, __version__
from sea_mujoco.cli import main
from sea_mujoco.errors import RenderError
from sea_mujoco.experiments.experiment import run_paper
from sea_mujoco.viz.render import write_video


def _fails(argv, capsys, *needles, code=2):
    """Run the CLI; assert the exit code and a one-line message holding every needle."""
    assert main(argv) == code
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"sea-mujoco {argv[0]}: error:"), err
    for needle in needles:
        assert needle in err, err
    return err


def _files(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*"))


@pytest.fixture
def a_file(tmp_path):
    """A plain file, so that a folder below it cannot be created."""
    path = tmp_path / "plain.txt"
    path.write_text("x")
    return path


@pytest.mark.parametrize(
    ("argv", "out"),
    [
        (["run"], "sub"),
        (["reproduce"], "sub"),
        (["compare"], "sub/c.json"),
        (["bench", "--quick"], "sub/b.json"),
        (["suite", "run"], "sub/s.json"),
        (["video", "--duration", "0.2"], "sub/v.mp4"),
    ],
)
def test_an_out_that_cannot_be_created_fails_before_any_work(argv, out, a_file, capsys):
    target = a_file / out  # below a plain file
    _fails([*argv, "--out", str(target)], capsys, "--out", "cannot be created: Not a directory")
    assert _files(a_file.parent) == ["plain.txt"]


def test_an_out_folder_that_is_not_writable(tmp_path, capsys, monkeypatch):
    import tempfile

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "TemporaryFile", refuse)  # root ignores chmod
    _fails(["run", "--out", str(tmp_path)], capsys, "--out", "not writable", "Permission denied")


@pytest.mark.parametrize("command", ["run", "compare"])
def test_an_unknown_scenario_before_any_work(command, tmp_path, capsys):
    out = tmp_path / ("r" if command == "run" else "c.json")
    _fails([command, "--scenario", "park", "--out", str(out)], capsys, "--scenario 'park'")
    assert _files(tmp_path) == []


def test_a_folder_given_for_a_file(tmp_path, capsys):
    _fails(["bench", "--out", str(tmp_path)], capsys, "--out", "is a folder")


@pytest.mark.parametrize(
    ("value", "needle"),
    [
        ("nan", "--duration must be a finite number > 0, got nan"),
        ("inf", "--duration must be a finite number > 0, got inf"),
        ("0", "--duration must be a finite number > 0, got 0.0"),
        ("-1", "--duration must be a finite number > 0, got -1.0"),
        ("1000", "--duration 1000 s is longer than the scenario's time limit of 30 s"),
        ("0.01", "--duration 0.01 s is shorter than one control step"),
    ],
)
def test_durations_are_positive_finite_and_within_the_scenario(value, needle, tmp_path, capsys):
    out = tmp_path / "v.mp4"
    _fails(["video", "--duration", value, "--out", str(out)], capsys, needle)
    assert _files(tmp_path) == []


@pytest.mark.parametrize(
    ("flag", "value", "needle"),
    [
        ("--fps", "nan", "--fps must be a finite number > 0"),
        ("--fps", "0", "--fps must be a finite number > 0"),
        ("--width", "8", "--width must be >= 16 pixels"),
        ("--scenario", "park", "--scenario 'park' is unknown; valid ones are"),
        ("--camera", "side", "--camera 'side' is unknown; valid ones are ['auto', 'showcase'"),
        ("--still", "x.gif", "--still"),
        ("--out", "x.avi", "the file must end in one of .mp4"),
    ],
)
def test_bad_video_values_name_the_flag(flag, value, needle, tmp_path, capsys):
    argv = ["video", "--duration", "0.2", "--out", str(tmp_path / "v.mp4")]
    if flag in ("--still", "--out"):
        value = str(tmp_path / value)
    _fails([*argv, flag, value], capsys, needle)
    assert _files(tmp_path) == []  # neither the MP4 nor the still


def _frame_size(path):
    return next(imageio_ffmpeg.read_frames(str(path)))["size"]


def test_odd_sizes_are_rounded_to_even_with_a_message(tmp_path, capsys):
    out = tmp_path / "v.mp4"
    argv = ["video", "--width", "97", "--height", "65", "--duration", "0.2", "--out", str(out)]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "--width 97 rounded to 96" in err and "--height 65 rounded to 64" in err
    assert _frame_size(out) == (96, 64)


def test_a_failure_while_rendering_leaves_no_file(tmp_path):
    def frames(k):
        if k == 3:
            raise RenderError("boom at frame 3")
        return np.zeros((32, 32, 3), np.uint8)

    with pytest.raises(RenderError, match="boom"):
        write_video(tmp_path / "v.mp4", frames, 10, 10.0, (32, 32), progress=False)
    assert _files(tmp_path) == []
    with pytest.raises(RenderError, match="even frame size, got 33x32"):
        write_video(tmp_path / "v.mp4", frames, 2, 10.0, (33, 32), progress=False)
    assert _files(tmp_path) == []


@pytest.mark.parametrize(
    ("value", "argv", "needle"),
    [
        ("bogus", ["suite", "list"], "MUJOCO_GL='bogus' is not a rendering back-end"),
        ("bogus", ["run"], "valid ones are ['egl', 'glfw', 'osmesa']"),
        ("glfw", ["video", "--duration", "0.2"], "MUJOCO_GL=glfw needs a display"),
    ],
)
def test_mujoco_gl_is_validated(value, argv, needle, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", value)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.chdir(tmp_path)
    _fails(argv, capsys, needle)
    assert _files(tmp_path) == []


def test_mujoco_gl_osmesa_without_its_library(tmp_path, capsys, monkeypatch):
    import ctypes.util

    real = ctypes.util.find_library
    monkeypatch.setattr(ctypes.util, "find_library", lambda n: None if n == "OSMesa" else real(n))
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    _fails(["suite", "list"], capsys, "MUJOCO_GL=osmesa", "OSMesa library is not installed")


@pytest.mark.parametrize(
    ("toml", "needles"),
    [
        ("d_min = 0.5\n", ["d_min must be > 0.6 m", "touch"]),
        ("ts = 2.0\n", ["ts must be < forget_after", "forgotten"]),
        ("d_min = [\n", ["is not valid TOML"]),
    ],
)
def test_meaningless_configs_are_refused_naming_the_file(toml, needles, tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(toml)
    out = tmp_path / "out"
    _fails(["run", "--config", str(path), "--out", str(out)], capsys, str(path), *needles)
    assert not out.exists()


def test_ts_longer_than_the_scenario_is_refused(tmp_path, capsys):
    path = tmp_path / "slow.toml"
    path.write_text("ts = 40.0\nforget_after = 100.0\n")
    argv = ["video", "--config", str(path), "--out", str(tmp_path / "v.mp4")]
    _fails(argv, capsys, "ts = 40 s is not shorter than the scenario (30 s)")


def test_plot_of_a_truncated_or_foreign_file(tmp_path, capsys):
    good = run_paper(Config(), "sea", duration=0.5).save(tmp_path / "g.npz")
    data = good.read_bytes()
    (tmp_path / "t.npz").write_bytes(data[: len(data) // 2])
    _fails(["plot", str(tmp_path / "t.npz")], capsys, "t.npz is not a readable episode log")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    _fails(["plot", str(tmp_path / "other.npz")], capsys, "is not an episode log: missing")
    _fails(["plot", str(tmp_path / "none.npz")], capsys, "does not exist")
    assert _files(tmp_path) == ["g.npz", "other.npz", "t.npz"]


def test_bench_without_daqp_names_the_extra(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "daqp", None)  # import daqp now raises ImportError
    _fails(
        ["bench", "--quick"], capsys, "optional package 'daqp'", 'pip install "sea_mujoco[bench]"'
    )


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"sea-mujoco {__version__}"


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["video", "--width", "abc"], "argument --width: invalid int value: 'abc'"),
        (["suite", "walk"], "argument action: invalid choice: 'walk'"),
        ([], "the following arguments are required: command"),
    ],
)
def test_argument_errors_are_one_line_too(argv, needle, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and needle in err and "--help" in err


def test_without_mujoco_gl_and_display_the_cli_renders_with_egl(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    out = tmp_path / "v.mp4"
    argv = ["video", "--duration", "0.2", "--width", "32", "--height", "32", "--out", str(out)]
    proc = subprocess.run(
        [sys.executable, "-m", "sea_mujoco", *argv], env=env, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    assert _frame_size(out) == (32, 32)
