"""Walkers faster than the suite's against the unicycle in MuJoCo, under SEA and SSA.

Usage: python scripts/fast_walkers.py [--episodes N] [--first F] [--index approach|paper]

Each episode: the robot crosses a 7 m circle through its centre; 2 humans walk
min-jerk segments between random waypoints in [-8, 8]^2 with peak speeds of
0.8-3 m/s (what recorded walkers reach), each starting at least START_CLEARANCE
from the robot (a walker drawn on top of it is drawn again). Prints collision
events, at-fault events, the pooled feasible fraction, the evasive steps
(`Config.evasion`), goals reached, the episodes below d_min and the smallest
distance, and the episodes with contacts.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from sea_mujoco.experiments.episode import metrics  # noqa: E402
from sea_mujoco.experiments.experiment import Experiment  # noqa: E402

#: The least distance (m) of a walker's first waypoint from the robot's start: d_min,
#: so that no episode starts inside the unsafe set.
START_CLEARANCE = 3.0


def walker(rng: np.random.Generator, robot_start: np.ndarray) -> dict:
    """4 min-jerk segments; a segment's peak speed is 1.875 x its mean speed."""
    first = rng.uniform(-8, 8, 2)
    while np.linalg.norm(first - robot_start) < START_CLEARANCE:
        first = rng.uniform(-8, 8, 2)
    points, durations = [first], []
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
    parser.add_argument("--first", type=int, default=0, help="the first episode's number")
    parser.add_argument("--index", default="approach", choices=("approach", "paper"))
    args = parser.parse_args()
    index = None if args.index == "approach" else "paper"
    totals = {
        a: dict(
            events=0, fault=0, active=0, feasible=0.0, evasive=0, goals=0, below=0, d=np.inf, eps=[]
        )
        for a in ("sea", "ssa")
    }
    for ep in range(args.first, args.first + args.episodes):
        rng = np.random.default_rng(1000 + ep)
        a = rng.uniform(0, 2 * np.pi)
        start = (7 * np.cos(a), 7 * np.sin(a), a + np.pi)
        humans = [walker(rng, np.array(start[:2])) for _ in range(2)]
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
            t["evasive"] += m["evasive_steps"]
            t["goals"] += m["reached_goal"]
            t["below"] += m["min_distance"] < cfg.d_min
            t["d"] = min(t["d"], m["min_distance"])
            if m["collision_events"]:
                t["eps"].append(f"{ep}({m['at_fault_collision_events']})")
    print(f"index={args.index} episodes={args.episodes}")
    for algo, t in totals.items():
        print(
            f"{algo}: collision events {t['events']} (at fault {t['fault']}), feasible "
            f"{t['feasible'] / max(t['active'], 1):.4f}, evasive steps {t['evasive']}, "
            f"goals {t['goals']}, below d_min "
            f"{t['below']}, min distance {t['d']:.2f} m; contacts in episodes (at fault): "
            f"{' '.join(t['eps']) or 'none'}"
        )


if __name__ == "__main__":
    main()
