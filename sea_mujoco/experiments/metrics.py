"""Per-episode metrics of safety, efficiency, smoothness and calibration, and their aggregates.

Every function here is pure: it reads arrays of one episode (one row per control
step k, K humans) and returns numbers. `GLOSSARY` is the one table of every
metric (name, unit, definition, equation); the README's "Metrics glossary" is
generated from it (`glossary_markdown`) and tests/test_metrics.py keeps the two equal.

Units: m, s, m/s. u = [v_dot, theta_dot] mixes m/s^2 and rad/s, so the
intervention |u - u_ref| is the Euclidean norm of those two numbers.

JSON written by the package holds null, never NaN (`json_safe`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
from scipy import stats

#: Distance (m) to the goal at which the robot has reached it.
GOAL_TOLERANCE = 0.3
#: Robot speed toward the human (m/s) above which a collision is the robot's fault.
AT_FAULT_SPEED = 0.1
#: Speed (m/s) below which the robot counts as stopped: 2.5% of its 2 m/s cruise,
#: well above the velocimeter's noise at rest. Near the goal the baseline (43-44)
#: slows as |R - G| / k_v, which is 0.05 m/s only at the goal tolerance.
FREEZE_SPEED = 0.05
#: Time (s) the robot must stay stopped, short of its goal, to count as frozen:
#: longer than a yield in which it brakes and drives on at once (from rest it
#: passes FREEZE_SPEED within 0.05 s at a_max = 1 m/s^2).
FREEZE_TIME = 2.0
#: Fractions of a Gaussian within 1, 2 and 3 standard deviations.
GAUSSIAN_COVERAGE = (0.682689, 0.954500, 0.997300)
#: Confidence of the NEES band and the exceedance quantile.
NEES_CONFIDENCE = 0.95


class Metric(NamedTuple):
    """One row of the glossary."""

    name: str
    unit: str
    definition: str
    equation: str = ""


#: Every metric the package writes per episode (`episode.metrics`,
#: `filter.run_filtered_episode`) and over episodes (`aggregate`).
GLOSSARY: tuple[Metric, ...] = (
    Metric("success", "bool", "reached the goal with no collision event",
           "reached_goal and collision_events = 0"),
    Metric("reached_goal", "bool",
           f"the robot came within GOAL_TOLERANCE = {GOAL_TOLERANCE} m of its goal",
           "min_k \\|p_R(k) - G\\| < 0.3"),
    Metric("time_to_goal", "s", "first time the goal was reached; null when it was not",
           "T_s min{k : \\|p_R(k) - G\\| < 0.3}"),
    Metric("collision_events", "count",
           "contacts counted as events: a maximal run of consecutive steps in contact "
           "with any human is one event"),
    Metric("at_fault_collision_events", "count",
           "events at whose first step the robot moved toward the human it touched "
           f"faster than AT_FAULT_SPEED = {AT_FAULT_SPEED} m/s",
           "v_R e_theta . (p_H - p_R) / \\|p_H - p_R\\| > 0.1"),
    Metric("collisions", "steps",
           "run/reproduce: control steps with the closest true distance below "
           "CONTACT_DISTANCE = 0.6 m; suite run: 1 if the episode ended in a collision"),
    Metric("min_distance", "m", "smallest true robot-human distance", "min_{k,j} d_j(k)"),
    Metric("d_min_violations", "steps", "control steps with the closest true distance below d_min"),
    Metric("path_length", "m", "distance travelled by the robot's base",
           "sum_k \\|p_R(k+1) - p_R(k)\\|"),
    Metric("froze", "bool",
           f"the robot stood still (\\|v\\| < FREEZE_SPEED = {FREEZE_SPEED} m/s) for at "
           f"least FREEZE_TIME = {FREEZE_TIME} s in a row before reaching its goal"),
    Metric("freezing_events", "count",
           "runs of such stillness before the goal, each at least FREEZE_TIME long"),
    Metric("frozen_time", "s", "total time of those runs"),
    Metric("frozen_fraction", "1",
           "frozen_time over the time before the goal (the whole episode if not reached)"),
    Metric("mean_intervention", "mixed",
           "mean over steps of the filter's own change of the reference, saturation "
           "excluded (u = [v_dot in m/s^2, theta_dot in rad/s])",
           "mean_k \\|u(k) - clip(u_ref(k))\\|"),
    Metric("max_intervention", "mixed", "the largest such change",
           "max_k \\|u(k) - clip(u_ref(k))\\|"),
    Metric("active_steps", "steps",
           "control steps with at least one active safety row (phi >= 0, known human)"),
    Metric("feasible_fraction", "1",
           "of the active steps, the fraction whose QP was feasible (the answer met every "
           "row); 1.0 when none was active. pf: always 1.0 (no constraint); sm: the "
           "fraction on which its reaching law was met within the bounds",
           "#{active and feasible} / #{active}"),
    Metric("phi_positive_time", "s",
           "time during which some human's safety index (the controller's own) was positive",
           "T_s #{k : max_j phi_j(k) > 0}"),
    Metric("phi_positive_fraction", "1", "phi_positive_time over the episode's duration"),
    Metric("sigma1_coverage", "1",
           "fraction of the a-priori prediction errors within 1 sigma of the MSEE, per "
           "component, all humans (a calibrated Gaussian: 0.683)",
           "#{\\|e_i(k)\\| <= sqrt(X_ii(k\\|k-1))} / #{e_i(k)}"),
    Metric("sigma2_coverage", "1", "the same within 2 sigma (calibrated: 0.954)"),
    Metric("sigma3_coverage", "1", "the same within 3 sigma (calibrated: 0.997)"),
    Metric("nees_mean", "1",
           "mean normalised estimation error squared of the a-priori errors "
           "e(k) = y(k) - x_hat(k\\|k-1), n = 4 (calibrated: 4)",
           "(1/N) sum e^T X(k\\|k-1)^-1 e"),
    Metric("nees_lower, nees_upper", "1",
           "two-sided 95% chi-square band of nees_mean for N independent samples: below "
           "it the MSEE is over-conservative, above it over-confident",
           "chi2_{0.025}(nN) / N, chi2_{0.975}(nN) / N"),
    Metric("nees_samples", "count",
           "N: the errors with a finite prior covariance (seen at k, predicted at k-1)"),
    Metric("nees_exceed_95", "1",
           "fraction of the samples whose NEES exceeds the chi-square(4) 95% quantile "
           "(calibrated: 0.05)", "#{NEES > chi2_{0.95}(n)} / N"),
    Metric("velocity_total_variation", "m/s", "total variation of the robot's speed",
           "sum_k \\|v(k+1) - v(k)\\|"),
    Metric("accel_sign_changes", "count",
           "sign changes of the commanded acceleration, ignoring \\|v_dot\\| < 1% of a_max"),
    Metric("first_accel_step", "step",
           "first k with v_dot >= 10% of a_max (-1 if never): when the robot set off"),
    Metric("mean_distance_k_lt_150", "m", "mean closest true distance over k < 150"),
    Metric("mean_margin_first_50, mean_margin_last_50", "m (m^2/s, paper index)",
           "the largest margin over humans (SSA's constant, SEA's learnt (27-29)), "
           "averaged over the first and the last 50 steps"),
    Metric("steps", "steps", "control steps in the episode"),
    Metric("qp_fallbacks", "steps",
           "steps where the QP's certificate failed and an exact method answered"),
    Metric("qp_infeasible_steps", "steps", "steps whose u violated a row (violation > 0)"),
    Metric("braking_steps", "steps",
           "steps where the velocity held left no safe control and the braking "
           "backup's rows (Config.approach_brake) were enforced instead"),
    Metric("arc_steps", "steps",
           "steps where the line's rows, held and braking, left no safe control and the "
           "arc backup's rows (Config.approach_arc_backup, a robot with a curvature) "
           "were enforced instead"),
    Metric("go_steps", "steps",
           "steps where the line's and the arc's rows, held and braking, left no safe "
           "control and a go backup's rows (Config.approach_go: accelerate along the "
           "heading, forward or in reverse) were enforced instead"),
    Metric("joint_steps", "steps",
           "steps where every backup's per-human rows left no safe control and the "
           "certified rows of the joint index max_j phi_j (Config.approach_joint) were "
           "enforced instead"),
    Metric("evasive_steps", "steps",
           "steps where the QP's answer, held, was predicted to end in contact (no safe "
           "control, or a backup passing within contact) and the evasive manoeuvre of "
           "the box (Config.evasion, control.evasion) was applied instead; on a feasible "
           "step it leaves the safe set, so its violation counts in qp_infeasible_steps"),
    Metric("return", "1", "suite run: the task's summed reward"),
    Metric("mean_qp_us, max_qp_us", "us",
           "suite run: mean and largest wall time of the controller step"),
    Metric("<rate>_rate, _lo, _hi", "1",
           "aggregate: the fraction of episodes with success, a collision event, an "
           "at-fault event or froze (success_rate, collision_rate, at_fault_rate, "
           "freezing_rate), with its Wilson 95% interval",
           "(p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)"),
    Metric("<metric>_mean, _ci", "as the metric",
           "aggregate: the mean of a numeric metric over episodes and its normal 95% "
           "interval; time_to_goal over the episodes that reached the goal",
           "mean +- 1.96 s / sqrt(n)"),
)  # fmt: skip


def glossary_markdown() -> str:
    """The glossary as a Markdown table (the README's "Metrics glossary" body)."""
    lines = ["| metric | unit | definition | equation |", "|---|---|---|---|"]
    for m in GLOSSARY:
        eq = f"`{m.equation}`" if m.equation else ""
        lines.append(f"| `{m.name}` | {m.unit} | {m.definition} | {eq} |")
    return "\n".join(lines) + "\n"


# --- safety --------------------------------------------------------------------------


def toward_speed(
    x_r: np.ndarray, human_xy: np.ndarray, velocity: np.ndarray | None = None
) -> float:
    """The speed (m/s) at which a robot at x_r[:2] moves toward a human at human_xy.

    velocity: the robot's planar velocity (m/s, world frame); None: v e_theta of the
    paper's vehicle's state [x, y, v, theta].
    """
    if velocity is None:
        velocity = (x_r[2] * math.cos(x_r[3]), x_r[2] * math.sin(x_r[3]))
    dx, dy = human_xy[0] - x_r[0], human_xy[1] - x_r[1]
    d = math.hypot(dx, dy)
    if d == 0.0:
        return math.hypot(velocity[0], velocity[1])
    return float((velocity[0] * dx + velocity[1] * dy) / d)


def collision_events(
    contact: np.ndarray,
    robot: np.ndarray,
    humans: np.ndarray,
    velocity: np.ndarray | None = None,
) -> tuple[int, int]:
    """(collision_events, at_fault_collision_events) of one episode.

    Args:
        contact: (T, K) bool, robot in contact with human j during step k.
        robot: (T, n_x) robot states at the steps ([x, y, ...]).
        humans: (T, K, >=2) human positions at the steps.
        velocity: (T, 2) the robot's planar velocity (m/s); None: the paper's vehicle's
            v e_theta from states [x, y, v, theta].
    """
    contact = np.asarray(contact, dtype=bool).reshape(len(robot), -1)
    any_contact = contact.any(axis=1)
    onsets = np.nonzero(any_contact & ~np.r_[False, any_contact[:-1]])[0]
    at_fault = 0
    for k in onsets:
        v = None if velocity is None else velocity[k]
        speeds = [toward_speed(robot[k], humans[k, j, :2], v) for j in np.nonzero(contact[k])[0]]
        at_fault += int(max(speeds) > AT_FAULT_SPEED)
    return int(onsets.size), at_fault


def min_distance(distance: np.ndarray) -> float:
    """The smallest true robot-human distance (m) of (T, K) distances; inf if there are none."""
    d = np.asarray(distance, dtype=float)
    d = d[np.isfinite(d)]
    return float(d.min()) if d.size else math.inf


def feasibility(active: np.ndarray, feasible: np.ndarray) -> tuple[int, float]:
    """(active_steps, feasible_fraction) from per-step flags (see `GLOSSARY`)."""
    active = np.asarray(active, dtype=bool)
    if active.ndim > 1:
        active = active.any(axis=1)
    n = int(active.sum())
    return n, float(np.asarray(feasible, dtype=bool)[active].mean()) if n else 1.0


def pooled_feasible_fraction(episodes: Iterable[Mapping[str, Any]]) -> float:
    """Feasible active steps / active steps over episodes' metrics (1.0 when none is active)."""
    episodes = list(episodes)
    active = sum(e["active_steps"] for e in episodes)
    feasible = sum(e["feasible_fraction"] * e["active_steps"] for e in episodes)
    return feasible / active if active else 1.0


def phi_positive(phi: np.ndarray, ts: float) -> tuple[float, float]:
    """(phi_positive_time in s, phi_positive_fraction) from (T, K) safety indices.

    A step counts when max_j phi_j > 0; unknown humans (NaN or -inf) never count.
    """
    phi = np.asarray(phi, dtype=float)
    if phi.ndim == 1:
        phi = phi[:, None]
    if phi.shape[0] == 0:
        return 0.0, 0.0
    positive = np.any(np.nan_to_num(phi, nan=-np.inf) > 0.0, axis=1)
    return float(positive.sum() * ts), float(positive.mean())


# --- efficiency ------------------------------------------------------------------------


def goal_reached(robot_xy: np.ndarray, goal: np.ndarray, ts: float) -> tuple[bool, float | None]:
    """(reached_goal, time_to_goal in s or None) from the robot positions at each step."""
    dist = np.linalg.norm(np.asarray(robot_xy)[:, :2] - np.asarray(goal)[:2], axis=1)
    hits = np.nonzero(dist < GOAL_TOLERANCE)[0]
    return (True, float(hits[0] * ts)) if hits.size else (False, None)


def success(reached_goal: bool, collision_events: int) -> bool:
    """Reached the goal with no collision event (the CrowdNav definition)."""
    return bool(reached_goal) and int(collision_events) == 0


def path_length(robot_xy: np.ndarray) -> float:
    """Distance (m) travelled: the sum of |p(k+1) - p(k)| over the (T, >=2) positions."""
    xy = np.asarray(robot_xy, dtype=float)[:, :2]
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()) if len(xy) > 1 else 0.0


