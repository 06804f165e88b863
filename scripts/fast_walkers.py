"""Walkers faster than the suite's against the unicycle in MuJoCo, under SEA and SSA.

Usage: python scripts/fast_walkers.py [--episodes N] [--index approach|paper]

Each episode: the robot crosses a 7 m circle through its centre; 2 humans walk
min-jerk segments between random waypoints in [-8, 8]^2 with peak speeds of
0.8-3 m/s (what recorded walkers reach). Prints collision events, at-fault
events, the pooled feasible fraction, goals reached and the smallest distance.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from sea_mujoco.experiments.episode import metrics  # noqa: E402
from sea_mujoco.experiments.experiment import Experiment  # noqa: E402


def walker(rng: np.random.Generator) -> dict:
    """4 min-jerk segments; a segment's peak speed is 1.875 x its mean speed."""
    points, durations = [rng.uniform(-8, 8, 2)], []
    for _ in range(4):
        nxt = rng.uniform(-8, 8, 2)
        peak = rng.uniform(0.8, 3.0)
        durations.append(max(1.875 * np.linalg.norm(nxt - points[-1]) / peak, 1.0))
        points.append(nxt)
    return {
        "kind": "waypoints",
        "points": [p.tolist() for p in points],
        "durations": [float(d) for d in durations],
        "start_time": float(rng.uniform(0, 3)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=60)
    parser.add_argument("--index", default="approach", choices=("approach", "paper"))
    args = parser.parse_args()
    index = None if args.index == "approach" else "paper"
    totals = {
        a: dict(events=0, fault=0, active=0, feasible=0.0, goals=0, d=np.inf)
        for a in ("sea", "ssa")
    }
    for ep in range(args.episodes):
        rng = np.random.default_rng(1000 + ep)
        humans = [walker(rng), walker(rng)]
        a = rng.uniform(0, 2 * np.pi)
        start = (7 * np.cos(a), 7 * np.sin(a), a + np.pi)
        goal = (-7 * np.cos(a), -7 * np.sin(a))
        exp = Experiment(
            scenario="paper",  # its robot and humans replaced; its 30 s kept
            humans=tuple(humans),
            start=start,
            goal=goal,
            human_goals="unknown",
            index=index,
        )
        cfg = exp.cfg()
        for algo, t in totals.items():
            log = exp.run(algo, ep)[1]
            m = metrics(log, cfg)
            t["events"] += m["collision_events"]
            t["fault"] += m["at_fault_collision_events"]
            t["active"] += m["active_steps"]
            t["feasible"] += m["feasible_fraction"] * m["active_steps"]
            t["goals"] += m["reached_goal"]
            t["d"] = min(t["d"], m["min_distance"])
    print(f"index={args.index} episodes={args.episodes}")
    for algo, t in totals.items():
        print(
            f"{algo}: collision events {t['events']} (at fault {t['fault']}), feasible "
            f"{t['feasible'] / max(t['active'], 1):.4f}, goals {t['goals']}, min distance "
            f"{t['d']:.2f} m"
        )


if __name__ == "__main__":
    main()
