"""Walkers faster than the suite's against a robot in MuJoCo, under SEA and SSA.

Usage: python scripts/fast_walkers.py [--episodes N] [--first F] [--index approach|paper]
       [--tracks | --recorded FILE] [--robot R] [--track-noise M] [--walkers K]
       [--set KEY=VALUE,...] [--workers N]

Each episode: the robot crosses a 7 m circle through its centre; 2 humans walk
min-jerk segments between random waypoints in [-8, 8]^2 with peak speeds of
0.8-3 m/s (what recorded walkers reach), each starting at least START_CLEARANCE
from the robot (a walker drawn on top of it is drawn again). With --tracks the
walkers are recorded-style CSV tracks instead (`track_walker`): samples every
TRACK_PERIOD with 3 cm of noise, read back through the `track` human (linear
interpolation, so the velocity jumps at each sample), aiming at points near the
robot's path at 0.5-2.5 m/s, sometimes pausing. With --recorded FILE the walkers
are recorded pedestrians (`recorded_episode`): FILE in the ETH/UCY format (frame,
pedestrian, x, y per line, whitespace-separated, a frame every 0.4 s), the robot
crossing the scene where a recorded pedestrian walks, among everyone recorded there
then. Prints collision
events, at-fault events, the pooled feasible fraction, the evasive steps
(`Config.evasion`), goals reached, the episodes below d_min and the smallest
distance, and the episodes with contacts.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import multiprocessing
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from sea_mujoco.cli import config_changes  # noqa: E402
from sea_mujoco.experiments.episode import metrics  # noqa: E402
from sea_mujoco.experiments.experiment import Experiment  # noqa: E402

#: The least distance (m) of a walker's first waypoint from the robot's start: d_min,
#: so that no episode starts inside the unsafe set.
START_CLEARANCE = 3.0


def walker(rng: np.random.Generator, robot_start: np.ndarray) -> dict:
    """4 min-jerk segments; a segment's peak speed is 1.875 x its mean speed."""
    first = rng.uniform(-8, 8, 2)
    while np.linalg.norm(first - robot_start) < START_CLEARANCE:
        first = rng.uniform(-8, 8, 2)
    points, durations = [first], []
    for _ in range(4):
        nxt = rng.uniform(-8, 8, 2)
        peak = rng.uniform(0.8, 3.0)
        durations.append(max(1.875 * np.linalg.norm(nxt - points[-1]) / peak, 1.0))
        points.append(nxt)
    return {
        "kind": "waypoints",
        "points": [p.tolist() for p in points],
        "durations": [float(d) for d in durations],
        "start_time": float(rng.uniform(0, 3)),
    }


#: The sample period (s) of the --tracks walkers: that of the ETH/UCY pedestrian data.
TRACK_PERIOD = 0.4


#: The std (m) of the --tracks walkers' sample noise, per axis, by default.
TRACK_NOISE = 0.03


def track_walker(
    rng: np.random.Generator,
    robot_start: np.ndarray,
    goal: np.ndarray,
    path: Path,
    noise: float = TRACK_NOISE,
) -> dict:
    """A track written to `path` (t,x,y), 32 s long, of a walker who starts more than
    3.5 m from the robot and then walks straight at 0.5-2.5 m/s to points within ~1 m
    of the robot's path (20-90% of the way), pausing 0.4-2.8 s after 30% of them.
    Each sample has Gaussian noise of std `noise` (m) per axis: at 0.03 m the slopes
    between samples change by a median 0.6 m/s^2, at 0.12 m by 2.5 m/s^2 (what
    shared/DESIGN.md measured on recorded walkers); the walk itself is the same."""
    p = rng.uniform(-8, 8, 2)
    while np.linalg.norm(p - robot_start) <= 3.5:
        p = rng.uniform(-8, 8, 2)
    t, rows = 0.0, [(0.0, *p)]
    while t < 32:
        aim = robot_start + rng.uniform(0.2, 0.9) * (goal - robot_start) + rng.normal(0, 1.0, 2)
        speed = rng.uniform(0.5, 2.5)
        n = max(int(np.linalg.norm(aim - p) / speed / TRACK_PERIOD), 1)
        for i in range(1, n + 1):
            t += TRACK_PERIOD
            rows.append((t, *(p + (aim - p) * i / n + rng.normal(0, noise, 2))))
        p = aim
        if rng.uniform() < 0.3:
            for _ in range(int(rng.uniform(1, 8))):
                t += TRACK_PERIOD
                rows.append((t, *(p + rng.normal(0, noise, 2))))
    path.write_text("t,x,y\n" + "".join(f"{t:.2f},{x:.4f},{y:.4f}\n" for t, x, y in rows))
    return {"kind": "track", "file": str(path)}