def freezing(
    speed: np.ndarray,
    ts: float,
    goal_step: int | None = None,
    speed_threshold: float = FREEZE_SPEED,
    min_time: float = FREEZE_TIME,
) -> dict[str, Any]:
    """Freezing: the robot stopped short of its goal (see `GLOSSARY`).

    Args:
        speed: (T,) robot speed v (m/s) per control step.
        ts: control period T_s (s).
        goal_step: the first step at the goal (None if never): later steps do not count.
        speed_threshold: |v| below it is stopped (m/s); min_time: shortest frozen run (s).
    Returns:
        froze (bool), freezing_events (int), frozen_time (s), frozen_fraction.
    """
    v = np.abs(np.asarray(speed, dtype=float))
    horizon = v.size if goal_step is None else min(int(goal_step), v.size)
    still = v[:horizon] < speed_threshold
    edges = np.diff(np.r_[0, still.astype(np.int8), 0])
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    lengths = ends - starts
    runs = lengths[lengths * ts >= min_time - 1e-9]
    frozen_time = float(runs.sum() * ts)
    return {
        "froze": bool(runs.size),
        "freezing_events": int(runs.size),
        "frozen_time": frozen_time,
        "frozen_fraction": frozen_time / (horizon * ts) if horizon else 0.0,
    }


