"""Calibration of the MSEE on the paper's run (MuJoCo, unicycle): coverage and NEES.

Usage: python scripts/msee_calibration.py [--seeds N] [--index approach|paper] [--algo sea]

Runs the paper's experiment (Sec. VI-C) over N noise seeds and prints, pooled over
the seeds, the 1/2/3-sigma coverage and the NEES with its chi-square 95% band
(`sea_mujoco.experiments.metrics.msee_calibration`), for all four components,
for the position and the velocity blocks alone, and for k < 50 and k >= 50.
BENCHMARKS.md's calibration table comes from this script. It measures; it
retunes nothing.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from sea_mujoco.config import Config  # noqa: E402
from sea_mujoco.experiments.episode import run_episode  # noqa: E402
from sea_mujoco.experiments.metrics import msee_calibration, prior_covariances  # noqa: E402
from sea_mujoco.world.humans import paper_human  # noqa: E402
from sea_mujoco.world.scene import World  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--index", default="approach", choices=("approach", "paper"))
    parser.add_argument("--algo", default="sea")
    args = parser.parse_args()
    cfg = Config() if args.index == "approach" else Config.paper()
    errors, priors = [], []
    for seed in range(args.seeds):
        world = World("unicycle", 1, cfg)
        log = run_episode(world, cfg, args.algo, [paper_human()], seed=seed)
        errors.append(log.error)
        priors.append(prior_covariances(log.X_pred))
    e, X = np.concatenate(errors), np.concatenate(priors)
    k = np.concatenate([np.arange(len(x)) for x in errors])
    parts = {
        "all 4": (slice(None), slice(None)),
        "position": (slice(0, 2), slice(0, 2)),
        "velocity": (slice(2, 4), slice(2, 4)),
    }
    print(f"index={args.index} algo={args.algo} seeds={args.seeds}")
    print("| components | steps | 1 sigma | 2 sigma | 3 sigma | NEES mean | 95% band | > q95 |")
    print("|---|---|---|---|---|---|---|---|")
    for name, (a, b) in parts.items():
        for label, sel in (("all k", k >= 0), ("k < 50", k < 50), ("k >= 50", k >= 50)):
            c = msee_calibration(e[sel][..., a], X[sel][..., a, b])
            print(
                f"| {name} | {label} | {c['sigma1_coverage']:.3f} | {c['sigma2_coverage']:.3f} "
                f"| {c['sigma3_coverage']:.3f} | {c['nees_mean']:.2f} "
                f"| [{c['nees_lower']:.2f}, {c['nees_upper']:.2f}] | {c['nees_exceed_95']:.3f} |"
            )


if __name__ == "__main__":
    main()
