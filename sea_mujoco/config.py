"""The one validated configuration of every parameter the paper leaves open.

Units: metres, seconds, radians. Equation numbers refer to Liu & Tomizuka,
ACC 2015. Each field's comment gives the reason for its default value.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from sea_mujoco.errors import ConfigError
from sea_mujoco.humans import CONTACT_DISTANCE

ALGORITHMS = ("sea", "ssa", "none")


@dataclasses.dataclass(frozen=True)
class Config:
    """Parameters of the controller, the belief and the paper scenario.

    Construct with keyword arguments; every value is checked and a bad one
    raises `ConfigError` (a `ValueError`) naming the field and its allowed range.
    Use `dataclasses.replace(cfg, field=value)` (re-validated) to change one.
    """

    # --- timing ---------------------------------------------------------------
    # Sampling time T_s (s) of sensing, belief and control. 0.1 s gives the
    # paper's ~300 steps for a ~30 s crossing at walking speed.
    ts: float = 0.1

    # --- robot bounds (Sec. VI: |v_dot| <= a_max, |theta_dot| <= omega_max) -----
    # 1 m/s^2 and 2 rad/s: a small mobile base; a_max also limits how hard the
    # vehicle can brake, which is what makes d_min worth a margin.
    a_max: float = 1.0
    omega_max: float = 2.0

    # --- baseline control (43-44) ----------------------------------------------
    # k_v sets the cruise speed ~ |R - G| / k_v and the approach time constant
    # ~ k_v s: 6 gives <= 2 m/s and reaches the goal in the paper's ~300 steps.
    k_v: float = 6.0
    # k_theta: heading gain (1/s); 2 turns to the goal within ~1 s.
    k_theta: float = 2.0

    # --- safety index phi = D* - d^2 - k_phi * d_dot (Sec. VI-B) ----------------
    # d_min: the paper's 3 m.
    d_min: float = 3.0
    # k_phi (s): weight of the closing speed; 1 s of look-ahead.
    k_phi: float = 1.0
    # eta_R (m^2/s): required decrease rate of phi when phi >= 0 (Sec. III-A).
    # 1.0: with 0.1 the paper scenario dipped below d_min under SSA (sweep of
    # 96 settings x 3 seeds, see the closing note of issue 3).
    eta_r: float = 1.0
    # lambda_SSA (m^2/s): SSA's constant uncertainty bound (9). Of 1, 2, 4, 5, 6
    # and 8, 6 is the smallest that kept SSA above d_min on 10 noise seeds of
    # the MuJoCo paper run (4: 2.95 m on one seed); it is near SEA's margin
    # once learnt (~7-10 m^2/s over the last 50 steps).
    lambda_ssa: float = 6.0
    # lambda_o (m^2/s): SEA's bound for other uncertainties (29).
    lambda_o: float = 0.1

    # --- QP (16) -----------------------------------------------------------------
    # Q: weight of (u - u_ref); heading rate weighted like acceleration.
    q: tuple[tuple[float, float], tuple[float, float]] = ((1.0, 0.0), (0.0, 1.0))

    # --- belief: RLS-PAA with MSEE propagation (13-15, 30-41) -------------------
    # Forgetting factor lambda in (15); the paper's 0.98 (Fig. 3).
    forgetting: float = 0.98
    # Process noise std of the human model, position (m) and velocity (m/s) per
    # step: W = diag(w_pos^2, w_pos^2, w_vel^2, w_vel^2) in (36).
    # w_vel covers the velocity rebuilt by differencing noisy positions
    # (sqrt(2) * 0.01 m / 0.1 s ~ 0.14 m/s).
    w_pos: float = 0.01
    w_vel: float = 0.15
    # Average time-varying rate d_theta of each parameter per step (39-40);
    # the floor of the tracked rate when dtheta_tracking > 0.
    dtheta: float = 1e-4
    # Weight beta of the online estimate of d_theta (see belief.HumanBelief).
    # 0 keeps d_theta constant: with velocities rebuilt from noisy positions,
    # a tracked rate follows the noise and inflates the margin. Fig. 3 (noise
    # 0.005) uses 0.9.
    dtheta_tracking: float = 0.0
    # Initial learning gain F(0) = gain0 * I in (15); 0.1 keeps the first
    # updates from over-reacting to the noisy rebuilt velocity.
    gain0: float = 0.1
    # Initial parameter MSEE X_theta(0) = theta_mse0 * I in (40): large, so that
    # SEA starts uncertain ("a newcomer behaves conservatively"); 1.0 against
    # 0.1 and 0.01 is what made SEA's start smooth (26 against ~140 sign changes).
    theta_mse0: float = 1.0
    # Upper bound on trace(F): stops the gain from winding up in directions the
    # data do not excite, which (15) with lambda < 1 would otherwise do.
    gain_max_trace: float = 100.0

    # A human unseen for longer than this (s) is forgotten: its belief restarts
    # from the prior when it is seen again, and until then it adds no row.
    # Without it the open-loop MSEE of a human who walked out of range grows
    # without bound (lambda_SEA ~ 1e4 m^2/s after 30 s) and freezes the robot.
    forget_after: float = 2.0

    # --- sensing ---------------------------------------------------------------
    # Range (m) and half field of view (rad) of the range-bearing sensor.
    sensor_range: float = 20.0
    sensor_half_fov: float = math.pi

    def __post_init__(self) -> None:
        _positive(self, "ts", "a_max", "omega_max", "k_v", "k_theta", "d_min", "k_phi")
        _positive(self, "w_pos", "w_vel", "gain0", "theta_mse0", "gain_max_trace")
        _positive(self, "sensor_range", "forget_after")
        _nonnegative(self, "eta_r", "lambda_ssa", "lambda_o", "dtheta")
        _open_interval(self, "forgetting", 0.0, 1.0)
        if not 0.0 <= _value(self, "dtheta_tracking") < 1.0:
            raise ConfigError(f"dtheta_tracking must be in [0, 1), got {self.dtheta_tracking!r}")
        _open_interval(self, "sensor_half_fov", 0.0, math.pi, upper_closed=True)
        q = np.asarray(self.q, dtype=float)
        if q.shape != (2, 2) or not np.all(np.isfinite(q)):
            raise ConfigError(f"q must be a finite 2x2 matrix, got {self.q!r}")
        if not np.allclose(q, q.T) or np.linalg.eigvalsh(q).min() <= 0.0:
            raise ConfigError(f"q must be symmetric positive definite, got {self.q!r}")
        object.__setattr__(self, "q", tuple(tuple(float(x) for x in row) for row in q))
        _physically_meaningful(self)

    @property
    def Q(self) -> np.ndarray:  # noqa: N802 - the paper's name
        """The QP weight Q (16) as a 2x2 array."""
        return np.array(self.q, dtype=float)

    @property
    def W(self) -> np.ndarray:  # noqa: N802 - the paper's name
        """Human process-noise covariance W (36), 4x4, for x_H = [Hx, Hy, Hx_dot, Hy_dot]."""
        return np.diag([self.w_pos**2, self.w_pos**2, self.w_vel**2, self.w_vel**2])

    @property
    def u_min(self) -> np.ndarray:
        """Lower saturation bound of u = [v_dot, theta_dot]."""
        return -np.array([self.a_max, self.omega_max])

    @property
    def u_max(self) -> np.ndarray:
        """Upper saturation bound of u = [v_dot, theta_dot]."""
        return np.array([self.a_max, self.omega_max])

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> Config:
        """Build a config from a mapping (a parsed TOML table); unknown keys are an error."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ConfigError(f"unknown config key(s) {unknown}; valid keys are {sorted(known)}")
        return cls(**dict(values))

    def to_dict(self) -> dict[str, Any]:
        """The config as plain JSON-friendly values."""
        return dataclasses.asdict(self)


