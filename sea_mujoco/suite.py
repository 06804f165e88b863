"""A dm_control-style suite: `load(domain_name, task_name)`, domain = robot, task = scenario.

A domain is a shipped robot, or any robot `robots.base.resolve_robot` finds: a path
to an MJCF, `module:Class`, or an entry point of the group `sea_mujoco.robots`.
"""

from __future__ import annotations

from sea_mujoco.errors import ConfigError
from sea_mujoco.tasks import car, diff_drive, holonomic, unicycle
from sea_mujoco.world.scenarios import SCENARIOS

_DOMAINS = {"unicycle": unicycle, "diff_drive": diff_drive, "holonomic": holonomic, "car": car}

#: Every (domain, task) pair.
ALL_TASKS = tuple((d, t) for d, module in _DOMAINS.items() for t in module.SUITE)
#: Pairs tagged "benchmarking".
BENCHMARKING = tuple(
    (d, t) for d, module in _DOMAINS.items() for t in module.SUITE.tagged("benchmarking")
)
#: Tasks per domain.
TASKS_BY_DOMAIN = {d: tuple(module.SUITE) for d, module in _DOMAINS.items()}
#: The tasks every domain has, a robot loaded by path too: one per scenario.
TASKS = tuple(SCENARIOS)


def load(
    domain_name: str,
    task_name: str,
    task_kwargs: dict | None = None,
    environment_kwargs: dict | None = None,
    visualize_reward: bool = False,
):
    """A `control.Environment` for (domain_name, task_name).

    task_kwargs go to the task factory (`random=` seeds it, `time_limit=`,
    `cfg=` a `sea_mujoco.Config`); environment_kwargs to `control.Environment`.
    `visualize_reward` is accepted for dm_control compatibility; it has no effect.

    Raises:
        ValueError: an unknown domain or task, listing the valid ones.
        ModelError: the domain is a broken robot model.
    """
    if domain_name in _DOMAINS:
        suite = _DOMAINS[domain_name].SUITE
    else:
        from sea_mujoco.robots.base import resolve_robot
        from sea_mujoco.tasks.hri import make_suite

        try:
            robot = resolve_robot(domain_name)
        except ConfigError:
            raise ValueError(
                f"unknown domain {domain_name!r}; valid domains are {sorted(_DOMAINS)}, "
                "a path to a robot's MJCF (.xml) or module:Class"
            ) from None
        suite = make_suite(robot)
    if task_name not in suite:
        raise ValueError(
            f"unknown task {task_name!r} for domain {domain_name!r}; "
            f"valid tasks are {sorted(suite)}"
        )
    kwargs = dict(task_kwargs or {})
    if environment_kwargs is not None:
        kwargs["environment_kwargs"] = environment_kwargs
    env = suite[task_name](**kwargs)
    env.task.visualize_reward = visualize_reward
    return env
