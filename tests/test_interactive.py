"""`sea-mujoco interactive` in a real mujoco.viewer window under Xvfb, with scripted input."""

import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

from sea_mujoco.errors import ConfigError
from sea_mujoco.experiments.interactive import read_script

XVFB = shutil.which("Xvfb")


@pytest.fixture(scope="module")
def display():
    if XVFB is None:
        pytest.skip("Xvfb is not installed (apt-get install xvfb): the viewer needs a display")
    number = 90 + os.getpid() % 500
    proc = subprocess.Popen(
        [XVFB, f":{number}", "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    time.sleep(1.0)
    if proc.poll() is not None:
        pytest.fail(f"Xvfb is installed but could not start display :{number}")
    yield f":{number}"
    proc.terminate()
    proc.wait(timeout=10)


def test_scripted_keys_and_a_drag_move_the_human_in_the_viewer(display, tmp_path):
    script = tmp_path / "input.csv"
    script.write_text("t,action\n0.5,right\n0.6,right\n1.5,up\n2.0,drag,-2.0,1.0\n")
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    env["DISPLAY"] = display  # MuJoCo's viewer opens a glfw window on Xvfb
    argv = [sys.executable, "-m", "sea_mujoco", "interactive", "--scenario", "crossing"]
    argv += ["--duration", "3", "--script", str(script), "--out", str(tmp_path / "out")]
    proc = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    from sea_mujoco.experiments.episode import EpisodeLog

    log = EpisodeLog.load(tmp_path / "out" / "episode_sea.npz")
    m = json.loads((tmp_path / "out" / "metrics_sea.json").read_text())
    assert log.steps == 30 and log.meta["interactive"] and m["collision_events"] == 0
    h = log.humans[:, 0]
    start = h[0, :2]
    np.testing.assert_allclose(h[5, :2], start, atol=1e-9)  # still until the first key
    # two presses: 0.6 m/s to the right (+x), then 0.3 m/s up (+y) from t = 1.5 s
    np.testing.assert_allclose(h[12, 2:], [0.6, 0.0], atol=1e-9)
    np.testing.assert_allclose(h[18, 2:], [0.6, 0.3], atol=1e-9)
    np.testing.assert_allclose(h[15, 0] - h[10, 0], 0.3, atol=1e-6)
    # dropped at (-2, 1) at t = 2 s, and standing there afterwards
    np.testing.assert_allclose(h[25, :2], [-2.0, 1.0], atol=1e-9)
    np.testing.assert_allclose(h[29, 2:], [0.0, 0.0], atol=1e-9)


def test_no_display_is_a_clear_error(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    argv = [sys.executable, "-m", "sea_mujoco", "interactive", "--duration", "1"]
    proc = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "needs a display" in proc.stderr


def test_bad_scripts_name_the_line(tmp_path):
    bad = tmp_path / "s.csv"
    bad.write_text("0.5,jump\n")
    with pytest.raises(ConfigError, match="s.csv:1: action must be one of"):
        read_script(bad)
    bad.write_text("0.5,drag,1\n")
    with pytest.raises(ConfigError, match="expected t,drag,x,y"):
        read_script(bad)
