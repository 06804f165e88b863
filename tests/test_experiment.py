"""The experiment as data: TOML files and CLI flags -> episodes of the one loop."""

import json
from pathlib import Path

import numpy as np
import pytest

from sea_mujoco.cli import main
from sea_mujoco.errors import SeaMujocoError
from sea_mujoco.experiments.experiment import Experiment
from sea_mujoco.world.humans import TrackHuman

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _track(path: Path) -> Path:
    """A human walking (4, -4) -> (-2, 4) at 0.5 m/s, sampled every 0.5 s."""
    t = np.arange(0.0, 20.5, 0.5)
    xy = np.array([4.0, -4.0]) + np.outer(t / 20.0, [-6.0, 8.0])
    path.write_text("t,x,y\n" + "".join(f"{a},{b},{c}\n" for a, (b, c) in zip(t, xy, strict=True)))
    return path


def test_run_replays_a_csv_track_from_the_cli(tmp_path, capsys):
    track = _track(tmp_path / "t.csv")
    out = tmp_path / "out"
    argv = ["run", "--track", str(track), "--start", "-5,-5,0", "--goal", "6,6"]
    argv += ["--duration", "30", "--algo", "sea", "--seed", "0", "--out", str(out)]
    assert main(argv) == 0
    m = json.loads((out / "metrics_sea.json").read_text())
    assert m["steps"] == 300 and m["collision_events"] == 0
    from sea_mujoco.experiments.episode import EpisodeLog

    log = EpisodeLog.load(out / "episode_sea.npz")
    # the human is the track, at every recorded period
    h = TrackHuman(track)
    for k in (0, 50, 150, 299):
        np.testing.assert_allclose(log.humans[k, 0, :2], h.state(log.t[k])[:2], atol=1e-9)
    np.testing.assert_allclose(log.robot[0, :2], [-5.0, -5.0], atol=1e-6)
    assert log.meta["goal"] == [6.0, 6.0]
    assert log.meta["human_goals"] is None  # unknown by default for a replayed human


def test_human_goals_are_unknown_by_default_for_given_humans(tmp_path):
    track = str(_track(tmp_path / "t.csv"))
    exp = Experiment(humans=({"kind": "track", "file": track},), duration=1.0)
    env = exp.environment("sea", 0)
    env.reset()
    assert env.task.human_goals is None
    np.testing.assert_array_equal(env._ctrl.human_goals, np.zeros((1, 2)))  # not (-5, 5)
    known = exp.replace(human_goals="known").environment("sea", 0)
    known.reset()
    np.testing.assert_allclose(known.task.human_goals, [[-2.0, 4.0]])  # the track's end
    given = exp.replace(human_goals=((1.0, 2.0),)).environment("sea", 0)
    given.reset()
    np.testing.assert_allclose(given._ctrl.human_goals, [[1.0, 2.0]])
    # a built-in scenario keeps the goals it declares (the paper's footnote 2)
    own = Experiment(scenario="paper").environment("sea", 0)
    own.reset()
    np.testing.assert_allclose(own.task.human_goals, [[-5.0, 5.0]])


def test_toml_file_gives_every_part_of_the_experiment(tmp_path):
    _track(tmp_path / "walk.csv")
    (tmp_path / "e.toml").write_text(
        """
robot = "diff_drive"
scenario = "head_on"
start = [-4.0, 1.0, 0.5]
goal = [5.0, -1.0]
duration = 2.0
algorithms = ["ssa", "none"]
seeds = [3, 4]
policy = "random"
[config]
d_min = 2.5
qp_rate = "control"
[[humans]]
kind = "track"
file = "walk.csv"
[[humans]]
kind = "orca"
start = [0.0, 5.0]
goal = [0.0, -5.0]
"""
    )
    exp = Experiment.from_toml(tmp_path / "e.toml")
    assert exp.robot == "diff_drive" and exp.algorithms == ("ssa", "none")
    assert exp.seeds == (3, 4) and exp.human_count == 2
    cfg = exp.cfg()
    assert cfg.d_min == 2.5 and cfg.qp_rate == "control"
    env, log = exp.run("ssa", 3)
    assert log.steps == 20 and log.humans.shape == (20, 2, 4)
    np.testing.assert_allclose(log.robot[0, [0, 1, 3]], [-4.0, 1.0, 0.5], atol=1e-3)
    assert log.meta["goal"] == [5.0, -1.0] and log.meta["policy"] == "random"
    assert env.task.robot_cls.name == "diff_drive"


