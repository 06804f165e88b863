"""Sources of human motion: each gives the human's planar state at time t.

A source answers `state(t, robot_xy) -> [H_x, H_y, H_x_dot, H_y_dot]` (world
frame, m and m/s). Sources that ignore the robot ignore `robot_xy`. Only the
task (world) writes the result to the mocap bodies.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import numpy as np

from sea_mujoco.config import CONTACT_DISTANCE
from sea_mujoco.errors import ConfigError, TrackError


class HumanMotion(Protocol):
    """What the world asks of a human."""

    def state(self, t: float, robot_xy: np.ndarray) -> np.ndarray:
        """The human's [x, y, x_dot, y_dot] at time t (s)."""
        ...


def min_jerk(tau: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Min-jerk profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1] and ds/dtau."""
    tau = np.clip(tau, 0.0, 1.0)
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    return s, ds


class WaypointHuman:
    """Min-jerk motion through waypoints, each segment with its own duration.

    With `overshoot` > 0 the last segment goes `overshoot` metres past the
    final waypoint and a `settle` second segment comes back, like the paper's
    human steered by a trackpad (Sec. VI-C).

    Args:
        waypoints: (N, 2) positions, N >= 2 (m).
        durations: N - 1 segment durations (s).
        start_time: the human stands at the first waypoint until then (s).
        overshoot: distance past the last waypoint (m).
        settle: duration of the way back from the overshoot (s).
    """

    def __init__(
        self,
        waypoints: Sequence[Sequence[float]],
        durations: Sequence[float],
        start_time: float = 0.0,
        overshoot: float = 0.0,
        settle: float = 2.0,
    ) -> None:
        pts = np.asarray(waypoints, dtype=float)
        dur = np.asarray(durations, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
            raise ConfigError(f"waypoints must have shape (N >= 2, 2), got {pts.shape}")
        if dur.shape != (pts.shape[0] - 1,) or np.any(dur <= 0) or not np.all(np.isfinite(dur)):
            raise ConfigError(f"durations must be {pts.shape[0] - 1} positive numbers, got {dur}")
        if overshoot < 0 or settle <= 0:
            raise ConfigError(f"need overshoot >= 0 and settle > 0, got {overshoot}, {settle}")
        if overshoot > 0:
            direction = pts[-1] - pts[-2]
            direction = direction / np.linalg.norm(direction)
            last = pts[-1].copy()
            pts = np.vstack([pts[:-1], last + overshoot * direction, last])
            dur = np.append(dur, settle)
        self.points = pts
        self.times = start_time + np.concatenate([[0.0], np.cumsum(dur)])

    def state(self, t: float, robot_xy: np.ndarray | None = None) -> np.ndarray:
        """[x, y, x_dot, y_dot] at time t; still at the ends."""
        if t <= self.times[0]:
            return np.concatenate([self.points[0], np.zeros(2)])
        if t >= self.times[-1]:
            return np.concatenate([self.points[-1], np.zeros(2)])
        i = int(np.searchsorted(self.times, t, side="right")) - 1
        t0, t1 = self.times[i], self.times[i + 1]
        s, ds = min_jerk((t - t0) / (t1 - t0))
        delta = self.points[i + 1] - self.points[i]
        return np.concatenate([self.points[i] + s * delta, ds / (t1 - t0) * delta])


def paper_human() -> WaypointHuman:
    """The human of Sec. VI-C: from (0, -3) to (-5, 5), with an overshoot of 0.6 m."""
    return WaypointHuman([(0.0, -3.0), (-5.0, 5.0)], [14.0], start_time=0.5, overshoot=0.6)


class ReactiveHuman:
    """A social-force style walker: goes to its goal and steps around the robot.

    The velocity follows a desired velocity (toward the goal at `speed`) plus a
    repulsion from the robot that decays with distance; it relaxes toward that
    with time constant `tau`. Integrated with the step `dt` the caller uses.

    Args:
        start, goal: (2,) positions (m).
        speed: preferred walking speed (m/s).
        dt: integration step (s), the caller's control period.
        avoid_strength: repulsion (m/s^2) when the bodies touch (centres 0.6 m apart).
        avoid_range: decay length of the repulsion (m).
    """

    def __init__(
        self,
        start: Sequence[float],
        goal: Sequence[float],
        speed: float = 1.0,
        dt: float = 0.1,
        tau: float = 0.5,
        avoid_strength: float = 4.0,
        avoid_range: float = 0.6,
    ) -> None:
        if speed <= 0 or dt <= 0 or tau <= 0 or avoid_range <= 0 or avoid_strength < 0:
            raise ConfigError("speed, dt, tau, avoid_range must be > 0 and avoid_strength >= 0")
        self.start = np.asarray(start, dtype=float)
        self.goal = np.asarray(goal, dtype=float)
        self.speed, self.dt, self.tau = float(speed), float(dt), float(tau)
        self.avoid_strength, self.avoid_range = float(avoid_strength), float(avoid_range)
        self._t = 0.0
        self._x = np.concatenate([self.start, np.zeros(2)])

    def state(self, t: float, robot_xy: np.ndarray) -> np.ndarray:
        """Advance to time t (in steps of dt; t must not go back) and return the state."""
        if t < self._t - 1e-9:  # a new episode
            self._t, self._x = 0.0, np.concatenate([self.start, np.zeros(2)])
        while self._t + 0.5 * self.dt <= t:
            self._x = self._advance(self._x, np.asarray(robot_xy, dtype=float))
            self._t += self.dt
        return self._x.copy()

    def _advance(self, x: np.ndarray, robot_xy: np.ndarray) -> np.ndarray:
        to_goal = self.goal - x[:2]
        dist = np.linalg.norm(to_goal)
        desired = to_goal / dist * min(self.speed, dist) if dist > 1e-6 else np.zeros(2)
        away = x[:2] - robot_xy
        r = max(np.linalg.norm(away), 1e-6)
        push = self.avoid_strength * np.exp((CONTACT_DISTANCE - r) / self.avoid_range) * away / r
        acc = (desired - x[2:]) / self.tau + push
        vel = x[2:] + self.dt * acc
        return np.concatenate([x[:2] + self.dt * vel, vel])


class TrackHuman:
    """Replay of a recorded track: a CSV file with columns t, x, y (a header row allowed).

    Positions are interpolated linearly, velocities are the slope of the
    segment. Before the first and after the last sample the human stands still.
    """

    def __init__(self, path: str | Path) -> None:
        path = Path(path)
        if not path.is_file():
            raise TrackError(f"track file {str(path)!r} does not exist")
        rows = []
        with path.open(newline="") as fh:
            for lineno, row in enumerate(csv.reader(fh), start=1):
                if not row or row[0].strip().startswith("#"):
                    continue
                if lineno == 1 and row[0].strip().lower() == "t":
                    continue
                if len(row) != 3:
                    raise TrackError(f"{path}:{lineno}: expected 3 columns t,x,y, got {row}")
                try:
                    values = [float(v) for v in row]
                except ValueError:
                    raise TrackError(f"{path}:{lineno}: not numbers: {row}") from None
                if not all(np.isfinite(values)):
                    raise TrackError(f"{path}:{lineno}: values must be finite, got {row}")
                rows.append(values)
        data = np.array(rows).reshape(-1, 3)
        if data.shape[0] < 2:
            raise TrackError(f"{path}: a track needs at least 2 samples, got {data.shape[0]}")
        if np.any(np.diff(data[:, 0]) <= 0):
            raise TrackError(f"{path}: times must increase strictly")
        self.t, self.xy = data[:, 0], data[:, 1:]

    def state(self, t: float, robot_xy: np.ndarray | None = None) -> np.ndarray:
        """[x, y, x_dot, y_dot] at time t."""
        if t <= self.t[0]:
            return np.concatenate([self.xy[0], np.zeros(2)])
        if t >= self.t[-1]:
            return np.concatenate([self.xy[-1], np.zeros(2)])
        i = int(np.searchsorted(self.t, t, side="right")) - 1
        w = (t - self.t[i]) / (self.t[i + 1] - self.t[i])
        vel = (self.xy[i + 1] - self.xy[i]) / (self.t[i + 1] - self.t[i])
        return np.concatenate([(1 - w) * self.xy[i] + w * self.xy[i + 1], vel])
