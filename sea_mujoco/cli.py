"""The `sea-mujoco` command line.

Exit codes: 0 on success, 2 on bad usage or bad input (the message names the value).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from sea_mujoco.config import Config
from sea_mujoco.errors import SeaMujocoError

EXAMPLES = {
    "reproduce": "example: sea-mujoco reproduce --out out/paper",
    "bench": "example: sea-mujoco bench --out out/bench.json",
}


def load_config(path: str | None) -> Config:
    """The config from a TOML file (every key a Config field), or the defaults."""
    if path is None:
        return Config()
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
    return Config.from_mapping(values)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from sea_mujoco import plots
    from sea_mujoco.episode import metrics, run_episode, run_numeric
    from sea_mujoco.fig3 import simulate_fig3
    from sea_mujoco.humans import paper_human
    from sea_mujoco.world import World

    cfg = load_config(args.config)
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
    plots.fig3(r3, out / "fig3_msee.png")
    plots.trajectories(logs, cfg, out / "fig5_trajectories.png")
    plots.profiles(logs, cfg, out / "fig6_profiles.png")
    plots.prediction_error(logs["sea"], out / "fig7_prediction_error.png")
    for algo, log in logs.items():
        log.save(out / f"episode_{algo}.npz", cfg)
    (out / "metrics.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    print(f"wrote figures, logs and metrics.json to {out}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from sea_mujoco.bench import run_benchmarks

    result = run_benchmarks(load_config(args.config), quick=args.quick)
    text = json.dumps(result, indent=2)
    print(text)
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text + "\n")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(
        prog="sea-mujoco",
        description="Safe Set (SSA) and Safe Exploration (SEA) for human-robot interaction.",
    )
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
        p.set_defaults(func=fn)
        return p

    p = add(
        "reproduce", "Reproduce the paper's Figs. 3, 5, 6, 7 and write metrics.json.", cmd_reproduce
    )
    p.add_argument("--out", default="out/paper", help="output folder (created if missing)")
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed (default 0)")
    p.add_argument(
        "--robot",
        default="unicycle",
        help="robot of the MuJoCo world (unicycle, diff_drive), or 'numeric' for no physics",
    )
    p = add("bench", "Benchmark the QP and the controller step; print medians (us).", cmd_bench)
    p.add_argument("--out", help="also write the results as JSON to this file")
    p.add_argument("--quick", action="store_true", help="fewer repetitions (for smoke tests)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of `sea-mujoco`; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (SeaMujocoError, ValueError, FileNotFoundError) as exc:
        print(f"sea-mujoco {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
