"""The `sea-mujoco` command line.

Exit codes: 0 on success, 2 on bad usage or bad input (one line that names the
flag or the value, checked by `sea_mujoco.usage` before any work), 1 when the
system fails part-way (a full disk), 130 on Ctrl-C. Outputs are written
atomically (`sea_mujoco.files`): a failure leaves no partial file.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from sea_mujoco import __version__, usage
from sea_mujoco.config import Config
from sea_mujoco.errors import ConfigError, SeaMujocoError
from sea_mujoco.files import write_text

EXAMPLES = {
    "run": "example: sea-mujoco run --robot unicycle --scenario crossing --algo sea --out out/run",
    "compare": "example: sea-mujoco compare --robot diff_drive --scenario head_on --seed 3",
    "video": "example: sea-mujoco video --scenario crossing --algo sea --out out/crossing.mp4\n"
    "example: sea-mujoco video --scenario crossing --compare --out out/compare.mp4\n"
    "example: sea-mujoco video --scenario crowd --camera showcase --panel --out out/crowd.mp4",
    "plot": "example: sea-mujoco plot out/run/episode_sea.npz --out out/run",
    "reproduce": "example: sea-mujoco reproduce --out out/paper\n"
    "example: sea-mujoco reproduce --index paper --out out/paper_index",
    "bench": "example: sea-mujoco bench --out out/bench.json",
    "synthesize": "example: sea-mujoco synthesize --robot unicycle --out out/unicycle_index.json",
    "suite": "example: sea-mujoco suite list\n"
    "example: sea-mujoco suite run --domain unicycle --task crossing --filter sea "
    "--policy goal --episodes 5 --seed 0 --out out/suite.json",
}


def load_config(path: str | None, index: str | None = None) -> Config:
    """The config from a TOML file (every key a Config field), or the defaults.

    index "paper" starts from `Config.paper()` (the paper's index and set-up),
    "approach" (or None) from `Config()`; the file's values override either.

    Raises:
        SeaMujocoError: the file is missing, not TOML, or holds a bad value; the
            message names the file.
    """
    base = Config.paper if index == "paper" else Config
    if path is None:
        return base()
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    p = Path(path)
    if not p.is_file():
        raise SeaMujocoError(f"config file {path!r} does not exist")
    try:
        values = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SeaMujocoError(f"config file {path!r} is not valid TOML: {exc}") from None
    for key, value in values.items():  # TOML arrays -> tuples (q)
        if isinstance(value, list):
            values[key] = tuple(tuple(v) if isinstance(v, list) else v for v in value)
    try:
        Config.from_mapping(values)  # names an unknown key or a bad value
        return base(**values)
    except ConfigError as exc:
        raise ConfigError(f"config file {path!r}: {exc}") from None


def _config(args: argparse.Namespace) -> Config:
    return load_config(args.config, getattr(args, "index", None))


def _write_json(path: str | Path, value) -> None:
    """Write valid JSON (null, never NaN), atomically."""
    from sea_mujoco.experiments.metrics import json_safe

    write_text(path, json.dumps(json_safe(value), indent=2) + "\n")


def cmd_reproduce(args: argparse.Namespace) -> int:
    from sea_mujoco.experiments.episode import metrics, run_episode, run_numeric
    from sea_mujoco.experiments.fig3 import simulate_fig3
    from sea_mujoco.viz import plots
    from sea_mujoco.world.humans import paper_human
    from sea_mujoco.world.scene import World

    cfg = _config(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    logs = {}
    for algo in ("sea", "ssa"):
        if args.robot == "numeric":
            logs[algo] = run_numeric(cfg, algo, seed=args.seed)
        else:
            world = World(args.robot, 1, cfg)
            logs[algo] = run_episode(world, cfg, algo, [paper_human()], seed=args.seed)
    result = {algo: metrics(log, cfg) for algo, log in logs.items()}
    r3 = simulate_fig3(args.seed)
    result["fig3"] = {"sigma3_coverage": r3.coverage()}
    result["world"] = args.robot
    result["index"] = cfg.index
    plots.fig3(r3, out / "fig3_msee.png")
    plots.trajectories(logs, cfg, out / "fig5_trajectories.png")
    plots.profiles(logs, cfg, out / "fig6_profiles.png")
    plots.prediction_error(logs["sea"], out / "fig7_prediction_error.png")
    for algo, log in logs.items():
        log.save(out / f"episode_{algo}.npz", cfg)
    _write_json(out / "metrics.json", result)
    print((out / "metrics.json").read_text(), end="")
    print(f"wrote figures, logs and metrics.json to {out}")
    return 0


def _scenario_run(args: argparse.Namespace, algorithm: str):
    """One MuJoCo run of args.scenario for args.robot; returns (log, cfg)."""
    from sea_mujoco.experiments.episode import run_scenario

    cfg = _config(args)
    _, log, _ = run_scenario(args.robot, args.scenario, algorithm, args.seed, cfg)
    return log, cfg


def cmd_run(args: argparse.Namespace) -> int:
    from sea_mujoco.experiments.episode import metrics
    from sea_mujoco.viz import plots

    log, cfg = _scenario_run(args, args.algo)
    out = Path(args.out)
    log.save(out / f"episode_{args.algo}.npz", cfg)
    result = metrics(log, cfg)
    _write_json(out / f"metrics_{args.algo}.json", result)
    plots.profiles({args.algo: log}, cfg, out / f"profiles_{args.algo}.png")
    print((out / f"metrics_{args.algo}.json").read_text(), end="")
    print(f"wrote the log, metrics and profiles of {args.algo} to {out}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from sea_mujoco.experiments.episode import metrics

    results = {}
    for algo in ("ssa", "sea", "none"):
        log, cfg = _scenario_run(args, algo)
        results[algo] = metrics(log, cfg)
    keys = list(results["sea"])
    print(f"{'metric':28s} {'ssa':>12s} {'sea':>12s} {'none':>12s}")
    for key in keys:
        cells = [results[a][key] for a in ("ssa", "sea", "none")]
        print(f"{key:28s} " + " ".join(f"{_cell(c):>12s}" for c in cells))
    if args.out:
        _write_json(args.out, results)
    return 0


def _cell(value) -> str:
    """A metric for a table: numbers in 4 significant digits, bools and None as words."""
    if value is None or isinstance(value, bool):
        return str(value)
    return f"{value:.4g}"


def cmd_video(args: argparse.Namespace) -> int:
    from sea_mujoco.viz.render import make_video

    path = make_video(
        args.out,
        _config(args),
        robot=args.robot,
        scenario=args.scenario,
        algorithm=args.algo,
        camera=args.camera,
        width=args.width,
        height=args.height,
        fps=args.fps,
        seed=args.seed,
        compare=args.compare,
        duration=args.duration,
        still=args.still,
        panel=args.panel,
    )
    print(f"wrote {path}" + (f" and {args.still}" if args.still else ""))
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from sea_mujoco.experiments.episode import EpisodeLog, saved_config
    from sea_mujoco.viz import plots

    log = EpisodeLog.load(args.log)
    # The run's own config (d_min, ...) unless --config or --index overrides it.
    if args.config or args.index:
        cfg = _config(args)
    else:
        cfg = saved_config(args.log) or Config()
    out = Path(args.out) if args.out else Path(args.log).parent
    stem = Path(args.log).stem
    a = plots.profiles({log.algorithm: log}, cfg, out / f"{stem}_profiles.png")
    b = plots.prediction_error(log, out / f"{stem}_prediction_error.png")
    print(f"wrote {a} and {b}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from sea_mujoco.bench import run_benchmarks

    result = run_benchmarks(_config(args), quick=args.quick)
    text = json.dumps(result, indent=2)
    print(text)
    if args.out:
        write_text(args.out, text + "\n")
    return 0


def cmd_suite(args: argparse.Namespace) -> int:
    from sea_mujoco import suite

    if args.action == "list":
        for domain, task in suite.ALL_TASKS:
            tag = " (benchmarking)" if (domain, task) in suite.BENCHMARKING else ""
            print(f"{domain:12s} {task}{tag}")
        return 0
    from sea_mujoco.experiments.filter import run_filtered_episode

    if (args.domain, args.task) not in suite.ALL_TASKS:
        suite.load(args.domain, args.task)  # raises the ValueError that lists valid names
    if args.episodes < 1:
        raise SeaMujocoError(f"--episodes must be >= 1, got {args.episodes}")
    cfg = _config(args)
    rows = []
    header = f"{'episode':>7} {'return':>8} {'collisions':>10} {'min_dist':>8} {'to_goal_s':>9} "
    header += f"{'feasible':>8} {'mean_qp_us':>10} {'max_qp_us':>9}"
    print(f"{args.domain}/{args.task} filter={args.filter} policy={args.policy} index={cfg.index}")
    print(header)
    for i in range(args.episodes):
        r = run_filtered_episode(
            args.domain, args.task, args.filter, args.policy, args.seed + i, cfg
        )
        rows.append(dict(r, seed=args.seed + i))
        to_goal = r["time_to_goal"] if r["time_to_goal"] is not None else float("nan")
        print(
            f"{i:>7} {r['return']:>8.2f} {r['collision_events']:>10d} {r['min_distance']:>8.2f} "
            f"{to_goal:>9.1f} {r['feasible_fraction']:>8.3f} {r['mean_qp_us']:>10.0f} "
            f"{r['max_qp_us']:>9.0f}"
        )
    total = suite_total(rows)
    print(
        f"{'total':>7} {total['mean_return']:>8.2f} {total['collision_events']:>10d} "
        f"{total['min_distance']:>8.2f} {_cell(total['time_to_goal']):>9s} "
        f"{total['feasible_fraction']:>8.3f} {total['mean_qp_us']:>10.0f} "
        f"{total['max_qp_us']:>9.0f}"
    )
    if args.out:
        meta = {k: getattr(args, k) for k in ("domain", "task", "filter", "policy", "seed")}
        _write_json(args.out, {**meta, "index": cfg.index, "episodes": rows, "total": total})
    return 0


def suite_total(rows: list[dict]) -> dict:
    """Aggregate of `run_filtered_episode` rows.

    feasible_fraction is pooled over the episodes' active steps; reached_goal
    counts the episodes that reached it; time_to_goal is their mean (None if none).
    """
    from sea_mujoco.experiments.metrics import pooled_feasible_fraction

    reached = [r["time_to_goal"] for r in rows if r["reached_goal"]]
    return {
        "episodes": len(rows),
        "mean_return": sum(r["return"] for r in rows) / len(rows),
        "collisions": sum(r["collisions"] for r in rows),
        "collision_events": sum(r["collision_events"] for r in rows),
        "at_fault_collision_events": sum(r["at_fault_collision_events"] for r in rows),
        "active_steps": sum(r["active_steps"] for r in rows),
        "feasible_fraction": pooled_feasible_fraction(rows),
        "min_distance": min(r["min_distance"] for r in rows),
        "reached_goal": len(reached),
        "time_to_goal": sum(reached) / len(reached) if reached else None,
        "mean_qp_us": sum(r["mean_qp_us"] for r in rows) / len(rows),
        "max_qp_us": max(r["max_qp_us"] for r in rows),
    }


def cmd_synthesize(args: argparse.Namespace) -> int:
    from sea_mujoco.control.synthesis import Envelope, feasibility_map, synthesize
    from sea_mujoco.world.scene import World

    if args.samples < 1000:
        raise SeaMujocoError(f"--samples must be >= 1000, got {args.samples}")
    cfg = _config(args)
    robot = World(args.robot, 1, cfg).robot  # its own box, limit rows and speed limit
    a_h_max = cfg.human_accel_max if args.a_h_max is None else args.a_h_max
    envelope = Envelope(v_h_max=args.v_h_max, a_h_max=a_h_max)
    out = Path(args.out)

    def progress(done: int, total: int) -> None:
        print(f"closed-loop check {done}/{total}", file=sys.stderr, flush=True)

    result = synthesize(cfg, robot, envelope, args.samples, args.seed, progress=progress)
    chosen = dataclasses.replace(cfg, **result["parameters"])
    png = feasibility_map(chosen, robot, envelope, out.with_suffix(".png"))
    result = {"robot": args.robot, "map": png.name, **result}
    _write_json(out, result)
    summary = {k: result[k] for k in ("robot", "samples", "feasible_fraction", "parameters")}
    print(json.dumps({**summary, "adversarial": result["adversarial"]}, indent=2))
    print(f"wrote {out} and {png}")
    return 0


#: What --robot (and suite --domain) accept.
ROBOT_HELP = "unicycle, diff_drive, holonomic, car, a path to a robot's MJCF (.xml) or module:Class"


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (exit code 2), like every usage error."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = OneLineParser(
        prog="sea-mujoco",
        description="Safe Set (SSA) and Safe Exploration (SEA) for human-robot interaction.",
    )
    parser.add_argument("--version", action="version", version=f"sea-mujoco {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name: str, help_: str, fn) -> argparse.ArgumentParser:
        p = sub.add_parser(
            name,
            help=help_,
            description=help_,
            epilog=EXAMPLES[name],
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        p.add_argument("--config", help="TOML file of config values (see sea_mujoco.config)")
        p.add_argument(
            "--index",
            choices=("approach", "paper"),
            help="safety index: the closest-approach index (default) or the paper's (6-9, 45) "
            "with its set-up (Config.paper())",
        )
        p.set_defaults(func=fn)
        return p

    def scenario_options(p: argparse.ArgumentParser, algo: bool = True) -> None:
        p.add_argument(
            "--robot",
            default="unicycle",
            help=ROBOT_HELP,
        )
        p.add_argument("--scenario", default="crossing", help="crossing, head_on, overtaking, ...")
        if algo:
            p.add_argument("--algo", default="sea", choices=("sea", "ssa", "none"))
        p.add_argument("--seed", type=int, default=0, help="scenario and sensor-noise seed")

    p = add("run", "Run one scenario in MuJoCo; save the episode log, metrics and plots.", cmd_run)
    scenario_options(p)
    p.add_argument("--out", default="out/run", help="output folder (created if missing)")
    p = add(
        "compare", "Run a scenario under SSA, SEA and no filter; print the metrics.", cmd_compare
    )
    scenario_options(p, algo=False)
    p.add_argument("--out", help="also write the metrics as JSON to this file")
    p = add("video", "Render a scenario to an MP4 (H.264), offscreen.", cmd_video)
    scenario_options(p)
    p.add_argument(
        "--camera",
        default="auto",
        help="auto (top-down, frames robot, humans and goal), showcase (perspective), top, chase",
    )
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--fps", type=float, default=10.0, help="10 plays at the speed of T_s = 0.1 s")
    p.add_argument("--compare", action="store_true", help="SSA (left) and SEA (right) side by side")
    p.add_argument("--duration", type=float, help="seconds of simulation (default: the scenario's)")
    p.add_argument("--out", default="out/video.mp4", help="the MP4 file")
    p.add_argument("--still", help="also save the middle frame as this PNG")
    p.add_argument(
        "--panel", action="store_true", help="a side panel of live distance, margin, feasibility"
    )
    p = add(
        "plot", "Plot distance, speed, margin and prediction error of an episode log.", cmd_plot
    )
    p.add_argument("log", help="an episode log (.npz) written by run or reproduce")
    p.add_argument("--out", help="output folder (default: the log's folder)")
    p.epilog += "\nThe figures use the config stored in the log unless --config is given."
    p = add(
        "reproduce", "Reproduce the paper's Figs. 3, 5, 6, 7 and write metrics.json.", cmd_reproduce
    )
    p.add_argument("--out", default="out/paper", help="output folder (created if missing)")
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed (default 0)")
    p.add_argument(
        "--robot",
        default="unicycle",
        help="robot of the MuJoCo world (unicycle, diff_drive, holonomic, car, a path to "
        "an MJCF, module:Class), or 'numeric' for no physics",
    )
    p = add("bench", "Benchmark the QP and the controller step; print medians (us).", cmd_bench)
    p.add_argument("--out", help="also write the results as JSON to this file")
    p.add_argument("--quick", action="store_true", help="fewer repetitions (for smoke tests)")
    p = add(
        "synthesize",
        "Choose the approach index's parameters for a robot and certify them on sampled states.",
        cmd_synthesize,
    )
    p.add_argument(
        "--robot",
        default="unicycle",
        help=ROBOT_HELP,
    )
    p.add_argument("--samples", type=int, default=100_000, help="sampled states (>= 1000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sampled states")
    p.add_argument("--v-h-max", type=float, default=3.0, help="envelope: human speed (m/s)")
    p.add_argument(
        "--a-h-max",
        type=float,
        help="envelope: human acceleration (m/s^2; default: the config's human_accel_max)",
    )
    p.add_argument("--out", required=True, help="the JSON certificate (a PNG map beside it)")
    p = add("suite", "List or run the dm_control tasks, with a safety filter.", cmd_suite)
    p.add_argument("action", choices=("list", "run"), help="list the tasks, or run episodes")
    p.add_argument(
        "--domain",
        default="unicycle",
        help=ROBOT_HELP,
    )
    p.add_argument("--task", default="crossing", help="scenario (see `suite list`)")
    p.add_argument("--filter", default="sea", choices=("sea", "ssa", "none"))
    p.add_argument("--policy", default="goal", choices=("goal", "random"))
    p.add_argument("--episodes", type=int, default=1)
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    p.add_argument("--out", help="also write the per-episode and total results as JSON")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of `sea-mujoco`; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        usage.check(args)
        return args.func(args)
    except (SeaMujocoError, ValueError, FileNotFoundError) as exc:  # RenderError included
        return _error(args, exc, 2)
    except OSError as exc:  # the system failed part-way; the output was not written
        return _error(args, exc, 1)
    except KeyboardInterrupt:
        return _error(args, "interrupted", 130)


def _error(args: argparse.Namespace, what: object, code: int) -> int:
    """Print one line `sea-mujoco CMD: error: ...` on stderr; returns `code`."""
    text = " ".join(str(what).split())  # one line, even for multi-line messages
    print(f"sea-mujoco {args.command}: error: {text}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
