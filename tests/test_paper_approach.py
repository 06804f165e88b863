"""The paper's claims (Sec. VI-C) under the default closest-approach index, MuJoCo run.

Same scenario and 10 noise seeds as tests/test_paper.py. The claims that hold
are asserted here; the one that does not (SEA's velocity profile smoother than
SSA's) is measured and reported in the README's results table instead: under
the paper's index SSA's serration was the chatter of infeasible steps.
"""

import numpy as np
import pytest
from checks import paper_runs

from sea_mujoco.config import Config
from sea_mujoco.experiments.metrics import pooled_feasible_fraction

SEEDS = range(10)


@pytest.fixture(scope="module")
def runs():
    cfg = Config()
    return cfg, paper_runs(cfg, SEEDS)


#: Where a claim does not hold in the one loop (its sensors see the humans where
#: they are; the loop before it saw them one period late and SSA kept 3.17 / 3.19 m
#: on seeds 4 / 7): SSA passes ahead of the crossing human, its window rows
#: feasible all the way (feasible_fraction 1.0), the present-distance rows dropped
#: as they conflict with them, and the distance dips below d_min = 3 m.
#: Measured (README, results table), kept as strict xfails: they fail the day the
#: claim holds again.
SSA_BELOW_D_MIN = {4: 2.924, 7: 2.886}
SSA_MISSES_GOAL = {
    5: "0.465 m short of its goal at 30 s (GOAL_TOLERANCE 0.3 m), at 0.08 m/s, no row active "
    "after k = 144: the reference's slow final approach after the detour"
}


#: The diff drive on wheel contacts (seeds 0-2), its chassis resting on its caster
#: (models/diff_drive). SSA keeps d_min there too (3.14-3.22 m; 2.83-3.01 m with 11-12
#: steps under d_min on seeds 0 and 2 while its chassis rocked on its axle and realised
#: a quarter of g's v_dot), but its detour is longer (17.9-20.0 m of path, against
#: 13.6-14.8 m then) and, as on seed 5 above, the reference's slow final approach
#: leaves it short of its goal at 30 s.
DD_SEEDS = range(3)
DD_SSA_MISSES_GOAL = {
    0: "0.375 m short of its goal at 30 s",
    1: "0.306 m short of its goal at 30 s (GOAL_TOLERANCE 0.3 m)",
    2: "0.919 m short of its goal at 30 s",
}


def _seeds(red: dict, what: str, seeds=SEEDS) -> list:
    return [
        pytest.param(s, marks=pytest.mark.xfail(strict=True, reason=f"{what}: {red[s]}"))
        if s in red
        else s
        for s in seeds
    ]


def test_both_stay_collision_free_and_the_filter_is_a_projection(runs):
    cfg, out = runs
    for seed in SEEDS:
        for algo in ("ssa", "sea"):
            log, m = out[seed][algo]
            assert m["collision_events"] == 0 and m["active_steps"] > 30
            assert m["feasible_fraction"] >= 0.97, (seed, algo)  # measured: 1.0
        assert out[seed]["sea"][0].distance.min() >= cfg.d_min, seed
    assert pooled_feasible_fraction(out[s][a][1] for s in SEEDS for a in ("ssa", "sea")) >= 0.99


@pytest.mark.parametrize("seed", _seeds(SSA_BELOW_D_MIN, "SSA's min distance (m)"))
def test_ssa_keeps_d_min(runs, seed):
    cfg, out = runs
    assert out[seed]["ssa"][0].distance.min() >= cfg.d_min


@pytest.mark.parametrize("seed", _seeds(SSA_MISSES_GOAL, "SSA"))
def test_ssa_reaches_its_goal(runs, seed):
    _, out = runs
    assert out[seed]["ssa"][1]["reached_goal"]


def test_sea_margin_shrinks_as_it_learns(runs):
    """Measured 7.9-12x between the first and the last 50 steps (m, not m^2/s)."""
    _, out = runs
    for seed in SEEDS:
        log, m = out[seed]["sea"]
        assert m["mean_margin_first_50"] > 5 * m["mean_margin_last_50"]
        lam = log.margin[:, 0]
        assert np.nanmedian(lam[:30]) > np.nanmedian(lam[100:150]) > 0


def test_sea_is_more_cautious_before_k150(runs):
    _, out = runs
    for seed in SEEDS:
        ssa, sea = out[seed]["ssa"][1], out[seed]["sea"][1]
        assert sea["mean_distance_k_lt_150"] > ssa["mean_distance_k_lt_150"] + 0.3
        assert sea["first_accel_step"] > ssa["first_accel_step"]


def test_a_priori_3_sigma_bound_covers_the_prediction_errors(runs):
    _, out = runs
    for seed in SEEDS:
        for algo in ("ssa", "sea"):
            assert out[seed][algo][1]["sigma3_coverage"] >= 0.99


@pytest.fixture(scope="module")
def dd_runs():
    cfg = Config()
    return cfg, paper_runs(cfg, DD_SEEDS, "diff_drive")


def test_on_the_differential_drive(dd_runs):
    """On wheel contacts both keep d_min, collision-free and feasible; SEA reaches its goal."""
    cfg, out = dd_runs
    for seed in DD_SEEDS:
        for algo in ("ssa", "sea"):
            log, m = out[seed][algo]
            assert m["collision_events"] == 0 and m["feasible_fraction"] >= 0.97, (seed, algo)
            assert log.distance.min() >= cfg.d_min, (seed, algo)
        assert out[seed]["sea"][1]["reached_goal"], seed


@pytest.mark.parametrize("seed", _seeds(DD_SSA_MISSES_GOAL, "SSA, diff drive", DD_SEEDS))
def test_ssa_reaches_its_goal_on_the_differential_drive(dd_runs, seed):
    _, out = dd_runs
    assert out[seed]["ssa"][1]["reached_goal"]
