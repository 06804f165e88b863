import json
import subprocess
import sys

import pytest

from sea_mujoco.bench import run_benchmarks
from sea_mujoco.cli import main

METRIC_KEYS = {
    "min_distance",
    "collisions",
    "sigma3_coverage",
    "velocity_total_variation",
    "accel_sign_changes",
    "mean_distance_k_lt_150",
    "first_accel_step",
    "steps",
}


@pytest.mark.parametrize(
    "argv", [["--help"], ["reproduce", "--help"], ["bench", "--help"], ["suite", "--help"]]
)
def test_help_everywhere(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "usage: sea-mujoco" in out
    if len(argv) > 1:
        assert "example: sea-mujoco" in out


def test_reproduce_writes_figures_and_metrics(tmp_path, capsys):
    out = tmp_path / "new" / "folder"  # created if missing
    assert main(["reproduce", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    for algo in ("ssa", "sea"):
        assert METRIC_KEYS <= set(metrics[algo])
        assert metrics[algo]["steps"] == 300
        assert metrics[algo]["min_distance"] >= 3.0
    for name in ("fig3_msee", "fig5_trajectories", "fig6_profiles", "fig7_prediction_error"):
        png = out / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert (out / "episode_sea.npz").is_file()


def test_bad_config_is_exit_2_naming_the_key(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("d_min = -1.0\n")
    assert main(["reproduce", "--out", str(tmp_path), "--config", str(cfg)]) == 2
    assert "d_min must be > 0" in capsys.readouterr().err
    cfg.write_text("dmin = 1.0\n")
    assert main(["reproduce", "--out", str(tmp_path), "--config", str(cfg)]) == 2
    assert "unknown config key" in capsys.readouterr().err
    assert main(["bench", "--config", str(tmp_path / "missing.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_config_file_values_are_used(tmp_path):
    from sea_mujoco.cli import load_config

    cfg = tmp_path / "c.toml"
    cfg.write_text("d_min = 2.5\nq = [[2.0, 0.0], [0.0, 1.0]]\n")
    c = load_config(str(cfg))
    assert c.d_min == 2.5 and c.Q[0, 0] == 2.0


def test_unknown_subcommand_is_usage_error():
    proc = subprocess.run(
        [sys.executable, "-m", "sea_mujoco", "frobnicate"], capture_output=True, text=True
    )
    assert proc.returncode == 2 and "invalid choice" in proc.stderr


def test_bench_reports_every_key_with_baselines():
    result = run_benchmarks(quick=True)
    for key in (
        "qp_solve_us",
        "daqp_qp_solve_us",
        "controller_step_us_1_human",
        "controller_step_us_10_humans",
        "mj_step_us",
        "episode_realtime_factor",
    ):
        assert result[key] > 0
    assert result["qp_vs_daqp_ratio"] == pytest.approx(
        result["qp_solve_us"] / result["daqp_qp_solve_us"]
    )
    assert result["bare_render_fps"] > 0 and result["video_fps"] > 0
    assert result["video_fps_ratio"] == pytest.approx(
        result["video_fps"] / result["bare_render_fps"]
    )


def test_suite_list_and_run(tmp_path, capsys):
    assert main(["suite", "list"]) == 0
    assert "diff_drive   crowd" in capsys.readouterr().out
    out = tmp_path / "s.json"
    argv = ["suite", "run", "--domain", "unicycle", "--task", "head_on", "--filter", "none"]
    assert main([*argv, "--episodes", "2", "--seed", "3", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "min_dist" in text and "total" in text
    result = json.loads(out.read_text())
    assert len(result["episodes"]) == 2 and result["total"]["collisions"] >= 1
    assert main(["suite", "run", "--domain", "tank"]) == 2
    assert "valid domains" in capsys.readouterr().err


def test_synthesize_writes_the_certificate_and_its_map(tmp_path, capsys):
    out = tmp_path / "cert" / "unicycle.json"
    assert main(["synthesize", "--robot", "unicycle", "--samples", "5000", "--out", str(out)]) == 0
    cert = json.loads(out.read_text())
    assert {"samples", "feasible_fraction", "parameters", "breakdown", "adversarial"} <= set(cert)
    assert cert["samples"] == 5000 and cert["feasible_fraction"] >= 0.99
    assert (out.parent / cert["map"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["synthesize", "--samples", "10", "--out", str(out)]) == 2
    assert "--samples must be >= 1000" in capsys.readouterr().err


FEASIBILITY_KEYS = {
    "active_steps",
    "feasible_fraction",
    "collision_events",
    "at_fault_collision_events",
    "reached_goal",
    "time_to_goal",
    "min_distance",
}


def test_feasibility_keys_in_run_and_suite_outputs_and_valid_json(tmp_path):
    assert main(["run", "--scenario", "head_on", "--algo", "ssa", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "metrics_ssa.json").read_text()
    assert "NaN" not in text and FEASIBILITY_KEYS <= set(json.loads(text))
    out = tmp_path / "suite.json"
    argv = ["suite", "run", "--task", "head_on", "--policy", "random", "--episodes", "2"]
    assert main([*argv, "--out", str(out)]) == 0
    text = out.read_text()
    result = json.loads(text)
    assert "NaN" not in text and result["index"] == "approach"
    assert all(FEASIBILITY_KEYS <= set(row) for row in result["episodes"])
    assert FEASIBILITY_KEYS <= set(result["total"]) and result["total"]["collision_events"] == 0
    assert main(["reproduce", "--index", "paper", "--out", str(tmp_path / "paper")]) == 0
    paper = json.loads((tmp_path / "paper" / "metrics.json").read_text())
    assert paper["index"] == "paper" and paper["sea"]["feasible_fraction"] < 0.1


def test_config_changes_reads_the_scripts_set_as_the_cli_reads_its_own():
    from sea_mujoco.cli import config_changes
    from sea_mujoco.errors import ConfigError

    changes = config_changes("stabilized_forgetting=true,horizon=4,index=paper")
    assert changes == {"stabilized_forgetting": True, "horizon": 4, "index": "paper"}
    assert config_changes("") == {}
    with pytest.raises(ConfigError, match="KEY=VALUE, got 'horizon'"):
        config_changes("horizon")
