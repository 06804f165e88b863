"""The per-episode safety metrics: events, fault, feasibility, goals and valid JSON."""

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from sea_mujoco.experiments.metrics import (
    GAUSSIAN_COVERAGE,
    GLOSSARY,
    accel_sign_changes,
    aggregate,
    collision_events,
    feasibility,
    freezing,
    glossary_markdown,
    goal_reached,
    horizon_calibration,
    intervention,
    json_safe,
    min_distance,
    msee_calibration,
    path_length,
    phi_positive,
    pooled_feasible_fraction,
    prior_covariances,
    toward_speed,
    velocity_total_variation,
    wilson_interval,
)


def _episode(contact_steps, robot_v, T=10):
    contact = np.zeros((T, 1), dtype=bool)
    contact[list(contact_steps), 0] = True
    robot = np.zeros((T, 4))
    robot[:, 2] = robot_v  # heading +x
    humans = np.tile([[1.0, 0.0]], (T, 1, 1))  # straight ahead
    return contact, robot, humans


def test_a_run_of_contact_steps_is_one_event():
    assert collision_events(*_episode([2, 3, 4], 1.0))[0] == 1
    assert collision_events(*_episode([2, 3, 6, 7, 9], 1.0))[0] == 3
    assert collision_events(*_episode([], 1.0)) == (0, 0)


def test_at_fault_means_moving_toward_the_human():
    assert collision_events(*_episode([3], 0.5)) == (1, 1)  # driving into it
    assert collision_events(*_episode([3], 0.0)) == (1, 0)  # standing still, hit
    assert collision_events(*_episode([3], -0.5)) == (1, 0)  # backing away
    assert collision_events(*_episode([3], 0.05)) == (1, 0)  # creeping below 0.1 m/s
    side = toward_speed(np.array([0.0, 0.0, 1.0, 0.0]), np.array([0.0, 1.0]))
    assert abs(side) < 1e-12  # moving past, not toward


def test_at_fault_uses_the_planar_velocity_of_any_class():
    """A holonomic state [x, y, vx, vy, psi]: its x[2], x[3] are not v, theta; with the
    logged planar velocity the judgement is the same as the unicycle's."""
    contact, _, humans = _episode([3], 0.0)
    robot = np.zeros((10, 5))
    robot[:, 3] = 0.9  # vy: read as theta it would point the robot at the human
    moving_in = np.tile([0.5, 0.0], (10, 1))  # toward the human at +x
    sliding_past = np.tile([0.0, 0.9], (10, 1))
    assert collision_events(contact, robot, humans, moving_in) == (1, 1)
    assert collision_events(contact, robot, humans, sliding_past) == (1, 0)
    assert toward_speed(robot[0], np.array([1.0, 0.0]), np.array([0.5, 0.0])) == 0.5


def test_feasible_fraction_counts_active_steps_only():
    active = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [0, 0]], dtype=bool)
    feasible = np.array([False, True, False, True, False])
    assert feasibility(active, feasible) == (3, 2 / 3)
    assert feasibility(np.zeros((4, 2), bool), np.zeros(4, bool)) == (0, 1.0)
    episodes = [
        {"active_steps": 3, "feasible_fraction": 2 / 3},
        {"active_steps": 1, "feasible_fraction": 1.0},
    ]
    assert pooled_feasible_fraction(episodes) == 0.75
    assert pooled_feasible_fraction([{"active_steps": 0, "feasible_fraction": 1.0}]) == 1.0


def test_goal_and_valid_json():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [1.9, 0.0], [2.0, 0.0]])
    assert goal_reached(xy, np.array([2.0, 0.0]), 0.1) == (True, 0.2)
    assert goal_reached(xy, np.array([9.0, 0.0]), 0.1) == (False, None)
    text = json.dumps(
        json_safe({"a": float("nan"), "b": [np.float64(1.5), np.inf], "c": np.bool_(True)})
    )
    assert json.loads(text) == {"a": None, "b": [1.5, None], "c": True}


# --- the metrics of issue 11: efficiency, freezing, intervention, phi, MSEE, aggregates ---


def test_path_length_and_min_distance():
    square = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0], [0.0, 4.0]])
    assert path_length(square) == 10.0
    assert path_length(square[:1]) == 0.0
    d = np.array([[2.0, np.nan], [0.7, 5.0]])
    assert min_distance(d) == 0.7


