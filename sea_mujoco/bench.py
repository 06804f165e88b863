"""Benchmarks: medians from one run, with ratios against baselines of the same run."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from qpsolvers import solve_qp

from sea_mujoco.config import Config
from sea_mujoco.episode import run_numeric
from sea_mujoco.humans import WaypointHuman, paper_human
from sea_mujoco.qp import SafeSetQP


def median_us(fn: Callable[[int], object], n: int, warmup: int = 20) -> float:
    """Median wall time of fn(i) in microseconds over n calls, after warm-up calls."""
    for i in range(warmup):
        fn(i)
    times = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        fn(i)
        times[i] = time.perf_counter() - t0
    return float(np.median(times) * 1e6)


def _qp_problems(cfg: Config, n: int, seed: int) -> list[tuple[np.ndarray, ...]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        L = rng.normal(size=(1, 2))
        S = L @ rng.uniform(cfg.u_min, cfg.u_max) + rng.exponential(0.3, 1)
        out.append((rng.normal(scale=2.0, size=2), L, S))
    return out


def bench_qp(cfg: Config, n: int = 2000, seed: int = 0) -> dict[str, float]:
    """qp_solve_us (proxsuite, workspace reused as in the controller) and daqp_qp_solve_us."""
    probs = _qp_problems(cfg, n + 20, seed)
    qp = SafeSetQP(cfg.Q, cfg.u_min, cfg.u_max, 1)
    Q = cfg.Q
    prox = median_us(lambda i: qp.solve(*probs[i]), n)

    def daqp(i: int) -> object:
        u_ref, L, S = probs[i]
        return solve_qp(Q, -Q @ u_ref, L, S, lb=cfg.u_min, ub=cfg.u_max, solver="daqp")

    ref = median_us(daqp, n)
    return {"qp_solve_us": prox, "daqp_qp_solve_us": ref, "qp_vs_daqp_ratio": prox / ref}


def bench_controller(cfg: Config, n_humans: int, episodes: int = 3, seed: int = 0) -> float:
    """Median us of one SEA controller step (belief + prediction + margins + QP).

    Timed inside the closed loop of the numeric paper scenario, with the paper's
    human plus n_humans - 1 scripted walkers crossing the area.
    """
    rng = np.random.default_rng(seed)
    times = []
    for e in range(episodes):
        humans = [paper_human()] + [
            WaypointHuman([rng.uniform(-8, 8, 2), rng.uniform(-8, 8, 2)], [rng.uniform(10, 25)])
            for _ in range(n_humans - 1)
        ]
        goals = [h.points[-1] for h in humans]
        log = run_numeric(cfg, "sea", seed=seed + e, humans=humans, human_goals=goals)
        times.append(log.controller_us[20:])
    return float(np.median(np.concatenate(times)))


def bench_physics(cfg: Config, episodes: int = 3) -> dict[str, float]:
    """mj_step_us (bare step of the paper world's model) and episode_realtime_factor.

    The realtime factor is simulated time / wall time of the whole paper
    episode under SEA (physics + sensing + controller, no rendering).
    """
    import mujoco

    from sea_mujoco.episode import run_episode
    from sea_mujoco.world import World

    world = World("unicycle", 1, cfg)
    model, data = world.model, world.data
    bare = median_us(lambda i: mujoco.mj_step(model, data), 2000)
    factors = []
    for e in range(episodes):
        t0 = time.perf_counter()
        log = run_episode(world, cfg, "sea", [paper_human()], seed=e)
        factors.append(log.steps * cfg.ts / (time.perf_counter() - t0))
    factor = float(np.median(factors))
    step_us = cfg.ts / factor * 1e6  # wall time of one control step of the episode
    return {
        "mj_step_us": bare,
        "episode_realtime_factor": factor,
        "episode_step_us": step_us,
        "episode_step_vs_mj_step_ratio": step_us / bare,
    }


def bench_video(cfg: Config, frames: int = 50, repeats: int = 3) -> dict[str, float]:
    """bare_render_fps, video_fps and their ratio at 640x480 on the crossing run.

    Bare: a plain `mujoco.Renderer` loop (set the recorded state, forward,
    update_scene, render). Video: the same frames through the video pipeline,
    overlays, labels and legend and H.264 encoding (ffmpeg in its own process)
    included. `video_fps_panel` adds the live side panel (a 880x480 frame).
    """
    import tempfile

    import mujoco

    from sea_mujoco.render import make_renderer, record_run, video_frames, write_video

    run = record_run("unicycle", "crossing", "sea", 0, cfg, frames * cfg.ts)
    world, log, states, scen = run
    model = world.model
    renderer = make_renderer(model, 640, 480)
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    n = len(states)

    def bare() -> None:
        for k in range(n):
            mujoco.mj_setState(model, data, states[k], spec)
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera="top")
            renderer.render()

    pipelines = {
        name: video_frames([run], cfg, "top", 640, 480, labels=True, panel=panel)
        for name, panel in (("video_fps", False), ("video_fps_panel", True))
    }
    fps: dict[str, list[float]] = {"bare_render_fps": [], **{name: [] for name in pipelines}}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):  # interleaved, so drift hits all alike
            t0 = time.perf_counter()
            bare()
            fps["bare_render_fps"].append(n / (time.perf_counter() - t0))
            for name, (frame, count, size) in pipelines.items():
                t0 = time.perf_counter()
                write_video(f"{tmp}/bench.mp4", frame, count, 10.0, size, progress=False)
                fps[name].append(count / (time.perf_counter() - t0))
    bare_fps = np.array(fps["bare_render_fps"])
    out = {name: float(np.median(values)) for name, values in fps.items()}
    # ratios per interleaved pair
    out["video_fps_ratio"] = float(np.median(np.array(fps["video_fps"]) / bare_fps))
    out["video_fps_ratio_panel"] = float(np.median(np.array(fps["video_fps_panel"]) / bare_fps))
    return out


def run_benchmarks(
    cfg: Config | None = None, quick: bool = False, video: bool = True
) -> dict[str, float]:
    """All benchmarks of the parts that exist, as a flat dict of medians and ratios."""
    cfg = cfg or Config()
    n = 200 if quick else 2000
    out = bench_qp(cfg, n=n)
    episodes = 1 if quick else 5
    out["controller_step_us_1_human"] = bench_controller(cfg, 1, episodes)
    out["controller_step_us_10_humans"] = bench_controller(cfg, 10, episodes)
    out["controller_10_vs_1_ratio"] = (
        out["controller_step_us_10_humans"] / out["controller_step_us_1_human"]
    )
    out.update(bench_physics(cfg, episodes))
    if video:
        out.update(bench_video(cfg, frames=10 if quick else 50, repeats=1 if quick else 5))
    return out
