"""Benchmarks: medians from one run, with ratios against baselines of the same run."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from qpsolvers import solve_qp

from sea_mujoco.config import Config
from sea_mujoco.control.belief import BeliefBank, HumanBelief
from sea_mujoco.control.qp import SOLVED, QPResult, SafeSetQP
from sea_mujoco.experiments.experiment import Experiment, run_paper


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


def _qp_problems(cfg: Config, n: int, seed: int, rows: int = 1) -> list[tuple[np.ndarray, ...]]:
    """n random feasible QPs: a point of the box meets every row, with some margin."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        L = rng.normal(size=(rows, 2))
        S = L @ rng.uniform(cfg.u_min, cfg.u_max) + rng.exponential(0.3, rows)
        out.append((rng.normal(scale=2.0, size=2), L, S))
    return out


def _time_against_daqp(cfg: Config, probs: list[tuple[np.ndarray, ...]]) -> tuple[np.ndarray, ...]:
    """Wall times (us) of SafeSetQP and of qpsolvers' daqp, back to back per problem, and
    SafeSetQP's thread CPU times (us), one workspace for all (as in the controller).

    A CPU time over 500 us is retimed 3 times and the least kept: on the shared
    2-core machine even CPU time jumps by milliseconds now and then.
    """
    qp = SafeSetQP(cfg.Q, cfg.u_min, cfg.u_max, probs[0][1].shape[0])
    Q = cfg.Q
    for p in probs[:20]:  # warm-up (numba's compiled code is loaded on first use)
        qp.solve(*p)
    ours, theirs, cpu = np.empty(len(probs)), np.empty(len(probs)), np.empty(len(probs))
    for i, (u_ref, L, S) in enumerate(probs):
        t0, c0 = time.perf_counter(), time.thread_time()
        qp.solve(u_ref, L, S)
        ours[i], cpu[i] = time.perf_counter() - t0, time.thread_time() - c0
        t0 = time.perf_counter()
        solve_qp(Q, -Q @ u_ref, L, S, lb=cfg.u_min, ub=cfg.u_max, solver="daqp")
        theirs[i] = time.perf_counter() - t0
    for i in np.flatnonzero(cpu > 500e-6):  # shared machine: retime, keep the least
        for _ in range(3):
            c0 = time.thread_time()
            qp.solve(*probs[i])
            cpu[i] = min(cpu[i], time.thread_time() - c0)
    return ours * 1e6, theirs * 1e6, cpu * 1e6


def _captured_qp_problems(cfg: Config, episodes: int, seed: int) -> list[tuple[np.ndarray, ...]]:
    """The (u_ref, L, S) of every QP the SEA controller solves in paper episodes (unicycle)."""
    captured = []
    solve = SafeSetQP.solve

    def record(self: SafeSetQP, u_ref, L, S) -> QPResult:  # noqa: N803
        captured.append((np.array(u_ref, float), np.array(L, float), np.array(S, float)))
        return solve(self, u_ref, L, S)

    SafeSetQP.solve = record
    try:
        for e in range(episodes):
            run_paper(cfg, "sea", seed=seed + e)
    finally:
        SafeSetQP.solve = solve
    return captured


