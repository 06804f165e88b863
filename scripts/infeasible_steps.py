"""Why the safe set is empty: every infeasible QP of some suite cells, classified.

Usage: python scripts/infeasible_steps.py [--seeds 5] [--workers 2]
       [--cells diff_drive/random/goal/ssa,...] [--set approach_brake=0]
       [--recorded A.txt,B.txt --episodes 20 --robot R --filters sea,ssa]

Runs each cell's episodes (the one loop, QP at every physics step) with a hook on
`SafetyController._solve` and counts, over its QPs with an active row: the
infeasible ones; those where two or more rows each fit alone but not together
("conflict"); those where some row does not fit even alone ("single"), with the
robot slower than 0.3 m/s ("single_slow"); those that would fit with the humans'
predicted acceleration left out ("fit_without_accel"); and those whose braking
backup's certified rows fit ("fit_braking", with `Config.approach_brake` or 1
m/s^2 when it is 0; "conflict_fit_braking" among the conflicts); and those where
some manoeuvre keeps every human the belief knows off over the horizon
("escapable", `control.synthesis.can_escape`: where it is not, no index could have
left a safe control). With --recorded the episodes are `fast_walkers.py --recorded`'s
(robot among recorded pedestrians), per file and filter. The README's
braking-backup paragraph quotes this script.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import multiprocessing
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import fast_walkers  # noqa: E402  (scripts/, beside this file)
import numpy as np  # noqa: E402

from sea_mujoco import suite  # noqa: E402
from sea_mujoco.cli import config_changes  # noqa: E402
from sea_mujoco.control import controller as ctl  # noqa: E402
from sea_mujoco.control.qp import INFEASIBLE, is_feasible_2d  # noqa: E402
from sea_mujoco.control.safety import approach_params, approach_tiers, safe_set  # noqa: E402
from sea_mujoco.control.synthesis import can_escape  # noqa: E402
from sea_mujoco.experiments.episode import run_episode  # noqa: E402
from sea_mujoco.experiments.filter import SafetyFilter, make_policy  # noqa: E402
from sea_mujoco.robots.defaults import robot_config  # noqa: E402

#: The six cells that missed the 0.99 bar over 20 seeds without the braking backup.
CELLS = (
    "diff_drive/random/goal/ssa,unicycle/random/goal/ssa,diff_drive/head_on/random/ssa,"
    "diff_drive/overtaking/goal/ssa,unicycle/overtaking/goal/ssa,diff_drive/random/random/sea"
)


def _fits(rows, pick, limits, lo, hi) -> bool:
    """Whether the rows `pick` of a SafeSet and the robot's own rows leave u in the box."""
    L_lim, S_lim = limits  # noqa: N806
    return is_feasible_2d(np.vstack([rows.L[pick], L_lim]), np.r_[rows.S[pick], S_lim], lo, hi)


