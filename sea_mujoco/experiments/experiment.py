"""The experiment as data: a TOML file (or the same as CLI flags) -> episodes of the one loop.

An experiment names the robot, the humans, the robot's start and goal, the
humans' goals, the duration, the algorithms, the seeds, the policy and any
config field. Keys of a TOML experiment file (all optional; `examples/` has
complete files):

    robot = "unicycle"            # or diff_drive, or any registered robot
    scenario = "crossing"         # world.scenarios.ALL_SCENARIOS: start, goal and humans
    n_humans = 6                  # crowd and random only
    human_model = "orca"          # their reactive walkers: social_force or orca
    start = [-5.0, -5.0, 0.0]     # x, y (m), theta (rad)
    goal = [6.0, 6.0]             # x, y (m)
    human_goals = "unknown"       # "scenario", "unknown", "known" or [[x, y], ...]
    duration = 30.0               # s (default: the scenario's time limit)
    algorithms = ["sea", "ssa"]
    seeds = [0, 1, 2]
    policy = "goal"               # goal (the baseline (43-44)) or random
    terminate = false             # end at the first collision or at the goal
    index = "approach"            # or "paper": start from Config.paper()
    [config]                      # any Config field (docs/config.md)
    d_min = 3.0
    [[humans]]                    # replaces the scenario's humans; repeat for more
    kind = "track"                # track, waypoints, social_force, orca, interactive, paper
    file = "walk.csv"             # relative to the experiment file

The humans' goals are unknown to the robot by default when the humans are
given (tracks, walkers); a built-in scenario's humans keep the goals the
scenario declares ("scenario", the paper's footnote 2). "known" gives the
robot each given human's true goal (a track's last sample, the last waypoint,
a walker's goal).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sea_mujoco.config import ALGORITHMS, Config
from sea_mujoco.errors import ConfigError
from sea_mujoco.experiments.episode import EpisodeLog, run_episode
from sea_mujoco.experiments.filter import POLICIES, SafetyFilter, make_policy
from sea_mujoco.files import read_toml
from sea_mujoco.robots.defaults import robot_config
from sea_mujoco.world.humans import (
    HumanMotion,
    InteractiveHuman,
    OrcaCrowd,
    ReactiveHuman,
    TrackHuman,
    WaypointHuman,
    paper_human,
)
from sea_mujoco.world.scenarios import (
    ALL_SCENARIOS,
    N_HUMANS,
    REACTIVE_MODELS,
    SIZED,
    Scenario,
)

#: Kinds of a [[humans]] entry and the keys each takes (besides `kind`).
HUMAN_KINDS = {
    "track": ("file",),
    "waypoints": ("points", "durations", "start_time", "overshoot"),
    "social_force": ("start", "goal", "speed"),
    "orca": ("start", "goal", "speed"),
    "interactive": ("start",),
    "paper": (),
}
#: The keys a kind cannot do without.
_REQUIRED = {
    "track": ("file",),
    "waypoints": ("points", "durations"),
    "social_force": ("start", "goal"),
    "orca": ("start", "goal"),
    "interactive": ("start",),
}
HUMAN_GOALS = ("scenario", "unknown", "known")


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One experiment (see the module docstring for each field's meaning and units).

    Construct with keywords or `from_mapping` / `from_toml`; values are checked
    there and a bad one raises `ConfigError` naming the key.
    """

    robot: str = "unicycle"
    scenario: str = "crossing"
    n_humans: int | None = None
    human_model: str = "social_force"
    humans: tuple[Mapping[str, Any], ...] = ()
    start: tuple[float, float, float] | None = None
    goal: tuple[float, float] | None = None
    human_goals: str | tuple[tuple[float, float], ...] | None = None
    duration: float | None = None
    algorithms: tuple[str, ...] = ("sea",)
    seeds: tuple[int, ...] = (0,)
    policy: str = "goal"
    terminate: bool = False
    index: str | None = None
    config: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.scenario not in ALL_SCENARIOS:
            raise ConfigError(
                f"scenario {self.scenario!r} is unknown; valid ones are {sorted(ALL_SCENARIOS)}"
            )
        if self.n_humans is not None:
            if self.scenario not in SIZED:
                raise ConfigError(
                    f"n_humans is for the scenarios {SIZED}; {self.scenario!r} has "
                    f"{N_HUMANS.get(self.scenario, 1)}"
                )
            if isinstance(self.n_humans, bool) or int(self.n_humans) != self.n_humans:
                raise ConfigError(f"n_humans must be an integer >= 1, got {self.n_humans!r}")
            if self.n_humans < 1:
                raise ConfigError(f"n_humans must be an integer >= 1, got {self.n_humans!r}")
        if self.human_model not in REACTIVE_MODELS:
            raise ConfigError(
                f"human_model must be one of {REACTIVE_MODELS}, got {self.human_model!r}"
            )
        object.__setattr__(self, "humans", tuple(_check_human(h) for h in self.humans))
        if self.start is not None:
            object.__setattr__(self, "start", _numbers(self.start, 3, "start", "X,Y,THETA"))
        if self.goal is not None:
            object.__setattr__(self, "goal", _numbers(self.goal, 2, "goal", "X,Y"))
        goals = self.human_goals
        if goals is not None and not isinstance(goals, str):
            goals = tuple(_numbers(g, 2, "human_goals", "[x, y]") for g in goals)
            object.__setattr__(self, "human_goals", goals)
        elif goals is not None and goals not in HUMAN_GOALS:
            raise ConfigError(
                f"human_goals must be one of {HUMAN_GOALS} or [[x, y], ...], got {goals!r}"
            )
        if self.duration is not None and not (
            isinstance(self.duration, (int, float)) and 0 < self.duration < float("inf")
        ):
            raise ConfigError(f"duration must be a number of seconds > 0, got {self.duration!r}")
        algorithms = tuple(self.algorithms)
        bad = [a for a in algorithms if a not in ALGORITHMS]
        if bad or not algorithms:
            raise ConfigError(f"algorithms must be among {ALGORITHMS}, got {list(algorithms)}")
        object.__setattr__(self, "algorithms", algorithms)
        seeds = tuple(self.seeds)
        if not seeds or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds):
            raise ConfigError(f"seeds must be a non-empty list of integers, got {list(seeds)}")
        object.__setattr__(self, "seeds", seeds)
        if self.policy not in POLICIES:
            raise ConfigError(f"policy must be one of {POLICIES}, got {self.policy!r}")
        if not isinstance(self.terminate, bool):
            raise ConfigError(f"terminate must be true or false, got {self.terminate!r}")
        if self.index not in (None, "approach", "paper"):
            raise ConfigError(f"index must be 'approach' or 'paper', got {self.index!r}")
        self.cfg()  # names a bad or unknown config key now, not mid-run
        n = self.human_count
        if isinstance(self.human_goals, tuple) and len(self.human_goals) != n:
            raise ConfigError(f"human_goals has {len(self.human_goals)} goals for {n} humans")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], base_dir: str | Path = ".") -> Experiment:
        """An experiment from a parsed TOML table; track files are relative to base_dir.

        Raises:
            ConfigError: an unknown key (listing the valid ones) or a bad value.
        """
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ConfigError(
                f"unknown experiment key(s) {unknown}; valid keys are {sorted(known)}"
            )
        values = dict(values)
        humans = []
        for h in values.get("humans", ()):
            h = dict(h)
            if h.get("kind") == "track" and "file" in h:
                h["file"] = str(Path(base_dir) / h["file"])
            humans.append(h)
        values["humans"] = tuple(humans)
        for key in ("algorithms", "seeds"):
            if key in values:
                values[key] = tuple(values[key]) if isinstance(values[key], list) else values[key]
        config = dict(values.get("config", {}))
        for key, value in config.items():  # TOML arrays -> tuples (q)
            if isinstance(value, list):
                config[key] = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        values["config"] = config
        return cls(**values)

    @classmethod
    def from_toml(cls, path: str | Path) -> Experiment:
        """Read an experiment file (module docstring).

        Raises:
            ConfigError: the file is missing, not TOML, or holds a bad value; the
                message names the file.
        """
        path = Path(path)
        values = read_toml(path, "experiment file")
        try:
            return cls.from_mapping(values, path.parent)
        except ConfigError as exc:
            raise ConfigError(f"experiment file {str(path)!r}: {exc}") from None

    def replace(self, **changes: Any) -> Experiment:
        """A copy with `changes` (re-validated); `config` entries merge into the current ones."""
        if "config" in changes:
            changes["config"] = {**self.config, **changes["config"]}
        return dataclasses.replace(self, **changes)

    def cfg(self) -> Config:
        """The config: the robot's defaults under the index (`robots.defaults.robot_config`:
        Config() or Config.paper(), then its safety_index.json), with `config` applied."""
        return robot_config(self.robot, self.config, self.index)

    @property
    def human_count(self) -> int:
        """K: the given humans, or the scenario's."""
        if self.humans:
            return len(self.humans)
        if self.n_humans is not None:
            return int(self.n_humans)
        return N_HUMANS.get(self.scenario, 1)

    def draw(self, random) -> Scenario:
        """One episode's scenario (the task calls it with its random source)."""
        kwargs: dict[str, Any] = {}
        if self.scenario in SIZED:
            kwargs["model"] = self.human_model
            if self.n_humans is not None:
                kwargs["n_humans"] = int(self.n_humans)
        base = ALL_SCENARIOS[self.scenario](random, **kwargs)
        start = base.start if self.start is None else np.array(self.start, dtype=float)
        goal = base.goal if self.goal is None else np.array(self.goal, dtype=float)
        if self.humans:
            humans, true_goals = _make_humans(self.humans)
            default = "unknown"
        else:
            humans, true_goals, default = base.humans, base.human_goals, "scenario"
        mode = default if self.human_goals is None else self.human_goals
        if isinstance(mode, tuple):
            goals = np.array(mode, dtype=float)
        elif mode == "unknown":
            goals = None
        elif mode == "scenario":
            goals = base.human_goals if not self.humans else None
        else:  # known
            goals = None if true_goals is None else np.array(true_goals, dtype=float)
        limit = base.time_limit if self.duration is None else float(self.duration)
        return Scenario(start, goal, humans, goals, limit)

    def environment(self, algorithm: str, seed: int) -> SafetyFilter:
        """The loop's environment for one episode: the task seeded by `seed`, wrapped by
        the safety filter `algorithm`."""
        from sea_mujoco.tasks.hri import make_environment

        cfg = self.cfg()
        limit = self.duration
        if limit is None:
            limit = ALL_SCENARIOS[self.scenario](np.random.RandomState(seed)).time_limit
        env = make_environment(
            self.robot,
            self.draw,
            time_limit=limit,
            random=seed,
            cfg=cfg,
            n_humans=self.human_count,
            terminate=self.terminate,
        )
        return SafetyFilter(env, algorithm, cfg)

    def run(self, algorithm: str, seed: int, on_step=None) -> tuple[SafetyFilter, EpisodeLog]:
        """One episode through the one loop; returns (environment, log)."""
        env = self.environment(algorithm, seed)
        log = run_episode(env, make_policy(self.policy, env.cfg, seed, env), on_step)
        log.meta.update(seed=seed, robot=self.robot, scenario=self.scenario, policy=self.policy)
        return env, log