def intervention(values: np.ndarray) -> tuple[float, float]:
    """(mean_intervention, max_intervention) of per-step |u - clip(u_ref)| (0, 0 if empty)."""
    x = np.asarray(values, dtype=float)
    return (float(x.mean()), float(x.max())) if x.size else (0.0, 0.0)


# --- smoothness ------------------------------------------------------------------------


def velocity_total_variation(speed: np.ndarray) -> float:
    """sum_k |v(k+1) - v(k)| (m/s) of the (T,) robot speeds."""
    return float(np.abs(np.diff(np.asarray(speed, dtype=float))).sum())


def accel_sign_changes(accel: np.ndarray, a_max: float) -> int:
    """Sign changes of the (T,) commanded accelerations, ignoring |v_dot| < 1% of a_max."""
    a = np.asarray(accel, dtype=float)
    signs = np.sign(a[np.abs(a) >= 0.01 * a_max])
    return int(np.sum(signs[1:] != signs[:-1]))


# --- calibration of the MSEE -------------------------------------------------------------


def prior_covariances(X_pred: np.ndarray) -> np.ndarray:  # noqa: N803 - the paper's name
    """X(k|k-1) per step from the logged X(k+1|k): shifted one step, NaN at k = 0.

    Args:
        X_pred: (T, K, n, n), row k holding X(k+1|k).
    Returns:
        (T, K, n, n), row k holding X(k|k-1), which matches the a-priori error at k.
    """
    X_pred = np.asarray(X_pred, dtype=float)
    out = np.full_like(X_pred, np.nan)
    out[1:] = X_pred[:-1]
    return out


