"""A robot's synthesised safety-index parameters are its defaults (`robots.defaults`).

Precedence: explicit values (a config TOML, [config], --set) > the robot's
safety_index.json > the Config defaults.
"""

import json
import shutil
from pathlib import Path

import pytest

from sea_mujoco import suite
from sea_mujoco.cli import build_parser, experiment_from_args, load_config
from sea_mujoco.config import Config
from sea_mujoco.errors import ConfigError
from sea_mujoco.experiments.experiment import Experiment
from sea_mujoco.experiments.sweep import Sweep, plan
from sea_mujoco.robots.base import MODELS_DIR
from sea_mujoco.robots.defaults import SAFETY_INDEX_FILE, robot_config, robot_parameters

FIXTURE = Path(__file__).parent / "fixtures" / "omni_bot"


def _shipped(robot: str) -> dict:
    return json.loads((MODELS_DIR / robot / SAFETY_INDEX_FILE).read_text())["parameters"]


def test_the_car_runs_under_its_own_parameters_not_configs():
    chosen = _shipped("car")
    defaults = Config()
    assert any(getattr(defaults, k) != v for k, v in chosen.items())  # the test means something
    for cfg in (
        robot_config("car"),
        suite.load("car", "crossing", task_kwargs={"random": 0}).task.cfg,
        Experiment(robot="car").cfg(),
        load_config(None, robot="car"),
        plan(Sweep(("car",), ("crossing",), ("sea",), (0,)))[0].cfg,
    ):
        assert {k: getattr(cfg, k) for k in chosen} == chosen
    assert robot_config("holonomic").horizon == _shipped("holonomic")["horizon"]


def test_an_explicit_value_wins_over_the_robots():
    assert robot_config("car", {"lookahead": 0.15}).lookahead == 0.15
    assert robot_config("car", {"lookahead": 0.15}).horizon == _shipped("car")["horizon"]
    args = build_parser().parse_args(["run", "--robot", "car", "--set", "tau_min=0.75"])
    cfg = experiment_from_args(args).cfg()
    assert cfg.tau_min == 0.75 and cfg.lookahead == _shipped("car")["lookahead"]
    # a whole Config given by hand is explicit as it is
    env = suite.load("car", "crossing", task_kwargs={"random": 0, "cfg": Config()})
    assert env.task.cfg == Config()
    # the paper preset keeps its own fields, and takes the robot's parameters
    paper = robot_config("car", index="paper")
    assert paper.index == "paper" and paper.lookahead == _shipped("car")["lookahead"]


@pytest.fixture
def bot(tmp_path):
    folder = tmp_path / "omni_bot"
    shutil.copytree(FIXTURE, folder)
    return folder / "omni_bot.xml"


def _write(bot: Path, value) -> Path:
    path = bot.parent / SAFETY_INDEX_FILE
    path.write_text(value if isinstance(value, str) else json.dumps(value))
    return path


def test_a_users_model_takes_the_file_beside_it(bot):
    assert robot_parameters(bot) == {}
    assert robot_config(bot) == Config()
    _write(bot, {"robot": str(bot), "parameters": {"horizon": 4.0, "approach_resolve": False}})
    cfg = suite.load(str(bot), "crossing", task_kwargs={"random": 0}).task.cfg
    assert cfg.horizon == 4.0 and cfg.approach_resolve is False


@pytest.mark.parametrize(
    "content, message",
    [
        ("{not json", "cannot be read as JSON"),
        ({"robot": "omni_bot"}, "key 'parameters' must be a table"),
        ({"parameters": [0.1]}, "key 'parameters' must be a table"),
        ({"robot": "car", "parameters": {}}, "key 'robot' is 'car'"),
        ({"parameters": {"look_ahead": 0.2}}, "unknown config key(s) ['look_ahead']"),
        ({"parameters": {"horizon": -1.0}}, "horizon must be > 0, got -1.0"),
    ],
)
def test_a_broken_safety_index_file_is_a_config_error_naming_file_and_key(bot, content, message):
    path = _write(bot, content)
    with pytest.raises(ConfigError) as exc:
        robot_config(bot)
    assert str(path) in str(exc.value) and message in str(exc.value)
