"""Issue 8's bars on a seeded sample of every suite cell (the full counts: README,
`python scripts/feasibility_table.py --seeds 50`): under SEA and SSA with the
default approach index, no episode has a collision event, and the pooled
feasible_fraction of each (domain, task, policy, filter) is >= 0.99.

Until this round six cells had floors under the bar, their measured values rounded
down: two or three humans' rows each feasible but not together (random task, goal
policy, SSA), the robot hovering on phi = 0 by a standing human whose predicted
acceleration is noise (overtaking, goal policy, SSA), and the diff drive's head_on /
random SSA and crowd / goal SEA (0.96-0.98). With the joint index's rows as the last
backup (`Config.approach_joint`: only max_j phi_j must fall, which two humans closing
from opposite sides no longer make impossible) every cell holds 0.99 on these 5
seeds, the lowest unicycle overtaking/goal SSA 0.992, so the floors are gone.

The episodes run the QP once per control period (`qp_rate = "control"`), the rate of
the suite loop these bars were first measured on; the default physics rate (25 QPs per
period on the diff drive, 5x the wall time) on the diff-drive cells: BENCHMARKS.md.
"""

import itertools

import pytest

from sea_mujoco import suite
from sea_mujoco.config import Config
from sea_mujoco.experiments.filter import run_filtered_episode
from sea_mujoco.experiments.metrics import pooled_feasible_fraction

SEEDS = range(5)
CONTROL_RATE = Config(qp_rate="control")
#: The unicycle-class domains issue 8's bars were set on; the holonomic base and
#: the car: scripts/robots_table.py and tests/test_robots_classes.py.
DOMAINS = ("diff_drive", "unicycle")
CELLS = [
    (d, t, p) for d in DOMAINS for t in suite.TASKS_BY_DOMAIN[d]
    for p in ("goal", "random")
]  # fmt: skip


@pytest.mark.parametrize(("domain", "task", "policy"), CELLS)
def test_feasible_and_collision_free(domain, task, policy):
    rows = {
        (algo, seed): run_filtered_episode(domain, task, algo, policy, seed, CONTROL_RATE)
        for algo, seed in itertools.product(("sea", "ssa"), SEEDS)
    }
    assert sum(r["collision_events"] for r in rows.values()) == 0
    for algo in ("sea", "ssa"):
        pooled = pooled_feasible_fraction(rows[algo, s] for s in SEEDS)
        assert pooled >= 0.99, (algo, pooled)
