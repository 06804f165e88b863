"""What solving the safe-set QP every physics step costs and changes, against once per T_s.

Usage: python scripts/qp_rates.py [--seeds N] [--domain diff_drive] [--tasks a,b,...]

Runs suite cells (goal policy) under cfg.qp_rate = "physics" and "control" with the same
seeds and prints, per cell, rate and algorithm: the real-time factor (simulated time /
wall time of the whole episode), the pooled feasible fraction, collision events, mean
acceleration sign changes and velocity total variation (smoothness). On the unicycle
(one physics step per T_s) both rates are the same loop.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from sea_mujoco import suite  # noqa: E402
from sea_mujoco.config import Config  # noqa: E402
from sea_mujoco.experiments.episode import metrics, run_episode  # noqa: E402
from sea_mujoco.experiments.filter import SafetyFilter, make_policy  # noqa: E402
from sea_mujoco.experiments.metrics import pooled_feasible_fraction  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--domain", default="diff_drive")
    parser.add_argument("--tasks", default="crossing,head_on,overtaking,crowd")
    parser.add_argument("--algos", default="sea,ssa")
    args = parser.parse_args()
    print(
        "| cell | algo | qp_rate | RTF | QPs / T_s | feasible | collision events | "
        "accel sign changes | velocity TV (m/s) | reached |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for task in args.tasks.split(","):
        for algo in args.algos.split(","):
            for rate in ("physics", "control"):
                cfg = Config(qp_rate=rate)
                rows, sim, wall, solves = [], 0.0, 0.0, []
                for seed in range(args.seeds):
                    env = suite.load(args.domain, task, task_kwargs={"random": seed, "cfg": cfg})
                    env = SafetyFilter(env, algo)
                    t0 = time.perf_counter()
                    log = run_episode(env, make_policy("goal", cfg, seed, env))
                    wall += time.perf_counter() - t0
                    sim += log.steps * cfg.ts
                    solves.append(log.qp_solves.mean())
                    rows.append(metrics(log, cfg))
                feasible = pooled_feasible_fraction(rows)
                events = sum(r["collision_events"] for r in rows)
                sign = np.mean([r["accel_sign_changes"] for r in rows])
                tv = np.mean([r["velocity_total_variation"] for r in rows])
                reached = sum(r["reached_goal"] for r in rows)
                print(
                    f"| {args.domain}/{task} | {algo} | {rate} | {sim / wall:.1f} | "
                    f"{np.mean(solves):.0f} | {feasible:.3f} | {events} | {sign:.1f} | "
                    f"{tv:.2f} | {reached}/{args.seeds} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
