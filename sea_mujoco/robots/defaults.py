"""A robot's default config: the safety-index parameters its synthesis chose.

`sea-mujoco synthesize --robot R --out <R's model folder>/safety_index.json`
certifies the approach index's parameters for robot R and writes them under
"parameters". Those values are R's defaults. `robot_config` builds every config
a robot runs under in three layers, each overriding the one before:

1. the Config defaults: `Config()`, or `Config.paper()` for the index "paper";
2. the "parameters" of `safety_index.json` in the folder of the robot's MJCF
   (the shipped robots' in `models/<robot>/`; a user's beside their model),
   when there is one; any Config field may be named there;
3. the explicit values: a config TOML, an experiment's [config], --set, --d-min.

A Config built by hand (`suite.load(..., task_kwargs={"cfg": cfg})`) is explicit
as a whole and is used as it is; `robot_config(robot, {...})` gives the robot's
defaults with a few values changed.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sea_mujoco.config import Config
from sea_mujoco.errors import ConfigError
from sea_mujoco.robots.base import ResolvedRobot, Robot, resolve_robot

#: The file, in the folder of a robot's MJCF, that holds its synthesised parameters.
SAFETY_INDEX_FILE = "safety_index.json"

RobotLike = str | Path | type[Robot] | ResolvedRobot


def robot_parameters(robot: RobotLike) -> dict[str, Any]:
    """The Config values the robot's `safety_index.json` names ({} without one).

    Raises:
        ConfigError: the file is not JSON, has no "parameters" table, was written
            for another robot (its "robot"), or names an unknown field or a bad
            value; the message names the file and the key.
    """
    description = resolve_robot(robot).description
    path = description.xml.parent / SAFETY_INDEX_FILE
    if not path.is_file():
        return {}
    where = f"safety index file {str(path)!r}"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{where}: cannot be read as JSON: {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get("parameters"), dict):
        got = data.get("parameters") if isinstance(data, dict) else data
        raise ConfigError(
            f"{where}: key 'parameters' must be a table of Config fields, got {got!r}"
        )
    written_for = data.get("robot")
    if written_for is not None and Path(str(written_for)).stem not in (
        description.name,
        description.xml.stem,
    ):
        raise ConfigError(
            f"{where}: key 'robot' is {written_for!r}, but the file sits beside the model of "
            f"robot {description.name!r} ({description.xml.name}); synthesize that robot's "
            "index there, or move the file"
        )
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in data["parameters"].items()}
    try:
        Config().updated(values)  # names an unknown field or a bad value
    except ConfigError as exc:
        raise ConfigError(f"{where}: key 'parameters': {exc}") from None
    return values


def robot_config(
    robot: RobotLike | None, changes: Mapping[str, Any] | None = None, index: str | None = None
) -> Config:
    """The config `robot` runs under: the defaults of `index` ("paper": `Config.paper()`,
    else `Config()`), then the robot's `safety_index.json` parameters (none for robot
    None), then `changes`.

    Raises:
        ConfigError: a broken `safety_index.json` (naming the file and key), or an
            unknown key or bad value in `changes`.
    """
    base = Config.paper() if index == "paper" else Config()
    own = {} if robot is None else robot_parameters(robot)
    return base.updated(own).updated(dict(changes or {}))
