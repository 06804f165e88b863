"""Whether the contacts of `fast_walkers.py` episodes could have been avoided, and when.

Usage: python scripts/contact_review.py (--tracks [--track-noise 0.12] | --recorded FILE)
       [--episodes 600] [--first 0] [--algo ssa] [--robot unicycle] [--workers 2]

Runs the episodes under one filter and, for every contact's onset, rolls each
manoeuvre of the input box (`control.evasion.manoeuvres`: every input at its bounds
or 0, held, met with the robot's own rows each period) out from the robot's logged
state 0.5, 1 and 2 s before it, through the robot's f and g, against the walkers'
true logged paths (which the robot could not know), up to 1 s past the contact. A
contact counts as avoidable from a lead time where some manoeuvre keeps the robot's
base beyond contact distance of every walker over that window. Prints one row per
contact (episode, time, at fault, the walker's and the robot's speed toward each
other at contact, avoidable from each lead) and the counts.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import fast_walkers  # noqa: E402  (scripts/, beside this file)
import numpy as np  # noqa: E402

from sea_mujoco.config import CONTACT_DISTANCE  # noqa: E402
from sea_mujoco.control.evasion import manoeuvres, rolled_out  # noqa: E402
from sea_mujoco.experiments.metrics import AT_FAULT_SPEED, toward_speed  # noqa: E402

#: Lead times (s) before a contact's onset from which a manoeuvre is rolled out.
LEADS = (0.5, 1.0, 2.0)
#: How long past the onset (s) a manoeuvre must stay clear.
PAST = 1.0


def best_clearance(robot, x0, lo, hi, humans_xy, dt) -> float:
    """The largest, over the box's manoeuvres held from x0, of the least distance (m)
    of the robot's base to the walkers' true positions humans_xy (S, K, 2) at the S
    periods after x0 (`control.evasion.rolled_out`)."""
    U = manoeuvres(lo, hi)  # noqa: N806
    X = np.repeat(np.asarray(x0, dtype=float)[None], len(U), axis=0)  # noqa: N806
    least = np.full(len(U), np.inf)
    points = rolled_out(robot, X, U[:, None], len(humans_xy), dt, 0.0)
    for p, h in zip(points, humans_xy, strict=True):
        d = np.linalg.norm(p[:, None, :] - h[None], axis=-1).min(axis=1)
        np.minimum(least, d, out=least)
    return float(least.max())


def _review(job) -> list[dict]:
    """The contacts of one episode, each with its avoidability from every lead time."""
    walk, algo, ep = job
    with fast_walkers.episode_experiment(walk, ep, {}) as exp:
        env, log = exp.run(algo, ep)
    robot, dt = env.task.robot, exp.cfg().ts
    lo, hi = np.asarray(robot.u_min, dtype=float), np.asarray(robot.u_max, dtype=float)
    touching = log.contact.any(axis=1)
    onsets = np.flatnonzero(touching & ~np.r_[False, touching[:-1]])
    out = []
    for k in onsets:
        j = int(np.flatnonzero(log.contact[k])[0])
        robot_toward = toward_speed(log.robot[k], log.humans[k, j, :2], log.velocity[k])
        human_toward = toward_speed(
            np.r_[log.humans[k, j, :2], 0.0, 0.0], log.robot[k, :2], log.humans[k, j, 2:]
        )
        end = min(len(log.t), k + int(round(PAST / dt)) + 1)
        row = dict(ep=ep, t=float(log.t[k]), robot_toward=robot_toward, human_toward=human_toward,
                   at_fault=robot_toward > AT_FAULT_SPEED)  # fmt: skip
        for lead in LEADS:
            k0 = k - int(round(lead / dt))
            if k0 < 0:
                row[lead] = None
                continue
            paths = log.humans[k0 + 1 : end, :, :2]
            row[lead] = best_clearance(robot, log.robot[k0], lo, hi, paths, dt) > CONTACT_DISTANCE
        out.append(row)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tracks", action="store_true")
    parser.add_argument("--track-noise", type=float, default=fast_walkers.TRACK_NOISE)
    parser.add_argument("--recorded", type=Path)
    parser.add_argument("--walkers", type=int, default=2)
    parser.add_argument("--episodes", type=int, default=600)
    parser.add_argument("--first", type=int, default=0)
    parser.add_argument("--algo", default="ssa")
    parser.add_argument("--robot", default="unicycle")
    parser.add_argument("--workers", type=int, default=1)
    opts = parser.parse_args()
    if not (opts.tracks or opts.recorded):
        raise SystemExit("give --tracks or --recorded FILE")
    given = ("tracks", "track_noise", "recorded", "walkers", "robot")
    walk = fast_walkers.options(**{k: getattr(opts, k) for k in given})
    jobs = [(walk, opts.algo, ep) for ep in range(opts.first, opts.first + opts.episodes)]
    with multiprocessing.Pool(opts.workers) as pool:
        rows = [r for per_ep in pool.imap(_review, jobs) for r in per_ep]
    last = opts.first + opts.episodes - 1
    print(f"robot={opts.robot} algo={opts.algo} episodes={opts.first}-{last} "
          f"tracks={opts.tracks} recorded={opts.recorded or '-'}")  # fmt: skip
    leads = " | ".join(f"avoidable {lead} s before" for lead in LEADS)
    print(f"| episode | t (s) | at fault | robot toward (m/s) | walker toward (m/s) | {leads} |")
    print("|---" * (5 + len(LEADS)) + "|")
    for r in rows:
        marks = " | ".join(
            "-" if r[lead] is None else ("yes" if r[lead] else "no") for lead in LEADS
        )
        print(f"| {r['ep']} | {r['t']:.1f} | {'yes' if r['at_fault'] else 'no'} | "
              f"{r['robot_toward']:+.2f} | {r['human_toward']:+.2f} | {marks} |")  # fmt: skip
    for label, sel in (("at fault", [r for r in rows if r["at_fault"]]), ("all", rows)):
        counts = ", ".join(f"{sum(bool(r[lead]) for r in sel)} from {lead} s" for lead in LEADS)
        print(f"{label}: {len(sel)} contacts; avoidable {counts}")


if __name__ == "__main__":
    main()