def msee_calibration(error: np.ndarray, X_prior: np.ndarray) -> dict[str, Any]:  # noqa: N803
    """How well the MSEE X(k|k-1) describes the a-priori errors y(k) - x_hat(k|k-1).

    Args:
        error: (T, K, n) a-priori errors, NaN where none exists.
        X_prior: (T, K, n, n) the matching X(k|k-1) (see `prior_covariances`).
    Returns:
        sigma1/2/3_coverage: per-component fractions within 1/2/3 sqrt(X_ii), over the
        components where both exist (NaN when none); nees_mean: the mean of
        e^T X^-1 e over the N samples with a finite error and covariance; nees_lower,
        nees_upper: its two-sided 95% chi-square band chi2(nN)/N (samples taken as
        independent); nees_samples: N; nees_exceed_95: the fraction of samples above
        the chi-square(n) 95% quantile. NaN where N = 0.
    """
    e = np.asarray(error, dtype=float)
    X = np.asarray(X_prior, dtype=float)
    n = e.shape[-1]
    e2, X2 = e.reshape(-1, n), X.reshape(-1, n, n)
    sigma = np.sqrt(np.maximum(np.diagonal(X2, axis1=1, axis2=2), 0.0))
    ok = np.isfinite(e2) & np.isfinite(sigma)
    out: dict[str, Any] = {}
    for i, name in enumerate(("sigma1_coverage", "sigma2_coverage", "sigma3_coverage"), 1):
        hit = np.abs(e2[ok]) <= i * sigma[ok]
        out[name] = float(hit.mean()) if hit.size else math.nan
    rows = np.isfinite(e2).all(axis=1) & np.isfinite(X2.reshape(len(X2), -1)).all(axis=1)
    N = int(rows.sum())  # noqa: N806
    if N == 0:
        out.update(nees_mean=math.nan, nees_lower=math.nan, nees_upper=math.nan)
        out.update(nees_samples=0, nees_exceed_95=math.nan)
        return out
    ee, XX = e2[rows], X2[rows]
    nees = np.einsum("ki,ki->k", ee, np.linalg.solve(XX, ee[..., None])[..., 0])
    tail = (1.0 - NEES_CONFIDENCE) / 2.0
    out["nees_mean"] = float(nees.mean())
    out["nees_lower"] = float(stats.chi2.ppf(tail, n * N) / N)
    out["nees_upper"] = float(stats.chi2.ppf(1.0 - tail, n * N) / N)
    out["nees_samples"] = N
    out["nees_exceed_95"] = float(np.mean(nees > stats.chi2.ppf(NEES_CONFIDENCE, n)))
    return out


