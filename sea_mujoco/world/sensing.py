"""Range-bearing sensing of humans (Sec. VI, Fig. 4b), independent of MuJoCo.

The robot measures the distance d_rel (m) and the bearing theta_rel (rad,
counter-clockwise from its heading) of each human. The human's state
[H_x, H_y, H_x_dot, H_y_dot] is rebuilt from these and the robot's own state:
position by polar-to-world, velocity by differencing positions over T_s.

The robot enters only through its pose [x, y, yaw] (`Robot.pose(x_R)`): the
heading is not assumed to be any entry of the state. A 4-vector is read as the
paper's x_R = [x, y, v, theta] (42).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sea_mujoco.errors import MeasurementError


def as_pose(pose: np.ndarray) -> np.ndarray:
    """[x, y, yaw] from a pose (3,) or the paper's x_R = [x, y, v, theta] (4,).

    Raises:
        MeasurementError: any other shape (pass `robot.pose(x_R)` for other classes).
    """
    pose = np.asarray(pose, dtype=float)
    if pose.shape == (3,):
        return pose
    if pose.shape == (4,):
        return pose[[0, 1, 3]]
    raise MeasurementError(
        f"the robot pose must be [x, y, yaw] (robot.pose(x_R)), got shape {pose.shape}"
    )


def range_bearing(pose: np.ndarray, p_h: np.ndarray) -> tuple[float, float]:
    """Exact (d_rel, theta_rel) of a human at world position p_h from the robot's pose."""
    pose = as_pose(pose)
    delta = np.asarray(p_h, dtype=float) - pose[:2]
    bearing = np.arctan2(delta[1], delta[0]) - pose[2]
    return float(np.hypot(*delta)), float(np.arctan2(np.sin(bearing), np.cos(bearing)))


def human_position(pose: np.ndarray, d_rel: float, theta_rel: float) -> np.ndarray:
    """World position (m) of a human seen at range d_rel and bearing theta_rel from `pose`."""
    pose = as_pose(pose)
    a = pose[2] + theta_rel
    return pose[:2] + d_rel * np.array([np.cos(a), np.sin(a)])


def in_view(d_rel: float, theta_rel: float, max_range: float, half_fov: float) -> bool:
    """True when a human at (d_rel, theta_rel) is within range and field of view."""
    return bool(d_rel <= max_range and abs(theta_rel) <= half_fov)


def noisy_range_bearing(
    x_local: float, y_local: float, sigma: float, rng, max_range: float, half_fov: float
) -> tuple[float, float] | None:
    """(d_rel, theta_rel) of a human at (x_local, y_local) in the robot frame, or None.

    Gaussian noise of std `sigma` (m) is added per component first (`rng` has
    `.normal`: a Generator or a RandomState); None when out of range or view.
    """
    x = x_local + rng.normal(0.0, sigma)
    y = y_local + rng.normal(0.0, sigma)
    d, b = math.hypot(x, y), math.atan2(y, x)
    return (d, b) if in_view(d, b, max_range, half_fov) else None


def rebuild_states(
    rebuilders: Sequence[HumanStateRebuilder],
    x_r: np.ndarray,
    readings: Sequence[tuple[float, float] | None],
) -> np.ndarray:
    """(K, 4) human states from one reading per human (None: not seen, a NaN row).

    x_r: the robot's pose [x, y, yaw] (or the paper's 4-state, see `as_pose`).
    """
    return np.array(
        [
            r.update(x_r, *(m if m is not None else (None, None)))
            for r, m in zip(rebuilders, readings, strict=True)
        ]
    )


def departure_variance(spread: float, newest: float) -> float:
    """Var of e = dp(k) / T_s - v(k-1) per axis, in units of (noise / T_s)^2, for a
    human at constant velocity under white position noise.

    The filtered velocity is v(k-1) T_s = sum_i c_i n_i over the noises n_i of the
    positions so far; `spread` is sum_i c_i^2 and `newest` the c of the latest
    position p(k-1), which the difference dp(k) = p(k) - p(k-1) shares:
    e T_s = n_k - (1 + newest) n_(k-1) - (the rest), so the variance is
    1 + (1 + newest)^2 + spread - newest^2. Right after a raw difference (spread 2,
    newest 1) it is 6; the low pass at beta brings it down to
    1 + (2 - beta)^2 + (1 - beta)^3 / (1 + beta) (2.71 at beta = 0.7).
    """
    return 1.0 + (1.0 + newest) ** 2 + spread - newest * newest


