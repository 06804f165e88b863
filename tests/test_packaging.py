"""The wheel carries every model and task: install it elsewhere and load the suite."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

SCRIPT = textwrap.dedent(
    """
    import numpy as np, sea_mujoco, sea_mujoco.suite as suite
    assert sea_mujoco.__file__.startswith(TARGET), sea_mujoco.__file__
    for domain, task in suite.ALL_TASKS:
        env = suite.load(domain, task, task_kwargs={"random": 0})
        env.reset()
        for _ in range(3):
            ts = env.step(np.zeros(env.action_spec().shape))
        assert np.all(np.isfinite(ts.observation["robot_state"]))
    print("loaded", len(suite.ALL_TASKS))
    """
)


def test_wheel_installs_and_loads_every_task_from_outside_the_repo(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(wheels),
            str(ROOT),
        ],
        check=True,
    )
    (wheel,) = wheels.glob("sea_mujoco-*.whl")
    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "-q",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
    )
    away = tmp_path / "elsewhere"
    away.mkdir()
    env = dict(os.environ, PYTHONPATH=str(target), MUJOCO_GL="egl")
    proc = subprocess.run(
        [sys.executable, "-c", f"TARGET = {str(target)!r}\n" + SCRIPT],
        cwd=away,
        env=env,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert "loaded 20" in proc.stdout
