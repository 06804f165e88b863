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

#: Robot radius + human radius (m): their bodies touch at this distance.
CONTACT_DISTANCE = 0.6
#: Radius (m) of a human's body: its collision cylinder (models/human/human.xml).
HUMAN_RADIUS = 0.3

#: The algorithms of `control.controller.SafetyController`: the paper's two and no filter.
SAFE_SET_ALGORITHMS = ("sea", "ssa", "none")
#: The comparators of `control.comparators` (as in BIS): potential field, sliding mode,
#: zeroing barrier function, safe sublevel set.
COMPARATOR_ALGORITHMS = ("pf", "sm", "zbf", "sss")
#: Every algorithm `--algo`, `--filter` and `control.make_controller` accept.
ALGORITHMS = SAFE_SET_ALGORITHMS + COMPARATOR_ALGORITHMS
#: Safety indices: the closest-approach index (feasible by design) and the paper's.
INDICES = ("approach", "paper")
#: When the QP runs: every physics step, or once per sensor period T_s.
QP_RATES = ("physics", "control")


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
    # When the safe-set QP (16) is solved: "physics" solves it every physics step
    # with the robot's current state and the latest prediction (the design's
    # default; on the diff drive 25 solves per T_s), "control" once per T_s with
    # u held in between (cheaper; BENCHMARKS.md compares both).
    qp_rate: str = "physics"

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

    # --- which safety index ------------------------------------------------------
    # "approach": the closest-approach index (sea_mujoco.control.approach), whose safe
    # set is non-empty on the certified envelope; "paper": phi = D* - d^2 -
    # k_phi d_dot (Sec. VI-B), empty on nearly every active step (issue 8).
    index: str = "approach"
    # d_min: the paper's 3 m (both indices).
    d_min: float = 3.0

    # --- the closest-approach index (defaults: `sea-mujoco synthesize --robot
    # unicycle`, models/unicycle/safety_index.json) -------------------------------
    # Speed limit |v| <= v_max (m/s), two QP rows; the paper's vehicle has none,
    # so the paper index ignores it. 2 m/s: the baseline's cruise, a brisk walk.
    v_max: float = 2.0
    # l (m): the reference point is l ahead of the base, so the heading rate moves
    # it sideways and the robot keeps authority at rest.
    lookahead: float = 0.1
    # T (s): closest approaches later than T are judged at T.
    horizon: float = 5.0
    # tau_0 (s): closest approaches earlier than tau_0 are judged at tau_0, so the
    # robot's acceleration always enters phi_dot (weight tau_0).
    tau_min: float = 0.5
    # a_b (m/s^2): a second backup manoeuvre, judged where the first (the
    # velocity held over the window) leaves no safe control: keep the velocity
    # for tau_0, then brake at a_b to a stop. Braking always moves the judged
    # path back, so two humans flanking the path, who ask the first for
    # opposite turns, both ask it to brake. 0: the first backup only.
    approach_brake: float = 1.0
    # a_g (m/s^2): the go backups, judged where every other backup leaves no safe
    # control, for a robot whose state begins [x, y, v, theta]: accelerate from now
    # at a_g along the heading, forward and then in reverse, up to v_max, the
    # heading held. At rest with a human abeam (setting off at it), the line held
    # and braking give the robot's throttle no authority across n (the closest
    # approach's direction), while the path driven off sideways to him clears
    # him (issue 8's setting-off family). 0: none.
    approach_go: float = 1.0
    # tau_g (s): the go backups judge closest approaches from max(tau_0, tau_g -
    # |v| / a_g) on (at most T): at rest from tau_g, under way from earlier, and from
    # tau_0 at |v| >= a_g (tau_g - tau_0). Driven off from rest, the path has moved
    # a_g tau^2 / 2 by tau, so judged from tau_0 its throttle's weight in phi_dot is
    # tau_0 (n.e), and its row asked more than a_max of the car at rest beside a
    # walker predicted to set off (a <= -1.05 m/s^2 of +-1, tau_0 = 0.25 s). The
    # approach before the start is the line's and the present distance's (and
    # evasion's). 0: from tau_0.
    approach_go_tau: float = 1.0
    # A robot whose state holds its path's curvature (the bicycle: tan(delta) / L)
    # is judged on the arc it drives with its steering held (turning at most a
    # quarter, then on along the tangent), instead of the straight line of its
    # velocity, so its steering rate bends the judged path (a lever ~ v^2 tau*^2 /
    # 2 L per rad against l v tau* / L on the line). Other robots ignore it.
    approach_arc: bool = False
    # Such a robot judged on the straight line also tries the arc, as a last backup:
    # where the line's rows (its velocity held, then its braking) leave no safe
    # control, the arc's rows (held, then braking) are enforced if they fit. The
    # index is safe while any of its backups is (the union of their safe sets).
    # The car's certificate: 0.941 -> 0.995; other robots ignore it.
    approach_arc_backup: bool = True
    # Where every backup's set is empty too (two humans closing from opposite
    # sides ask for opposite controls), enforce the certified rows of the one index
    # max_j phi_j, the paper's "minimum distance among all agents" (Sec. III-A):
    # only its largest phi must fall, by eta over a period, so each lower phi_j gets
    # the slack (phi_max - phi_j) / T_s. It certifies the same safe set. Off: over
    # 20 seeds the cells under 0.99 go 1 -> 0 (unicycle), 2 -> 1 (diff drive), but
    # on noisy tracks with 6 walkers SEA collides (1 at fault) where it had none:
    # the largest phi, a jerky walker's, rose, and the slack let another walk in.
    approach_joint: bool = False
    # eta (m/s): required decrease rate of phi where phi >= 0.
    approach_eta: float = 0.05
    # Also ask, when the QP allows it, that a shortfall phi > 0 close by the time
    # of closest approach (phi_dot <= -eta - phi / tau*); without it SSA kept
    # phi ~ +0.6 m for 8 s in the paper run (eta alone restores 0.05 m/s).
    approach_resolve: bool = True
    # Where the QP's answer is predicted to end in contact (no safe control, or an
    # active row's backup passing within CONTACT_DISTANCE + l of its human), roll
    # the box's extreme inputs out over the window against the humans walking on
    # and apply the one that keeps them farthest, if it beats the QP's answer held
    # (`control.evasion`; counted in evasive_steps). False: the QP's answer as it is.
    evasion: bool = True
    # Bound (m/s^2) on the human acceleration the rows use (the belief's predicted
    # velocity change is saturated there): the certified envelope's a_h_max.
    # The prediction is mostly noise (~0.5 m/s^2 for a standing human) and the
    # rows weigh it by tau* (up to T): over 5 seeds of every suite cell, 15 cells
    # were under 0.99 feasible with 1.0, 7 with 0.5, 2 with 0 (ignored); against
    # fast walkers (2 humans, 0.8-3 m/s, 60 episodes) 0 dropped it to 4 SSA
    # collisions (1 at fault) from 2 (0 at fault) with 0.5.
    human_accel_max: float = 0.5
    # Time (s) a human's belief must have learnt before the rows use its
    # predicted acceleration (0 before): the first predictions are the prior's,
    # perturbed by the first noisy velocity differences (1-3 m/s^2 seen).
    accel_after: float = 1.0
    # Human speed (m/s) under which the rows scale the predicted acceleration by
    # (|v| / accel_speed)^2, |v| the estimated speed: to 0 at rest, where it is
    # fitted noise (~0.3 m/s^2, weighed by tau*); 0: off. At 0.3, 20 seeds of the
    # unicycle and diff drive cells under 0.99 went 5 -> 2, but on the noisy tracks
    # (400 episodes) SSA 5 (3 at fault) -> 8 (6) and SEA 0 -> 1 (1): a walker who
    # pauses sets off unseen (docs/feasibility_log.md, "A speed gate").
    accel_speed: float = 0.0
    # SSA's constant margin (m), and SEA's bound for other uncertainties (m)
    # added to its 3-sigma margin (27).
    ssa_margin: float = 0.3
    sea_margin_o: float = 0.05

    # --- the paper's index phi = D* - d^2 - k_phi * d_dot (Sec. VI-B) -----------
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
    # Q: weight of (u - u_ref). diag(0.25, 1): changing the heading rate costs 4x
    # changing the acceleration, so the filter yields by speed first (as walkers
    # do). With I, SSA on the approach index swerved ahead of the crossing human
    # in the paper run and did not reach its goal in 300 steps (4 of 4 seeds);
    # with diag(0.25, 1) it did (4 of 4). The paper preset keeps I.
    q: tuple[tuple[float, float], tuple[float, float]] = ((0.25, 0.0), (0.0, 1.0))

    # --- belief: RLS-PAA with MSEE propagation (13-15, 30-41) -------------------
    # Forgetting factor lambda in (15); the paper's 0.98 (Fig. 3).
    forgetting: float = 0.98
    # Forget toward the prior (constant velocity) instead of into nothing
    # (`belief.HumanBelief`, stabilized). A standing human's rebuilt velocity
    # is noise, which (15) fits: its learnt velocity coefficient falls from 1 to
    # 0.16-0.75 and the rows read the noise as a 0.3 m/s^2 acceleration (0.03
    # stabilized). Off: over 400 noisy tracks it took SSA from 5 collision
    # events (3 at fault) to 9 (4) and halved SEA's goals (136 -> 70), though
    # the suite's cells under 0.99 fell from 5 to 3 (docs/feasibility_log.md).
    stabilized_forgetting: bool = False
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

    # --- comparators (sea_mujoco.control.comparators; BIS's defaults where they fit) -----
    # Potential field: eta (m^3/s^2) of U = eta/2 (1/d - 1/d_0)^2. 10 gives a push of
    # 1.5 m/s^2 (> a_max) at d = 1.5 m and 6.7 m/s^2 at 1 m, so the field overrides
    # the baseline's a_max before contact (0.6 m).
    pf_gain: float = 10.0
    # d_0 (m): the field's range; the paper's d_min.
    pf_range: float = 3.0
    # Sliding mode on the paper's index: reaching rate kappa (m^2/s) of s_dot = -kappa,
    # the decrease SSA asks of the same index (eta_r + lambda_ssa = 1 + 6).
    sm_rate: float = 7.0
    # Boundary layer epsilon (m^2): s_dot = -kappa s / epsilon for 0 < s < epsilon, so
    # the law is continuous at the surface s = 0 and does not chatter. 1 m^2 is
    # about 0.17 m of distance at d = 3 m.
    sm_layer: float = 1.0
    # ZBF as in BIS (its defaults): h = d + t d_dot - d_min >= 0 with t (s) = 0.5,
    # h_dot >= -gamma h with gamma (1/s) = 1.
    zbf_horizon: float = 0.5
    zbf_gamma: float = 1.0
    # Safe sublevel set: phi_dot <= -gamma phi (1/s) on the paper's index; 1 as the ZBF's,
    # so the two differ in their index only.
    sss_gamma: float = 1.0

    # --- sensing ---------------------------------------------------------------
    # beta of the human-velocity low-pass (sensing.HumanStateRebuilder); 0 is
    # the raw difference of positions. 0.7: in the paper run SEA on the
    # approach index went below d_min on 3 of 4 seeds with 0 and on none with
    # 0.7 (0.5: SSA on 1 of 4). The paper preset keeps 0.
    velocity_smoothing: float = 0.7
    # Chance per sighting that position noise alone passes for a manoeuvre, which
    # restarts the low-pass from the raw difference (sensing.departure_variance);
    # 0: never (the low-pass alone). Walkers that turn or dash at 2-3 m/s
    # (fast_walkers.py --tracks, 400 episodes): SSA 5 collision events (4 at
    # fault) with 0, 2 (1) with 1e-3.
    manoeuvre_false_alarm: float = 1e-3
    # Range (m) and half field of view (rad) of the range-bearing sensor.
    sensor_range: float = 20.0
    sensor_half_fov: float = math.pi
    # Std (m) of the noise on each human's measured position, for a robot model
    # that declares none (the shipped robots declare 0.01 m; the world warns).
    human_sensor_noise: float = 0.01

    def __post_init__(self) -> None:
        _positive(self, "ts", "a_max", "omega_max", "k_v", "k_theta", "d_min", "k_phi")
        _positive(self, "w_pos", "w_vel", "gain0", "theta_mse0", "gain_max_trace")
        _positive(self, "sensor_range", "forget_after", "v_max", "horizon", "tau_min")
        _positive(self, "pf_gain", "pf_range", "sm_rate", "sm_layer", "zbf_horizon")
        _positive(self, "zbf_gamma", "sss_gamma")
        if self.tau_min > self.horizon:
            raise ConfigError(f"tau_min must be <= horizon, got {self.tau_min} > {self.horizon}")
        for name in (
            "approach_resolve",
            "approach_arc",
            "approach_arc_backup",
            "approach_joint",
            "evasion",
            "stabilized_forgetting",
        ):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name} must be true or false, got {getattr(self, name)!r}")
        _nonnegative(
            self,
            "lookahead",
            "approach_eta",
            "approach_brake",
            "approach_go",
            "approach_go_tau",
            "ssa_margin",
            "sea_margin_o",
            "human_accel_max",
            "accel_after",
            "accel_speed",
            "human_sensor_noise",
        )
        if self.qp_rate not in QP_RATES:
            raise ConfigError(f"qp_rate must be one of {QP_RATES}, got {self.qp_rate!r}")
        if self.index not in INDICES:
            raise ConfigError(f"index must be one of {INDICES}, got {self.index!r}")
        _nonnegative(self, "eta_r", "lambda_ssa", "lambda_o", "dtheta")
        _open_interval(self, "forgetting", 0.0, 1.0)
        if not 0.0 <= _value(self, "manoeuvre_false_alarm") < 1.0:
            raise ConfigError(
                f"manoeuvre_false_alarm must be in [0, 1), got {self.manoeuvre_false_alarm!r}"
            )
        if not 0.0 <= _value(self, "velocity_smoothing") < 1.0:
            raise ConfigError(
                f"velocity_smoothing must be in [0, 1), got {self.velocity_smoothing!r}"
            )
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
    def paper(cls, **changes: Any) -> Config:
        """The paper's set-up: its index (6-9, 45), Q = I, raw velocities, no speed limit,
        the RLS of (15) as written.

        These are the defaults of the first round, under which the paper's
        claims are tested (tests/test_paper.py); `changes` override fields.
        """
        values = dict(
            index="paper",
            q=((1.0, 0.0), (0.0, 1.0)),
            velocity_smoothing=0.0,
            stabilized_forgetting=False,
        )
        return cls(**{**values, **changes})

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> Config:
        """Build a config from a mapping (a parsed TOML table); unknown keys are an error."""
        return cls().updated(values)

    def updated(self, values: Mapping[str, Any]) -> Config:
        """A copy with `values` (field name -> value) applied and re-validated.

        Raises:
            ConfigError: an unknown key (listing the valid ones) or a bad value.
        """
        known = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ConfigError(f"unknown config key(s) {unknown}; valid keys are {sorted(known)}")
        return dataclasses.replace(self, **dict(values))

    def to_dict(self) -> dict[str, Any]:
        """The config as plain JSON-friendly values."""
        return dataclasses.asdict(self)


def _physically_meaningful(cfg: Config) -> None:
    """Refuse values that pass their own range but make no sense together."""
    if cfg.d_min <= CONTACT_DISTANCE:
        raise ConfigError(
            f"d_min must be > {CONTACT_DISTANCE} m, the distance at which robot and human "
            f"touch (config.CONTACT_DISTANCE), got {cfg.d_min!r}: a safe distance inside "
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