class HumanStateRebuilder:
    """Rebuilds x_H = [H_x, H_y, H_x_dot, H_y_dot] of one human, step by step.

    The velocity is the difference of consecutive positions over T_s, low-passed
    with weight `smoothing` beta: v <- beta v + (1 - beta) dp / T_s (0: the raw
    difference). With 0.01 m of position noise the raw difference has ~0.14 m/s
    of noise, which the closest-approach index multiplies by up to its horizon.

    A low pass lags a human who turns or dashes: at beta = 0.7 it takes 3
    periods to show 2/3 of a jump of velocity, and a walker at 3 m/s covers
    0.9 m meanwhile. Given the sensor's position noise (`noise`, std m), a raw
    difference that departs from the filtered velocity by more than noise
    explains but with chance `false_alarm` (`departure_variance`) is taken as a
    manoeuvre: the low pass restarts from that raw difference. At beta = 0.7,
    0.01 m, T_s = 0.1 s and 1e-3 (`Config.manoeuvre_false_alarm`) the filter,
    once settled, restarts past 0.61 m/s, which a walker's steady acceleration
    a reaches at a T_s / (1 - beta), a = 1.8 m/s^2. No noise, no smoothing or
    no false alarm: the low pass alone.
    The velocity needs two consecutive sightings. At a first sighting the
    human is taken as standing (velocity 0): the belief starts at once, with
    its prior MSEE covering that guess, so SEA is cautious from the first
    step instead of blind. While the human is not seen the state is NaN,
    which the belief rejects.
    """

    def __init__(
        self, ts: float, smoothing: float = 0.0, noise: float = 0.0, false_alarm: float = 0.0
    ) -> None:
        if not 0.0 <= smoothing < 1.0:
            raise MeasurementError(f"smoothing must be in [0, 1), got {smoothing!r}")
        if not noise >= 0.0:
            raise MeasurementError(f"noise must be >= 0 m, got {noise!r}")
        if not 0.0 <= false_alarm < 1.0:
            raise MeasurementError(f"false_alarm must be in [0, 1), got {false_alarm!r}")
        self.ts, self.smoothing = float(ts), float(smoothing)
        # |e| over its std at which noise alone passes with chance false_alarm (|e|^2 /
        # var is chi-square with 2 degrees of freedom); inf: the low pass alone.
        detect = noise > 0.0 and smoothing > 0.0 and false_alarm > 0.0
        self._alarm = math.sqrt(-2.0 * math.log(false_alarm)) * noise / ts if detect else math.inf
        self._spread = self._newest = 0.0  # the filtered velocity's noise (departure_variance)
        self._last: np.ndarray | None = None
        self._vel: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the last sighting."""
        self._last = self._vel = None

    def update(self, x_r: np.ndarray, d_rel: float | None, theta_rel: float | None) -> np.ndarray:
        """Take one measurement from the robot's pose x_r (`as_pose`); return x_H or NaN.

        None or a non-finite value means "not seen" (a dropped or corrupt
        reading): the row is NaN and the belief only predicts.
        Raises:
            MeasurementError: when d_rel is negative.
        """
        if d_rel is None or theta_rel is None or not np.isfinite(d_rel + theta_rel):
            self.reset()
            return np.full(4, np.nan)
        if d_rel < 0:
            raise MeasurementError(f"d_rel must be >= 0 m, got {d_rel!r}")
        pos = human_position(x_r, d_rel, theta_rel)
        last, self._last = self._last, pos
        if last is None:
            return np.concatenate([pos, np.zeros(2)])
        vel = (pos - last) / self.ts
        b, c = self.smoothing, self._newest
        limit = self._alarm * math.sqrt(departure_variance(self._spread, c))
        if self._vel is not None and math.hypot(*(vel - self._vel)) <= limit:
            vel = b * self._vel + (1.0 - b) * vel
            self._spread = (1 - b) ** 2 + (b * c - (1 - b)) ** 2 + b * b * (self._spread - c * c)
            self._newest = 1.0 - b
        else:  # a first difference, or a manoeuvre: the raw difference
            self._spread, self._newest = 2.0, 1.0
        self._vel = vel
        return np.concatenate([pos, vel])
