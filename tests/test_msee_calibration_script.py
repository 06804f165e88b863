"""`scripts/msee_calibration.py`: its tables, on the paper run and on recorded walkers."""

import os
import re
import subprocess
import sys
from pathlib import Path

from test_recorded_walkers import _scene

_SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "msee_calibration.py"


def _run(*args: str) -> str:
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    done = subprocess.run(
        [sys.executable, str(_SCRIPT), *args], capture_output=True, text=True, env=env, timeout=300
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def _window_rows(out: str, label: str) -> dict[float, list[str]]:
    """{tau: cells} of the window table under `label`."""
    part = out.split(f"window, {label}:")[1].split("window,")[0]
    rows = [r.strip("|").split("|") for r in part.splitlines() if re.match(r"\| \d", r)]
    return {float(r[0]): [c.strip() for c in r[1:]] for r in rows}


def test_paper_run_tables():
    out = _run("--seeds", "1", "--horizons", "0,1,2")
    assert "| all 4 | k < 50 |" in out and "| velocity | k >= 50 |" in out
    window = _window_rows(out, "every prediction")
    assert sorted(window) == [0.0, 1.0, 2.0]
    assert int(window[0.0][0]) == 299  # 300 steps, the last one predicts past the log
    assert int(window[2.0][0]) == 299 - 20
    # the held velocity's error grows with the window (median |e|, m)
    assert float(window[0.0][3]) < float(window[1.0][3]) < float(window[2.0][3])


def test_recorded_walkers_on_straight_lines_are_covered(tmp_path):
    _scene(tmp_path / "scene.txt")  # three pedestrians on straight lines at constant speed
    out = _run("--recorded", str(tmp_path / "scene.txt"), "--episodes", "2", "--horizons", "0,1")
    window = _window_rows(out, "every prediction")
    samples, nees = int(window[1.0][0]), float(window[1.0][1])
    within_3 = float(window[1.0][2].split("/")[2])
    assert samples > 100
    assert within_3 > 0.95 and nees < 2.0  # walking straight, the velocity held is right