#: The seed of episode e among recorded pedestrians is RECORDED_SEED + e.
RECORDED_SEED = 9000
#: An episode's length (s): the paper scenario's time limit.
DURATION = 30.0
#: The time (s) between two annotated frames of the ETH/UCY files (every 10th video frame).
RECORDED_PERIOD = 0.4
#: The robot's start and goal lie this far (m) on either side of the crossing point.
RECORDED_RADIUS = 6.0
#: The recorded pedestrians an episode simulates at most: those whose walk comes
#: nearest the robot's straight path.
RECORDED_MAX = 8
#: Draws of an episode's crossing before a scene counts as too dense to start clear.
RECORDED_DRAWS = 1000
#: A pedestrian is simulated where his walk comes within this distance (m) of the
#: robot's straight path during the episode.
RECORDED_NEAR = 6.0


def read_recorded(path: Path) -> dict[int, np.ndarray]:
    """{pedestrian id: (N, 3) samples t (s), x, y (m)} of an ETH/UCY file (frame,
    pedestrian, x, y per line), t = frame / frame step x RECORDED_PERIOD, each
    pedestrian's samples in time order; pedestrians with fewer than 2 are left out."""
    data = np.loadtxt(path, ndmin=2)
    if data.shape[1] != 4 or not np.isfinite(data).all():
        raise SystemExit(f"{path}: expected finite rows of frame, pedestrian, x, y")
    frames = np.unique(data[:, 0])
    step = float(np.median(np.diff(frames))) if frames.size > 1 else 1.0
    t = (data[:, 0] - frames[0]) / step * RECORDED_PERIOD
    peds = {}
    for ped in np.unique(data[:, 1]):
        rows = data[:, 1] == ped
        order = np.argsort(t[rows])
        samples = np.column_stack([t[rows], data[rows, 2:]])[order]
        if samples.shape[0] >= 2:
            peds[int(ped)] = samples
    return peds


