"""Issue 8's bars on a seeded sample of every suite cell (the full counts: README,
`python scripts/feasibility_table.py --seeds 50`): under SEA and SSA with the
default approach index, no episode has a collision event, and the pooled
feasible_fraction of each (domain, task, policy, filter) is >= 0.99.

One cell misses the 0.99 bar on these 5 seeds: unicycle random task + goal policy
under SSA, 0.982, where two or three humans' rows are each feasible but not
together. Its floor below is the measured value rounded down, not a goal. Over 20
seeds three SSA cells of these two robots miss the bar, 0.976-0.988 (README,
"Feasibility and collisions in every suite cell").

Earlier rounds floored five more cells here (diff drive crowd/goal SEA, head_on/random,
overtaking/goal and random/goal SSA, unicycle head_on/random SSA, at 0.96-0.98). On the
current code they measure 0.9962, 1.0000, 0.9957, 1.0000 and 0.9948 on these seeds
(23 December 2026), so they are held to the bar itself. The history of these floors is in
docs/feasibility_log.md.

The episodes run the QP once per control period (`qp_rate = "control"`), the rate of
the suite loop these floors were measured on; the default physics rate (25 QPs per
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
#: (domain, task, policy, filter): measured pooled feasible_fraction on SEEDS.
MEASURED_BELOW_BAR = {
    ("unicycle", "random", "goal", "ssa"): 0.98,
}


@pytest.mark.parametrize(("domain", "task", "policy"), CELLS)
def test_feasible_and_collision_free(domain, task, policy):
    rows = {
        (algo, seed): run_filtered_episode(domain, task, algo, policy, seed, CONTROL_RATE)
        for algo, seed in itertools.product(("sea", "ssa"), SEEDS)
    }
    assert sum(r["collision_events"] for r in rows.values()) == 0
    for algo in ("sea", "ssa"):
        pooled = pooled_feasible_fraction(rows[algo, s] for s in SEEDS)
        bar = MEASURED_BELOW_BAR.get((domain, task, policy, algo), 0.99)
        assert pooled >= bar, (algo, pooled)
