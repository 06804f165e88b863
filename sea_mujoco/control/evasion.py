"""The evasive manoeuvre: what the filter does where its QP's answer runs into a human.

The rows of the safe set are first order: they say which way phi_dot points now.
Three cases leave that answer on a collision course (issue 8, `scripts/fast_walkers.py`,
walkers at 2-3 m/s cutting in on a robot at its top speed):
- no safe control exists, and the least-violation answer (`qp`) breaks the rows
  least *now*: it kept the robot at top speed into the walker, where a hard turn
  would have passed clear;
- a safe control exists, but the backup passes through the human (d_c ~ 0), where
  the direction of closest approach n flips side with each small turn: the rows
  asked for a full turn left, then right, then left, and the robot went straight on;
- the closest approach comes before tau_0, where the rows do not look: a walker
  closing at 3.6 m/s passed 0.62 m from the robot 0.25 s ahead while the rows saw
  1.09 m at tau_0 (`approach.nearest_pass` judges it from now on).

This module judges whole manoeuvres instead: each corner, edge midpoint and the
centre of the input box (every input at its bound or 0; 3^m of them), and the QP's
own answer, each held over the window, rolled out through the robot's own f and g
(clipped to its state-dependent box, `Robot.limit_box`, each period) against every
human walking on at its estimated velocity. The controller applies the one whose
reference point keeps the largest least distance to every human, where the QP's
answer is predicted to come within contact (`SafetyController._evade`), met with
the robot's own rows at the present state (no speed past v_max). Only its first
period is applied; the next step judges again, keeping the manoeuvre of the step
before while it is still predicted to stay clear of contact and no closer than the
QP's answer. Only a step with a human's row active evades: the speed rows alone
can leave the QP infeasible too.

May import: numpy. Pure functions.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from typing import Protocol

import numpy as np


class _Rollable(Protocol):
    def f(self, x: np.ndarray) -> np.ndarray: ...

    def g(self, x: np.ndarray) -> np.ndarray: ...

    def reference(self, x: np.ndarray, lookahead: float) -> tuple[np.ndarray, ...]: ...


def manoeuvres(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(3^m, m): every input at its lower bound, at 0 (clipped into the box) or at its
    upper bound, in every combination."""
    levels = [(a, min(max(0.0, a), b), b) for a, b in zip(lo, hi, strict=True)]
    return np.array(list(itertools.product(*levels)), dtype=float)


def limited(robot: _Rollable, X: np.ndarray, U: np.ndarray, dt: float) -> np.ndarray:  # noqa: N803
    """U (N, m) met with the robot's own rows at the states X (N, n): clipped into its
    state-dependent box `limit_box(X, dt)` (a `Robot`: no speed past v_max), or U as
    it is for a robot without one."""
    box = getattr(robot, "limit_box", None)
    if box is None:
        return U
    lo, hi = box(X, dt)
    return np.minimum(np.maximum(U, lo), hi)


def clearance(
    robot: _Rollable,
    x_r: np.ndarray,
    U: np.ndarray,  # noqa: N803
    humans: np.ndarray,
    horizon: float,
    dt: float,
    lookahead: float,
) -> np.ndarray:
    """The least predicted distance (m) of each manoeuvre over (0, horizon].

    Args:
        robot: vectorised f(x) (N, n), g(x) ((n, m) or (N, n, m)) and
            reference(x, l) (its first output p_ref (N, 2)); where it has
            `limit_box(x, dt)` (a `Robot`), each period's input is clipped into it.
        x_r: (n,) the robot's state now.
        U: (C, m) the manoeuvres, each held over the window.
        humans: (K, 4) human states [x, y, vx, vy] now (world frame), walking on
            at their velocity; K may be 0 (then every clearance is inf).
        horizon, dt: the window and its step (s); lookahead: l of the reference point (m).
    Returns:
        (C,) min over the steps t = dt, 2 dt, ..., horizon and the humans of
        |p_ref(t) - p_H(t)|, m. The robot integrates by the midpoint rule.
    """
    if humans.shape[0] == 0:
        return np.full(U.shape[0], np.inf)
    x = np.asarray(x_r, dtype=float)[None]
    return clearances(robot, x, U, humans[None], horizon, dt, lookahead)[0].min(axis=-1)


def clearances(
    robot: _Rollable,
    X: np.ndarray,  # noqa: N803
    U: np.ndarray,  # noqa: N803
    humans: np.ndarray,
    horizon: float,
    dt: float,
    lookahead: float,
) -> np.ndarray:
    """`clearance` of B robot states at once, per human: (B, C, K) m.

    X is (B, n); humans (B, K, 4), K >= 1, each state's own; U is (C, m), each
    manoeuvre held over the window, or (C, S, m), S inputs held in turn for equal
    parts of it. Entry [b, c, j] is the least distance of the reference point of
    state b under manoeuvre c to human j over t = dt, ..., horizon.
    """
    U = np.asarray(U, dtype=float)  # noqa: N806
    if U.ndim == 2:
        U = U[:, None, :]  # noqa: N806
    B, C = X.shape[0], U.shape[0]  # noqa: N806
    X = np.repeat(np.asarray(X, dtype=float), C, axis=0)  # noqa: N806  (B C, n)
    best = np.full((B, C, humans.shape[1]), np.inf)
    steps = int(round(horizon / dt))
    for i, p in enumerate(rolled_out(robot, X, np.tile(U, (B, 1, 1)), steps, dt, lookahead), 1):
        h = humans[:, None, :, :2] + humans[:, None, :, 2:] * (i * dt)  # (B, 1, K, 2)
        np.minimum(best, np.linalg.norm(p.reshape(B, C, 1, 2) - h, axis=-1), out=best)
    return best


def rolled_out(
    robot: _Rollable,
    X: np.ndarray,  # noqa: N803
    U: np.ndarray,  # noqa: N803
    steps: int,
    dt: float,
    lookahead: float,
) -> Iterator[np.ndarray]:
    """The reference points p_ref (N, 2) of N robot states X (N, n) after each of
    `steps` periods of dt (s), state i under the inputs U[i] (N, S, m): S inputs held
    in turn for equal parts of the steps. Each period's input is met with the robot's
    own rows (`limited`); the state integrates by the midpoint rule."""
    S = U.shape[1]  # noqa: N806

    def rate(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        g = np.asarray(robot.g(x), dtype=float)
        gu = u @ g.T if g.ndim == 2 else np.einsum("cnm,cm->cn", g, u)
        return robot.f(x) + gu

    for i in range(1, steps + 1):
        u = limited(robot, X, U[:, min(S - 1, (i - 1) * S // steps)], dt)
        X = X + dt * rate(X + 0.5 * dt * rate(X, u), u)  # noqa: N806
        yield robot.reference(X, lookahead)[0]


__all__ = ["clearance", "clearances", "limited", "manoeuvres", "rolled_out"]
