"""The car's rows along the line and along the arc (`Config.approach_arc`), timed.

Usage: python scripts/bench_arc.py [--calls 5000] [--repeats 7]

Times `safety.approach_tiers` (the controller's one call for the window rows, the
present rows and the tiers) for the car at a cruise turning at 0.3 rad, with 1 and
10 humans around it, once with the velocity held and once with the braking backup;
prints the best of `repeats` runs of `calls` calls (us per call), line and arc
interleaved. BENCHMARKS.md quotes it.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import os
import timeit

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from sea_mujoco.control.safety import RESOLVE_FRACTIONS, approach_params, approach_tiers  # noqa: E402
from sea_mujoco.robots.defaults import robot_config  # noqa: E402
from sea_mujoco.world.scene import World  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--calls", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    cfg = robot_config("car")
    robot = World("car", 1, cfg).robot
    x_r = np.array([0.0, 0.0, 1.2, 0.2, 0.3])
    rng = np.random.default_rng(0)
    print("| humans | backup | line (us) | arc (us) | arc / line |\n|---|---|---|---|---|")
    for k in (1, 10):
        x_h = np.hstack([rng.uniform(-5, 5, (k, 2)), rng.uniform(-1.5, 1.5, (k, 2))])
        X = np.ascontiguousarray(np.tile(0.01 * np.eye(4), (k, 1, 1)))  # noqa: N806
        age = np.full(k, 100, dtype=np.int64)
        L_lim, S_lim = robot.limit_rows(x_r, cfg.ts)  # noqa: N806
        for braking in (False, True):
            best = {}
            for _ in range(args.repeats):
                for arc in (False, True):
                    trial = dataclasses.replace(cfg, approach_arc=arc)
                    prm = approach_params(trial, "ssa", braking)
                    L = np.zeros((2 * k + len(S_lim), 2))  # noqa: N806
                    tiers = np.ones((2 * len(RESOLVE_FRACTIONS), 2 * k + len(S_lim)))

                    call = functools.partial(
                        approach_tiers, x_r, robot, x_h, x_h, X, age, cfg.accel_after, False,
                        prm, L_lim, S_lim, True, L, tiers,
                    )  # fmt: skip
                    call()
                    t = timeit.timeit(call, number=args.calls) / args.calls * 1e6
                    best[arc] = min(best.get(arc, np.inf), t)
            name = "braking" if braking else "velocity held"
            print(f"| {k} | {name} | {best[False]:.1f} | {best[True]:.1f} | "
                  f"{best[True] / best[False]:.2f} |")  # fmt: skip


if __name__ == "__main__":
    main()
