"""Sweeps: robots x tasks x algorithms x parameter grids x seeds, locally or on Ray.

An experiment file (TOML, parsed by `parse_experiment`) names what to vary:

```toml
robots = ["unicycle"]              # suite domains (or `robot = "unicycle"`)
tasks = ["crossing", "head_on"]    # suite tasks (or `task = "crossing"`)
algorithms = ["sea", "ssa", "none"]
seeds = 20                         # 0..19; or a list [0, 5, 7]; or {start = 100, count = 20}
policy = "goal"                    # the reference policy: "goal" (43-44) or "random"
index = "approach"                 # base config: "approach" (Config()) or "paper" (Config.paper()),
                                   # then each robot's safety_index.json (robots.defaults)

[config]                           # fixed Config fields for every episode
ssa_margin = 0.3

[grid]                             # Config fields, each a list: the sweep runs their product
d_min = [1.5, 3.0]
```

One episode is `sea_mujoco.experiments.filter.run_filtered_episode` (called in
`run_episode` only). Common random numbers: an episode's seed is the seed of the
list, whatever the robot, algorithm or grid point, so every algorithm meets the
same humans and the same sensor noise for the same seed.

Each finished episode is appended as one JSON line to `DIR/episodes.jsonl`,
keyed by a hash of its parameters (robot, task, algorithm, policy, seed and the
full config): a sweep started again on the same folder skips what is there.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import statistics
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

from sea_mujoco.config import ALGORITHMS, Config
from sea_mujoco.errors import ConfigError, SeaMujocoError
from sea_mujoco.experiments.metrics import json_safe, pooled_feasible_fraction, wilson_interval
from sea_mujoco.files import read_toml
from sea_mujoco.robots.defaults import robot_config

#: The keys an experiment file may hold (top level), and its tables.
EXPERIMENT_KEYS = ("robots", "robot", "tasks", "task", "algorithms", "seeds", "policy", "index")
EXPERIMENT_TABLES = ("config", "grid")
POLICIES = ("goal", "random")
#: Per-episode columns that are wall-clock measurements: they differ from run to run.
TIMING_COLUMNS = ("mean_qp_us", "max_qp_us", "wall_s", "worker")
#: Files of a sweep folder.
RECORD_FILE = "episodes.jsonl"
#: One JSON line per invocation that ran episodes: when, how, how many, how long.
RUNS_FILE = "runs.jsonl"


@dataclasses.dataclass(frozen=True)
class Sweep:
    """What a sweep runs: the product of every tuple below (an experiment file's
    sweep; `experiments.experiment.Experiment` is one run's experiment).

    `grid` maps Config field names to the values to try (their product is the
    grid); `config` holds fixed Config fields; `index` picks the base config.
    """

    robots: tuple[str, ...]
    tasks: tuple[str, ...]
    algorithms: tuple[str, ...]
    seeds: tuple[int, ...]
    policy: str = "goal"
    index: str = "approach"
    config: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    grid: Mapping[str, tuple[Any, ...]] = dataclasses.field(default_factory=dict)

    def grid_points(self) -> list[dict[str, Any]]:
        """Every point of the grid as {field: value}, in file order ([{}] when no grid)."""
        names = list(self.grid)
        return [
            dict(zip(names, values, strict=True))
            for values in itertools.product(*self.grid.values())
        ]

    def base_config(self, robot: str | None = None, base: Config | None = None) -> Config:
        """The config before the grid: `base` (a whole Config, explicit), else `robot`'s
        defaults under the index (`robots.defaults.robot_config`), + the [config] table."""
        if base is None:
            return robot_config(robot, self.config, self.index)
        return base.updated(self.config)


class EpisodeSpec(NamedTuple):
    """One episode of a sweep: a cell (robot, task, algorithm, grid point) and a seed."""

    robot: str
    task: str
    algorithm: str
    policy: str
    seed: int
    params: tuple[tuple[str, Any], ...]  # the grid point, (field, value) in grid order
    cfg: Config

    @property
    def key(self) -> str:
        """A stable hash of everything that decides the episode's result."""
        what = {
            "robot": self.robot,
            "task": self.task,
            "algorithm": self.algorithm,
            "policy": self.policy,
            "seed": self.seed,
            "config": self.cfg.to_dict(),
        }
        return hashlib.sha1(json.dumps(what, sort_keys=True).encode()).hexdigest()[:20]


def _names(values: Mapping[str, Any], plural: str, singular: str, source: str) -> tuple[str, ...]:
    if plural in values and singular in values:
        raise ConfigError(f"{source}: give {plural!r} or {singular!r}, not both")
    if singular in values:
        value = [values[singular]]
    elif plural in values:
        value = values[plural]
    else:
        raise ConfigError(f"{source}: missing key {plural!r} (a list of names)")
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"{source}: {plural!r} must be a non-empty list of names, got {value!r}")
    if len(set(value)) != len(value):
        raise ConfigError(f"{source}: {plural!r} repeats a name: {value!r}")
    return tuple(value)


