"""A robot from an MJCF path, outside the package: loading, entry points, broken models."""

import shutil
from pathlib import Path

import numpy as np
import pytest

from sea_mujoco import suite
from sea_mujoco.config import Config
from sea_mujoco.errors import ModelError
from sea_mujoco.experiments.filter import SafetyFilter, goal_policy
from sea_mujoco.robots.base import Holonomic, resolve_robot
from sea_mujoco.world.scene import World

FIXTURE = Path(__file__).parent / "fixtures" / "omni_bot"
HUMAN = np.array([[5.0, 0.0, 0.0, 0.0]])


@pytest.fixture
def bot(tmp_path):
    """A copy of the fixture robot in a folder of its own (relative assets travel with it)."""
    folder = tmp_path / "omni_bot"
    shutil.copytree(FIXTURE, folder)
    return folder / "omni_bot.xml"


def test_a_robot_outside_the_package_loads_from_its_path(bot):
    w = World(str(bot), 1, Config())
    assert isinstance(w.robot, Holonomic) and w.robot.description.root == "chassis"
    assert w.decimation == 10  # 0.1 s control period / the model's own 0.01 s
    assert w.robot.v_max == 1.5  # its own limit, not the config's 2.0
    assert w.model.camera("chase").id >= 0  # added: the model has none
    assert w.model.sensor_noise[w.model.sensor("human0_rel").id] == pytest.approx(0.01)
    # its collision geom is on contype bit 0 (menagerie), and still touches humans
    w.reset(np.array([0.0, 0.0, 0.0]), np.array([[0.5, 0.0, 0.0, 0.0]]))
    w.step(np.zeros(3), np.array([[0.5, 0.0, 0.0, 0.0]]))
    assert w.in_contact().all()


def test_suite_load_takes_a_path_and_sea_runs_the_crossing(bot):
    env = SafetyFilter(suite.load(str(bot), "crossing", task_kwargs={"random": 3}), "sea")
    ts = env.reset()
    for _ in range(30):
        ts = env.step(goal_policy(ts.observation, env.cfg, env.task.robot))
    assert env.action_spec().shape == (3,)
    assert ts.observation["robot_state"].shape == (5,)
    assert np.linalg.norm(ts.observation["robot_state"][2:4]) > 0.1  # it drives
    assert ts.observation["collision"][0] == 0.0


def test_entry_points_register_robots(monkeypatch, bot, tmp_path):
    """A third-party distribution's entry points (a path and a class), found by
    importlib.metadata on sys.path like an installed package's."""
    pkg = tmp_path / "site"
    (pkg / "ext_robots").mkdir(parents=True)
    (pkg / "ext_robots" / "__init__.py").write_text(f"MJCF = {str(bot)!r}\n")
    info = pkg / "ext_robots-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ext-robots\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[sea_mujoco.robots]\next_omni = ext_robots:MJCF\n"
        "ext_class = sea_mujoco.robots.base:Holonomic\n"
    )
    monkeypatch.syspath_prepend(str(pkg))
    found = resolve_robot("ext_omni")
    assert found.cls is Holonomic and found.description.xml == bot.resolve()
    assert found.description.name == "ext_omni"
    assert resolve_robot("ext_class").cls is Holonomic
    assert isinstance(World("ext_omni", 1, Config()).robot, Holonomic)
    assert resolve_robot("sea_mujoco.robots.base:Holonomic").cls is Holonomic
    with pytest.raises(ValueError, match=r"unknown robot 'nope'.*ext_class.*ext_omni"):
        resolve_robot("nope")


