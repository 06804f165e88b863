"""An interactive human, as in the paper's own experiment (a person at a trackpad).

`run_interactive` opens `mujoco.viewer` (passive) on the one loop's physics with
the robot under SEA (or any filter) and a person moving the human: the arrow
keys walk it (each press adds 0.3 m/s toward the arrow, space stops it), or the
person drags its body (double-click it, then ctrl + right mouse button). The
viewer writes a dragged mocap body at `sync`; the loop reads it back there and
hands it to the `humans.InteractiveHuman`, so the task stays the only writer
of mocap during the physics steps.

A script (`--script FILE.csv`, rows `t,action[,x,y]`: up, down, left, right,
stop, or drag to x,y) replays input through the same two paths at simulated
time t: a key goes through the viewer's key callback, a drag is written to the
mocap body before `sync`, as the viewer writes one. That is how it is tested
headless, under Xvfb.
"""

from __future__ import annotations

import queue
import time
from pathlib import Path

import numpy as np

from sea_mujoco.errors import ConfigError, RenderError
from sea_mujoco.experiments.episode import EpisodeLog, run_episode
from sea_mujoco.experiments.filter import make_policy
from sea_mujoco.files import csv_rows
from sea_mujoco.world.humans import InteractiveHuman

#: GLFW key codes of the viewer's key callback -> InteractiveHuman.key directions.
KEYS = {265: "up", 264: "down", 263: "left", 262: "right", 32: "stop"}
KEYCODES = {name: code for code, name in KEYS.items()}
ACTIONS = (*KEYCODES, "drag")


def read_script(path: str | Path) -> list[tuple[float, str, tuple[float, float] | None]]:
    """Rows (t, action, xy or None) of an input script, sorted by t.

    Raises:
        ConfigError: a missing file or a malformed row, naming the file and line.
    """
    path = Path(path)
    rows = []
    for lineno, row in csv_rows(path, "script"):
        if row[0].strip() == "t":  # a header row
            continue
        action = row[1].strip() if len(row) > 1 else ""
        if action not in ACTIONS:
            raise ConfigError(f"{path}:{lineno}: action must be one of {ACTIONS}, got {row}")
        want = 4 if action == "drag" else 2
        try:
            if len(row) != want:
                raise ValueError
            t = float(row[0])
            xy = (float(row[2]), float(row[3])) if action == "drag" else None
        except ValueError:
            form = "t,drag,x,y" if action == "drag" else "t,action"
            raise ConfigError(f"{path}:{lineno}: expected {form}, got {row}") from None
        rows.append((t, action, xy))
    return sorted(rows, key=lambda r: r[0])


def interactive_experiment(exp, seed: int):
    """`exp` with a person's human: its own interactive humans, or one at the position
    of the scenario's first human (the others are dropped), goal unknown."""
    if any(h["kind"] == "interactive" for h in exp.humans):
        return exp
    first = exp.draw(np.random.RandomState(seed))
    xy = first.humans[0].state(0.0, np.asarray(first.start[:2]))[:2]
    human = {"kind": "interactive", "start": [float(xy[0]), float(xy[1])]}
    return exp.replace(humans=(human,), human_goals="unknown")


def run_interactive(
    exp, algorithm: str = "sea", seed: int = 0, script=None, realtime: bool = True
) -> EpisodeLog:
    """One episode of `exp` (an `experiments.experiment.Experiment`) in the viewer.

    The episode ends at its time limit or when the viewer is closed. With
    `realtime` the loop waits so that simulated time keeps up with wall time.

    Returns:
        The episode's log (`episode.EpisodeLog`).
    Raises:
        RenderError: no display (DISPLAY is empty): run under a desktop or `xvfb-run`.
        ConfigError: a bad script.
    """
    import mujoco.viewer

    from sea_mujoco.viz import gl

    if not gl.has_display():
        raise RenderError(
            "interactive needs a display and DISPLAY is empty: run it on a desktop, or "
            "headless as `xvfb-run -a sea-mujoco interactive ...`"
        )
    events = read_script(script) if script is not None else []
    exp = interactive_experiment(exp, seed)
    env = exp.environment(algorithm, seed)
    keys: queue.SimpleQueue[int] = queue.SimpleQueue()

    def key_callback(keycode: int) -> None:  # the viewer's thread
        keys.put(int(keycode))

    state: dict = {"viewer": None, "t0": None, "next": 0}

    def on_step(k: int, env) -> bool:
        physics, task = env.physics, env.task
        model, data = physics.model.ptr, physics.data.ptr
        people = [
            (j, h) for j, h in enumerate(task.scenario.humans) if isinstance(h, InteractiveHuman)
        ]
        if state["viewer"] is None:
            state["viewer"] = mujoco.viewer.launch_passive(
                model, data, key_callback=key_callback, show_left_ui=False, show_right_ui=False
            )
            state["t0"] = time.perf_counter()
        viewer = state["viewer"]
        if not viewer.is_running():
            return True
        t = float(data.time)
        while state["next"] < len(events) and events[state["next"]][0] <= t + 1e-9:
            _, action, xy = events[state["next"]]
            state["next"] += 1
            if action == "drag":
                j = people[0][0]
                with viewer.lock():  # as the viewer writes a dragged mocap body
                    data.mocap_pos[j, :2] = xy
            else:
                key_callback(KEYCODES[action])
        with viewer.lock():
            viewer.sync()
            for j, human in people:  # a drag moved the body: the human is there
                if np.linalg.norm(data.mocap_pos[j, :2] - task.human_states[j, :2]) > 1e-9:
                    human.grab(data.mocap_pos[j, :2])
        while not keys.empty():
            direction = KEYS.get(keys.get())
            if direction is not None:
                for _, human in people:
                    human.key(direction)
        if realtime:
            wait = state["t0"] + t - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
        return False

    try:
        log = run_episode(env, make_policy(exp.policy, env.cfg, seed, env), on_step)
    finally:
        if state["viewer"] is not None:
            _close(state["viewer"])
    log.meta.update(seed=seed, robot=exp.robot, scenario=exp.scenario, interactive=True)
    return log


def _close(viewer, timeout: float = 5.0) -> None:
    """Close the viewer and wait for its window to go (its thread renders until then)."""
    viewer.close()
    end = time.perf_counter() + timeout
    while viewer.is_running() and time.perf_counter() < end:
        time.sleep(0.02)
    time.sleep(0.1)  # let the render thread leave its last frame
