"""Calibration of the MSEE: coverage and NEES, one step ahead and over the window.

Usage: python scripts/msee_calibration.py [--seeds N] [--index approach|paper] [--algo sea]
       [--horizons 0,0.5,1,2,3,5]
       [--recorded A.txt,B.txt | --tracks [--track-noise 0.12]] [--episodes N]
       [--robot R] [--workers 2]

Without --recorded or --tracks it runs the paper's experiment (Sec. VI-C, MuJoCo,
unicycle) over N noise seeds; with them, `fast_walkers.py`'s episodes (the robot
among recorded ETH/UCY pedestrians, or among jerky recorded-style tracks), N
episodes per file. It prints, pooled:
- the one-step table: the 1/2/3-sigma coverage and the NEES of the a-priori errors
  under X(k|k-1), with its chi-square 95% band
  (`sea_mujoco.experiments.metrics.msee_calibration`), for all four components,
  the position and the velocity blocks, and k < 50 and k >= 50 (paper run only);
- the window table (`metrics.horizon_calibration`): where each human really was tau
  seconds after the prediction walked on at its velocity, against the MSEE carried
  there (Sigma = G X G^T, G = [I, tau I]), which is what SEA's margin (27) on the
  approach index assumes, over all predictions and over those whose row was active.
BENCHMARKS.md's calibration tables come from this script. It measures; it retunes
nothing.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import fast_walkers  # noqa: E402  (scripts/, beside this file)
import numpy as np  # noqa: E402

from sea_mujoco.config import Config  # noqa: E402
from sea_mujoco.experiments.experiment import run_paper  # noqa: E402
from sea_mujoco.experiments.metrics import (  # noqa: E402
    horizon_calibration,
    msee_calibration,
    prior_covariances,
)


def _paper_log(job):
    """The paper run's log of one noise seed."""
    index, algo, seed = job
    cfg = Config() if index == "approach" else Config.paper()
    return run_paper(cfg, algo, seed), cfg.ts


def _walker_log(job):
    """The log of one `fast_walkers.py` episode: recorded (a file) or tracks (None)."""
    path, ep, algo, robot, index, noise = job
    opts = fast_walkers.options(
        recorded=path, tracks=path is None, track_noise=noise, robot=robot, index=index
    )
    with fast_walkers.episode_experiment(opts, ep, {}) as exp:
        return exp.run(algo, ep)[1], exp.cfg().ts


def _summary(log, ts) -> tuple:
    """What the tables pool of one log: its one-step errors and priors (X(k|k-1)), and
    what the window needs: true states, x_hat(k+1|k), X(k+1|k), the active rows, T_s."""
    prior = prior_covariances(log.X_pred)
    return (log.error, prior, log.humans, log.x_pred, log.X_pred, log.active, ts)


