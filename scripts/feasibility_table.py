"""Feasibility, collisions and goals of every suite cell, and the paper scenario.

Usage: python scripts/feasibility_table.py [--seeds N] [--first-seed F]
       [--index approach|paper] [--workers W] [--domains a,b] [--tasks a,b]
       [--out FILE.json] [--table-from A.json,B.json]

Runs every (domain, task, policy) of `sea_mujoco.suite` under SEA and SSA over
N seeds (the issue's bars: feasible_fraction >= 0.99 over 20 seeds, 0 collision
events over 50) and prints a Markdown table: per cell the median and worst
feasible_fraction, the collision events (at fault), the goals reached and the
smallest distance. The README's results table comes from this script. Seeds
F, ..., F + N - 1 run (`--first-seed`), so a longer count can be run in parts and
their JSON files printed as one table (`--table-from`).
"""

from __future__ import annotations

import argparse
import itertools
import json
import multiprocessing
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from sea_mujoco import suite  # noqa: E402
from sea_mujoco.cli import config_changes  # noqa: E402
from sea_mujoco.experiments.filter import run_filtered_episode  # noqa: E402
from sea_mujoco.experiments.metrics import pooled_feasible_fraction  # noqa: E402
from sea_mujoco.robots.defaults import robot_config  # noqa: E402


def _one(job):
    domain, task, policy, algo, seed, index, changes = job
    cfg = robot_config(domain, changes, index)  # the robot's defaults, then --set
    return job, run_filtered_episode(domain, task, algo, policy, seed, cfg)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=0, help="the first seed run")
    parser.add_argument("--index", default="approach", choices=("approach", "paper"))
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument(
        "--domains",
        default=",".join(sorted(suite.TASKS_BY_DOMAIN)),
        help="suite domains or paths to robots' MJCF, comma-separated",
    )
    parser.add_argument(
        "--tasks", default=",".join(suite.TASKS), help="suite tasks, comma-separated"
    )
    parser.add_argument("--out", help="also write every episode's row as JSON")
    parser.add_argument(
        "--table-from",
        help="print the table of JSON files written by --out (comma-separated); no run",
    )
    parser.add_argument(
        "--feasibility-seeds",
        type=int,
        default=20,
        help="also pool feasible_fraction over the seeds below N (the issue's bar: 20)",
    )
    parser.add_argument("--set", default="", help="config changes, e.g. 'horizon=4,evasion=false'")
    args = parser.parse_args()
    domains = args.domains.split(",")
    tasks = args.tasks.split(",")  # every domain has every task, a robot by path too
    cells = [(d, t, p) for d in domains for t in tasks for p in ("goal", "random")]
    changes = config_changes(args.set)
    jobs = [
        (d, t, p, a, s, args.index, changes)
        for (d, t, p), a, s in itertools.product(
            cells, ("sea", "ssa"), range(args.first_seed, args.first_seed + args.seeds)
        )
    ]
    t0 = time.perf_counter()
    if args.table_from:
        saved = []
        for path in args.table_from.split(","):
            with open(path) as fh:
                saved += json.load(fh)
        keys = ("domain", "task", "policy", "algo", "seed")
        episodes = [tuple(r[k] for k in keys) for r in saved]
        if len(set(episodes)) < len(episodes):
            twice = sorted(e for e in set(episodes) if episodes.count(e) > 1)[0]
            parser.error(f"episode {twice} appears twice in --table-from {args.table_from}")
        results = [((*e, args.index, changes), r) for e, r in zip(episodes, saved, strict=True)]
        args.seeds = len({r["seed"] for r in saved})
    else:
        with multiprocessing.Pool(args.workers) as pool:
            results = pool.map(_one, jobs, chunksize=4)
    rows = {}
    first = {}
    for (d, t, p, a, s, _, _), r in results:
        rows.setdefault((d, t, p, a), []).append(r)
        if s < args.feasibility_seeds:
            first.setdefault((d, t, p, a), []).append(r)
    print(f"index={args.index} seeds={args.seeds} ({time.perf_counter() - t0:.0f} s)\n")
    print(
        f"| domain | task | policy | algo | feasible, {args.feasibility_seeds} seeds (pooled) "
        f"| feasible, {args.seeds} seeds | per-episode median (min) "
        "| collision events (at fault) | goals | min distance (m) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for (d, t, p, a), rs in sorted(rows.items()):
        ff = np.array([r["feasible_fraction"] for r in rs])
        pooled = pooled_feasible_fraction(rs)
        early = first.get((d, t, p, a))  # none where every seed run is >= N
        pooled_first = f"{pooled_feasible_fraction(early):.3f}" if early else "-"
        ev = sum(r["collision_events"] for r in rs)
        af = sum(r["at_fault_collision_events"] for r in rs)
        goals = sum(r["reached_goal"] for r in rs)
        md = min(r["min_distance"] for r in rs)
        print(
            f"| {d} | {t} | {p} | {a} | {pooled_first} | {pooled:.3f} "
            f"| {np.median(ff):.3f} ({ff.min():.3f}) "
            f"| {ev} ({af}) | {goals}/{len(rs)} | {md:.2f} |"
        )
    if args.out:
        out = [
            dict(r, domain=d, task=t, policy=p, algo=a, seed=s)
            for (d, t, p, a, s, _, _), r in results
        ]
        with open(args.out, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
