"""How a robot's servos realise the controller's inputs: step responses in its world.

The controller plans with the class model x_dot = f(x) + g(x) u, u held over each
control period; the robot's MJCF (its servos, wheels and contacts) decides what
happens. `input_responses` drives the robot from rest in its own MuJoCo world (one
human, far away), holding one input at a fraction of its bound, each sign in turn
and the others at 0. It compares the state entry that input moves (the largest
entry of g's column at rest: v for an acceleration, theta for a yaw rate, delta for
a steering rate), its change from rest averaged over the periods' ends (a rocking
chassis' velocimeter is noisy at any one instant), with the model's own rollout
(Euler at T_s, the same inputs, each period's held inside the robot's limit rows).
A ratio realised / modelled of 1 means the servos realise the model; outside
`RESPONSE_BAND` the filter's rows describe another robot. Measured: menagerie's
Clearpath Jackal (four skid-steered wheels on kv 1 velocity servos) realises 3% of
a 1 rad/s yaw rate held for 1 s on the kinematic wheel differential (86% through the
turn map its adapter identifies, `robots.base.identify_turn`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sea_mujoco.errors import ConfigError
from sea_mujoco.world.scene import World

#: Ratios realised / modelled outside this band are flagged (`InputResponse.flagged`).
RESPONSE_BAND = (0.5, 1.5)
_FAR = np.array([[1.0e3, 1.0e3, 0.0, 0.0]])  # the one human, out of sensor range


class InputResponse(NamedTuple):
    """One step response: input `input` held at `asked` from rest for `duration` s."""

    input: int  # index into u
    asked: float  # the input held (its units: m/s^2, rad/s, ...)
    entry: int  # index into x of the state entry compared
    duration: float  # s
    modelled: float  # mean change of x[entry] from rest over the model's periods (its units)
    realised: float  # the same in MuJoCo

    @property
    def ratio(self) -> float:
        """realised / modelled (NaN when the model moves nothing)."""
        return self.realised / self.modelled if self.modelled != 0.0 else float("nan")

    @property
    def flagged(self) -> bool:
        """Whether the ratio lies outside RESPONSE_BAND (or is NaN)."""
        lo, hi = RESPONSE_BAND
        return not lo <= self.ratio <= hi


def input_responses(
    world: World, fraction: float = 0.5, duration: float = 1.0
) -> list[InputResponse]:
    """Step responses of every input of `world.robot`, each sign, from rest at the origin.

    Args:
        world: the robot's world (`World`); it is reset for each response.
        fraction: the input held, as a fraction of its bound (u_max, or -u_min).
        duration: seconds each input is held.
    Returns:
        2 n_u responses, input by input, + then -.
    Raises:
        ConfigError: fraction outside (0, 1] or duration <= 0.
    """
    if not 0.0 < fraction <= 1.0:
        raise ConfigError(f"fraction must be in (0, 1], got {fraction!r}")
    if not duration > 0.0:
        raise ConfigError(f"duration must be > 0 s, got {duration!r}")
    robot, ts = world.robot, world.ts
    steps = max(1, round(duration / ts))
    start = np.array([0.0, 0.0, 0.0])
    world.reset(start, _FAR)
    x0 = world.robot_state()
    g0 = np.asarray(robot.g(x0), dtype=float)
    out = []
    for i in range(robot.n_u):
        entry = int(np.argmax(np.abs(g0[:, i])))
        for bound in (robot.u_max[i], robot.u_min[i]):
            u = np.zeros(robot.n_u)
            u[i] = fraction * bound
            world.reset(start, _FAR)
            x_model = world.robot_state()
            modelled = realised = 0.0
            for _ in range(steps):
                lo, hi = robot.limit_box(x_model, ts)
                held = np.clip(u, lo[0], hi[0])
                x_model = x_model + ts * (robot.f(x_model) + robot.g(x_model) @ held)
                world.step(held, _FAR)
                modelled += (x_model[entry] - x0[entry]) / steps
                realised += (world.robot_state()[entry] - x0[entry]) / steps
            out.append(InputResponse(i, float(u[i]), entry, steps * ts, modelled, realised))
    world.reset(start, _FAR)
    return out
