"""Issue 8's bars on a seeded sample of every suite cell (the full counts: README,
`python scripts/feasibility_table.py --seeds 50`): under SEA and SSA with the
default approach index, no episode has a collision event, and the pooled
feasible_fraction of each (domain, task, policy, filter) is >= 0.99.

Every cell is held to the bar itself. The last floor, unicycle random task + goal
policy under SSA at 0.98 (0.982 measured, two or three humans' rows each feasible but
not together), went when the cell measured 1.0000 on these seeds with the go backups
(24 December 2026). Earlier rounds floored five more cells here (diff drive crowd/goal
SEA, head_on/random, overtaking/goal and random/goal SSA, unicycle head_on/random SSA,
at 0.96-0.98); they measured 0.9962, 1.0000, 0.9957, 1.0000 and 0.9948 on these seeds
on 23 December 2026. The history of these floors is in docs/feasibility_log.md.

The car joined these bars when its last three cells under 0.99 over 20 seeds cleared
it (head_on/random SEA and SSA, random/goal SSA, with the go backups in their window,
`approach.go_start`): on these 5 seeds its lowest is head_on/random SEA, 0.9936
(24 December 2026). Each domain runs under its own defaults (`robots.defaults`:
its safety_index.json; the unicycle's and the diff drive's are the Config defaults).
The holonomic base: scripts/robots_table.py and tests/test_robots_classes.py.

The episodes run the QP once per control period (`qp_rate = "control"`), the rate of
the suite loop these floors were measured on; the default physics rate (25 QPs per
period on the diff drive, 5x the wall time) on the diff-drive cells: BENCHMARKS.md.
"""

import itertools

import pytest

from sea_mujoco import suite
from sea_mujoco.experiments.filter import run_filtered_episode
from sea_mujoco.experiments.metrics import pooled_feasible_fraction
from sea_mujoco.robots.defaults import robot_config

SEEDS = range(5)
#: The unicycle-class domains issue 8's bars were set on, and the car; the holonomic
#: base: scripts/robots_table.py and tests/test_robots_classes.py.
DOMAINS = ("diff_drive", "unicycle", "car")
CELLS = [
    (d, t, p) for d in DOMAINS for t in suite.TASKS_BY_DOMAIN[d]
    for p in ("goal", "random")
]  # fmt: skip


@pytest.mark.parametrize(("domain", "task", "policy"), CELLS)
def test_feasible_and_collision_free(domain, task, policy):
    cfg = robot_config(domain, {"qp_rate": "control"})
    rows = {
        (algo, seed): run_filtered_episode(domain, task, algo, policy, seed, cfg)
        for algo, seed in itertools.product(("sea", "ssa"), SEEDS)
    }
    assert sum(r["collision_events"] for r in rows.values()) == 0
    for algo in ("sea", "ssa"):
        pooled = pooled_feasible_fraction(rows[algo, s] for s in SEEDS)
        assert pooled >= 0.99, (algo, pooled)
