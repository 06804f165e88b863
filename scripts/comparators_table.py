"""Every algorithm (SEA, SSA, none and the comparators) on a few suite cells, with intervals.

Usage: python scripts/comparators_table.py [--seeds N] [--tasks unicycle/crossing,...]
       [--algos sea,ssa,...] [--workers W] [--out FILE.json] [--table-from FILE.json]

Runs `run_filtered_episode` with the goal policy for every (cell, algorithm, seed),
the same seeds for every algorithm (common random numbers), and prints a Markdown
table per cell: success and collision rates with Wilson 95% intervals, at-fault
events, the pooled feasible_fraction, time to goal (mean over the episodes that
reached it, with its 95% interval), the episodes that froze, the smallest distance
and the mean fraction of time with phi > 0 (each controller's own index).
The README's comparator table comes from this script.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

from sea_mujoco.config import ALGORITHMS  # noqa: E402
from sea_mujoco.experiments.filter import run_filtered_episode  # noqa: E402
from sea_mujoco.experiments.metrics import aggregate, json_safe  # noqa: E402
from sea_mujoco.robots.defaults import robot_config  # noqa: E402


def _one(job):
    domain, task, algo, seed = job
    return job, run_filtered_episode(domain, task, algo, "goal", seed, robot_config(domain))


def _cell(x, fmt="{:.2f}"):
    return "-" if x is None else fmt.format(x)


def table(rows: list[dict]) -> str:
    """Markdown table of the rows (each: domain, task, algo, seed + the episode's metrics)."""
    out = [
        "| cell | algo | success [95% CI] | collisions [95% CI] | at fault | feasible "
        "| time to goal s [95% CI] | froze | min dist m | phi > 0 |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    cells = sorted({(r["domain"], r["task"]) for r in rows})
    algos = [a for a in ALGORITHMS if any(r["algo"] == a for r in rows)]
    for domain, task in cells:
        for algo in algos:
            eps = [r for r in rows if (r["domain"], r["task"], r["algo"]) == (domain, task, algo)]
            if not eps:
                continue
            a = aggregate(eps)
            n = a["episodes"]
            ci = a.get("time_to_goal_ci")
            ttg = _cell(a.get("time_to_goal_mean"), "{:.1f}")
            if ci:
                ttg += f" [{ci[0]:.1f}, {ci[1]:.1f}]"
            out.append(
                f"| {domain}/{task} | {algo} "
                f"| {round(a['success_rate'] * n)}/{n} "
                f"[{a['success_lo']:.2f}, {a['success_hi']:.2f}] "
                f"| {round(a['collision_rate'] * n)}/{n} "
                f"[{a['collision_lo']:.2f}, {a['collision_hi']:.2f}] "
                f"| {sum(e['at_fault_collision_events'] for e in eps)} "
                f"| {a['feasible_fraction']:.3f} | {ttg} | {round(a['freezing_rate'] * n)}/{n} "
                f"| {min(e['min_distance'] for e in eps):.2f} "
                f"| {_cell(a.get('phi_positive_fraction_mean'))} |"
            )
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--tasks", default="unicycle/crossing,unicycle/head_on,diff_drive/crowd")
    parser.add_argument("--algos", default=",".join(ALGORITHMS))
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", help="also write every episode's row as JSON")
    parser.add_argument("--table-from", help="print the table of a JSON written by --out; no run")
    args = parser.parse_args()
    if args.table_from:
        with open(args.table_from) as f:
            print(table(json.load(f)["episodes"]))
        return
    cells = [tuple(c.split("/")) for c in args.tasks.split(",")]
    jobs = [
        (d, t, a, s) for d, t in cells for a in args.algos.split(",") for s in range(args.seeds)
    ]
    t0 = time.perf_counter()
    with multiprocessing.Pool(args.workers) as pool:
        results = pool.map(_one, jobs, chunksize=1)
    rows = [dict(r, domain=d, task=t, algo=a, seed=s) for (d, t, a, s), r in results]
    wall = time.perf_counter() - t0
    print(table(rows))
    print(f"\n{len(rows)} episodes in {wall:.0f} s ({args.workers} workers)")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(json_safe({"episodes": rows, "wall_s": wall}), f, indent=1)


if __name__ == "__main__":
    main()