def bench_qp(cfg: Config, n: int = 2000, seed: int = 0) -> dict[str, float]:
    """The QP as the controller uses it, against daqp on the same problems, same run.

    Problems: n random feasible 1-row ones (a point of the box meets the row)
    and every QP of 3 SEA paper episodes (MuJoCo unicycle) (the controller's 2K + 2 rows
    under the approach index; some infeasible: `qp_infeasible_fraction`), one
    workspace per row count. Each problem is solved by
    `SafeSetQP` and by qpsolvers' daqp back to back, so drift hits both alike.
    qp_fallbacks: certificate failures per 10,000 solves over the same set,
    repeated to at least 10,000 solves. `*_10_rows`: n random feasible QPs of
    10 rows (10 humans).
    """
    feasible = _qp_problems(cfg, n, seed)
    captured = _captured_qp_problems(cfg, 3, seed)  # the controller's row count (2K + 2)
    probs = feasible + captured
    timed = [_time_against_daqp(cfg, group) for group in (feasible, captured)]
    ours, theirs, cpu = (np.concatenate([t[i] for t in timed]) for i in range(3))
    counters = [
        SafeSetQP(cfg.Q, cfg.u_min, cfg.u_max, g[0][1].shape[0]) for g in (feasible, captured)
    ]
    infeasible = 0
    while sum(c.solves for c in counters) < 10_000:
        for counter, group in zip(counters, (feasible, captured), strict=True):
            for p in group:
                infeasible += counter.solve(*p).status != SOLVED
    solves = sum(c.solves for c in counters)
    out = {
        "qp_solve_us": float(np.median(ours)),
        "qp_solve_p99_us": float(np.percentile(ours, 99)),
        "qp_solve_max_us": float(ours.max()),
        "qp_solve_max_cpu_us": float(cpu.max()),  # CPU time, retimed: preemption left out
        "daqp_qp_solve_us": float(np.median(theirs)),
        "daqp_qp_solve_p99_us": float(np.percentile(theirs, 99)),
        "qp_solve_feasible_us": float(np.median(ours[:n])),
        "daqp_qp_solve_feasible_us": float(np.median(theirs[:n])),
        "qp_solve_captured_us": float(np.median(ours[n:])),
        "daqp_qp_solve_captured_us": float(np.median(theirs[n:])),
        "qp_fallbacks": 1e4 * sum(c.fallbacks for c in counters) / solves,
        "qp_problems": float(len(probs)),
        "qp_infeasible_fraction": infeasible / solves,
    }
    ours10, theirs10, cpu10 = _time_against_daqp(cfg, _qp_problems(cfg, n, seed + 1, rows=10))
    out["qp_solve_us_10_rows"] = float(np.median(ours10))
    out["qp_solve_p99_us_10_rows"] = float(np.percentile(ours10, 99))
    out["qp_solve_max_cpu_us_10_rows"] = float(cpu10.max())
    out["daqp_qp_solve_us_10_rows"] = float(np.median(theirs10))
    for key in ("", "_p99"):
        out[f"qp_vs_daqp{key}_ratio"] = out[f"qp_solve{key}_us"] / out[f"daqp_qp_solve{key}_us"]
    for ours_key, daqp_key, ratio in (
        ("qp_solve_feasible_us", "daqp_qp_solve_feasible_us", "qp_vs_daqp_feasible_ratio"),
        ("qp_solve_us_10_rows", "daqp_qp_solve_us_10_rows", "qp_vs_daqp_10_rows_ratio"),
    ):
        out[ratio] = out[ours_key] / out[daqp_key]
    return out


def bench_belief(cfg: Config, n: int = 2000, seed: int = 0) -> dict[str, float]:
    """belief_step_us_{1_human,10_humans}: one `BeliefBank.update` of K humans, against
    K `HumanBelief.update` calls (the baseline) on the same inputs, interleaved.

    Inputs are random-walk human states (5% unmeasured) and u_cl = [x_R, G_H].
    """
    from sea_mujoco.control.controller import belief_parameters

    params = belief_parameters(cfg)
    rng = np.random.default_rng(seed)
    out = {}
    for K, label in ((1, "1_human"), (10, "10_humans")):  # noqa: N806
        bank = BeliefBank(K, **params)
        singles = [HumanBelief(**params) for _ in range(K)]
        pos = np.cumsum(rng.normal(0, 0.1, (n, K, 2)), axis=0)
        y = np.concatenate([pos, np.gradient(pos, cfg.ts, axis=0)], axis=2)
        y[rng.random((n, K)) < 0.05] = np.nan
        u = np.concatenate([rng.normal(0, 1, (n, K, 4)), rng.uniform(-5, 5, (n, K, 2))], axis=2)
        ours, theirs = np.empty(n), np.empty(n)
        for k in range(n):
            t0 = time.perf_counter()
            bank.update(y[k], u[k])
            t1 = time.perf_counter()
            for j in range(K):
                singles[j].update(y[k, j] if np.isfinite(y[k, j]).all() else None, u[k, j])
            theirs[k], ours[k] = time.perf_counter() - t1, t1 - t0
        out[f"belief_step_us_{label}"] = float(np.median(ours[20:]) * 1e6)
        out[f"human_belief_step_us_{label}"] = float(np.median(theirs[20:]) * 1e6)
        out[f"belief_bank_speedup_{label}"] = float(np.median(theirs[20:]) / np.median(ours[20:]))
    return out


def paper_with_walkers(
    cfg: Config, n_humans: int, rng: np.random.Generator, duration: float | None = None
) -> Experiment:
    """The paper's scenario with n_humans - 1 scripted walkers crossing the area (one
    straight segment each, drawn from rng); the robot knows every human's goal."""
    walkers = [
        {
            "kind": "waypoints",
            "points": [rng.uniform(-8, 8, 2).tolist(), rng.uniform(-8, 8, 2).tolist()],
            "durations": [float(rng.uniform(10, 25))],
        }
        for _ in range(n_humans - 1)
    ]
    return Experiment(
        scenario="paper",
        humans=({"kind": "paper"}, *walkers),
        human_goals="known",
        duration=duration,
        config=cfg.to_dict(),
    )