def _walked(samples: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(len(t), 2) positions of a recorded pedestrian at the times t: his samples
    interpolated, and before his first (after his last) the straight walk at the
    velocity of his first (last) 3 samples, into (out of) the camera's view."""
    ts, xy = samples[:, 0], samples[:, 1:]
    k = min(3, ts.size - 1)
    v_in = (xy[k] - xy[0]) / (ts[k] - ts[0])
    v_out = (xy[-1] - xy[-1 - k]) / (ts[-1] - ts[-1 - k])
    out = np.column_stack([np.interp(t, ts, xy[:, 0]), np.interp(t, ts, xy[:, 1])])
    before, after = t < ts[0], t > ts[-1]
    out[before] = xy[0] + (t[before] - ts[0])[:, None] * v_in
    out[after] = xy[-1] + (t[after] - ts[-1])[:, None] * v_out
    return out


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) distance (m) of the points p (N, 2) from the segment a-b."""
    ab = b - a
    s = np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + s[:, None] * ab), axis=1)


def recorded_episode(
    rng: np.random.Generator, peds: dict[int, np.ndarray], duration: float, tracks: Path, ep: int
) -> tuple[tuple[float, float, float], tuple[float, float], list[dict]]:
    """(start, goal, humans) of an episode among recorded pedestrians.

    A pedestrian and a moment of his walk are drawn; the robot's straight path of
    2 x RECORDED_RADIUS crosses his position then, at a random angle, and the episode
    starts RECORDED_RADIUS / (1 m/s) before that moment. The humans are the
    RECORDED_MAX pedestrians recorded during the episode whose walks (`_walked`) come
    nearest that path over it, within RECORDED_NEAR, each written as a track (t, x, y every
    RECORDED_PERIOD, t = 0 at the start). A draw with a pedestrian within
    START_CLEARANCE of the robot's start is drawn again, up to RECORDED_DRAWS times.
    """
    ids = list(peds)
    t = np.arange(0.0, duration + RECORDED_PERIOD, RECORDED_PERIOD)
    for _ in range(RECORDED_DRAWS):
        ped = peds[ids[rng.integers(len(ids))]]
        t_cross = rng.uniform(ped[0, 0], ped[-1, 0])
        centre = _walked(ped, np.array([t_cross]))[0]
        a = rng.uniform(0, 2 * np.pi)
        here = centre + RECORDED_RADIUS * np.array([np.cos(a), np.sin(a)])
        there = 2 * centre - here
        t0 = round((t_cross - RECORDED_RADIUS) / RECORDED_PERIOD) * RECORDED_PERIOD  # a frame
        seen = {i: s for i, s in peds.items() if s[0, 0] <= t0 + duration and s[-1, 0] >= t0}
        walks = {i: _walked(s, t + t0) for i, s in seen.items()}
        near = {i: float(_segment_distance(w, here, there).min()) for i, w in walks.items()}
        chosen = sorted((d, i) for i, d in near.items() if d < RECORDED_NEAR)[:RECORDED_MAX]
        if all(np.linalg.norm(walks[i][0] - here) >= START_CLEARANCE for _, i in chosen):
            break
    else:
        raise SystemExit(
            f"episode {ep}: {RECORDED_DRAWS} draws all started within {START_CLEARANCE} m "
            "of a recorded pedestrian; the scene is too dense for this set-up"
        )
    humans = []
    for _, i in chosen:
        path = tracks / f"e{ep}_{i}.csv"
        xy = walks[i]
        rows = "".join(f"{ti:.2f},{x:.4f},{y:.4f}\n" for ti, (x, y) in zip(t, xy, strict=True))
        path.write_text("t,x,y\n" + rows)
        humans.append({"kind": "track", "file": str(path)})
    start = (float(here[0]), float(here[1]), float(a + np.pi))
    return start, (float(there[0]), float(there[1])), humans


def experiment(
    robot: str, index: str | None, humans: list[dict], start: tuple, goal: tuple, changes: dict
) -> Experiment:
    """An episode's experiment: the paper scenario's, with its robot, start, goal and
    humans replaced (their goals unknown to the robot), DURATION long."""
    return Experiment(
        robot=robot,
        scenario="paper",
        humans=tuple(humans),
        duration=DURATION,
        start=start,
        goal=goal,
        human_goals="unknown",
        index=index,
        config=changes,
    )


def episode_setup(
    opts: argparse.Namespace, ep: int, tracks: Path
) -> tuple[tuple, tuple, list[dict]]:
    """(start, goal, humans) of episode `ep` under the command line's options
    (`options`); its track files are written into `tracks`."""
    if opts.recorded:
        return recorded_setup(opts.recorded, ep, tracks)
    rng = np.random.default_rng((5000 if opts.tracks else 1000) + ep)
    a = rng.uniform(0, 2 * np.pi)
    start = (7 * np.cos(a), 7 * np.sin(a), a + np.pi)
    goal = (-7 * np.cos(a), -7 * np.sin(a))
    here, there = np.array(start[:2]), np.array(goal)
    humans = [
        track_walker(rng, here, there, tracks / f"e{ep}_{j}.csv", opts.track_noise)
        if opts.tracks
        else walker(rng, here)
        for j in range(opts.walkers)
    ]
    return start, goal, humans


@functools.cache
def _scene(path: Path) -> dict[int, np.ndarray]:
    """`read_recorded(path)`, read once per process."""
    return read_recorded(path)


def recorded_setup(path: Path, ep: int, tracks: Path) -> tuple[tuple, tuple, list[dict]]:
    """(start, goal, humans) of episode `ep` among the recorded pedestrians of `path`
    (`recorded_episode`, seeded RECORDED_SEED + ep); its tracks are written into `tracks`."""
    rng = np.random.default_rng(RECORDED_SEED + ep)
    return recorded_episode(rng, _scene(Path(path)), DURATION, tracks, ep)


@contextlib.contextmanager
def episode_experiment(opts: argparse.Namespace, ep: int, changes: dict) -> Iterator[Experiment]:
    """The experiment of episode `ep` under the options `opts` (`options`) and the
    config changes `changes`; its track files last as long as the context."""
    index = None if opts.index == "approach" else "paper"
    with tempfile.TemporaryDirectory(prefix="sea_mujoco_tracks_") as tracks:
        start, goal, humans = episode_setup(opts, ep, Path(tracks))
        yield experiment(opts.robot, index, humans, start, goal, changes)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=60)
    parser.add_argument("--first", type=int, default=0, help="the first episode's number")
    parser.add_argument("--index", default="approach", choices=("approach", "paper"))
    parser.add_argument("--tracks", action="store_true", help="recorded-style CSV tracks")
    parser.add_argument("--recorded", type=Path, help="an ETH/UCY file: recorded pedestrians")
    parser.add_argument("--robot", default="unicycle", help="a registered name or an MJCF path")
    parser.add_argument(
        "--track-noise", type=float, default=TRACK_NOISE, help="--tracks sample noise, m (std)"
    )
    parser.add_argument("--walkers", type=int, default=2, help="humans per episode")
    parser.add_argument("--set", default="", help="config changes, e.g. 'evasion=false'")
    parser.add_argument("--workers", type=int, default=1, help="processes running episodes")
    return parser


def options(**given) -> argparse.Namespace:
    """The command line's options for other scripts: its defaults, then `given`.

    Raises:
        TypeError: a name that is not one of the options.
    """
    opts = _parser().parse_args([])
    unknown = sorted(set(given) - set(vars(opts)))
    if unknown:
        raise TypeError(f"not options of fast_walkers.py: {unknown}; expected {sorted(vars(opts))}")
    vars(opts).update(given)
    return opts


def _episode(job: tuple[argparse.Namespace, dict, int]) -> tuple[int, dict[str, dict]]:
    """(ep, {filter: its metrics}) of one episode under SEA and SSA with the config
    changes `changes`, plus `below_d_min` (the closest distance under d_min)."""
    opts, changes, ep = job
    with episode_experiment(opts, ep, changes) as exp:
        cfg = exp.cfg()
        out = {}
        for algo in ("sea", "ssa"):
            m = metrics(exp.run(algo, ep)[1], cfg)
            out[algo] = {**m, "below_d_min": m["min_distance"] < cfg.d_min}
    return ep, out


def main() -> None:
    args = _parser().parse_args()
    changes = config_changes(args.set)  # a bad --set fails here, before any episode
    if args.recorded:
        _scene(args.recorded)  # a bad file too; forked workers inherit the cache
    totals = {
        a: dict(
            events=0, fault=0, active=0, feasible=0.0, evasive=0, goals=0, below=0, d=np.inf, eps=[]
        )
        for a in ("sea", "ssa")
    }
    jobs = [(args, changes, ep) for ep in range(args.first, args.first + args.episodes)]
    with multiprocessing.Pool(args.workers) as pool:
        for ep, per_algo in pool.imap(_episode, jobs):
            for algo, t in totals.items():
                m = per_algo[algo]
                t["events"] += m["collision_events"]
                t["fault"] += m["at_fault_collision_events"]
                t["active"] += m["active_steps"]
                t["feasible"] += m["feasible_fraction"] * m["active_steps"]
                t["evasive"] += m["evasive_steps"]
                t["goals"] += m["reached_goal"]
                t["below"] += m["below_d_min"]
                t["d"] = min(t["d"], m["min_distance"])
                if m["collision_events"]:
                    t["eps"].append(f"{ep}({m['at_fault_collision_events']})")
    print(
        f"robot={args.robot} index={args.index} episodes={args.episodes} tracks={args.tracks} "
        f"recorded={args.recorded or '-'} "
        f"track_noise={args.track_noise} walkers={args.walkers} set={args.set or '-'}"
    )
    for algo, t in totals.items():
        print(
            f"{algo}: collision events {t['events']} (at fault {t['fault']}), feasible "
            f"{t['feasible'] / max(t['active'], 1):.4f}, evasive steps {t['evasive']}, "
            f"goals {t['goals']}, below d_min "
            f"{t['below']}, min distance {t['d']:.2f} m; contacts in episodes (at fault): "
            f"{' '.join(t['eps']) or 'none'}"
        )


if __name__ == "__main__":
    main()
