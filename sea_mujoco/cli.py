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
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from sea_mujoco import __version__, usage
from sea_mujoco.config import ALGORITHMS, Config
from sea_mujoco.errors import ConfigError, SeaMujocoError
from sea_mujoco.files import read_toml, write_text
from sea_mujoco.robots.defaults import robot_config

EXAMPLES = {
    "run": "example: sea-mujoco run --robot unicycle --scenario crossing --algo sea --out out/run\n"
    "example: sea-mujoco run --track t.csv --start -5,-5,0 --goal 6,6 --duration 30 "
    "--algo sea --seed 0 --out out/track\n"
    "example: sea-mujoco run --experiment examples/orca_crowd.toml --out out/orca",
    "compare": "example: sea-mujoco compare --robot diff_drive --scenario head_on --seed 3\n"
    "example: sea-mujoco compare --experiment examples/track_replay.toml",
    "interactive": "example: sea-mujoco interactive --scenario crossing --algo sea\n"
    "keys: the arrows walk the human (each press adds 0.3 m/s), space stops it; or drag "
    "its body (double-click it, then ctrl + right mouse button)",
    "video": "example: sea-mujoco video --scenario crossing --algo sea --out out/crossing.mp4\n"
    "example: sea-mujoco video --scenario crossing --compare --out out/compare.mp4\n"
    "example: sea-mujoco video --scenario crowd --camera showcase --panel --out out/crowd.mp4",
    "plot": "example: sea-mujoco plot out/run/episode_sea.npz --out out/run",
    "reproduce": "example: sea-mujoco reproduce --out out/paper\n"
    "example: sea-mujoco reproduce --index paper --out out/paper_index",
    "bench": "example: sea-mujoco bench --out out/bench.json",
    "synthesize": "example: sea-mujoco synthesize --robot unicycle --out out/unicycle_index.json",
    "robot": "example: sea-mujoco robot --robot path/to/robot.xml --out out/robot.json",
    "suite": "example: sea-mujoco suite list\n"
    "example: sea-mujoco suite run --domain unicycle --task crossing --filter sea "
    "--policy goal --episodes 5 --seed 0 --out out/suite.json",
    "sweep": "example: sea-mujoco sweep examples/sweeps/small.toml --out out/sweep --workers 2\n"
    "example: sea-mujoco sweep examples/sweeps/small.toml --out out/sweep_ray --ray local\n"
    "Run again on the same --out to resume: finished episodes are skipped.",
}


def load_config(path: str | None, index: str | None = None, robot: str | None = None) -> Config:
    """The config from a TOML file (every key a Config field), or the defaults.

    index "paper" starts from `Config.paper()` (the paper's index and set-up),
    "approach" (or None) from `Config()`; then come `robot`'s own defaults (its
    safety_index.json, `robots.defaults.robot_config`), then the file's values.

    Raises:
        SeaMujocoError: the file is missing, not TOML, or holds a bad value; the
            message names the file (a broken safety_index.json: that file).
    """
    base = robot_config(robot, index=index)  # a broken safety_index.json names itself
    if path is None:
        return base
    try:
        return base.updated(_config_file_values(path))
    except ConfigError as exc:
        raise ConfigError(f"config file {path!r}: {exc}") from None


def _config_file_values(path: str) -> dict:
    """The values of a config TOML file, checked against Config's fields (q as tuples)."""
    values = read_toml(path, "config file")
    for key, value in values.items():  # TOML arrays -> tuples (q)
        if isinstance(value, list):
            values[key] = tuple(tuple(v) if isinstance(v, list) else v for v in value)
    try:
        Config.from_mapping(values)  # names an unknown key or a bad value
    except ConfigError as exc:
        raise ConfigError(f"config file {path!r}: {exc}") from None
    return values


def _config(args: argparse.Namespace) -> Config:
    """The command's config: --index, the --robot's (or --domain's) defaults, --config."""
    robot = getattr(args, "robot", None) or getattr(args, "domain", None)
    return load_config(args.config, getattr(args, "index", None), robot)