def _seeds(value: Any, source: str) -> tuple[int, ...]:
    if isinstance(value, bool):
        pass
    elif isinstance(value, int) and value >= 1:
        return tuple(range(value))
    elif isinstance(value, dict) and set(value) == {"start", "count"}:
        start, count = value["start"], value["count"]
        if all(isinstance(v, int) and not isinstance(v, bool) for v in (start, count)):
            if start >= 0 and count >= 1:
                return tuple(range(start, start + count))
    elif isinstance(value, list) and value:
        if all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in value):
            if len(set(value)) == len(value):
                return tuple(value)
    raise ConfigError(
        f"{source}: 'seeds' must be a count >= 1, a list of distinct seeds >= 0, or "
        f"{{start = S, count = N}}, got {value!r}"
    )


def _tuples(value: Any) -> Any:
    """TOML arrays -> tuples (the 2x2 `q`), so a value can be a Config field."""
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    return value


def parse_experiment(values: Mapping[str, Any], source: str = "experiment") -> Sweep:
    """A `Sweep` from a parsed TOML mapping; every name and value is checked.

    Raises:
        ConfigError: an unknown key, robot, task, algorithm or config field, a
            bad seed list, or a config value (fixed or on the grid) out of its
            range; the message starts with `source` and names the value.
    """
    from sea_mujoco import suite

    unknown = sorted(set(values) - set(EXPERIMENT_KEYS) - set(EXPERIMENT_TABLES))
    if unknown:
        raise ConfigError(
            f"{source}: unknown key(s) {unknown}; valid keys are "
            f"{sorted(EXPERIMENT_KEYS)} and the tables {list(EXPERIMENT_TABLES)}"
        )
    robots = _names(values, "robots", "robot", source)
    tasks = _names(values, "tasks", "task", source)
    for robot in robots:
        if robot not in suite.TASKS_BY_DOMAIN:
            raise ConfigError(
                f"{source}: unknown robot {robot!r}; valid robots are "
                f"{sorted(suite.TASKS_BY_DOMAIN)}"
            )
        for task in tasks:
            if task not in suite.TASKS_BY_DOMAIN[robot]:
                raise ConfigError(
                    f"{source}: unknown task {task!r} for robot {robot!r}; valid tasks are "
                    f"{sorted(suite.TASKS_BY_DOMAIN[robot])}"
                )
    algorithms = _names(values, "algorithms", "algorithm", source)
    for algo in algorithms:
        if algo not in ALGORITHMS:
            raise ConfigError(f"{source}: unknown algorithm {algo!r}; valid ones are {ALGORITHMS}")
    if "seeds" not in values:
        raise ConfigError(f"{source}: missing key 'seeds' (a count, a list or {{start, count}})")
    seeds = _seeds(values["seeds"], source)
    policy = values.get("policy", "goal")
    if policy not in POLICIES:
        raise ConfigError(f"{source}: policy must be one of {POLICIES}, got {policy!r}")
    index = values.get("index", "approach")
    if index not in ("approach", "paper"):
        raise ConfigError(f"{source}: index must be 'approach' or 'paper', got {index!r}")
    tables = {}
    for name in EXPERIMENT_TABLES:
        table = values.get(name, {})
        if not isinstance(table, dict):
            raise ConfigError(f"{source}: [{name}] must be a table of Config fields, got {table!r}")
        fields = {f.name for f in dataclasses.fields(Config)}
        bad = sorted(set(table) - fields)
        if bad:
            raise ConfigError(
                f"{source}: [{name}] has unknown config field(s) {bad}; valid ones are "
                f"{sorted(fields)}"
            )
        tables[name] = {k: _tuples(v) for k, v in table.items()}
    grid = {}
    for name, value in tables["grid"].items():
        if not isinstance(value, tuple) or not value:
            raise ConfigError(
                f"{source}: [grid] {name} must be a non-empty list of values, got {value!r}"
            )
        if len(set(value)) != len(value):
            raise ConfigError(f"{source}: [grid] {name} repeats a value: {list(value)!r}")
        grid[name] = value
    both = sorted(set(grid) & set(tables["config"]))
    if both:
        raise ConfigError(f"{source}: field(s) {both} are in both [config] and [grid]")
    experiment = Sweep(robots, tasks, algorithms, seeds, policy, index, tables["config"], grid)
    try:  # every config of the grid is built (and validated) before any work
        for robot in robots:
            base = experiment.base_config(robot)
            for point in experiment.grid_points():
                dataclasses.replace(base, **point)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    return experiment