def _physically_meaningful(cfg: Config) -> None:
    """Refuse values that pass their own range but make no sense together."""
    if cfg.d_min <= CONTACT_DISTANCE:
        raise ConfigError(
            f"d_min must be > {CONTACT_DISTANCE} m, the distance at which robot and human "
            f"touch (humans.CONTACT_DISTANCE), got {cfg.d_min!r}: a safe distance inside "
            "the bodies allows collisions"
        )
    if cfg.ts >= cfg.forget_after:
        raise ConfigError(
            f"ts must be < forget_after ({cfg.forget_after!r} s), got {cfg.ts!r}: a human "
            "missed for one sample would be forgotten, and the belief would never learn"
        )


def _value(cfg: Config, name: str) -> float:
    value = getattr(cfg, name)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{name} must be finite, got {value!r}")
    return float(value)


def _positive(cfg: Config, *names: str) -> None:
    for name in names:
        if _value(cfg, name) <= 0.0:
            raise ConfigError(f"{name} must be > 0, got {getattr(cfg, name)!r}")


def _nonnegative(cfg: Config, *names: str) -> None:
    for name in names:
        if _value(cfg, name) < 0.0:
            raise ConfigError(f"{name} must be >= 0, got {getattr(cfg, name)!r}")


def _open_interval(
    cfg: Config, name: str, low: float, high: float, upper_closed: bool = False
) -> None:
    value = _value(cfg, name)
    ok = low < value <= high if upper_closed else low < value < high
    if not ok:
        bracket = "]" if upper_closed else ")"
        raise ConfigError(f"{name} must be in ({low}, {high}{bracket}, got {value!r}")