def test_the_model_declaring_no_noise_warns_and_takes_the_configs(bot):
    toml = bot.with_suffix(".toml")
    toml.write_text(toml.read_text().replace("sensor_noise = 0.01\n", ""))
    with pytest.warns(UserWarning, match="declares no human sensor noise"):
        w = World(str(bot), 1, Config(human_sensor_noise=0.02))
    assert w.model.sensor_noise[w.model.sensor("human0_rel").id] == pytest.approx(0.02)


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("toml", 'kind = "holonomic"', 'kind = "holonomic"\nroot = "base"'), "root body 'base'"),
        (("xml", 'file="hull.obj"', 'file="gone.obj"'), "gone.obj"),
        (("toml", 'yaw = "spin"', 'yaw = "twist"'), "no actuator named 'twist'"),
        (("xml", 'timestep="0.01"', 'timestep="0.5"'), r"decimation < 1"),
        (("toml", 'kind = "holonomic"\n', ""), "cannot tell the kind"),
        (("toml", "[limits]", "[limits]\ntop_speed = 2"), "unknown limit 'top_speed'"),
        (("xml", 'contype="1" conaffinity="1"', 'contype="0" conaffinity="0"'), "no collision"),
        (("xml", '<geom name="hull_visual"', "<geom typo='1' name=\"hull_visual\""), "line 15"),
    ],
)
def test_each_broken_model_is_a_model_error_naming_the_problem(bot, change, message):
    which, old, new = change
    _edit(bot if which == "xml" else bot.with_suffix(".toml"), old, new)
    with pytest.raises(ModelError, match=message):
        World(str(bot), 1, Config())


def test_the_readme_steps_with_a_robot_not_in_models(bot, tmp_path, capsys):
    """`Bring your own robot`: run, then a video with its added chase camera, by path."""
    from sea_mujoco.cli import main

    out = tmp_path / "run"
    assert main(["run", "--robot", str(bot), "--scenario", "crossing", "--out", str(out)]) == 0
    assert (out / "metrics_sea.json").is_file()
    video = tmp_path / "bot.mp4"
    args = ["video", "--robot", str(bot), "--scenario", "crossing", "--camera", "chase"]
    args += ["--width", "160", "--height", "120", "--duration", "0.5", "--out", str(video)]
    assert main(args) == 0
    assert video.stat().st_size > 1000


def _on_position_servos(bot: Path) -> Path:
    """Menagerie's TidyBot pattern: world-frame slides on stiff position servos, named
    x, y, yaw in the description."""
    _edit(
        bot,
        '<velocity name="move_x" joint="x" kv="3000"/>',
        '<position name="move_x" joint="x" kp="1000000" kv="50000"/>',
    )
    _edit(
        bot,
        '<velocity name="move_y" joint="y" kv="3000"/>',
        '<position name="move_y" joint="y" kp="1000000" kv="50000"/>',
    )
    _edit(
        bot,
        '<velocity name="spin" joint="heading" kv="300"/>',
        '<position name="spin" joint="heading" kp="50000" kv="1000"/>',
    )
    toml = bot.with_suffix(".toml")
    toml.write_text(
        toml.read_text().replace('vx = "move_x"\nvy = "move_y"', 'x = "move_x"\ny = "move_y"')
    )
    return bot


def test_a_base_on_position_servos_runs_unedited(bot):
    """The targets move one period on per control step (`Holonomic.apply`)."""
    w = World(str(_on_position_servos(bot)), 1, Config())
    assert w.robot.position_servos
    w.reset(np.array([-5.0, -5.0, 0.0]), HUMAN)
    rates = []
    for _ in range(10):
        x0 = w.robot_state()
        w.step(np.array([1.0, -0.5, 0.4]), HUMAN)
        x1 = w.robot_state()
        rates.append([*(x1[2:4] - x0[2:4]) / w.ts, (x1[4] - x0[4]) / w.ts])
    # the mean velocity over a period lags half a period: 0.87 of the acceleration
    np.testing.assert_allclose(np.median(rates, axis=0), [1.0, -0.5, 0.4], rtol=0.15)
    assert np.all(np.abs(w.data.ctrl[:2] - w.data.qpos[:2]) < 0.2)  # targets stay close


def test_a_base_on_position_servos_drives_on_the_physics_rate_loop(bot):
    """The suite's loop reads the state every physics step (the QP at each one): the
    velocity is still the mean over the last period, so the base drives as its
    velocity-servo twin (head_on seed 0: at the goal in 26.8 s, 4.36 m clear; when
    the velocity came from the last two reads it crept 1.4 m and was walked into)."""
    from sea_mujoco.experiments.filter import run_filtered_episode

    r = run_filtered_episode(str(_on_position_servos(bot)), "head_on", "sea", "goal", 0)
    assert r["collision_events"] == 0 and r["reached_goal"] and r["min_distance"] > 3.0
    assert r["feasible_fraction"] >= 0.99 and r["path_length"] > 14.0