def test_freezing_counts_long_stops_before_the_goal_only():
    ts = 0.1
    v = np.full(100, 1.0)
    v[10:25] = 0.0  # 1.5 s: a yield, not frozen
    v[40:70] = 0.01  # 3.0 s: frozen
    v[90:] = 0.0  # 1.0 s... and after the goal anyway
    f = freezing(v, ts, goal_step=85)
    assert f["froze"] and f["freezing_events"] == 1
    assert abs(f["frozen_time"] - 3.0) < 1e-9
    assert abs(f["frozen_fraction"] - 3.0 / 8.5) < 1e-9
    v[75:] = 0.0  # a 2.5 s stop that reaches past the goal step counts up to it (1.0 s)
    assert freezing(v, ts, goal_step=85)["freezing_events"] == 1
    assert freezing(v, ts, goal_step=None)["freezing_events"] == 2  # never reached: all count
    assert freezing(-v, ts)["freezing_events"] == 2  # reversing counts by |v|
    assert freezing(np.ones(5), ts) == {
        "froze": False,
        "freezing_events": 0,
        "frozen_time": 0.0,
        "frozen_fraction": 0.0,
    }


def test_phi_positive_time_ignores_unknown_humans():
    phi = np.array([[-1.0, -np.inf], [0.5, np.nan], [-0.2, 0.1], [0.0, -np.inf]])
    assert phi_positive(phi, 0.1) == (0.2, 0.5)  # steps 1 and 2; phi = 0 is on the boundary
    assert phi_positive(np.full((3, 2), np.nan), 0.1) == (0.0, 0.0)


def test_smoothness_metrics():
    v = np.array([0.0, 1.0, 0.5, 0.5, 2.0])
    assert velocity_total_variation(v) == 3.0
    a = np.array([1.0, 0.005, -1.0, -0.5, 0.0, 0.2, -0.001, 0.3])  # a_max 1: |a| < 0.01 ignored
    assert accel_sign_changes(a, 1.0) == 2


def test_intervention():
    assert intervention(np.array([0.0, 1.0, 2.0])) == (1.0, 2.0)
    assert intervention(np.array([])) == (0.0, 0.0)


def test_wilson_interval_solves_the_score_equation():
    z = 1.96
    for k, n in [(0, 10), (3, 10), (5, 10), (10, 10), (17, 250)]:
        lo, hi = wilson_interval(k, n, z)
        p_hat = k / n
        for p in (lo, hi):  # the endpoints are the roots of (p_hat - p)^2 = z^2 p (1 - p) / n
            if 0.0 < p < 1.0:
                assert abs((p_hat - p) ** 2 - z * z * p * (1 - p) / n) < 1e-12
            else:  # clipped at 0 or 1 only where p_hat is 0 or 1
                assert p == p_hat
        assert lo <= p_hat <= hi
    assert round(wilson_interval(5, 10)[0], 4) == 0.2366  # the value tables give
    assert wilson_interval(0, 0) == (0.0, 1.0)
    for bad in [(-1, 5), (6, 5), (1, -1)]:
        with pytest.raises(ValueError, match="successes"):
            wilson_interval(*bad)