def _write_json(path: str | Path, value) -> None:
    """Write valid JSON (null, never NaN), atomically."""
    from sea_mujoco.experiments.metrics import json_safe

    write_text(path, json.dumps(json_safe(value), indent=2) + "\n")


def cmd_reproduce(args: argparse.Namespace) -> int:
    from sea_mujoco.experiments.episode import metrics
    from sea_mujoco.experiments.experiment import run_paper
    from sea_mujoco.experiments.fig3 import simulate_fig3
    from sea_mujoco.viz import plots

    cfg = _config(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    logs = {algo: run_paper(cfg, algo, args.seed, args.robot) for algo in ("sea", "ssa")}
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


def experiment_from_args(args: argparse.Namespace):
    """The experiment of a command: --experiment FILE.toml (or the defaults), then the flags.

    Flags override the file: --robot, --scenario, --n-humans, --human-model, --track
    (repeatable; the tracks replace the humans), --start, --goal, --human-goals,
    --duration, --algo, --seed, --policy, --index; config values come from the file's
    [config], then --config FILE.toml, then --d-min and --set KEY=VALUE (repeatable).

    Raises:
        ConfigError: a bad value; the message names the flag or the key.
    """
    from sea_mujoco.experiments.experiment import Experiment

    exp = Experiment.from_toml(args.experiment) if args.experiment else Experiment()
    changes: dict = {}
    for flag in ("robot", "scenario", "n_humans", "human_model", "duration", "policy", "index"):
        value = getattr(args, flag, None)
        if value is not None:
            changes[flag] = value
    if getattr(args, "track", None):
        changes["humans"] = tuple({"kind": "track", "file": f} for f in args.track)
    if getattr(args, "start", None) is not None:
        changes["start"] = _floats(args.start, 3, "--start", "X,Y,THETA")
    if getattr(args, "goal", None) is not None:
        changes["goal"] = _floats(args.goal, 2, "--goal", "X,Y")
    goals = getattr(args, "human_goals", None)
    if goals is not None:
        if goals in ("unknown", "known", "scenario"):
            changes["human_goals"] = goals
        else:
            changes["human_goals"] = tuple(
                _floats(g, 2, "--human-goals", "X,Y;X,Y;...") for g in goals.split(";")
            )
    if getattr(args, "algo", None) is not None:
        changes["algorithms"] = (args.algo,)
    if getattr(args, "seed", None) is not None:
        changes["seeds"] = (args.seed,)
    config = dict(_config_file_values(args.config)) if args.config else {}
    if getattr(args, "d_min", None) is not None:
        config["d_min"] = args.d_min
    for item in getattr(args, "set", None) or ():
        key, value = _key_value(item)
        config[key] = value
    if config:
        changes["config"] = config
    try:
        return exp.replace(**changes) if changes else exp
    except ConfigError as exc:
        raise ConfigError(f"experiment: {exc}") from None


def _floats(text: str, n: int, flag: str, form: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{flag} must be {n} finite numbers {form}, got {text!r}")
    return values


def _key_value(item: str) -> tuple[str, object]:
    """KEY=VALUE of --set; VALUE is read as TOML (a number, true/false, a list), else text."""
    if "=" not in item:
        raise ConfigError(f"--set must be KEY=VALUE, got {item!r}")
    key, text = (part.strip() for part in item.split("=", 1))
    tomllib = _tomllib()
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text
    if isinstance(value, list):
        value = tuple(tuple(v) if isinstance(v, list) else v for v in value)
    return key, value


def config_changes(text: str) -> dict[str, object]:
    """The config changes of a scripts' `--set 'KEY=VALUE,KEY=VALUE'` (comma-separated),
    each VALUE read as the CLI's --set reads it (`_key_value`); "" gives {}.

    Raises:
        ConfigError: an item that is not KEY=VALUE.
    """
    return dict(_key_value(item) for item in text.split(",") if item)


def _tomllib():
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    return tomllib


def cmd_run(args: argparse.Namespace) -> int:
    from sea_mujoco.experiments.episode import metrics
    from sea_mujoco.viz import plots

    exp = experiment_from_args(args)
    cfg = exp.cfg()
    out = Path(args.out)
    for algo in exp.algorithms:
        for seed in exp.seeds:
            name = algo if len(exp.seeds) == 1 else f"{algo}_seed{seed}"
            _, log = exp.run(algo, seed)
            log.save(out / f"episode_{name}.npz", cfg)
            _write_json(out / f"metrics_{name}.json", metrics(log, cfg))
            plots.profiles({algo: log}, cfg, out / f"profiles_{name}.png")
            print((out / f"metrics_{name}.json").read_text(), end="")
    print(f"wrote the logs, metrics and profiles of {', '.join(exp.algorithms)} to {out}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from sea_mujoco.experiments.episode import metrics

    exp = experiment_from_args(args)
    if not args.experiment:
        exp = exp.replace(algorithms=("ssa", "sea", "none"))
    cfg = exp.cfg()
    seed = exp.seeds[0]
    results = {algo: metrics(exp.run(algo, seed)[1], cfg) for algo in exp.algorithms}
    algos = list(results)
    keys = list(results[algos[0]])
    print(f"{'metric':28s} " + " ".join(f"{a:>12s}" for a in algos))
    for key in keys:
        cells = [results[a][key] for a in algos]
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

    exp = experiment_from_args(args)
    path = make_video(
        args.out,
        exp.cfg(),
        algorithm=exp.algorithms[0],
        camera=args.camera,
        width=args.width,
        height=args.height,
        fps=args.fps,
        seed=exp.seeds[0],
        compare=args.compare,
        still=args.still,
        panel=args.panel,
        experiment=exp,
    )
    print(f"wrote {path}" + (f" and {args.still}" if args.still else ""))
    return 0


def cmd_interactive(args: argparse.Namespace) -> int:
    from sea_mujoco.experiments.episode import metrics
    from sea_mujoco.experiments.interactive import run_interactive

    exp = experiment_from_args(args)
    log = run_interactive(exp, exp.algorithms[0], exp.seeds[0], script=args.script)
    if args.out:
        cfg, out = exp.cfg(), Path(args.out)
        log.save(out / f"episode_{log.algorithm}.npz", cfg)
        _write_json(out / f"metrics_{log.algorithm}.json", metrics(log, cfg))
        print(f"wrote the log and metrics of {log.algorithm} to {out}")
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
    from sea_mujoco.experiments.metrics import aggregate, pooled_feasible_fraction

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
        "intervals": aggregate(rows),  # rates with Wilson 95% intervals, means with CIs
    }


def cmd_sweep(args: argparse.Namespace) -> int:
    from sea_mujoco.experiments import sweep
    from sea_mujoco.viz import sweep_plots

    if args.workers < 1:
        raise SeaMujocoError(f"--workers must be >= 1, got {args.workers}")
    experiment = sweep.load_experiment(args.experiment)
    if args.ray:
        sweep.import_ray()  # the clear error, before any work
    # The index, each robot's defaults, --config, then the file's [config] and [grid].
    if args.index:
        experiment = dataclasses.replace(experiment, index=args.index)
    if args.config:
        config = {**_config_file_values(args.config), **experiment.config}
        experiment = dataclasses.replace(experiment, config=config)
    out = Path(args.out)
    rows = sweep.run_sweep(experiment, out, args.workers, args.ray, progress=True)
    paths = sweep.write_outputs(experiment, rows, out)
    cells = sweep.summarize(rows, list(experiment.grid))
    paths["roc"] = sweep_plots.roc(cells, out / "roc.png")
    paths["bars"] = sweep_plots.bars(cells, out / "bars.png")
    print(paths["markdown"].read_text(), end="")
    names = ", ".join(p.name for p in paths.values())
    print(f"{len(rows)} episodes; wrote {names} to {out}")
    return 0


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

    def progress(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    result = synthesize(cfg, robot, envelope, args.samples, args.seed, progress=progress)
    chosen = dataclasses.replace(cfg, **result["parameters"])
    png = feasibility_map(chosen, robot, envelope, out.with_suffix(".png"))
    result = {"robot": args.robot, "map": png.name, **result}
    _write_json(out, result)
    keys = ("robot", "samples", "feasible_fraction", "escapable", "parameters")
    summary = {k: result[k] for k in keys}
    print(json.dumps({**summary, "adversarial": result["adversarial"]}, indent=2))
    print(f"wrote {out} and {png}")
    return 0


def cmd_robot(args: argparse.Namespace) -> int:
    from sea_mujoco.world.drive import RESPONSE_BAND, input_responses
    from sea_mujoco.world.scene import World

    world = World(args.robot, 1, _config(args))
    robot, desc = world.robot, world.robot.description
    responses = input_responses(world, args.fraction, args.duration)
    print(f"robot {desc.name!r}: {desc.kind} ({type(robot).__name__}), {desc.source}")
    print(f"  drive: {desc.drive or 'by role names'}; reference {list(desc.reference)} m")
    limits = {"v_max": robot.v_max, "a_max": robot.a_max, "omega_max": robot.omega_max}
    print("  " + ", ".join(f"{k} {v:g}" for k, v in {**limits, **desc.limits}.items()))
    print(f"  T_s {world.ts:g} s = {world.decimation} x {world.model.opt.timestep:g} s")
    print(
        f"step responses from rest, each input held {responses[0].duration:g} s at "
        f"{args.fraction:g} of its bound (mean change of the state entry it moves):"
    )
    print(f"  {'input':>10} {'asked':>8} {'entry':>6} {'modelled':>9} {'realised':>9} ratio")
    for r in responses:
        print(
            f"  {robot.input_names[r.input]:>10} {r.asked:+8.3f} "
            f"{robot.state_names[r.entry]:>6} {r.modelled:+9.3f} {r.realised:+9.3f} "
            f"{r.ratio:5.2f}" + ("  <- outside the band" if r.flagged else "")
        )
    flagged = [r for r in responses if r.flagged]
    if flagged:
        lo, hi = RESPONSE_BAND
        print(
            f"warning: {len(flagged)} of {len(responses)} responses lie outside "
            f"{lo:g}-{hi:g} x the model's: the servos do not realise the class model "
            "there, so the filter's rows describe another robot (see the README, "
            "Bring your own robot)"
        )
    if args.out:
        _write_json(
            args.out,
            {
                "robot": args.robot,
                "name": desc.name,
                "kind": desc.kind,
                "source": desc.source,
                "limits": limits,
                "ts": world.ts,
                "decimation": world.decimation,
                "responses": [
                    {
                        "input": robot.input_names[r.input],
                        "asked": r.asked,
                        "entry": robot.state_names[r.entry],
                        "duration": r.duration,
                        "modelled": r.modelled,
                        "realised": r.realised,
                        "ratio": r.ratio,
                        "flagged": r.flagged,
                    }
                    for r in responses
                ],
            },
        )
        print(f"wrote {args.out}")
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
        """The experiment as flags (`experiment_from_args`); unset flags keep the file's."""
        p.add_argument(
            "--experiment", help="TOML experiment file (examples/; the flags below override it)"
        )
        p.add_argument("--robot", help=ROBOT_HELP + " (default unicycle)")
        p.add_argument(
            "--scenario",
            help="crossing (default), head_on, overtaking, crowd, random, or paper (the "
            "paper's exact run)",
        )
        p.add_argument("--n-humans", type=int, help="number of humans (crowd, random)")
        p.add_argument(
            "--human-model", choices=("social_force", "orca"), help="reactive walkers' model"
        )
        p.add_argument(
            "--track",
            action="append",
            metavar="FILE.csv",
            help="replay a recorded track t,x,y as a human (repeatable; replaces the humans)",
        )
        p.add_argument("--start", metavar="X,Y,THETA", help="robot start (m, m, rad)")
        p.add_argument("--goal", metavar="X,Y", help="robot goal (m)")
        p.add_argument(
            "--human-goals",
            metavar="unknown|known|scenario|X,Y;...",
            help="what the robot is told of the humans' goals (default: unknown for given "
            "humans, the scenario's for its own)",
        )
        p.add_argument("--d-min", type=float, help="safe distance d_min (m)")
        p.add_argument(
            "--set",
            action="append",
            metavar="KEY=VALUE",
            help="any config field (docs/config.md), e.g. --set qp_rate=control (repeatable)",
        )
        p.add_argument("--policy", choices=("goal", "random"), help="reference policy")
        if algo:
            p.add_argument("--algo", choices=ALGORITHMS, help="default sea")
        p.add_argument("--seed", type=int, help="scenario and sensor-noise seed (default 0)")
        p.add_argument(
            "--duration", type=float, help="seconds of simulation (default: the scenario's)"
        )

    p = add(
        "run", "Run an experiment in MuJoCo; save the episode logs, metrics and plots.", cmd_run
    )
    scenario_options(p)
    p.add_argument("--out", default="out/run", help="output folder (created if missing)")
    p = add(
        "compare",
        "Run an experiment under SSA, SEA and no filter (or its algorithms); print the metrics.",
        cmd_compare,
    )
    scenario_options(p, algo=False)
    p.add_argument("--out", help="also write the metrics as JSON to this file")
    p = add(
        "interactive",
        "Open the MuJoCo viewer with the robot under SEA; move the human with the mouse or keys.",
        cmd_interactive,
    )
    scenario_options(p)
    p.add_argument(
        "--script",
        help="CSV t,key of scripted key presses (up, down, left, right, stop) instead of a person",
    )
    p.add_argument("--out", help="also save the log and metrics to this folder")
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
        help="robot of the MuJoCo world: " + ROBOT_HELP,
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
    p = add(
        "robot",
        "Describe a robot as the controller sees it, and how its servos realise the inputs.",
        cmd_robot,
    )
    p.add_argument("--robot", default="unicycle", help=ROBOT_HELP)
    p.add_argument("--fraction", type=float, default=0.5, help="input held, fraction of its bound")
    p.add_argument("--duration", type=float, default=1.0, help="seconds each input is held")
    p.add_argument("--out", help="also write the description and responses as JSON")
    p = add("suite", "List or run the dm_control tasks, with a safety filter.", cmd_suite)
    p.add_argument("action", choices=("list", "run"), help="list the tasks, or run episodes")
    p.add_argument(
        "--domain",
        default="unicycle",
        help=ROBOT_HELP,
    )
    p.add_argument("--task", default="crossing", help="scenario (see `suite list`)")
    p.add_argument("--filter", default="sea", choices=ALGORITHMS)
    p.add_argument("--policy", default="goal", choices=("goal", "random"))
    p.add_argument("--episodes", type=int, default=1)
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    p.add_argument("--out", help="also write the per-episode and total results as JSON")
    p = add(
        "sweep",
        "Run robots x tasks x algorithms x config grid x seeds from an experiment TOML file.",
        cmd_sweep,
    )
    p.add_argument("experiment", help="the experiment file (TOML; see the README, Sweeps)")
    p.add_argument("--out", required=True, help="output folder; an existing one is resumed")
    p.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="local worker processes (default: the CPU count); with --ray local, its CPUs",
    )
    p.add_argument(
        "--ray",
        metavar="ADDRESS",
        help="run on a Ray cluster at ADDRESS, or 'local' to start one here "
        '(pip install "sea_mujoco[ray]")',
    )
    p.epilog += (
        "\n--config/--index give the base config (--index over the experiment's index); "
        "the experiment's [config] and [grid] override it."
    )
    return parser


#: Flags whose value may start with "-" (a negative coordinate: --start -5,-5,0).
COORDINATE_FLAGS = ("--start", "--goal", "--human-goals")


def _join_coordinates(argv: list[str]) -> list[str]:
    """`--start -5,-5,0` as `--start=-5,-5,0`, which argparse reads as a value."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] in COORDINATE_FLAGS and i + 1 < len(argv):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of `sea-mujoco`; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(_join_coordinates(sys.argv[1:] if argv is None else list(argv)))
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
