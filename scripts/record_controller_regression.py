"""Record a controller's inputs and outputs over closed-loop episodes, for the regression test.

    python scripts/record_controller_regression.py --out tests/data/controller_regression.npz

Each case is an episode of the paper's scenario (plus walkers for K > 1; the
recording committed was re-made in MuJoCo's one loop when the velocity's manoeuvre
detection and the evasion's hand-back rule came in, `control.evasion`: 7 of
sea_10's steps take the manoeuvre; re-made again when the go backups came in,
`Config.approach_go`: the old recording replays exactly with them off; with them 28 of
sea_10's 150 replayed steps take their rows; and again when their window moved to
`approach.go_start`, `Config.approach_go_tau`: the recording before replays exactly
with approach_go_tau = 0, and with 1 s 9 of sea_10's 150 steps differ, 15 taking go
rows against 12; the unicycle's physics step is its control period, so the loop
calls only `step`). Its
inputs (x_r, y_h, u_ref per step) replayed open loop into a fresh SafetyController
must give the recorded u, status and rows again (tests/test_controller_regression.py).
Re-record only when a change of behaviour is meant, and say so in the commit.
"""

from __future__ import annotations

import argparse

import numpy as np

from sea_mujoco.bench import paper_with_walkers
from sea_mujoco.config import Config
from sea_mujoco.control.controller import SafetyController

#: (name, index, algorithm, n_humans, steps)
CASES = [
    ("sea_1", "approach", "sea", 1, 200),
    ("ssa_1", "approach", "ssa", 1, 200),
    ("sea_10", "approach", "sea", 10, 150),
    ("ssa_10", "approach", "ssa", 10, 150),
    ("paper_sea_1", "paper", "sea", 1, 150),
]


def record(index: str, algorithm: str, n_humans: int, steps: int, seed: int = 0) -> dict:
    """Run one episode with a recording wrapper around SafetyController.step."""
    cfg = Config() if index == "approach" else Config.paper()
    exp = paper_with_walkers(cfg, n_humans, np.random.default_rng(seed), steps * cfg.ts)
    keys = ("x_r", "y_h", "u_ref", "u", "status", "evasive", "S", "phi")
    rows: dict[str, list] = {k: [] for k in keys}
    original = SafetyController.step

    def step(self, x_r, robot, y_h, u_ref):
        out = original(self, x_r, robot, y_h, u_ref)
        for key, value in (("x_r", x_r), ("y_h", y_h), ("u_ref", u_ref), ("u", out.u)):
            rows[key].append(np.array(value, dtype=float))
        rows["status"].append(out.status)
        rows["evasive"].append(out.evasive)
        rows["S"].append(out.safe_set.S.copy())
        rows["phi"].append(out.safe_set.phi.copy())
        return out

    SafetyController.step = step
    try:
        env = exp.run(algorithm, seed)[0]
    finally:
        SafetyController.step = original
    out = {k: np.array(v) for k, v in rows.items()}
    out["goals"] = np.array(env.task.human_goals, dtype=float)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="tests/data/controller_regression.npz")
    args = parser.parse_args()
    arrays = {}
    for name, index, algorithm, k, steps in CASES:
        for key, value in record(index, algorithm, k, steps).items():
            arrays[f"{name}/{key}"] = value
        print(name, "active steps:", int((arrays[f"{name}/phi"] >= 0).any(axis=1).sum()))
    np.savez_compressed(args.out, **arrays)


if __name__ == "__main__":
    main()
