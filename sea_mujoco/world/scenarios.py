"""Human-robot scenarios, independent of the robot: starts, goals and human motions.

Each factory takes a random source (`numpy.random.RandomState`, as dm_control
tasks hold, or a `Generator`) and returns a `Scenario`. The number of humans
of a scenario is fixed (`N_HUMANS`) so that observation shapes are fixed.
Units: m, s, rad; world frame.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from sea_mujoco.errors import ConfigError
from sea_mujoco.world.humans import (
    HumanMotion,
    OrcaCrowd,
    ReactiveHuman,
    WaypointHuman,
    paper_human,
)

#: Models of the reactive walkers of `crowd` and `random`: the social-force walker
#: (`humans.ReactiveHuman`) or ORCA (`humans.OrcaCrowd`, as CrowdNav's humans).
REACTIVE_MODELS = ("social_force", "orca")


@dataclasses.dataclass
class Scenario:
    """One episode's set-up."""

    start: np.ndarray  # robot pose [x, y, theta]
    goal: np.ndarray  # robot goal [x, y]
    humans: list[HumanMotion]
    # (K, 2) goals the robot is told (the paper's footnote 2 assumes them known),
    # or None: unknown, the controller's goal inputs are zero.
    human_goals: np.ndarray | None
    time_limit: float  # s


#: Smallest distance (m) of a human's start from the robot's in the random task: the
#: safety index's guarantee needs a start in the safe set (d >= d_min = 3 m, plus
#: margin). Without it seed 42 started a human 1.06 m from the robot.
START_CLEARANCE = 4.0


def _jitter(random, scale: float, size: int = 2) -> np.ndarray:
    return random.uniform(-scale, scale, size)


def crossing(random) -> Scenario:
    """The paper's Sec. VI-C: robot (-5, -5) -> (0, 5); a human (0, -3) -> (-5, 5), overshooting."""
    start = np.array([-5.0, -5.0, np.pi / 2]) + np.r_[_jitter(random, 0.3), _jitter(random, 0.2, 1)]
    h_start = np.array([0.0, -3.0]) + _jitter(random, 0.3)
    h_goal = np.array([-5.0, 5.0]) + _jitter(random, 0.3)
    human = WaypointHuman(
        [h_start, h_goal],
        [random.uniform(12.0, 16.0)],
        start_time=random.uniform(0.0, 1.0),
        overshoot=random.uniform(0.3, 0.8),
    )
    return Scenario(start, np.array([0.0, 5.0]), [human], h_goal[None], 30.0)


def head_on(random) -> Scenario:
    """Robot and human walk toward each other along the same line."""
    y = random.uniform(-0.3, 0.3)
    start = np.array([-6.0, y, 0.0])
    h_start = np.array([6.0, y + random.uniform(-0.3, 0.3)])
    h_goal = np.array([-7.0, y + random.uniform(-0.3, 0.3)])
    human = WaypointHuman([h_start, h_goal], [random.uniform(11.0, 15.0)])
    return Scenario(start, np.array([7.0, y]), [human], h_goal[None], 30.0)


def overtaking(random) -> Scenario:
    """A corridor along x: a slower human walks ahead of the robot, the same way."""
    start = np.array([-7.0, random.uniform(-0.2, 0.2), 0.0])
    h_start = np.array([-2.5 + random.uniform(-0.5, 0.5), random.uniform(-0.3, 0.3)])
    h_goal = np.array([12.0, h_start[1]])
    human = WaypointHuman([h_start, h_goal], [random.uniform(30.0, 40.0)])
    return Scenario(start, np.array([9.0, 0.0]), [human], h_goal[None], 40.0)


def _reactive(model: str, starts, goals, speeds) -> list[HumanMotion]:
    """Reactive walkers of `model` (REACTIVE_MODELS) from starts to goals."""
    if model == "social_force":
        return [ReactiveHuman(a, b, speed=v) for a, b, v in zip(starts, goals, speeds, strict=True)]
    if model == "orca":
        crowd = OrcaCrowd(starts, goals, speeds)
        return [crowd.human(j) for j in range(len(starts))]
    raise ConfigError(f"reactive model must be one of {REACTIVE_MODELS}, got {model!r}")


def crowd(random, n_humans: int = 6, model: str = "social_force") -> Scenario:
    """Reactive humans crossing the area between the robot and its goal."""
    start = np.array([-7.0, -7.0, np.pi / 4]) + np.r_[_jitter(random, 0.3), 0.0]
    starts, goals, speeds = [], [], []
    for _ in range(n_humans):
        angle = random.uniform(0, 2 * np.pi)
        h_start = 5.5 * np.array([np.cos(angle), np.sin(angle)]) + _jitter(random, 1.0)
        h_goal = -h_start + _jitter(random, 1.5)
        speeds.append(random.uniform(0.6, 1.2))
        starts.append(h_start)
        goals.append(h_goal)
    humans = _reactive(model, starts, goals, speeds)
    return Scenario(start, np.array([7.0, 7.0]), humans, np.array(goals), 40.0)


def random_scenario(random, n_humans: int = 3, model: str = "social_force") -> Scenario:
    """Start, goal and humans (scripted or reactive) all drawn from the seed."""
    a = random.uniform(0, 2 * np.pi)
    start_xy = 7.0 * np.array([np.cos(a), np.sin(a)])
    goal = -start_xy + _jitter(random, 2.0)
    heading = np.arctan2(*(goal - start_xy)[::-1]) + random.uniform(-0.5, 0.5)
    humans: list[HumanMotion | None] = []
    goals, reactive = [], []
    for j in range(n_humans):
        h_start, h_goal = random.uniform(-6, 6, 2), random.uniform(-6, 6, 2)
        while np.linalg.norm(h_start - start_xy) < START_CLEARANCE:  # start in the safe set
            h_start = random.uniform(-6, 6, 2)
        if random.uniform() < 0.5:
            humans.append(WaypointHuman([h_start, h_goal], [random.uniform(8.0, 20.0)]))
        else:
            humans.append(None)
            reactive.append((j, h_start, h_goal, random.uniform(0.5, 1.2)))
        goals.append(h_goal)
    if reactive:
        index, starts, ends, speeds = zip(*reactive, strict=True)
        for j, h in zip(index, _reactive(model, starts, ends, speeds), strict=True):
            humans[j] = h
    return Scenario(np.r_[start_xy, heading], goal, humans, np.array(goals), 40.0)


def paper(random=None) -> Scenario:
    """The paper's run exactly (Sec. VI-C): robot (-5, -5) heading north -> (0, 5); its
    human (0, -3) -> (-5, 5) with the overshoot, goal known; 300 steps of 0.1 s. Not
    drawn from the seed (only the sensor noise is)."""
    return Scenario(
        np.array([-5.0, -5.0, np.pi / 2]),
        np.array([0.0, 5.0]),
        [paper_human()],
        np.array([[-5.0, 5.0]]),
        30.0,
    )


SCENARIOS: dict[str, Callable[..., Scenario]] = {
    "crossing": crossing,
    "head_on": head_on,
    "overtaking": overtaking,
    "crowd": crowd,
    "random": random_scenario,
}

#: Humans per scenario (fixed, so observation shapes are fixed).
N_HUMANS = {"crossing": 1, "head_on": 1, "overtaking": 1, "crowd": 6, "random": 3}
#: Scenarios whose number of humans (`n_humans`) and reactive model (`model`) can be chosen.
SIZED = ("crowd", "random")
#: Every scenario an experiment can name: the suite's and the paper's fixed run.
ALL_SCENARIOS: dict[str, Callable[..., Scenario]] = {**SCENARIOS, "paper": paper}
