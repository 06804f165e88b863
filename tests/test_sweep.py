"""Sweeps: the experiment file, the plan (common random numbers), the local pool and Ray
giving the same episodes, resume, the summary's intervals and the outputs."""

import importlib.util
import json
import math
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sea_mujoco.cli import main
from sea_mujoco.errors import ConfigError
from sea_mujoco.experiments import sweep

#: 2 tasks x 2 algorithms x 2 values of d_min x 3 seeds = 24 short episodes.
SMALL = {
    "robots": ["unicycle"],
    "tasks": ["crossing", "head_on"],
    "algorithms": ["sea", "none"],
    "seeds": 3,
    "grid": {"d_min": [1.5, 3.0]},
}


def _results(rows):
    """Rows without their wall-clock columns, by key: what must repeat exactly."""
    return {r["key"]: {k: v for k, v in r.items() if k not in sweep.TIMING_COLUMNS} for r in rows}


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The SMALL sweep on a local pool of 2 workers: (experiment, folder, rows)."""
    experiment = sweep.parse_experiment(SMALL)
    out = tmp_path_factory.mktemp("local")
    rows = sweep.run_sweep(experiment, out, workers=2, progress=False)
    return experiment, out, rows


def test_plan_is_the_product_with_the_same_seeds_in_every_cell():
    experiment = sweep.parse_experiment(SMALL)
    specs = sweep.plan(experiment)
    assert len(specs) == 1 * 2 * 2 * 2 * 3
    assert len({s.key for s in specs}) == len(specs)
    cells = {}
    for s in specs:
        cells.setdefault((s.task, s.algorithm, s.params), []).append(s.seed)
        assert s.cfg.d_min == dict(s.params)["d_min"]
    assert len(cells) == 8
    assert all(seeds == [0, 1, 2] for seeds in cells.values())


def test_common_random_numbers_across_the_grid(local):
    """The unfiltered robot ignores d_min: with the same seed (same humans, same noise)
    its episodes at d_min 1.5 and 3.0 are the same episode, metric for metric (but
    d_min_violations, which counts the steps below the d_min it is given)."""
    _, _, rows = local
    none = {}
    for r in _results(rows).values():
        if r["algorithm"] == "none":
            metrics = {k: v for k, v in r.items() if k not in ("key", "params", "d_min_violations")}
            none.setdefault((r["task"], r["seed"]), []).append(metrics)
    assert len(none) == 6
    for pair in none.values():
        assert len(pair) == 2 and pair[0] == pair[1]
    collided = [r for r in rows if r["collision_events"] > 0]
    assert collided and all(r["algorithm"] == "none" for r in collided)


def test_a_sweep_resumes_without_redoing_finished_episodes(local, tmp_path, monkeypatch):
    experiment, out, rows = local
    folder = tmp_path / "resumed"
    shutil.copytree(out, folder)
    record = folder / sweep.RECORD_FILE
    lines = record.read_text().splitlines()
    assert len(lines) == len(rows)
    # an interruption: the last line torn mid-write, the two before it never written
    record.write_text("\n".join(lines[:-3]) + "\n" + lines[-1][:25])
    lost = {json.loads(line)["key"] for line in lines[-3:]}
    ran = []
    real = sweep.run_episode

    def counting(spec):
        ran.append(spec.key)
        return real(spec)

    monkeypatch.setattr(sweep, "run_episode", counting)
    again = sweep.run_sweep(experiment, folder, workers=1, progress=False)
    assert set(ran) == lost and len(ran) == 3
    assert _results(again) == _results(rows)
    ran.clear()
    sweep.run_sweep(experiment, folder, workers=1, progress=False)
    assert ran == []
    assert len(sweep.read_records(record)) == len(rows)
    runs = sweep.read_lines(folder / sweep.RUNS_FILE)  # the first run, the resumed one
    assert [(r["episodes_run"], r["finished"], r["workers"]) for r in runs] == [
        (len(rows), True, 2),
        (3, True, 1),
    ]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_ray_head_on_loopback_gives_the_same_episodes(local, tmp_path, monkeypatch):
    pytest.importorskip("ray", reason="ray is not installed (pip install 'sea_mujoco[ray]')")
    experiment, _, rows = local
    # one auth mode for head and driver (Ray turns tokens on for a head when
    # ~/.ray/auth_token exists, but not for a driver joining by address): conftest
    # sets RAY_AUTH_MODE=disabled before ray is imported; the head inherits it
    monkeypatch.setenv("RAY_AUTH_MODE", "disabled")
    port = _free_port()
    ray_exe = Path(sys.executable).with_name("ray")
    head = subprocess.Popen(
        [str(ray_exe), "start", "--head", "--node-ip-address", "127.0.0.1", "--port", str(port)]
        + ["--num-cpus", "2", "--include-dashboard", "false", "--disable-usage-stats", "--block"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        address = f"127.0.0.1:{port}"
        deadline = time.monotonic() + 60
        while True:  # the head is up once its GCS port accepts a connection
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert time.monotonic() < deadline and head.poll() is None, "ray head did not start"
                time.sleep(0.5)
        on_ray = sweep.run_sweep(experiment, tmp_path, ray=address, progress=False)
    finally:
        head.terminate()  # --block: the head stops its own processes on SIGTERM
        head.wait(timeout=60)
    assert _results(on_ray) == _results(rows)


def test_summary_intervals_are_wilson_and_json_is_valid(local):
    experiment, _, rows = local
    cells = sweep.summarize(rows, list(experiment.grid))
    assert len(cells) == 8 and all(c["episodes"] == 3 for c in cells)
    z = 1.96  # metrics.wilson_interval's default
    for c in cells:
        for name in ("success", "collision", "at_fault_collision"):
            k, n = c[name]["count"], c["episodes"]
            p = k / n
            centre = (p + z * z / (2 * n)) / (1 + z * z / n)
            half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
            assert c[name]["ci95"] == pytest.approx([centre - half, centre + half], abs=1e-12)
        reached = [r["time_to_goal"] for r in rows if _in(r, c) and r["reached_goal"]]
        if reached:
            assert c["time_to_goal_s"] == pytest.approx(sorted(reached)[len(reached) // 2])
        else:
            assert c["time_to_goal_s"] is None
    text = json.dumps(cells)
    json.loads(text, parse_constant=lambda name: pytest.fail(f"{name} in JSON"))


def _in(row, cell):
    same = (row["task"], row["algorithm"]) == (cell["task"], cell["algorithm"])
    return same and row["params"] == cell["params"]


def test_the_table_holds_one_tidy_row_per_episode(local, tmp_path, monkeypatch):
    experiment, _, rows = local
    table = sweep.tidy(rows, list(experiment.grid))
    assert len(table) == len(rows) and "d_min" in table[0] and "params" not in table[0]
    with monkeypatch.context() as m:
        m.setitem(sys.modules, "pyarrow", None)  # as if it were not installed
        path = sweep.write_table(table, tmp_path)
    assert path.name == "episodes.csv"
    lines = path.read_text().splitlines()
    assert len(lines) == len(rows) + 1
    assert lines[0].split(",")[:6] == ["robot", "task", "algorithm", "policy", "seed", "d_min"]
    pq = pytest.importorskip("pyarrow.parquet")
    path = sweep.write_table(table, tmp_path)
    assert path.name == "episodes.parquet"
    assert pq.read_table(path).to_pylist() == table


def test_cli_sweep_writes_every_output_and_resumes(local, tmp_path, capsys):
    _, out, rows = local
    folder = tmp_path / "cli"
    shutil.copytree(out, folder)
    toml = _small_toml(tmp_path)
    assert main(["sweep", str(toml), "--out", str(folder), "--workers", "1"]) == 0
    assert f"{len(rows)} episodes" in capsys.readouterr().out
    table = "episodes.parquet" if importlib.util.find_spec("pyarrow") else "episodes.csv"
    for name in (table, "summary.json", "summary.md", "roc.png", "bars.png"):
        assert (folder / name).stat().st_size > 0, name
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["episodes"] == len(rows) and len(summary["cells"]) == 8
    assert len(summary["runs"]) == 1 and summary["wall_s"] == summary["runs"][0]["wall_s"] > 0


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        ("robots = [unicycle", ["not valid TOML"]),
        ('robot = "unicycle"\ntask = "crossing"\nalgorithms = ["sea"]\nseed = 3', ["'seed'"]),
        ('robot = "tank"\ntask = "crossing"\nalgorithms = ["sea"]\nseeds = 2', ["'tank'"]),
        ('robot = "unicycle"\ntask = "maze"\nalgorithms = ["sea"]\nseeds = 2', ["'maze'"]),
        ('robot = "unicycle"\ntask = "crossing"\nalgorithms = ["cbf?"]\nseeds = 2', ["'cbf?'"]),
        ('robot = "unicycle"\ntask = "crossing"\nalgorithms = ["sea"]\nseeds = 0', ["seeds"]),
        ('robot = "unicycle"\ntask = "crossing"\nalgorithms = ["sea"]', ["missing key 'seeds'"]),
        (
            'robot = "unicycle"\ntask = "crossing"\nalgorithms = ["sea"]\nseeds = 2\n'
            "[grid]\nd_min = [3.0, 0.2]",
            ["d_min", "0.2"],
        ),
        (
            'robot = "unicycle"\ntask = "crossing"\nalgorithms = ["sea"]\nseeds = 2\n'
            "[grid]\nd_mn = [3.0]",
            ["d_mn"],
        ),
        (
            'robot = "unicycle"\ntask = "crossing"\nalgorithms = ["sea"]\nseeds = 2\n'
            "[grid]\nd_min = 3.0",
            ["[grid] d_min", "list"],
        ),
    ],
)
def test_a_malformed_experiment_is_a_config_error(tmp_path, capsys, text, needles):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        sweep.load_experiment(path)
    for needle in [str(path), *needles]:
        assert needle in str(err.value)
    assert main(["sweep", str(path), "--out", str(tmp_path / "o")]) == 2
    line = capsys.readouterr().err.strip()
    assert line.startswith("sea-mujoco sweep: error:") and needles[0] in line


def test_bench_reports_the_sweep_rates():
    from sea_mujoco.bench import bench_sweep
    from sea_mujoco.config import Config

    result = bench_sweep(Config(), episodes=2, repeats=1)
    assert set(result) == {"sweep_episodes_per_s_1_worker", "sweep_speedup_2_workers"}
    assert all(math.isfinite(v) and v > 0 for v in result.values())


def _small_toml(tmp_path):
    toml = tmp_path / "small.toml"
    toml.write_text(
        'robots = ["unicycle"]\ntasks = ["crossing", "head_on"]\nalgorithms = ["sea", "none"]\n'
        "seeds = 3\n[grid]\nd_min = [1.5, 3.0]\n"
    )
    return toml


def test_cli_ray_local_finishes_a_sweep_with_the_same_episodes(local, tmp_path, monkeypatch):
    """`--ray local` (a private cluster on 127.0.0.1) runs the 2 episodes the record lacks."""
    pytest.importorskip("ray", reason="ray is not installed (pip install 'sea_mujoco[ray]')")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    _, out, rows = local
    folder = tmp_path / "ray_local"
    shutil.copytree(out, folder)
    record = folder / sweep.RECORD_FILE
    lines = record.read_text().splitlines()
    record.write_text("\n".join(lines[:-2]) + "\n")
    argv = ["sweep", str(_small_toml(tmp_path)), "--out", str(folder), "--ray", "local"]
    assert main([*argv, "--workers", "2"]) == 0
    again = list(sweep.read_records(record).values())
    assert _results(again) == _results(rows)
    ray_workers = {r["worker"] for r in again} - {r["worker"] for r in rows}
    assert 1 <= len(ray_workers) <= 2


def test_cli_ray_without_ray_names_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if it were not installed
    argv = ["sweep", str(_small_toml(tmp_path)), "--out", str(tmp_path / "o"), "--ray", "local"]
    assert main(argv) == 2
    line = capsys.readouterr().err.strip()
    assert "optional package 'ray'" in line and 'pip install "sea_mujoco[ray]"' in line
    assert not (tmp_path / "o" / sweep.RECORD_FILE).exists()


@pytest.mark.parametrize(
    "path", sorted((Path(__file__).resolve().parent.parent / "examples" / "sweeps").glob("*.toml"))
)
def test_every_example_sweep_parses(path):
    """The shipped sweep files (examples/sweeps/) plan a non-empty product of cells."""
    experiment = sweep.load_experiment(path)
    assert list(sweep.plan(experiment))
