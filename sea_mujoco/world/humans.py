"""Sources of human motion: each gives the human's planar state at time t.

A source answers `state(t, robot_xy) -> [H_x, H_y, H_x_dot, H_y_dot]` (world
frame, m and m/s). Sources that ignore the robot ignore `robot_xy`. Only the
task (world) writes the result to the mocap bodies.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import numpy as np

from sea_mujoco.config import CONTACT_DISTANCE, HUMAN_RADIUS
from sea_mujoco.errors import ConfigError, TrackError
from sea_mujoco.files import csv_rows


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
        dt: largest integration step (s); the last step of each call ends at the time asked.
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
        """Advance to time t (in steps of at most dt, the last one ending at t; t must
        not go back) and return the state. A loop that asks every physics step moves
        the human every physics step."""
        if t < self._t - 1e-9:  # a new episode
            self._t, self._x = 0.0, np.concatenate([self.start, np.zeros(2)])
        robot_xy = np.asarray(robot_xy, dtype=float)
        while self._t < t - 1e-9:
            h = min(self.dt, t - self._t)
            self._x = self._advance(self._x, robot_xy, h)
            self._t += h
        return self._x.copy()

    def _advance(self, x: np.ndarray, robot_xy: np.ndarray, h: float) -> np.ndarray:
        to_goal = self.goal - x[:2]
        dist = np.linalg.norm(to_goal)
        desired = to_goal / dist * min(self.speed, dist) if dist > 1e-6 else np.zeros(2)
        away = x[:2] - robot_xy
        r = max(np.linalg.norm(away), 1e-6)
        push = self.avoid_strength * np.exp((CONTACT_DISTANCE - r) / self.avoid_range) * away / r
        acc = (desired - x[2:]) / self.tau + push
        vel = x[2:] + h * acc
        return np.concatenate([x[:2] + h * vel, vel])


class TrackHuman:
    """Replay of a recorded track: a CSV file with columns t, x, y (a header row allowed).

    Positions are interpolated linearly, velocities are the slope of the
    segment. Before the first and after the last sample the human stands still.
    """

    def __init__(self, path: str | Path) -> None:
        path = Path(path)
        rows = []
        for lineno, row in csv_rows(path, "track file", TrackError):
            if lineno == 1 and row[0].strip().lower() == "t":  # a header row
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


def orca_half_plane(
    p_a: np.ndarray,
    v_a: np.ndarray,
    p_b: np.ndarray,
    v_b: np.ndarray,
    radius: float,
    tau: float,
    dt: float,
    responsibility: float = 0.5,
) -> tuple[np.ndarray, float]:
    """The ORCA half-plane of agent A against agent B: A's velocities v with n . v >= b.

    Van den Berg, Guy, Lin and Manocha, "Reciprocal n-body collision avoidance"
    (ISRR 2011), as RVO2 computes it: u is the smallest change of the relative
    velocity v_a - v_b that takes it out of the velocity obstacle VO^tau (the
    relative velocities that collide within tau); A takes `responsibility` of it
    (1/2 between two ORCA agents). When the bodies already overlap, the obstacle
    is the one of a single step dt. Positions in m, velocities in m/s.

    Returns:
        (n, b): unit normal n (2,) and offset b (m/s).
    """
    rel_p = np.asarray(p_b, float) - np.asarray(p_a, float)
    rel_v = np.asarray(v_a, float) - np.asarray(v_b, float)
    dist_sq, r_sq = float(rel_p @ rel_p), radius * radius
    if dist_sq > r_sq:
        w = rel_v - rel_p / tau  # from the centre of the cut-off circle
        w_len_sq, dot1 = float(w @ w), float(w @ rel_p)
        if dot1 < 0.0 and dot1 * dot1 > r_sq * w_len_sq:  # the cut-off circle is nearest
            w_len = math.sqrt(w_len_sq)
            unit_w = w / w_len
            u = (radius / tau - w_len) * unit_w
            n = unit_w
        else:  # a leg of the cone is nearest
            leg = math.sqrt(dist_sq - r_sq)
            if rel_p[0] * w[1] - rel_p[1] * w[0] > 0.0:  # left leg
                d = np.array(
                    [rel_p[0] * leg - rel_p[1] * radius, rel_p[0] * radius + rel_p[1] * leg]
                )
            else:  # right leg
                d = -np.array(
                    [rel_p[0] * leg + rel_p[1] * radius, -rel_p[0] * radius + rel_p[1] * leg]
                )
            d /= dist_sq
            u = float(rel_v @ d) * d - rel_v
            n = np.array([-d[1], d[0]])  # the permitted side is left of the direction d
    else:  # overlapping: leave within one step
        w = rel_v - rel_p / dt
        w_len = max(float(np.linalg.norm(w)), 1e-12)
        unit_w = w / w_len
        u = (radius / dt - w_len) * unit_w
        n = unit_w
    point = np.asarray(v_a, float) + responsibility * u
    return n, float(n @ point)


def orca_velocity(
    v_pref: np.ndarray, planes: Sequence[tuple[np.ndarray, float]], v_max: float
) -> np.ndarray:
    """The velocity nearest v_pref with n_i . v >= b_i for every ORCA half-plane and
    |v| <= v_max (the speed disc as a 16-gon), solved exactly by qpsolvers' daqp. When
    the half-planes leave no such velocity (a dense crowd), they are relaxed by one
    common slack, heavily penalised (RVO2's third linear program, as a QP)."""
    import qpsolvers

    angles = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
    disc = np.column_stack([np.cos(angles), np.sin(angles)])  # disc . v <= v_max cos(pi/16)
    G = np.vstack([disc, *[-np.asarray(n, float)[None] for n, _ in planes]])
    h = np.concatenate([np.full(16, v_max * math.cos(math.pi / 16)), [-b for _, b in planes]])
    v_pref = np.asarray(v_pref, dtype=float)
    sol = qpsolvers.solve_qp(np.eye(2), -v_pref, G, h, solver="daqp")
    if sol is not None:
        return sol
    slack = np.r_[np.zeros(16), -np.ones(len(planes))][:, None]  # -n.v - s <= -b
    P = np.diag([1.0, 1.0, 1e4])
    q = np.array([-v_pref[0], -v_pref[1], 0.0])
    lb = np.array([-np.inf, -np.inf, 0.0])
    sol = qpsolvers.solve_qp(P, q, np.hstack([G, slack]), h, lb=lb, solver="daqp")
    return np.zeros(2) if sol is None else sol[:2]  # None cannot happen with the slack


class OrcaCrowd:
    """Walkers that avoid each other and the robot with ORCA, as CrowdNav's humans.

    Each agent walks toward its goal at its preferred speed; every `dt` seconds
    its velocity becomes the ORCA answer (`orca_velocity`) against every other
    agent within `neighbour_range`, the robot included (its velocity estimated
    from its positions, responsibility `robot_responsibility`: 0.5 assumes the
    robot reciprocates, as CrowdNav's visible robot). Between updates the agents
    walk in straight lines. `human(j)` is the motion source of agent j.

    Args:
        starts, goals: (N, 2) positions (m).
        speeds: N preferred speeds (m/s), also their largest speeds.
        radius: body radius of each agent (m); the robot's is CONTACT_DISTANCE - radius.
        tau: time horizon of the velocity obstacles (s); dt: update period (s).
    """

    def __init__(
        self,
        starts: Sequence[Sequence[float]],
        goals: Sequence[Sequence[float]],
        speeds: Sequence[float] | float = 1.0,
        radius: float = HUMAN_RADIUS,
        tau: float = 3.0,
        dt: float = 0.1,
        neighbour_range: float = 10.0,
        robot_responsibility: float = 0.5,
    ) -> None:
        self.starts = np.asarray(starts, dtype=float).reshape(-1, 2)
        self.goals = np.asarray(goals, dtype=float).reshape(-1, 2)
        n = self.starts.shape[0]
        if self.goals.shape != (n, 2) or n < 1:
            raise ConfigError(
                f"starts and goals must both be (N >= 1, 2), got {n} and {self.goals.shape}"
            )
        self.speeds = np.broadcast_to(np.asarray(speeds, dtype=float), (n,)).copy()
        if np.any(self.speeds <= 0) or radius <= 0 or tau <= 0 or dt <= 0:
            raise ConfigError("ORCA speeds, radius, tau and dt must be > 0")
        if not 0.0 <= robot_responsibility <= 1.0:
            raise ConfigError(
                f"robot_responsibility must be in [0, 1], got {robot_responsibility!r}"
            )
        self.radius, self.tau, self.dt = float(radius), float(tau), float(dt)
        self.neighbour_range = float(neighbour_range)
        self.robot_responsibility = float(robot_responsibility)
        self.reset()

    def reset(self) -> None:
        """Agents at their starts, at rest, at t = 0."""
        self._t = 0.0
        self._p = self.starts.copy()
        self._v = np.zeros_like(self._p)
        self._robot: np.ndarray | None = None

    def human(self, j: int) -> _OrcaAgent:
        """The motion source of agent j."""
        return _OrcaAgent(self, j)

    def preferred(self) -> np.ndarray:
        """(N, 2) preferred velocities: toward the goal, slowing within one step of it."""
        to_goal = self.goals - self._p
        dist = np.linalg.norm(to_goal, axis=1, keepdims=True)
        speed = np.minimum(self.speeds[:, None], dist / self.dt)
        return np.where(dist > 1e-9, to_goal / np.maximum(dist, 1e-12) * speed, 0.0)

    def advance_to(self, t: float, robot_xy: np.ndarray | None) -> None:
        """Move every agent to time t (a time before the last one starts a new episode)."""
        if t < self._t - 1e-9:
            self.reset()
        robot_xy = None if robot_xy is None else np.asarray(robot_xy, dtype=float)
        while self._t < t - 1e-9:
            if abs(self._t / self.dt - round(self._t / self.dt)) < 1e-6:  # an update instant
                self._v = self._orca_velocities(robot_xy)
            next_update = (math.floor(self._t / self.dt + 1e-6) + 1) * self.dt
            h = min(next_update, t) - self._t
            self._p = self._p + h * self._v
            self._t += h

    def _orca_velocities(self, robot_xy: np.ndarray | None) -> np.ndarray:
        v_robot = np.zeros(2)
        if robot_xy is not None and self._robot is not None:
            v_robot = (robot_xy - self._robot) / self.dt
        self._robot = robot_xy
        pref = self.preferred()
        out = np.empty_like(self._v)
        robot_radius = CONTACT_DISTANCE
        for a in range(len(self._p)):
            planes = []
            for b in range(len(self._p)):
                if b != a and np.linalg.norm(self._p[b] - self._p[a]) < self.neighbour_range:
                    planes.append(
                        orca_half_plane(
                            self._p[a],
                            self._v[a],
                            self._p[b],
                            self._v[b],
                            2 * self.radius,
                            self.tau,
                            self.dt,
                        )
                    )
            if (
                robot_xy is not None
                and np.linalg.norm(robot_xy - self._p[a]) < self.neighbour_range
            ):
                planes.append(
                    orca_half_plane(
                        self._p[a],
                        self._v[a],
                        robot_xy,
                        v_robot,
                        robot_radius,
                        self.tau,
                        self.dt,
                        self.robot_responsibility,
                    )
                )
            out[a] = orca_velocity(pref[a], planes, self.speeds[a])
        return out

    def state_of(self, j: int) -> np.ndarray:
        """Agent j's [x, y, x_dot, y_dot] now."""
        return np.concatenate([self._p[j], self._v[j]])


class _OrcaAgent:
    """One agent of an `OrcaCrowd` as a motion source."""

    def __init__(self, crowd: OrcaCrowd, j: int) -> None:
        self.crowd, self.j = crowd, j

    def state(self, t: float, robot_xy: np.ndarray | None = None) -> np.ndarray:
        """[x, y, x_dot, y_dot] at time t (the crowd moves on to t first)."""
        self.crowd.advance_to(t, robot_xy)
        return self.crowd.state_of(self.j)


class InteractiveHuman:
    """A human a person moves: by dragging its mocap body, or with the arrow keys.

    `key(direction)` adds `step` m/s toward a direction ("up" = +y, "down",
    "left", "right"; "stop" stands still); `grab(xy)` puts the human where the
    person dropped it. Between two inputs the human walks at its velocity (speed
    at most `v_max`). After a drag it stands where it was dropped; the velocity of
    that state is the drag's (displacement / time since the last state).

    Args:
        start: (2,) position (m).
    """

    DIRECTIONS = {"up": (0.0, 1.0), "down": (0.0, -1.0), "left": (-1.0, 0.0), "right": (1.0, 0.0)}

    def __init__(self, start: Sequence[float], step: float = 0.3, v_max: float = 2.0) -> None:
        if step <= 0 or v_max <= 0:
            raise ConfigError(f"step and v_max must be > 0, got {step}, {v_max}")
        self.start = np.asarray(start, dtype=float)
        self.step, self.v_max = float(step), float(v_max)
        self.reset()

    def reset(self) -> None:
        """At the start, standing, at t = 0."""
        self._t = 0.0
        self._p = self.start.copy()
        self._v = np.zeros(2)
        self._grabbed: np.ndarray | None = None

    def key(self, direction: str) -> None:
        """Change the walking velocity by `step` toward `direction`, or stop."""
        if direction == "stop":
            self._v = np.zeros(2)
            return
        if direction not in self.DIRECTIONS:
            raise ConfigError(
                f"direction must be one of {[*self.DIRECTIONS, 'stop']}, got {direction!r}"
            )
        v = self._v + self.step * np.array(self.DIRECTIONS[direction])
        speed = np.linalg.norm(v)
        self._v = v if speed <= self.v_max else v / speed * self.v_max

    def grab(self, xy: Sequence[float]) -> None:
        """The person dragged the body to xy (m): the human is there at the next state."""
        self._grabbed = np.asarray(xy, dtype=float)[:2].copy()

    def state(self, t: float, robot_xy: np.ndarray | None = None) -> np.ndarray:
        """[x, y, x_dot, y_dot] at time t."""
        if t < self._t - 1e-9:
            self.reset()
        h = t - self._t
        if self._grabbed is not None:  # dropped by the person: stands there afterwards
            drag = self._grabbed - self._p
            vel = drag / h if h > 1e-9 else np.zeros(2)
            self._p, self._grabbed, self._v = self._grabbed, None, np.zeros(2)
        else:
            self._p = self._p + h * self._v
            vel = self._v
        self._t = t
        return np.concatenate([self._p, vel])
