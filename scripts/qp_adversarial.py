"""The safe-set QP against an exact long-double reference on adversarial families.

    python scripts/qp_adversarial.py [--groups N] [--seed S]

Each family gets N groups of 10 problems; a group shares Q, the box and the
row count, and one SafeSetQP workspace solves all ten, as in the controller.
The default (N = 560, 9 families) is 50,400 problems. Prints one row per
family: problems by reference verdict, wrong statuses, answers off by more
than 1e-6 of the box size, violation errors, answers outside the box,
fallbacks and the worst solve time.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from qp_families import FAMILIES, groups, judge  # noqa: E402

from sea_mujoco.qp import SafeSetQP  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--groups", type=int, default=560, help="groups of 10 per family")
    parser.add_argument("--seed", type=int, default=2026)
    args = parser.parse_args(argv)
    rows: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))
    times = []
    for grp in groups(args.seed, args.groups):
        qp = SafeSetQP(grp.Q, grp.lb, grp.ub, grp.problems[0].L.shape[0])
        r = rows[grp.family]
        for prob in grp.problems:
            t0 = time.perf_counter()
            res = qp.solve(*prob)
            dt = (time.perf_counter() - t0) * 1e6
            times.append(dt)
            c = judge(grp.Q, grp.lb, grp.ub, prob, res)
            r["problems"] += 1
            r[c.kind] += 1
            r["wrong_status"] += c.wrong_status
            if c.kind != "band":
                r["off_1e-6"] += c.error > 1e-6
                r["worst_err"] = max(r["worst_err"], c.error)
            r["viol_err_1e-6"] += c.violation_error > 1e-6
            r["out_of_box"] += not c.in_box
            r["worst_us"] = max(r["worst_us"], dt)
        r["fallbacks"] += qp.fallbacks
    cols = [
        "problems",
        "feasible",
        "infeasible",
        "band",
        "wrong_status",
        "off_1e-6",
        "worst_err",
        "viol_err_1e-6",
        "out_of_box",
        "fallbacks",
        "worst_us",
    ]
    print("| family | " + " | ".join(cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    total: dict[str, float] = defaultdict(float)
    for name in FAMILIES:
        r = rows[name]
        for c in cols:
            total[c] = max(total[c], r[c]) if c in ("worst_err", "worst_us") else total[c] + r[c]
        print(f"| {name} | " + " | ".join(_fmt(c, r[c]) for c in cols) + " |")
    print("| **all** | " + " | ".join(_fmt(c, total[c]) for c in cols) + " |")
    t = np.array(times)
    print(
        f"\nsolve time: median {np.median(t):.1f} us, p99 {np.percentile(t, 99):.1f} us, "
        f"max {t.max():.1f} us over {t.size} solves (first solve of each workspace included)"
    )
    bad = total["wrong_status"] + total["off_1e-6"] + total["viol_err_1e-6"] + total["out_of_box"]
    return 0 if bad == 0 else 1


def _fmt(col: str, v: float) -> str:
    if col == "worst_err":
        return f"{v:.1e}"
    if col == "worst_us":
        return f"{v:.0f}"
    return f"{int(v)}"


if __name__ == "__main__":
    raise SystemExit(main())
