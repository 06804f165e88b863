"""Every kinematic class on every task: the certificate and SEA over N seeds.

Usage: python scripts/robots_table.py [--seeds N] [--workers W] [--domains a,b]
       [--samples S] [--out FILE.json] [--table-from FILE.json]

For each domain of `sea_mujoco.suite` (one robot per kinematic class: unicycle,
diff_drive, holonomic, car), the certificate of the robot's own approach index
(its defaults, `robots.defaults.robot_config`; `control.synthesis.certify` on S
sampled states and the two stress families, with the robot's own box, limit rows
and speed limit), then every task under SEA with the goal policy over seeds 0..N-1.
Prints a Markdown table per (domain, task): collision events (at fault), the
pooled feasible fraction, the goals reached and the smallest distance. The
README's "Bring your own robot" table comes from this script (--seeds 20).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from sea_mujoco import suite  # noqa: E402
from sea_mujoco.control.synthesis import (  # noqa: E402
    Envelope,
    adversarial_states,
    certify,
    sample_states,
)
from sea_mujoco.experiments.filter import run_filtered_episode  # noqa: E402
from sea_mujoco.experiments.metrics import pooled_feasible_fraction  # noqa: E402
from sea_mujoco.robots.base import resolve_robot  # noqa: E402
from sea_mujoco.robots.defaults import robot_config  # noqa: E402
from sea_mujoco.world.scene import World  # noqa: E402


def certificate(domain: str, samples: int) -> dict:
    """Feasible fraction of the robot's own index (its defaults): sampled and stress states."""
    cfg = robot_config(domain)
    robot = World(domain, 1, cfg).robot
    envelope = Envelope()
    out = {}
    families = {"sampled": sample_states(cfg, envelope, samples, 0, robot)}
    families.update(adversarial_states(cfg, envelope, robot))
    for name, states in families.items():
        active, feasible = certify(cfg, states, robot)
        out[name] = float(feasible[active].mean()) if active.any() else 1.0
    return out


def _one(job):
    domain, task, seed = job
    return job, run_filtered_episode(domain, task, "sea", "goal", seed, robot_config(domain))


def table(rows: list[dict], certificates: dict) -> str:
    """The Markdown table of the rows (one per episode)."""
    lines = [
        "| robot (class) | certificate: sampled / abeam at rest / head-on | task | collision "
        "events (at fault) | feasible | goals | min distance (m) |",
        "|---|---|---|---|---|---|---|",
    ]
    cells = sorted({(r["domain"], r["task"]) for r in rows}, key=lambda c: (c[0], c[1]))
    for domain, task in cells:
        sel = [r for r in rows if r["domain"] == domain and r["task"] == task]
        cert = certificates[domain]
        c = f"{cert['sampled']:.4f} / {cert['abeam_at_rest']:.3f} / {cert['head_on_top_speed']:.3f}"
        events = sum(r["collision_events"] for r in sel)
        fault = sum(r["at_fault_collision_events"] for r in sel)
        name = f"{Path(domain).stem} ({resolve_robot(domain).description.kind})"
        lines.append(
            f"| {name} | {c} | {task} | {events} ({fault}) | "
            f"{pooled_feasible_fraction(sel):.4f} | {sum(r['reached_goal'] for r in sel)}/"
            f"{len(sel)} | {min(r['min_distance'] for r in sel):.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument(
        "--domains",
        default="unicycle,diff_drive,holonomic,car",
        help="suite domains or paths to robots' MJCF, comma-separated",
    )
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--out", help="also write every episode's row as JSON")
    parser.add_argument("--table-from", help="print the table of a JSON written by --out; no run")
    args = parser.parse_args()
    if args.table_from:
        with open(args.table_from) as f:
            saved = json.load(f)
        print(table(saved["rows"], saved["certificates"]))
        return
    domains = args.domains.split(",")
    certificates = {d: certificate(d, args.samples) for d in domains}
    tasks = suite.TASKS  # every domain has every task, a robot by path too
    jobs = [(d, t, s) for d in domains for t in tasks for s in range(args.seeds)]
    start = time.time()
    rows = []
    with multiprocessing.Pool(args.workers) as pool:
        for (domain, task, seed), r in pool.imap_unordered(_one, jobs):
            rows.append({"domain": domain, "task": task, "seed": seed, **r})
    print(table(rows, certificates))
    print(f"\n{len(rows)} episodes in {time.time() - start:.0f} s")
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"certificates": certificates, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