def _side_by_side(arrays: list[np.ndarray]) -> np.ndarray:
    """Logs (T_i, K_i, ...) as one (max T_i, sum K_i, ...), NaN past each log's end:
    each human of each log a column of its own, so that the window's pairs (k, k + 1
    + m) never cross from one log into another."""
    T = max(a.shape[0] for a in arrays)  # noqa: N806
    out = np.full((T, sum(a.shape[1] for a in arrays), *arrays[0].shape[2:]), np.nan)
    col = 0
    for a in arrays:
        out[: a.shape[0], col : col + a.shape[1]] = a
        col += a.shape[1]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=5, help="paper run: noise seeds")
    parser.add_argument("--index", default="approach", choices=("approach", "paper"))
    parser.add_argument("--algo", default="sea")
    parser.add_argument("--horizons", default="0,0.5,1,2,3,5", help="window taus (s)")
    parser.add_argument("--recorded", default="", help="ETH/UCY files, comma-separated")
    parser.add_argument("--tracks", action="store_true", help="fast_walkers.py --tracks")
    parser.add_argument("--track-noise", type=float, default=0.12, help="--tracks noise, m")
    parser.add_argument("--episodes", type=int, default=20, help="per file, or of --tracks")
    parser.add_argument("--robot", default="unicycle")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    horizons = tuple(float(h) for h in args.horizons.split(","))
    if args.recorded or args.tracks:
        files = [Path(p) for p in args.recorded.split(",")] if args.recorded else [None]
        jobs = [
            (f, ep, args.algo, args.robot, args.index, args.track_noise)
            for f in files
            for ep in range(args.episodes)
        ]
        run, what = _walker_log, f"walkers={args.recorded or 'tracks'} episodes={args.episodes}"
    else:
        jobs = [(args.index, args.algo, seed) for seed in range(args.seeds)]
        run, what = _paper_log, f"paper run, seeds={args.seeds}"
    with multiprocessing.Pool(args.workers) as pool:
        summaries = [_summary(*out) for out in pool.imap(run, jobs)]
    print(f"index={args.index} algo={args.algo} robot={args.robot} {what}")
    _one_step_table(summaries, paper=not (args.recorded or args.tracks))
    humans, x_pred, X_pred, active = (  # noqa: N806
        _side_by_side([s[i].astype(float) for s in summaries]) for i in range(2, 6)
    )
    window = (humans, x_pred, X_pred, summaries[0][6], horizons)
    for label, where in (("every prediction", None), ("active rows", active == 1.0)):
        print(f"\nwindow, {label}:")
        print("| tau (s) | samples | NEES mean (2) | within 1 / 2 / 3 sigma (0.393 / 0.865 / "
              "0.989) | median \\|e\\| (m) | p95 \\|e\\| (m) | median sigma (m) |")  # fmt: skip
        print("|---|---|---|---|---|---|---|")
        for r in horizon_calibration(*window, where):
            if not r["samples"]:
                print(f"| {r['tau']:.1f} | 0 | | | | | |")
                continue
            print(
                f"| {r['tau']:.1f} | {r['samples']} | {r['nees_mean']:.2f} | {r['within_1']:.3f}"
                f" / {r['within_2']:.3f} / {r['within_3']:.3f} | {r['median_error']:.2f} "
                f"| {r['p95_error']:.2f} | {r['median_sigma']:.2f} |"
            )


def _one_step_table(summaries: list[tuple], paper: bool) -> None:
    """The a-priori errors under X(k|k-1), pooled over the logs."""
    n = summaries[0][0].shape[-1]  # humans per log differ: one sample row per (k, j)
    e = np.concatenate([s[0].reshape(-1, 1, n) for s in summaries])
    X = np.concatenate([s[1].reshape(-1, 1, n, n) for s in summaries])  # noqa: N806
    k = np.concatenate([np.repeat(np.arange(len(s[0])), s[0].shape[1]) for s in summaries])
    parts = {
        "all 4": (slice(None), slice(None)),
        "position": (slice(0, 2), slice(0, 2)),
        "velocity": (slice(2, 4), slice(2, 4)),
    }
    steps = (("all k", k >= 0), ("k < 50", k < 50), ("k >= 50", k >= 50))
    print("| components | steps | 1 sigma | 2 sigma | 3 sigma | NEES mean | 95% band | > q95 |")
    print("|---|---|---|---|---|---|---|---|")
    for name, (a, b) in parts.items():
        for label, sel in steps if paper else steps[:1]:
            c = msee_calibration(e[sel][..., a], X[sel][..., a, b])
            print(
                f"| {name} | {label} | {c['sigma1_coverage']:.3f} | {c['sigma2_coverage']:.3f} "
                f"| {c['sigma3_coverage']:.3f} | {c['nees_mean']:.2f} "
                f"| [{c['nees_lower']:.2f}, {c['nees_upper']:.2f}] | {c['nees_exceed_95']:.3f} |"
            )


if __name__ == "__main__":
    main()
