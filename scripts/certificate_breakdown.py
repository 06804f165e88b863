"""Where a robot's certificate fails: its infeasible sampled states, binned.

Usage: python scripts/certificate_breakdown.py [--robot car] [--samples 100000]
       [--set lateral_accel_max=1.0]

Certifies the robot's own index (its defaults, `robots.defaults.robot_config`) on the
synthesis's sampled states (`control.synthesis.sample_states`, seed 0) and prints,
per bin, the active states and the feasible fraction: by the alignment |n . e_theta|
of the direction of closest approach with the robot's heading (0: abeam), by the
robot's speed, by the steering angle |delta| (a car), and how many infeasible states
would fit with the human's predicted acceleration left out; and the certificate split
by whether any manoeuvre of the box keeps the human off at all
(`control.synthesis.escapable`). Last, the family the choice does not use
(`control.synthesis.setting_off_states`: the robot at rest, a human setting off
straight at it at a_h_max), by the human's bearing. `--set` changes config
fields (e.g. approach_arc_backup=false) or the robot's own limits (its description's
[limits]) before the certificate; the README's
red line on the car's certificate quotes this script.
"""

from __future__ import annotations

import argparse
import dataclasses
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from sea_mujoco.cli import config_changes  # noqa: E402
from sea_mujoco.config import Config  # noqa: E402
from sea_mujoco.control import synthesis  # noqa: E402
from sea_mujoco.control.approach import closest_approach  # noqa: E402
from sea_mujoco.robots.defaults import robot_config  # noqa: E402
from sea_mujoco.world.scene import World  # noqa: E402


def _table(title, key, edges, active, feasible) -> None:
    print(f"\n| {title} | active | infeasible | feasible |\n|---|---|---|---|")
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = active & (key >= lo) & (key < hi)
        if sel.any():
            print(f"| [{lo:.3g}, {hi:.3g}) | {sel.sum()} | {(sel & ~feasible).sum()} | "
                  f"{feasible[sel].mean():.3f} |")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robot", default="car")
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument(
        "--set", default="", help="config fields or robot limits, e.g. 'lateral_accel_max=1.0'"
    )
    args = parser.parse_args()
    changes = config_changes(args.set)
    fields = {f.name for f in dataclasses.fields(Config)}
    cfg = robot_config(args.robot, {k: v for k, v in changes.items() if k in fields})
    robot = World(args.robot, 1, cfg).robot
    for key, value in changes.items():
        if key in fields:
            continue
        if not hasattr(robot, key):
            raise SystemExit(f"robot {args.robot!r} has no limit or config field {key!r}")
        setattr(robot, key, float(value))
    envelope = synthesis.Envelope(a_h_max=cfg.human_accel_max)
    states = synthesis.sample_states(cfg, envelope, args.samples, 0, robot)
    active, feasible = synthesis.certify(cfg, states, robot)
    bad = active & ~feasible
    without = _without_acceleration(cfg, states, robot)
    x = states.x_r
    p_ref, v_ref = robot.reference(x, cfg.lookahead)[:2]
    near = closest_approach(p_ref - states.x_h[:, :2], v_ref - states.x_h[:, 2:],
                            cfg.horizon, cfg.tau_min)  # fmt: skip
    heading = np.column_stack([np.cos(x[:, 3]), np.sin(x[:, 3])])
    print(f"robot {args.robot}: l = {cfg.lookahead} m, T = {cfg.horizon} s, tau_0 = "
          f"{cfg.tau_min} s; {active.sum()} active of {len(states)}, {bad.sum()} infeasible, "
          f"feasible {feasible[active].mean():.4f}; {(bad & without).sum()} of the infeasible "
          "fit without the human's predicted acceleration")  # fmt: skip
    esc = synthesis.escapable(cfg, states, robot, among=active)
    for label, sel in (("with an escape", active & esc), ("without", active & ~esc)):
        bad_here = (sel & ~feasible).sum()
        print(f"{label} (synthesis.escapable): {sel.sum()} active, {bad_here} infeasible, "
              f"feasible {feasible[sel].mean():.4f}")  # fmt: skip
    along = np.abs((near.n * heading).sum(axis=1))
    _table("\\|n . e_theta\\|", along, [0, 0.2, 0.4, 0.6, 0.8, 1.01], active, feasible)
    _table("\\|n . e_theta\\|, escapable", along, [0, 0.2, 0.4, 0.6, 0.8, 1.01], active & esc,
           feasible)  # fmt: skip
    _table("\\|v\\| (m/s)", np.abs(x[:, 2]), [0, 0.3, 0.7, 1.2, 2.01], active, feasible)
    if x.shape[1] == 5 and hasattr(robot, "steer_max"):
        edges = np.append(np.linspace(0, robot.steer_max, 6)[:-1], robot.steer_max + 1e-9)
        _table("\\|delta\\| (rad)", np.abs(x[:, 4]), edges, active, feasible)
    _setting_off(cfg, envelope, robot)


def _without_acceleration(cfg, states, robot) -> np.ndarray:
    """(N,) bool: the states feasible with the human's acceleration left out."""
    still = np.column_stack([states.x_h_dot[:, :2], np.zeros((len(states), 2))])
    return synthesis.certify(cfg, dataclasses.replace(states, x_h_dot=still), robot)[1]


def _setting_off(cfg, envelope, robot) -> None:
    """The family `synthesis.setting_off_states` (the choice does not use it), by bearing."""
    family = synthesis.setting_off_states(cfg, envelope, robot)
    active, feasible = synthesis.certify(cfg, family, robot)
    without = _without_acceleration(cfg, family, robot)
    esc = synthesis.escapable(cfg, family, robot, among=active)
    print(f"\nsetting off at rest (a_h = {envelope.a_h_max} m/s^2): {active.sum()} active of "
          f"{len(family)}, feasible {feasible[active].mean():.3f}; with an escape "
          f"{(active & esc).sum()}, feasible there {feasible[active & esc].mean():.3f}; "
          f"{(active & ~feasible & without).sum()} of the {(active & ~feasible).sum()} "
          "infeasible fit without the acceleration")  # fmt: skip
    bearing = np.degrees(np.abs(np.arctan2(family.x_h[:, 1], family.x_h[:, 0])))
    _table("\\|bearing\\| (deg), one row per 15", bearing, np.arange(-7.5, 190.0, 15.0), active,
           feasible)  # fmt: skip


if __name__ == "__main__":
    main()