def bench_controller(
    cfg: Config, n_humans: int, episodes: int = 3, seed: int = 0
) -> dict[str, float]:
    """One SEA controller step (belief + prediction + margins + tiers + QP), in us.

    Timed inside the one loop on the paper scenario (MuJoCo unicycle: one physics
    step per period, so one QP per step), with the paper's human plus n_humans - 1
    scripted walkers crossing the area. Returns the median and p99 over all steps
    but each episode's first 20, and the median over the steps where some row was
    active (the QP had a safety row to meet).
    """
    rng = np.random.default_rng(seed)
    times, active = [], []
    for e in range(episodes):
        log = paper_with_walkers(cfg, n_humans, rng).run("sea", seed + e)[1]
        times.append(log.controller_us[20:])
        active.append(log.active[20:].any(axis=1))
    times, active = np.concatenate(times), np.concatenate(active)
    return {
        "median": float(np.median(times)),
        "p99": float(np.percentile(times, 99)),
        "active_median": float(np.median(times[active])) if active.any() else float("nan"),
    }


def bench_physics(cfg: Config, episodes: int = 3) -> dict[str, float]:
    """mj_step_us (bare step of the paper world's model) and episode_realtime_factor.

    The realtime factor is simulated time / wall time of the whole paper
    episode under SEA (physics + sensing + controller, no rendering).
    """
    import mujoco

    from sea_mujoco.world.scene import World

    world = World("unicycle", 1, cfg)
    model, data = world.model, world.data
    bare = median_us(lambda i: mujoco.mj_step(model, data), 2000)
    factors = []
    for e in range(episodes):
        t0 = time.perf_counter()
        log = run_paper(cfg, "sea", seed=e)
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

    from sea_mujoco.viz.render import make_renderer, record_run, video_frames, write_video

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


def bench_sweep(cfg: Config, episodes: int = 12, repeats: int = 5) -> dict[str, float]:
    """sweep_episodes_per_s_1_worker and sweep_speedup_2_workers (same episodes, same run).

    The episodes are SEA on unicycle/crossing, seeds 0..episodes-1, run by the
    sweep's `LocalRunner` (1 worker: in this process; 2: a pool of spawned
    processes). Each runner is warmed first (a worker's first episode imports
    the package and loads numba's cache, ~2 s), so the rates are steady-state.
    Each of `repeats` rounds times 1 then 2 workers back to back; the speed-up
    is the median of the rounds' ratios (so a load change from other processes
    hits both sides of a ratio alike), the rate the median of the 1-worker rounds.
    """
    from sea_mujoco.experiments import sweep

    experiment = sweep.parse_experiment(
        {"robots": ["unicycle"], "tasks": ["crossing"], "algorithms": ["sea"], "seeds": episodes}
    )
    specs = sweep.plan(experiment, base=cfg)
    rates: dict[int, list[float]] = {1: [], 2: []}
    runners = {w: sweep.LocalRunner(w) for w in rates}
    try:
        for workers, runner in runners.items():
            for _ in runner.run(specs[: 2 * workers]):  # warm-up: every worker starts
                pass
        for _ in range(repeats):
            for workers, runner in runners.items():
                t0 = time.perf_counter()
                n = sum(1 for _ in runner.run(specs))
                rates[workers].append(n / (time.perf_counter() - t0))
    finally:
        for runner in runners.values():
            runner.close()
    ratios = np.array(rates[2]) / np.array(rates[1])
    return {
        "sweep_episodes_per_s_1_worker": float(np.median(rates[1])),
        "sweep_speedup_2_workers": float(np.median(ratios)),
    }


def run_benchmarks(
    cfg: Config | None = None, quick: bool = False, video: bool = True
) -> dict[str, float]:
    """All benchmarks of the parts that exist, as a flat dict of medians and ratios."""
    cfg = cfg or Config()
    n = 200 if quick else 2000
    out = bench_qp(cfg, n=n)
    out.update(bench_belief(cfg, n=n))
    episodes = 1 if quick else 5
    for k, key in ((1, "1_human"), (10, "10_humans")):
        step = bench_controller(cfg, k, episodes)
        out[f"controller_step_us_{key}"] = step["median"]
        out[f"controller_step_p99_us_{key}"] = step["p99"]
        out[f"controller_step_active_us_{key}"] = step["active_median"]
        # baseline in the same run: the paper's index (K rows, no tiers) on the same loop
        paper = bench_controller(Config.paper(), k, episodes)
        out[f"controller_step_paper_index_us_{key}"] = paper["median"]
        out[f"controller_vs_paper_index_ratio_{key}"] = step["median"] / paper["median"]
    out["controller_10_vs_1_ratio"] = (
        out["controller_step_us_10_humans"] / out["controller_step_us_1_human"]
    )
    out.update(bench_physics(cfg, episodes))
    if video:
        out.update(bench_video(cfg, frames=10 if quick else 50, repeats=1 if quick else 5))
    out.update(bench_sweep(cfg, episodes=4 if quick else 12, repeats=1 if quick else 5))
    return out