def _gaussian_errors(scale, T=4000, K=2, seed=7):
    """Errors drawn from N(0, X) with a random SPD X per sample; the MSEE logged is scale * X."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(T, K, 4, 4))
    X = A @ np.swapaxes(A, -1, -2) + 0.1 * np.eye(4)
    e = np.einsum("tkij,tkj->tki", np.linalg.cholesky(X), rng.normal(size=(T, K, 4)))
    return e, scale * X


def test_msee_calibration_of_a_calibrated_gaussian():
    e, X = _gaussian_errors(1.0)
    c = msee_calibration(e, X)
    for got, want in zip(
        (c["sigma1_coverage"], c["sigma2_coverage"], c["sigma3_coverage"]),
        GAUSSIAN_COVERAGE,
        strict=True,
    ):
        assert abs(got - want) < 0.01
    assert c["nees_samples"] == 8000
    assert c["nees_lower"] < c["nees_mean"] < c["nees_upper"]
    assert c["nees_lower"] < 4.0 < c["nees_upper"]
    assert abs(c["nees_exceed_95"] - 0.05) < 0.01


def test_msee_calibration_flags_over_and_under_confidence():
    over = msee_calibration(*_gaussian_errors(4.0))  # X four times too large: sigma doubled
    assert abs(over["nees_mean"] - 1.0) < 0.05 and over["nees_mean"] < over["nees_lower"]
    assert abs(over["sigma1_coverage"] - GAUSSIAN_COVERAGE[1]) < 0.01  # 1 sigma is 2 true sigma
    under = msee_calibration(*_gaussian_errors(0.25))
    assert abs(under["nees_mean"] - 16.0) < 1.0 and under["nees_mean"] > under["nees_upper"]


def test_nees_by_hand_and_missing_samples():
    e = np.full((3, 1, 4), np.nan)
    e[1, 0] = [1.0, 2.0, 0.0, 0.0]
    e[2, 0] = [0.0, 0.0, 3.0, np.nan]  # one component missing: no NEES sample, still coverage
    X_pred = np.tile(np.diag([4.0, 1.0, 9.0, 1.0]), (3, 1, 1, 1))
    c = msee_calibration(e, prior_covariances(X_pred))
    assert c["nees_samples"] == 1
    assert c["nees_mean"] == 1.0 / 4.0 + 4.0 / 1.0
    assert c["nees_lower"] == pytest.approx(stats.chi2.ppf(0.025, 4), rel=1e-12)
    assert c["nees_upper"] == pytest.approx(stats.chi2.ppf(0.975, 4), rel=1e-12)
    assert c["sigma1_coverage"] == 6 / 7  # of 7 components only |2| > 1 sigma is outside
    assert c["sigma2_coverage"] == 1.0
    none = msee_calibration(np.full((2, 1, 4), np.nan), np.full((2, 1, 4, 4), np.nan))
    assert none["nees_samples"] == 0
    assert json.loads(json.dumps(json_safe(none)))["nees_mean"] is None


def _walked_predictions(scale, T=3000, seed=11):
    """A walker at constant velocity whose predictions x_hat(k+1|k) err by N(0, X), one
    fixed SPD X; the MSEE logged is scale * X."""
    rng = np.random.default_rng(seed)
    t = 0.1 * np.arange(T)
    truth = np.zeros((T, 1, 4))
    truth[:, 0] = np.column_stack([1.0 * t, 0.5 * t, np.full(T, 1.0), np.full(T, 0.5)])
    A = rng.normal(size=(4, 4))
    X = 0.01 * (A @ A.T + 0.5 * np.eye(4))
    x_pred = np.full_like(truth, np.nan)
    noise = rng.normal(size=(T - 1, 4)) @ np.linalg.cholesky(X).T
    x_pred[:-1, 0] = truth[1:, 0] + noise  # row k predicts k + 1
    return truth, x_pred, np.tile(scale * X, (T, 1, 1, 1))


def test_horizon_calibration_of_a_calibrated_gaussian():
    truth, x_pred, X = _walked_predictions(1.0)
    for c in horizon_calibration(truth, x_pred, X, 0.1, (0.0, 1.0, 5.0)):
        assert c["samples"] == 3000 - 1 - int(round(c["tau"] / 0.1))
        assert abs(c["nees_mean"] - 2.0) < 0.12  # chi-square(2): mean 2
        assert abs(c["within_1"] - (1 - np.exp(-0.5))) < 0.03
        assert abs(c["within_2"] - (1 - np.exp(-2.0))) < 0.02
        assert abs(c["within_3"] - (1 - np.exp(-4.5))) < 0.006


def test_horizon_calibration_flags_a_wide_msee_and_grows_with_tau():
    wide = horizon_calibration(*_walked_predictions(4.0), 0.1, (0.0, 3.0))
    assert all(abs(c["nees_mean"] - 0.5) < 0.04 for c in wide)  # X four times too large
    assert all(c["within_3"] > 0.9999 for c in wide)
    # the error of the velocity held grows with tau, and sigma with it
    assert wide[1]["median_error"] > 3 * wide[0]["median_error"]
    assert wide[1]["median_sigma"] > 3 * wide[0]["median_sigma"]


def test_horizon_calibration_by_hand_and_missing_samples():
    humans = np.zeros((4, 2, 4))
    humans[3, 0, :2] = [1.0, 2.0]  # human 0 at k = 3 (tau = 0.2 s after the prediction of k = 0)
    x_pred = np.full((4, 2, 4), np.nan)  # human 1 never known
    x_pred[0, 0] = [0.0, 0.0, 1.0, 0.0]  # predicted at (0.2, 0) by tau = 0.2 s
    X = np.tile(np.diag([1.0, 1.0, 25.0, 25.0]), (4, 2, 1, 1))  # Sigma = (1 + 0.04 * 25) I = 2 I
    (c,) = horizon_calibration(humans, x_pred, X, 0.1, (0.2,))
    assert c["tau"] == pytest.approx(0.2) and c["samples"] == 1
    assert c["nees_mean"] == pytest.approx((0.8**2 + 2.0**2) / 2.0)
    assert c["median_error"] == pytest.approx(np.hypot(0.8, 2.0))
    assert c["median_sigma"] == pytest.approx(np.sqrt(2.0))
    assert c["within_1"] == 0.0 and c["within_3"] == 1.0
    where = np.zeros((4, 2), bool)
    (masked,) = horizon_calibration(humans, x_pred, X, 0.1, (0.2,), where)
    assert masked["samples"] == 0 and np.isnan(masked["within_3"])
    where[0, 0] = True
    assert horizon_calibration(humans, x_pred, X, 0.1, (0.2,), where) == [c]
    (beyond,) = horizon_calibration(humans, x_pred, X, 0.1, (1.0,))  # past the log's end
    assert beyond["samples"] == 0 and np.isnan(beyond["nees_mean"])
    with pytest.raises(ValueError, match="horizons must be >= 0 s, got \\[-0.5\\]"):
        horizon_calibration(humans, x_pred, X, 0.1, (1.0, -0.5))
    with pytest.raises(ValueError, match="ts must be > 0 s"):
        horizon_calibration(humans, x_pred, X, 0.0, (1.0,))


def test_prior_covariances_shift_one_step():
    X_pred = np.arange(3 * 16, dtype=float).reshape(3, 1, 4, 4)
    prior = prior_covariances(X_pred)
    assert np.isnan(prior[0]).all()
    assert np.array_equal(prior[1:], X_pred[:-1])


def test_aggregate_rates_intervals_and_valid_json():
    eps = [
        dict(reached_goal=True, collision_events=0, at_fault_collision_events=0, froze=False,
             time_to_goal=10.0, min_distance=3.0, active_steps=10, feasible_fraction=1.0),
        dict(reached_goal=True, collision_events=1, at_fault_collision_events=0, froze=False,
             time_to_goal=12.0, min_distance=0.5, active_steps=30, feasible_fraction=0.5),
        dict(reached_goal=False, collision_events=0, at_fault_collision_events=0, froze=True,
             time_to_goal=None, min_distance=float("nan"), active_steps=0, feasible_fraction=1.0),
    ]  # fmt: skip
    agg = aggregate(eps)
    assert agg["episodes"] == 3
    assert agg["success_rate"] == 1 / 3 and agg["collision_rate"] == 1 / 3
    assert (agg["success_lo"], agg["success_hi"]) == wilson_interval(1, 3)
    assert agg["freezing_rate"] == 1 / 3 and agg["at_fault_rate"] == 0.0
    assert agg["time_to_goal_mean"] == 11.0  # over the two that reached it
    lo, hi = agg["time_to_goal_ci"]
    assert abs((hi - lo) / 2 - 1.96 * np.std([10.0, 12.0], ddof=1) / np.sqrt(2)) < 1e-12
    assert agg["min_distance_mean"] == 1.75  # NaN left out
    assert agg["feasible_fraction"] == 25 / 40
    text = json.dumps(json_safe(aggregate([])), allow_nan=False)
    assert json.loads(text)["success_rate"] is None


def test_episode_metrics_use_the_metric_functions():
    from sea_mujoco.config import Config
    from sea_mujoco.experiments.episode import metrics
    from sea_mujoco.experiments.experiment import run_paper

    cfg = Config()
    log = run_paper(cfg, "sea", seed=0, duration=12.0)
    got = metrics(log, cfg)
    assert got["velocity_total_variation"] == velocity_total_variation(log.robot[:, 2])
    assert got["accel_sign_changes"] == accel_sign_changes(log.u[:, 0], cfg.a_max)
    assert got["path_length"] == path_length(log.robot)
    # the coverage from the logged sigma column equals the one from the shifted MSEE
    ok = np.isfinite(log.error) & np.isfinite(log.sigma)
    assert got["sigma3_coverage"] == np.mean(np.abs(log.error[ok]) <= 3 * log.sigma[ok])
    names = {n.strip() for m in GLOSSARY for n in m.name.split(",")}
    missing = sorted(set(got) - names)
    assert not missing, f"metrics missing from GLOSSARY: {missing}"
    assert json.loads(json.dumps(json_safe(got), allow_nan=False))


def test_readme_glossary_is_generated_from_the_table():
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    start, end = "<!-- glossary:start -->\n", "<!-- glossary:end -->"
    assert start in readme and end in readme, "README lacks the glossary markers"
    body = readme.split(start, 1)[1].split(end, 1)[0]
    assert body == glossary_markdown(), "README glossary is stale: paste glossary_markdown()"