def horizon_calibration(
    humans: np.ndarray,
    x_pred: np.ndarray,
    X_pred: np.ndarray,  # noqa: N803 - the paper's name
    ts: float,
    horizons: Sequence[float],
    where: np.ndarray | None = None,
) -> list[dict[str, Any]]:
    """How well the MSEE, held over a window, describes where the humans went.

    SEA's margin on the approach index is 3 sqrt(g X g^T) with g = [n, tau n]: the
    one-step MSEE X(k+1|k) carried tau seconds along the velocity held. This is
    the check of that claim. At each horizon tau (a multiple m of T_s), the
    prediction x_hat(k+1|k) walked on at its velocity, p = p_hat + tau v_hat, is
    compared with the true position at k + 1 + m under Sigma = G X G^T,
    G = [I, tau I] (2 x 4).

    Args:
        humans: (T, K, 4) true human states [x, y, vx, vy] per control step (m, m/s).
        x_pred: (T, K, 4) x_hat(k+1|k), NaN where the human is unknown.
        X_pred: (T, K, 4, 4) X(k+1|k).
        ts: the control period T_s (s).
        horizons: the windows tau (s), each rounded to a multiple of ts.
        where: (T, K) bool, the predictions to judge (e.g. where the row was active);
            None: all.
    Returns:
        one dict per horizon: tau (s); samples; nees_mean (the mean of e^T Sigma^-1 e,
        calibrated: 2); within_1/2/3 (the fractions of the true positions inside
        the 1/2/3-sigma ellipse, calibrated: 0.393, 0.865, 0.989; within_3 is where
        a 3-sigma margin covers the error along every direction); median_error and
        p95_error (|e|, m); median_sigma (sqrt(trace Sigma / 2), m). NaN where no
        sample exists.
    Raises:
        ValueError: ts not > 0, or a horizon not >= 0.
    """
    if not ts > 0:
        raise ValueError(f"ts must be > 0 s, got {ts!r}")
    bad = [h for h in horizons if not h >= 0]
    if bad:
        raise ValueError(f"horizons must be >= 0 s, got {bad}")
    humans = np.asarray(humans, dtype=float)
    x_pred = np.asarray(x_pred, dtype=float)
    X = np.asarray(X_pred, dtype=float)
    out = []
    for tau_asked in horizons:
        m = int(round(tau_asked / ts))
        tau = m * ts
        T = humans.shape[0] - 1 - m  # noqa: N806 - pairs (k, k + 1 + m) inside the log
        row: dict[str, Any] = {"tau": tau, "samples": 0}
        if T <= 0:
            out.append(row | _empty_horizon())
            continue
        p_hat = x_pred[:T, :, :2] + tau * x_pred[:T, :, 2:]
        e = (humans[1 + m : 1 + m + T, :, :2] - p_hat).reshape(-1, 2)
        Xk = X[:T].reshape(-1, 4, 4)  # noqa: N806
        sigma = Xk[:, :2, :2] + tau * (Xk[:, :2, 2:] + Xk[:, 2:, :2]) + tau**2 * Xk[:, 2:, 2:]
        ok = np.isfinite(e).all(axis=1) & np.isfinite(sigma.reshape(-1, 4)).all(axis=1)
        if where is not None:
            ok &= np.asarray(where, dtype=bool)[:T].reshape(-1)
        if not ok.any():
            out.append(row | _empty_horizon())
            continue
        e, sigma = e[ok], sigma[ok]
        nees = np.einsum("ki,ki->k", e, np.linalg.solve(sigma, e[..., None])[..., 0])
        size = np.linalg.norm(e, axis=1)
        row.update(
            samples=int(ok.sum()),
            nees_mean=float(nees.mean()),
            within_1=float(np.mean(nees <= 1.0)),
            within_2=float(np.mean(nees <= 4.0)),
            within_3=float(np.mean(nees <= 9.0)),
            median_error=float(np.median(size)),
            p95_error=float(np.percentile(size, 95)),
            median_sigma=float(np.median(np.sqrt(np.trace(sigma, axis1=1, axis2=2) / 2.0))),
        )
        out.append(row)
    return out


