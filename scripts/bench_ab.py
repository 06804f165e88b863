"""The controller step and the QP of two source trees, interleaved on one machine state.

Usage: python scripts/bench_ab.py BASE NEW [--rounds 3] [--episodes 5] [--qp]

Each round runs `bench_controller` (1 and 10 humans) of BASE, then of NEW, each in
a fresh process with PYTHONPATH set to its tree (so both load their own numba
cache), so that the load of a shared machine hits both alike. Prints each run,
then the median over the rounds of each key and NEW / BASE. With --qp, one
`bench_qp` per tree after the rounds (its daqp baseline is timed inside it).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

_CODE = """
import json, sys, sea_mujoco
from sea_mujoco.config import Config
from sea_mujoco.bench import bench_controller, bench_qp
episodes, qp = int(sys.argv[1]), sys.argv[2] == "qp"
out = {"file": sea_mujoco.__file__}
if qp:
    out.update(bench_qp(Config()))
else:
    for k, key in ((1, "1_human"), (10, "10_humans")):
        step = bench_controller(Config(), k, episodes)
        out[f"controller_step_us_{key}"] = step["median"]
        out[f"controller_step_p99_us_{key}"] = step["p99"]
        out[f"controller_step_active_us_{key}"] = step["active_median"]
print(json.dumps(out))
"""


def run_tree(tree: Path, episodes: int, qp: bool) -> dict[str, float]:
    """One benchmark process on `tree`'s code; its keys (checks the code came from tree)."""
    env = dict(os.environ, PYTHONPATH=str(tree), MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    argv = [sys.executable, "-c", _CODE, str(episodes), "qp" if qp else "steps"]
    out = subprocess.run(argv, env=env, cwd=tree, capture_output=True, text=True, check=True)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    if not result.pop("file").startswith(str(tree.resolve())):
        raise RuntimeError(f"{tree}: imported another sea_mujoco")
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("base", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--qp", action="store_true", help="also one bench_qp per tree")
    args = parser.parse_args()
    trees = {"base": args.base.resolve(), "new": args.new.resolve()}
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in trees}
    for r in range(args.rounds):
        for name, tree in trees.items():
            runs[name].append(run_tree(tree, args.episodes, False))
            print(json.dumps({"round": r, "tree": name, **runs[name][-1]}), flush=True)
    print("| key | base | new | new / base |")
    print("|---|---|---|---|")
    for key in runs["base"][0]:
        base, new = (float(np.median([d[key] for d in runs[n]])) for n in trees)
        print(f"| `{key}` | {base:.1f} | {new:.1f} | {new / base:.3f} |")
    if args.qp:
        for name, tree in trees.items():
            print(json.dumps({"tree": name, **run_tree(tree, args.episodes, True)}), flush=True)


if __name__ == "__main__":
    main()