def load_experiment(path: str | Path) -> Sweep:
    """`parse_experiment` of a TOML file.

    Raises:
        SeaMujocoError: the file is missing. ConfigError: it is not TOML, or
            `parse_experiment` refuses it; the message names the file.
    """
    values = read_toml(path, "experiment file")
    return parse_experiment(values, f"experiment file {str(path)!r}")


def plan(experiment: Sweep, base: Config | None = None) -> list[EpisodeSpec]:
    """Every episode of the experiment, seeds innermost (robot, task, grid point, algorithm).

    Each robot's episodes start from its own defaults (`Sweep.base_config`) unless
    `base` is given.
    """
    out = []
    bases = {robot: experiment.base_config(robot, base) for robot in experiment.robots}
    for robot, task, point in itertools.product(
        experiment.robots, experiment.tasks, experiment.grid_points()
    ):
        cfg = dataclasses.replace(bases[robot], **point)
        params = tuple(point.items())
        for algo in experiment.algorithms:
            for seed in experiment.seeds:  # the same seeds for every cell: common random numbers
                out.append(EpisodeSpec(robot, task, algo, experiment.policy, seed, params, cfg))
    return out


def run_episode(spec: EpisodeSpec) -> dict[str, Any]:
    """One episode (the adapter to the loop): its metrics, its parameters, wall_s and worker."""
    from sea_mujoco.experiments.filter import run_filtered_episode

    t0 = time.perf_counter()
    metrics = run_filtered_episode(
        spec.robot, spec.task, spec.algorithm, spec.policy, spec.seed, spec.cfg
    )
    wall = time.perf_counter() - t0
    return json_safe(
        {
            "key": spec.key,
            "robot": spec.robot,
            "task": spec.task,
            "algorithm": spec.algorithm,
            "policy": spec.policy,
            "seed": spec.seed,
            "params": dict(spec.params),
            **metrics,
            "wall_s": wall,
            "worker": os.getpid(),
        }
    )


# --- runners: local process pool, or Ray -----------------------------------------


class LocalRunner:
    """Runs episodes in this process (workers=1) or in a pool of spawned processes.

    Each spawned worker imports the package and loads numba's cached code on its
    first episode (about 1.5-2.5 s here, once per worker).
    """

    def __init__(self, workers: int) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ConfigError(f"workers must be an integer >= 1, got {workers!r}")
        self.workers = workers
        self._pool = None
        if workers > 1:
            ctx = multiprocessing.get_context("spawn")  # no fork of a process holding threads
            self._pool = concurrent.futures.ProcessPoolExecutor(workers, mp_context=ctx)

    def run(self, specs: Sequence[EpisodeSpec]) -> Iterator[dict[str, Any]]:
        """Yield each episode's row as it finishes (any order)."""
        if self._pool is None:
            for spec in specs:
                yield run_episode(spec)
            return
        futures = [self._pool.submit(run_episode, spec) for spec in specs]
        try:
            for future in concurrent.futures.as_completed(futures):
                yield future.result()
        finally:
            for future in futures:
                future.cancel()

    def close(self) -> None:
        """Stop the pool (running episodes are abandoned)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> LocalRunner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def import_ray():
    """The `ray` module, or a SeaMujocoError that says how to install it."""
    try:
        import ray
    except ImportError:
        raise SeaMujocoError(
            "--ray needs the optional package 'ray': pip install \"sea_mujoco[ray]\""
        ) from None
    return ray


class RayRunner:
    """Runs episodes as Ray tasks (one CPU each).

    address "local" starts a private cluster of `workers` CPUs on the loopback
    address (stopped on close); any other address joins that cluster
    (`ray.init(address=...)`; e.g. "auto" or "127.0.0.1:6379"), whose nodes need
    this package installed.
    """

    def __init__(self, address: str, workers: int) -> None:
        ray = import_ray()
        self._ray = ray
        if address == "local":
            ray.init(
                address="local",  # a new cluster, even where another one is running
                num_cpus=workers,
                include_dashboard=False,
                _node_ip_address="127.0.0.1",
                log_to_driver=False,
            )
        else:
            ray.init(address=address, log_to_driver=False)
        self._task = ray.remote(num_cpus=1)(run_episode)

    def run(self, specs: Sequence[EpisodeSpec]) -> Iterator[dict[str, Any]]:
        """Yield each episode's row as it finishes (any order)."""
        pending = [self._task.remote(spec) for spec in specs]
        try:
            while pending:
                done, pending = self._ray.wait(pending, num_returns=1)
                yield self._ray.get(done[0])
        finally:
            for ref in pending:
                self._ray.cancel(ref)

    def close(self) -> None:
        """Disconnect from (and, for "local", stop) the cluster."""
        self._ray.shutdown()

    def __enter__(self) -> RayRunner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# --- the record of finished episodes ---------------------------------------------