def _empty_horizon() -> dict[str, float]:
    """`horizon_calibration`'s figures where no sample exists."""
    keys = ("nees_mean", "within_1", "within_2", "within_3", "median_error", "p95_error")
    return dict.fromkeys((*keys, "median_sigma"), math.nan)


# --- one episode ---------------------------------------------------------------------------


def trajectory_metrics(
    robot: np.ndarray,
    goal: Sequence[float] | None,
    ts: float,
    interventions: np.ndarray,
    phi: np.ndarray | None = None,
) -> dict[str, Any]:
    """Efficiency, freezing, intervention and time outside the safe set of one episode.

    Args:
        robot: (T, 4) robot states [x, y, v, theta] per control step.
        goal: [G_x, G_y] (m), or None where the caller judges the goal itself (an
            episode that ends at the goal): then reached_goal is False, time_to_goal
            None and every step counts for freezing.
        ts: control period (s).
        interventions: (T,) |u - clip(u_ref)| per step.
        phi: (T, K) the controller's safety index per human (None: not filtered).
    Returns:
        reached_goal, time_to_goal, path_length, froze, freezing_events,
        frozen_time, frozen_fraction, mean_intervention, max_intervention,
        phi_positive_time, phi_positive_fraction.
    """
    robot = np.asarray(robot, dtype=float)
    reached, time_to_goal = (
        (False, None) if goal is None else goal_reached(robot, np.asarray(goal, dtype=float), ts)
    )
    goal_step = None if time_to_goal is None else int(round(time_to_goal / ts))
    mean_fix, max_fix = intervention(interventions)
    positive_time, positive_fraction = (0.0, 0.0) if phi is None else phi_positive(phi, ts)
    return {
        "reached_goal": reached,
        "time_to_goal": time_to_goal,
        "path_length": path_length(robot),
        **freezing(robot[:, 2], ts, goal_step),
        "mean_intervention": mean_fix,
        "max_intervention": max_fix,
        "phi_positive_time": positive_time,
        "phi_positive_fraction": positive_fraction,
    }


