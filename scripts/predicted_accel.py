"""The humans' predicted acceleration against their true one, in one suite episode.

Usage: python scripts/predicted_accel.py [CELL ...] [--set KEY=VALUE,...]
       (CELL: domain/task/policy/filter/seed; default diff_drive/overtaking/goal/ssa/0;
       --set: config changes over the robot's defaults, as the CLI's)

Hooks `SafetyController.step` and records, each control period, the acceleration the
rows would use before its cap, (v_hat(k+1|k) - v_hat(k|k)) / T_s (`safety._rates`),
and compares it with the true human's: per cell, over the periods where the human
stands (true speed < 0.05 m/s) and where he walks (> 0.3 m/s), the median and 90th
percentile of its norm (m/s^2). For a standing human the true value is 0, so the
predicted one is the belief's noise (the Rayleigh median is 1.18 sigma per axis).
The last column asks whether a significance test could tell the two apart: the
median, after the first second, of |v_hat(k+1|k) - v_hat(k|k)| over the standard
deviation the parameters' MSEE alone gives it, sqrt(trace of Phi X_theta Phi^T) on
the velocity (X(k+1|k) less W).
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from sea_mujoco import suite  # noqa: E402
from sea_mujoco.cli import config_changes  # noqa: E402
from sea_mujoco.control import controller as ctl  # noqa: E402
from sea_mujoco.experiments.episode import run_episode  # noqa: E402
from sea_mujoco.experiments.filter import SafetyFilter, make_policy  # noqa: E402
from sea_mujoco.robots.defaults import robot_config  # noqa: E402


def predicted_and_true(domain: str, task: str, policy: str, algo: str, seed: int, changes=None):
    """(predicted (T, K), true (T, K) acceleration norms, true speeds (T, K), the predicted
    velocity change over its parameter-only std (T, K), NaN until learnt for accel_after),
    m/s^2, m/s, -."""
    seen, ratio = [], []
    step = ctl.SafetyController.step

    def hooked(self, *args, **kwargs):
        out = step(self, *args, **kwargs)
        rate = (out.x_pred[:, 2:] - out.x_post[:, 2:]) / self.cfg.ts
        seen.append(np.linalg.norm(rate, axis=1))
        vel_cov = out.X_pred[:, 2:, 2:] - self.cfg.W[2:, 2:]  # Phi X_theta Phi^T on v
        sd = np.sqrt(np.trace(vel_cov, axis1=1, axis2=2).clip(0.0))
        ratio.append(seen[-1] * self.cfg.ts / np.maximum(sd, 1e-9))
        return out

    ctl.SafetyController.step = hooked
    try:
        cfg = robot_config(domain, changes or {})
        env = SafetyFilter(suite.load(domain, task, task_kwargs={"random": seed, "cfg": cfg}), algo)
        log = run_episode(env, make_policy(policy, env.cfg, seed, env))
    finally:
        ctl.SafetyController.step = step
    n = min(len(seen), log.steps - 1)
    velocity = log.humans[:, :, 2:]
    true = np.linalg.norm(np.diff(velocity, axis=0), axis=2) / env.cfg.ts
    speed = np.linalg.norm(velocity, axis=2)[:n]
    ratio = np.array(ratio[:n])
    ratio[: round(env.cfg.accel_after / env.cfg.ts) + 1] = np.nan  # not yet learnt
    return np.array(seen[:n]), true[:n], speed, ratio


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("cells", nargs="*", default=["diff_drive/overtaking/goal/ssa/0"])
    parser.add_argument("--set", default="", help="config changes, e.g. 'human_accel_max=0'")
    args = parser.parse_args()
    changes = config_changes(args.set)
    print(
        "| cell | human | periods | predicted median (p90) | true median (p90) "
        "| over its parameter std, median |"
    )
    print("|---|---|---|---|---|---|")
    for cell in args.cells:
        domain, task, policy, algo, seed = cell.split("/")
        predicted, true, speed, ratio = predicted_and_true(
            domain, task, policy, algo, int(seed), changes
        )
        for name, sel in (("standing", speed < 0.05), ("walking", speed > 0.3)):
            if sel.any():
                p, t = predicted[sel], true[sel]
                r = ratio[sel & np.isfinite(ratio)]
                print(f"| {cell} | {name} | {sel.sum()} | {np.median(p):.2f} "
                      f"({np.percentile(p, 90):.2f}) | {np.median(t):.2f} "
                      f"({np.percentile(t, 90):.2f}) | {np.median(r):.2f} |")  # fmt: skip


if __name__ == "__main__":
    main()