def read_lines(path: str | Path) -> list[dict[str, Any]]:
    """The JSON objects of a JSON-lines file; a torn line (an interrupted write) is skipped."""
    p = Path(path)
    if not p.is_file():
        return []
    out = []
    for line in p.read_text().splitlines():
        try:
            value = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(value, dict):
            out.append(value)
    return out


def read_records(path: str | Path) -> dict[str, dict[str, Any]]:
    """Rows of an append-only record by key (a torn line is skipped; the last row of a key wins)."""
    return {row["key"]: row for row in read_lines(path) if "key" in row}


def run_sweep(
    experiment: Sweep,
    out: str | Path,
    workers: int = 1,
    ray: str | None = None,
    base: Config | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run the episodes of `experiment` not yet recorded in `out`; returns every row of it.

    Rows come back in plan order (robot, task, grid point, algorithm, seed). Each
    finished episode is appended to `out/episodes.jsonl` at once, so an
    interrupted sweep loses only the episodes that were running; each invocation
    that ran episodes appends its wall time to `out/runs.jsonl`, interrupted or not.
    """
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    record = out / RECORD_FILE
    specs = plan(experiment, base)
    done = read_records(record)
    todo = [s for s in specs if s.key not in done]
    if todo:
        runner = RayRunner(ray, workers) if ray else LocalRunner(workers)
        bar = tqdm(
            total=len(specs),
            initial=len(specs) - len(todo),
            desc="episodes",
            unit="ep",
            disable=not progress,
            file=sys.stderr,
        )
        run = {
            "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "workers": workers,
            "ray": ray,
            "episodes_run": 0,
            "finished": False,
        }
        t0 = time.perf_counter()
        try:
            with runner, bar, record.open("a") as f:
                if record.stat().st_size and not record.read_text().endswith("\n"):
                    f.write("\n")  # a torn last line stays on its own
                for row in runner.run(todo):
                    f.write(json.dumps(row) + "\n")
                    f.flush()
                    done[row["key"]] = row
                    run["episodes_run"] += 1
                    bar.update(1)
            run["finished"] = True
        finally:
            run["wall_s"] = time.perf_counter() - t0
            with (out / RUNS_FILE).open("a") as f:
                f.write(json.dumps(run) + "\n")
    return [done[s.key] for s in specs]


# --- tables and the summary -------------------------------------------------------


def tidy(rows: Iterable[Mapping[str, Any]], grid: Sequence[str]) -> list[dict[str, Any]]:
    """One flat dict per episode: the cell, each grid field as its own column, the metrics."""
    out = []
    for row in rows:
        flat = {k: row[k] for k in ("robot", "task", "algorithm", "policy", "seed")}
        flat.update({name: row["params"][name] for name in grid})
        flat.update({k: v for k, v in row.items() if k not in flat and k not in ("params",)})
        out.append(flat)
    return out


def write_table(rows: list[dict[str, Any]], out: str | Path) -> Path:
    """Write tidy rows as `out/episodes.parquet` when pyarrow is installed, else CSV."""
    import csv

    from sea_mujoco.files import atomic_path

    out = Path(out)
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        path = out / "episodes.csv"
        with atomic_path(path) as tmp, tmp.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else [])
            writer.writeheader()
            writer.writerows(
                {k: ("" if v is None else _cell_value(v)) for k, v in r.items()} for r in rows
            )
        return path
    path = out / "episodes.parquet"
    columns = {k: [_cell_value(r[k]) for r in rows] for k in (rows[0] if rows else {})}
    with atomic_path(path) as tmp:
        pq.write_table(pa.table(columns), tmp)
    return path


def _cell_value(value: Any) -> Any:
    """A value for a table column: tuples (the 2x2 q) as text."""
    return json.dumps(value) if isinstance(value, (list, tuple, dict)) else value


def wilson(successes: int, n: int) -> tuple[float | None, float | None]:
    """Wilson score 95% interval of a binomial rate (`metrics.wilson_interval`);
    (None, None) when n = 0."""
    if n == 0:
        return None, None
    return wilson_interval(successes, n)


def _median(values: Iterable[float | None]) -> float | None:
    values = [v for v in values if v is not None and math.isfinite(v)]
    return statistics.median(values) if values else None


def _rate(rows: Sequence[Mapping[str, Any]], test: Callable[[Mapping[str, Any]], bool]) -> dict:
    k = sum(bool(test(r)) for r in rows)
    low, high = wilson(k, len(rows))
    return {"rate": k / len(rows) if rows else None, "count": k, "ci95": [low, high]}


def summarize(rows: Sequence[Mapping[str, Any]], grid: Sequence[str]) -> list[dict[str, Any]]:
    """One entry per cell (robot, task, grid point, algorithm), in the rows' order.

    Rates with Wilson 95% intervals: `success` (reached the goal), `collision`
    (at least one collision event), `at_fault_collision`. Medians over the
    cell's episodes: `time_to_goal_s` (of the episodes that reached the goal),
    `min_distance_m`, `mean_intervention`, `steps`. `feasible_fraction` is pooled
    over the active steps of all its episodes.
    """
    cells: dict[tuple, list[Mapping[str, Any]]] = {}
    for row in rows:
        cell = (row["robot"], row["task"], tuple(row["params"][g] for g in grid), row["algorithm"])
        cells.setdefault(cell, []).append(row)
    out = []
    for (robot, task, point, algo), members in cells.items():
        out.append(
            json_safe(
                {
                    "robot": robot,
                    "task": task,
                    "algorithm": algo,
                    "params": dict(zip(grid, point, strict=True)),
                    "episodes": len(members),
                    "success": _rate(members, lambda r: r["reached_goal"]),
                    "collision": _rate(members, lambda r: r["collision_events"] > 0),
                    "at_fault_collision": _rate(
                        members, lambda r: r["at_fault_collision_events"] > 0
                    ),
                    "time_to_goal_s": _median(r["time_to_goal"] for r in members),
                    "min_distance_m": _median(r["min_distance"] for r in members),
                    "mean_intervention": _median(r["mean_intervention"] for r in members),
                    "steps": _median(r["steps"] for r in members),
                    "feasible_fraction": pooled_feasible_fraction(members),
                }
            )
        )
    return out


def summary_markdown(cells: Sequence[Mapping[str, Any]], grid: Sequence[str]) -> str:
    """The summary as a Markdown table (rates in %, with their 95% intervals)."""

    def rate(r: Mapping[str, Any]) -> str:
        low, high = r["ci95"]
        return f"{100 * r['rate']:.1f} [{100 * low:.1f}, {100 * high:.1f}]"

    def num(x: float | None, fmt: str) -> str:
        return "-" if x is None else format(x, fmt)

    head = ["robot", "task", *grid, "algorithm", "n", "success % [95% CI]", "collision % [95% CI]"]
    head += ["at fault %", "median time to goal (s)", "median min dist (m)", "feasible"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in cells:
        cols = [c["robot"], c["task"], *(str(c["params"][g]) for g in grid), c["algorithm"]]
        cols += [str(c["episodes"]), rate(c["success"]), rate(c["collision"])]
        cols += [f"{100 * c['at_fault_collision']['rate']:.1f}"]
        cols += [num(c["time_to_goal_s"], ".1f"), num(c["min_distance_m"], ".2f")]
        cols += [num(c["feasible_fraction"], ".3f")]
        lines.append("| " + " | ".join(cols) + " |")
    return "\n".join(lines) + "\n"


def write_outputs(
    experiment: Sweep, rows: list[dict[str, Any]], out: str | Path
) -> dict[str, Path]:
    """The table, `summary.json` (cells + run facts), `summary.md`; returns their paths.

    The run facts: `runs` (the invocations of `out/runs.jsonl`) and `wall_s`,
    their total wall time (s), so a sweep resumed in parts reports all of them.
    """
    from sea_mujoco.files import write_text

    out = Path(out)
    grid = list(experiment.grid)
    cells = summarize(rows, grid)
    runs = [r for r in read_lines(out / RUNS_FILE) if "wall_s" in r]
    meta = {
        "episodes": len(rows),
        "wall_s": sum(r["wall_s"] for r in runs),
        "runs": runs,
        "episode_wall_s_median": _median(r["wall_s"] for r in rows),
        "workers_seen": len({r["worker"] for r in rows}),
        "grid": grid,
        "experiment": dataclasses.asdict(experiment),
    }
    paths = {"table": write_table(tidy(rows, grid), out)}
    paths["summary"] = write_text(
        out / "summary.json", json.dumps(json_safe({**meta, "cells": cells}), indent=2) + "\n"
    )
    paths["markdown"] = write_text(out / "summary.md", summary_markdown(cells, grid))
    return paths