# --- over episodes ---------------------------------------------------------------------------


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval (lo, hi) of a binomial proportion successes / n.

    z = 1.96 gives 95% (the confidence is 2 Phi(z) - 1); scipy's `binomtest` computes
    it. With n = 0 nothing is known and the interval is (0, 1).

    Raises:
        ValueError: n < 0, successes outside [0, n], or z <= 0.
    """
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, got successes={successes!r}, n={n!r}")
    if z <= 0:
        raise ValueError(f"z must be > 0, got {z!r}")
    if n == 0:
        return 0.0, 1.0
    confidence = 2.0 * float(stats.norm.cdf(z)) - 1.0
    ci = stats.binomtest(int(successes), int(n)).proportion_ci(confidence, method="wilson")
    return float(ci.low), float(ci.high)


#: Per-episode rates of `aggregate`: name -> the test of one episode's metrics.
RATES = {
    "success": lambda e: success(e["reached_goal"], e["collision_events"]),
    "collision": lambda e: e["collision_events"] > 0,
    "at_fault": lambda e: e["at_fault_collision_events"] > 0,
    "freezing": lambda e: bool(e.get("froze", False)),
}
#: Numeric per-episode metrics `aggregate` averages (when present).
MEANS = (
    "min_distance",
    "time_to_goal",
    "path_length",
    "frozen_time",
    "mean_intervention",
    "phi_positive_fraction",
    "velocity_total_variation",
    "accel_sign_changes",
    "sigma1_coverage",
    "nees_mean",
)


def aggregate(episodes: Iterable[Mapping[str, Any]], z: float = 1.96) -> dict[str, Any]:
    """Rates with Wilson intervals and means with normal intervals over episodes' metrics.

    Returns:
        episodes (n); <rate>_rate, <rate>_lo, <rate>_hi for each of `RATES`;
        <metric>_mean and <metric>_ci = [lo, hi] for each of `MEANS` present
        (None values, e.g. time_to_goal when not reached, are left out;
        None when no value is left); feasible_fraction pooled over active steps.
    """
    episodes = list(episodes)
    n = len(episodes)
    out: dict[str, Any] = {"episodes": n}
    for name, test in RATES.items():
        k = sum(1 for e in episodes if test(e))
        lo, hi = wilson_interval(k, n, z)
        out[f"{name}_rate"] = k / n if n else None
        out[f"{name}_lo"], out[f"{name}_hi"] = lo, hi
    for key in MEANS:
        values = [e[key] for e in episodes if e.get(key) is not None]
        values = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
        if not values.size:
            if any(key in e for e in episodes):
                out[f"{key}_mean"], out[f"{key}_ci"] = None, None
            continue
        mean = float(values.mean())
        half = z * float(values.std(ddof=1)) / math.sqrt(values.size) if values.size > 1 else 0.0
        out[f"{key}_mean"], out[f"{key}_ci"] = mean, [mean - half, mean + half]
    if all("active_steps" in e for e in episodes) and episodes:
        out["feasible_fraction"] = pooled_feasible_fraction(episodes)
    return out


def json_safe(value: Any) -> Any:
    """`value` with NaN and infinities replaced by None and numpy scalars by Python ones."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
