"""Step responses of a robot's inputs in its world (`world.drive`, `sea-mujoco robot`)."""

import json

import numpy as np
import pytest
from checks import skid_bot_copy

from sea_mujoco.cli import main
from sea_mujoco.config import Config
from sea_mujoco.errors import ConfigError
from sea_mujoco.world.drive import input_responses
from sea_mujoco.world.scene import World

FAR = np.array([[1.0e3, 1.0e3, 0.0, 0.0]])


def test_the_unicycle_realises_its_model():
    """Held 1 s at half its bound from rest, the model's mean change is closed form:
    v = 0.05 k m/s (v_dot 0.5) and theta = 0.1 k rad (1 rad/s) over k = 1..10, means
    0.275 and 0.55; the unicycle's servos realise 0.96 and 1.00 of them (measured)."""
    world = World("unicycle", 1, Config())
    rs = input_responses(world)
    assert [(r.input, r.entry) for r in rs] == [(0, 2), (0, 2), (1, 3), (1, 3)]
    assert [r.asked for r in rs] == pytest.approx([0.5, -0.5, 1.0, -1.0])
    assert [r.modelled for r in rs] == pytest.approx([0.275, -0.275, 0.55, -0.55])
    for r in rs:
        assert 0.9 < r.ratio < 1.1 and not r.flagged


def test_a_skid_steered_base_that_cannot_scrub_is_flagged(tmp_path):
    """Driven by the kinematic differential, the skid-steered fixture (four wheels, kv 5
    servos) drives straight but turns at a quarter of the yaw rate asked (measured
    0.255); the response equals the same rollout written out here."""
    world = World(str(skid_bot_copy(tmp_path, 'turn = "kinematic"\n')), 1, Config())
    assert world.robot.turn_map is None
    rs = input_responses(world)
    forward, turn = rs[0], rs[2]
    assert not forward.flagged and 0.8 < forward.ratio < 1.0
    assert turn.flagged and turn.ratio < 0.5 and rs[3].flagged
    world.reset(np.zeros(3), FAR)
    theta0 = world.robot_state()[3]
    mean = 0.0
    for _ in range(10):
        world.step(np.array([0.0, 1.0]), FAR)
        mean += (world.robot_state()[3] - theta0) / 10
    assert turn.realised == pytest.approx(mean, abs=1e-9)


def test_bad_arguments_are_named():
    world = World("unicycle", 1, Config())
    with pytest.raises(ConfigError, match="fraction must be in"):
        input_responses(world, fraction=0.0)
    with pytest.raises(ConfigError, match="duration must be > 0"):
        input_responses(world, duration=float("nan"))


def test_robot_command_prints_and_writes_the_responses(tmp_path, capsys):
    out = tmp_path / "skid.json"
    xml = skid_bot_copy(tmp_path, 'turn = "kinematic"\n')
    assert main(["robot", "--robot", str(xml), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "diff_drive" in text and "warning: 2 of 4 responses" in text
    result = json.loads(out.read_text())
    assert result["kind"] == "diff_drive" and result["decimation"] == 50
    flagged = {(r["input"], r["flagged"]) for r in result["responses"]}
    assert flagged == {("v_dot", False), ("theta_dot", True)}
    assert main(["robot", "--robot", "unicycle", "--fraction", "2"]) == 2
    assert "fraction must be in (0, 1]" in capsys.readouterr().err