def paper_experiment(
    robot: str = "unicycle", index: str | None = None, **config: Any
) -> Experiment:
    """The paper's run (Sec. VI-C) on `robot`: scenario "paper", SSA and SEA, full 300 steps."""
    return Experiment(
        robot=robot, scenario="paper", algorithms=("ssa", "sea"), index=index, config=config
    )


def run_paper(
    cfg: Config,
    algorithm: str,
    seed: int = 0,
    robot: str = "unicycle",
    duration: float | None = None,
) -> EpisodeLog:
    """The paper's run under `cfg` (all fields used as given) for one algorithm and noise
    seed; `duration` (s) cuts it short of its 30 s."""
    exp = Experiment(robot=robot, scenario="paper", duration=duration, config=cfg.to_dict())
    return exp.run(algorithm, seed)[1]


def _numbers(value: Any, n: int, name: str, form: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be {n} numbers {form}, got {value!r}") from None
    if len(out) != n or not all(np.isfinite(out)):
        raise ConfigError(f"{name} must be {n} finite numbers {form}, got {value!r}")
    return out


def _check_human(spec: Mapping[str, Any]) -> Mapping[str, Any]:
    spec = dict(spec)
    kind = spec.get("kind")
    if kind not in HUMAN_KINDS:
        raise ConfigError(f"a human's kind must be one of {sorted(HUMAN_KINDS)}, got {kind!r}")
    extra = sorted(set(spec) - {"kind", *HUMAN_KINDS[kind]})
    if extra:
        raise ConfigError(
            f"unknown key(s) {extra} for a {kind} human; valid keys are {HUMAN_KINDS[kind]}"
        )
    missing = [key for key in _REQUIRED.get(kind, ()) if key not in spec]
    if missing:
        raise ConfigError(f"a {kind} human needs {missing}")
    if kind == "track":
        TrackHuman(spec["file"])  # names a missing or malformed file now
    for key in ("start", "goal"):
        if key in spec:
            spec[key] = _numbers(spec[key], 2, f"a {kind} human's {key}", "[x, y]")
    return spec


def _make_humans(
    specs: Sequence[Mapping[str, Any]],
) -> tuple[list[HumanMotion], np.ndarray]:
    """Fresh motion sources for the specs, and each one's true goal (K, 2)."""
    humans: list[HumanMotion | None] = [None] * len(specs)
    goals = np.zeros((len(specs), 2))
    orca = [j for j, s in enumerate(specs) if s["kind"] == "orca"]
    if orca:  # the ORCA walkers of one experiment avoid each other: one crowd
        crowd = OrcaCrowd(
            [specs[j]["start"] for j in orca],
            [specs[j]["goal"] for j in orca],
            [float(specs[j].get("speed", 1.0)) for j in orca],
        )
        for i, j in enumerate(orca):
            humans[j], goals[j] = crowd.human(i), specs[j]["goal"]
    makers: dict[str, Callable[[Mapping[str, Any]], tuple[HumanMotion, Any]]] = {
        "track": _track,
        "waypoints": _waypoints,
        "social_force": lambda s: (
            ReactiveHuman(s["start"], s["goal"], speed=float(s.get("speed", 1.0))),
            s["goal"],
        ),
        "interactive": lambda s: (InteractiveHuman(s["start"]), s["start"]),
        "paper": lambda s: (paper_human(), (-5.0, 5.0)),
    }
    for j, spec in enumerate(specs):
        if spec["kind"] != "orca":
            humans[j], goals[j] = makers[spec["kind"]](spec)
    return humans, goals


def _track(spec: Mapping[str, Any]) -> tuple[HumanMotion, np.ndarray]:
    h = TrackHuman(spec["file"])
    return h, h.xy[-1]


def _waypoints(spec: Mapping[str, Any]) -> tuple[HumanMotion, np.ndarray]:
    h = WaypointHuman(
        spec["points"],
        spec["durations"],
        start_time=float(spec.get("start_time", 0.0)),
        overshoot=float(spec.get("overshoot", 0.0)),
    )
    return h, np.asarray(spec["points"][-1], dtype=float)
