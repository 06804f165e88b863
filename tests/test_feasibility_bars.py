"""Issue 8's bars on a seeded sample of every suite cell (the full counts: README,
scripts/feasibility_table.py): under SEA and SSA with the default approach index,
the pooled feasible_fraction of each (domain, task, policy) is >= 0.99 and no
episode has a collision event."""

import itertools

import pytest

from sea_mujoco import suite
from sea_mujoco.filter import run_filtered_episode

SEEDS = range(5)
CELLS = [
    (d, t, p) for d in sorted(suite.TASKS_BY_DOMAIN) for t in suite.TASKS_BY_DOMAIN[d]
    for p in ("goal", "random")
]  # fmt: skip


@pytest.mark.parametrize(("domain", "task", "policy"), CELLS)
def test_feasible_and_collision_free(domain, task, policy):
    rows = [
        run_filtered_episode(domain, task, algo, policy, seed)
        for algo, seed in itertools.product(("sea", "ssa"), SEEDS)
    ]
    assert sum(r["collision_events"] for r in rows) == 0
    for algo in ("sea", "ssa"):
        mine = rows[:5] if algo == "sea" else rows[5:]
        active = sum(r["active_steps"] for r in mine)
        feasible = sum(r["feasible_fraction"] * r["active_steps"] for r in mine)
        assert active == 0 or feasible / active >= 0.99, (algo, feasible / active)
