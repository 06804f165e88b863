"""The paper's claims (Sec. VI-C) as tests on the MuJoCo run of its experiment,
under the paper's own index and set-up (`Config.paper()`).

The vehicle starts at (-5, -5) heading north with goal (0, 5); the human walks
(0, -3) -> (-5, 5) with an overshoot; d_min = 3; 300 control steps. Each claim
must hold on 10 seeds of sensor noise.
"""

import numpy as np
import pytest
from checks import paper_runs

from sea_mujoco.config import Config
from sea_mujoco.experiments.experiment import run_paper

SEEDS = range(10)


@pytest.fixture(scope="module")
def runs():
    cfg = Config.paper()
    return cfg, paper_runs(cfg, SEEDS)


@pytest.mark.parametrize("seed", SEEDS)
def test_both_keep_d_min_at_every_step(runs, seed):
    cfg, out = runs
    for algo in ("ssa", "sea"):
        log, m = out[seed][algo]
        assert log.distance.min() >= cfg.d_min, algo
        assert m["collisions"] == 0 and log.meta["contacts"] == 0


@pytest.mark.parametrize("seed", SEEDS)
def test_sea_margin_shrinks_as_it_learns(runs, seed):
    _, out = runs
    log, m = out[seed]["sea"]
    assert m["mean_margin_first_50"] > 10 * m["mean_margin_last_50"]
    lam = log.margin[:, 0]
    assert np.nanmedian(lam[:30]) > np.nanmedian(lam[100:150]) > 0


@pytest.mark.parametrize("seed", SEEDS)
def test_sea_is_more_cautious_before_k150(runs, seed):
    _, out = runs
    ssa, sea = out[seed]["ssa"][1], out[seed]["sea"][1]
    assert sea["mean_distance_k_lt_150"] > ssa["mean_distance_k_lt_150"]
    assert sea["first_accel_step"] > ssa["first_accel_step"]


@pytest.mark.parametrize("seed", SEEDS)
def test_sea_velocity_profile_is_smoother(runs, seed):
    _, out = runs
    ssa, sea = out[seed]["ssa"][1], out[seed]["sea"][1]
    assert sea["accel_sign_changes"] < ssa["accel_sign_changes"]
    assert sea["velocity_total_variation"] < ssa["velocity_total_variation"]


@pytest.mark.parametrize("seed", SEEDS)
def test_a_priori_3_sigma_bound_covers_the_prediction_errors(runs, seed):
    _, out = runs
    for algo in ("ssa", "sea"):
        assert out[seed][algo][1]["sigma3_coverage"] >= 0.99


def test_sea_on_the_differential_drive_keeps_its_distance():
    """The same controller on wheel contacts: SEA stays above d_min on 3 seeds."""
    cfg = Config.paper()
    for seed in range(3):
        log = run_paper(cfg, "sea", seed, "diff_drive")
        assert log.distance.min() >= cfg.d_min and log.meta["contacts"] == 0
