"""`scripts/fast_walkers.py --recorded`: episodes among recorded (ETH/UCY-format) pedestrians."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from sea_mujoco.world.humans import TrackHuman

_SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "fast_walkers.py"


@pytest.fixture(scope="module")
def fw():
    spec = importlib.util.spec_from_file_location("fast_walkers", _SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _scene(path: Path) -> dict[int, np.ndarray]:
    """Three pedestrians on straight lines, in the ETH/UCY layout (frame, id, x, y),
    a frame every 10 video frames; pedestrian 9 has one sample only. Returns the
    true walks {id: (t, x, y)} at 0.4 s per annotated frame."""
    lines, truth = [], {}
    walks = {1: ((0.0, 0.0), (1.2, 0.3), 0, 40), 2: ((10.0, 2.0), (-1.0, 0.0), 10, 30),
             3: ((5.0, -6.0), (0.0, 1.5), 20, 45)}  # fmt: skip
    for ped, (p0, v, first, n) in walks.items():
        k = np.arange(n)
        t = k * 0.4
        xy = np.asarray(p0) + t[:, None] * np.asarray(v)
        truth[ped] = np.column_stack([t + first * 0.4, xy])
        lines += [f"{(first + i) * 10}\t{ped}.0\t{x}\t{y}" for i, (x, y) in zip(k, xy, strict=True)]
    lines.append("120\t9.0\t3.0\t3.0")
    path.write_text("\n".join(sorted(lines, key=lambda s: float(s.split()[0]))) + "\n")
    return truth


def test_read_recorded_gives_each_pedestrians_samples_in_seconds(fw, tmp_path):
    truth = _scene(tmp_path / "scene.txt")
    peds = fw.read_recorded(tmp_path / "scene.txt")
    assert sorted(peds) == [1, 2, 3]  # one sample is no walk
    for ped, samples in truth.items():
        np.testing.assert_allclose(peds[ped], samples, atol=1e-9)


def test_walked_interpolates_and_extends_the_walk_straight_out_of_view(fw, tmp_path):
    truth = _scene(tmp_path / "scene.txt")
    peds = fw.read_recorded(tmp_path / "scene.txt")
    s = peds[2]  # x = 10 - (t - 4), y = 2, seen over t in [4, 15.6]
    t = np.array([0.0, 4.0, 5.3, 15.6, 20.0])
    expected = np.column_stack([10.0 - (t - 4.0), np.full(5, 2.0)])
    np.testing.assert_allclose(fw._walked(s, t), expected, atol=1e-9)
    assert truth[2][0, 0] == pytest.approx(4.0)


def test_recorded_episode_crosses_a_walkers_path_clear_of_everyone_at_the_start(fw, tmp_path):
    _scene(tmp_path / "scene.txt")
    peds = fw.read_recorded(tmp_path / "scene.txt")
    for ep in range(5):
        rng = np.random.default_rng(9000 + ep)
        start, goal, humans = fw.recorded_episode(rng, peds, 30.0, tmp_path, ep)
        here, there = np.array(start[:2]), np.array(goal)
        assert np.linalg.norm(there - here) == pytest.approx(2 * fw.RECORDED_RADIUS)
        heading = np.array([np.cos(start[2]), np.sin(start[2])])
        np.testing.assert_allclose(heading, (there - here) / np.linalg.norm(there - here))
        assert 1 <= len(humans) <= min(fw.RECORDED_MAX, len(peds))
        for h in humans:
            track = TrackHuman(h["file"])
            assert track.t[0] == 0.0 and track.t[-1] >= 30.0
            assert np.linalg.norm(track.state(0.0)[:2] - here) >= fw.START_CLEARANCE
            ped = int(Path(h["file"]).stem.split("_")[1])
            # the written samples are the walk at the episode's frames
            t0 = None
            for t_rec, x, y in peds[ped]:
                hits = np.flatnonzero(np.linalg.norm(track.xy - (x, y), axis=1) < 1e-3)
                if hits.size:
                    t0 = t_rec - track.t[hits[0]]
                    break
            assert t0 is not None, "a simulated pedestrian's recorded samples are in his track"
            np.testing.assert_allclose(track.xy, fw._walked(peds[ped], track.t + t0), atol=1e-4)


def test_recorded_setup_draws_the_same_episode_for_the_same_number(fw, tmp_path):
    _scene(tmp_path / "scene.txt")
    drawn = []
    for run in ("a", "b", "c"):
        (tmp_path / run).mkdir()
        ep = 3 if run != "c" else 4
        start, goal, humans = fw.recorded_setup(tmp_path / "scene.txt", ep, tmp_path / run)
        files = [Path(h["file"]).read_text() for h in humans]
        drawn.append((start, goal, files))
    assert drawn[0] == drawn[1]
    assert drawn[0][:2] != drawn[2][:2]


def test_recorded_episode_stops_with_a_clear_error_where_no_draw_starts_clear(
    fw, tmp_path, monkeypatch
):
    _scene(tmp_path / "scene.txt")
    peds = fw.read_recorded(tmp_path / "scene.txt")
    monkeypatch.setattr(fw, "START_CLEARANCE", 1e3)  # no draw can start that far
    with pytest.raises(SystemExit, match="episode 7: 1000 draws"):
        fw.recorded_episode(np.random.default_rng(0), peds, 30.0, tmp_path, 7)


def test_options_and_episode_experiment_serve_the_other_scripts(fw, tmp_path):
    """`options` is the command line's defaults with changes, and rejects names it does
    not have; `episode_experiment` builds the same episode as `recorded_setup`, its
    track files gone once the context ends."""
    _scene(tmp_path / "scene.txt")
    opts = fw.options(recorded=tmp_path / "scene.txt", robot="diff_drive")
    assert (opts.robot, opts.walkers, opts.index, opts.track_noise) == (
        "diff_drive", 2, "approach", fw.TRACK_NOISE,
    )  # fmt: skip
    with pytest.raises(TypeError, match="bogus"):
        fw.options(bogus=1)
    start, goal, humans = fw.recorded_setup(tmp_path / "scene.txt", 4, tmp_path)
    with fw.episode_experiment(opts, 4, {"ssa_margin": 0.5}) as exp:
        files = [Path(h["file"]) for h in exp.humans]
        assert (exp.start, exp.goal, exp.robot) == (start, goal, "diff_drive")
        assert [f.read_text() for f in files] == [Path(h["file"]).read_text() for h in humans]
        assert exp.cfg().ssa_margin == 0.5
    assert files and not any(f.exists() for f in files)