def test_the_same_experiment_as_flags_overrides_the_file(tmp_path):
    from sea_mujoco.cli import build_parser, experiment_from_args

    (tmp_path / "e.toml").write_text('scenario = "crowd"\nn_humans = 4\n[config]\nd_min = 2.0\n')
    argv = ["run", "--experiment", str(tmp_path / "e.toml"), "--human-model", "orca"]
    argv += ["--d-min", "2.5", "--set", "qp_rate=control", "--set", "v_max=1.5", "--seed", "7"]
    exp = experiment_from_args(build_parser().parse_args(argv))
    assert exp.scenario == "crowd" and exp.n_humans == 4 and exp.human_model == "orca"
    cfg = exp.cfg()
    assert (cfg.d_min, cfg.qp_rate, cfg.v_max) == (2.5, "control", 1.5)
    assert exp.seeds == (7,)
    scen = exp.draw(np.random.RandomState(0))
    assert len(scen.humans) == 4 and type(scen.humans[0]).__name__ == "_OrcaAgent"


@pytest.mark.parametrize(
    ("values", "needle"),
    [
        ({"robots": "x"}, "unknown experiment key"),
        ({"scenario": "park"}, "scenario 'park' is unknown"),
        ({"n_humans": 3}, "n_humans is for the scenarios"),
        ({"scenario": "crowd", "n_humans": 0}, "n_humans must be an integer >= 1"),
        ({"start": [1, 2]}, "start must be 3 finite numbers"),
        ({"goal": [1, "a"]}, "goal must be 2 numbers"),
        ({"human_goals": "maybe"}, "human_goals must be one of"),
        ({"algorithms": ["cbf?"]}, "algorithms must be among"),
        ({"seeds": [1.5]}, "seeds must be a non-empty list of integers"),
        ({"config": {"dmin": 1}}, "unknown config key"),
        ({"config": {"qp_rate": "sometimes"}}, "qp_rate must be one of"),
        ({"humans": [{"kind": "ghost"}]}, "a human's kind must be one of"),
        ({"humans": [{"kind": "orca", "start": [0, 0]}]}, "needs \\['goal'\\]"),
        ({"humans": [{"kind": "track", "file": "nope.csv"}]}, "does not exist"),
        ({"human_goals": [[0, 0], [1, 1]]}, "2 goals for 1 humans"),
    ],
)
def test_bad_experiments_name_the_key(values, needle):
    with pytest.raises(SeaMujocoError, match=needle):  # ConfigError, TrackError
        Experiment.from_mapping(values)


def test_cli_flag_errors_are_one_line_exit_2(tmp_path, capsys):
    assert main(["run", "--start", "1,2", "--out", str(tmp_path)]) == 2
    assert "--start must be 3 finite numbers X,Y,THETA" in capsys.readouterr().err
    assert main(["run", "--set", "nokey", "--out", str(tmp_path)]) == 2
    assert "--set must be KEY=VALUE" in capsys.readouterr().err
    assert main(["run", "--set", "dmin=1", "--out", str(tmp_path)]) == 2
    assert "unknown config key" in capsys.readouterr().err


@pytest.mark.parametrize("name", sorted(p.stem for p in EXAMPLES.glob("*.toml")))
def test_every_example_file_loads(name):
    exp = Experiment.from_toml(EXAMPLES / f"{name}.toml")
    scen = exp.draw(np.random.RandomState(0))
    assert len(scen.humans) == exp.human_count
    assert exp.cfg() is not None


def test_track_example_runs_a_short_episode():
    exp = Experiment.from_toml(EXAMPLES / "track_replay.toml").replace(duration=1.0)
    _, log = exp.run("sea", 0)
    assert log.steps == 10 and log.humans.shape[1] == 2