def _classify(job):
    """(job, Counter) of one episode: a suite cell's (domain, task, policy, filter, seed,
    changes) or, with a path first, a recorded one's (path, episode, filter, robot,
    changes; `fast_walkers.recorded_episode`)."""
    count = collections.Counter()
    solve = ctl.SafetyController._solve

    def hooked(self, x_r, robot, u_ref, elapsed=0.0):
        step = solve(self, x_r, robot, u_ref, elapsed)
        held = step.safe_set
        if held is None or not (held.active.any() or held.active_now.any()):
            return step
        count["active"] += 1
        if step.status != INFEASIBLE:
            return step
        count["infeasible"] += 1
        cfg, b, lo, hi = self.cfg, self._belief, self._lo, self._hi
        limits, act = self._limit_rows(x_r), np.flatnonzero(held.active)
        alone = [_fits(held, [j], limits, lo, hi) for j in act]
        if len(act) > 1 and all(alone):
            count["conflict"] += 1
        elif not all(alone):
            count["single"] += 1
            speed = np.linalg.norm(robot.reference(x_r[None], 0.0)[1][0])
            count["single_slow"] += bool(speed < 0.3)
        known = np.isfinite(step.x_post).all(axis=1) & np.isfinite(held.margin)
        humans, margins = step.x_post[known], held.margin[known]
        count["escapable"] += can_escape(cfg, robot, x_r, humans, margins)
        args = (x_r, robot, step.x_post, step.x_pred, b.covariance)
        still = safe_set(*args, cfg, self.algorithm, np.zeros(self.n_humans, bool))
        count["fit_without_accel"] += _fits(still, still.active, limits, lo, hi)
        brake = dataclasses.replace(cfg, approach_brake=cfg.approach_brake or 1.0)
        braking = approach_params(brake, self.algorithm, True)
        L, tiers = np.zeros_like(self._L), np.ones_like(self._tiers)  # noqa: N806
        rows, _ = approach_tiers(
            x_r, robot, step.x_post, step.x_pred, b.covariance, b.age, cfg.accel_after,
            self.algorithm == "sea", braking, *limits, cfg.approach_resolve, L, tiers,
        )  # fmt: skip
        fit = _fits(rows, rows.active, limits, lo, hi)
        count["fit_braking"] += fit
        count["conflict_fit_braking"] += fit and len(act) > 1 and all(alone)
        return step

    ctl.SafetyController._solve = hooked
    try:
        if isinstance(job[0], Path):
            _recorded(*job)
        else:
            domain, task, policy, algo, seed, changes = job
            cfg = robot_config(domain, changes)
            task_kwargs = {"random": seed, "cfg": cfg}
            env = SafetyFilter(suite.load(domain, task, task_kwargs=task_kwargs), algo)
            run_episode(env, make_policy(policy, env.cfg, seed, env))
    finally:
        ctl.SafetyController._solve = solve
    return job, count


def _recorded(path: Path, episode: int, algo: str, robot: str, changes: dict) -> None:
    """`fast_walkers.py --recorded path` episode `episode` under `algo`."""
    opts = fast_walkers.options(recorded=path, robot=robot)
    with fast_walkers.episode_experiment(opts, episode, changes) as exp:
        exp.run(algo, episode)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--cells", default=CELLS, help="domain/task/policy/filter, comma-separated")
    parser.add_argument("--set", default="", help="config changes, e.g. 'approach_brake=0'")
    parser.add_argument(
        "--recorded", default="", help="ETH/UCY files, comma-separated: their episodes instead"
    )
    parser.add_argument("--episodes", type=int, default=20, help="--recorded episodes per file")
    parser.add_argument("--robot", default="unicycle", help="--recorded: the robot")
    parser.add_argument("--filters", default="sea,ssa", help="--recorded: the filters")
    args = parser.parse_args()
    changes = config_changes(args.set)
    if args.recorded:
        jobs = [
            (Path(f), ep, algo, args.robot, changes)
            for f in args.recorded.split(",")
            for algo in args.filters.split(",")
            for ep in range(args.episodes)
        ]
    else:
        cells = [tuple(c.split("/")) for c in args.cells.split(",")]
        jobs = [(*c, s, changes) for c in cells for s in range(args.seeds)]
    with multiprocessing.Pool(args.workers) as pool:
        results = pool.map(_classify, jobs, chunksize=1)
    totals = collections.defaultdict(collections.Counter)
    for job, count in results:
        name = f"{job[0].stem}/{job[3]}/{job[2]}" if isinstance(job[0], Path) else None
        totals[name or "/".join(job[:4])].update(count)
    keys = ("active", "infeasible", "conflict", "single", "single_slow")
    keys += ("fit_without_accel", "fit_braking", "conflict_fit_braking", "escapable")
    print("| cell | " + " | ".join(keys) + " |\n|---|" + "---|" * len(keys))
    for cell, count in totals.items():
        print(f"| {cell} | " + " | ".join(str(count[k]) for k in keys) + " |")
    every = sum(totals.values(), collections.Counter())
    print("| all | " + " | ".join(str(every[k]) for k in keys) + " |")


if __name__ == "__main__":
    main()
