"""The safe-set QP against an exact long-double reference on adversarial families.

    python scripts/qp_adversarial.py [--groups N] [--seed S]

Each family gets N groups of 10 problems; a group shares Q, the box and the
row count, and one SafeSetQP workspace solves all ten, as in the controller.
The default (N = 560, 9 families) is 50,400 problems. Prints one row per
family: problems by reference verdict, wrong statuses, answers off by more
than 1e-6 of the box size, least-violation answers that differ from the
reference only below double rounding (`_at_rounding` in tests/qp_families.py),
violation errors, answers outside the box,
fallbacks (proxsuite's answer failed its certificate, on the scaled problem),
the same certificate's failures when proxsuite gets the unscaled problem, and
the worst solve time: CPU time of the thread, so that a preemption by another
process does not count, and a solve over 500 us is timed 3 more times and its
least time kept (on the shared 2-core machine CPU time itself jumps by ms).
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import proxsuite  # noqa: E402
from qp_families import FAMILIES, groups, judge  # noqa: E402

from sea_mujoco.control import _qp_kernels  # noqa: E402
from sea_mujoco.control.qp import PRIMAL_TOL, SOLVED, SafeSetQP, _configure  # noqa: E402


class RawProxsuite:
    """proxsuite on the unscaled problem, same settings and the same certificate.

    Its answer (x, duals) is mapped into the scaled variables of `qp` (z = (x - c)/h,
    row duals times |L_j h| / s, box duals times h / s, s the cost scale) and given
    to the same polish-and-verify: the certificate's failure rate without scaling.
    """

    def __init__(self, qp: SafeSetQP):
        self.qp = qp
        self.ws = proxsuite.proxqp.dense.QP(2, 0, qp.n_rows, True)
        _configure(self.ws)
        self.started = False

    def certified(self, u_ref, L, S) -> bool:  # noqa: N803
        qp, k = self.qp, self.qp.n_rows
        g = -qp.Q @ u_ref
        if self.started:
            self.ws.update(None, g, None, None, L, None, S, None, None)
        else:
            self.ws.init(qp.Q, g, None, None, L, np.full(k, -1e20), S, qp.u_min, qp.u_max)
            self.started = True
        self.ws.solve()
        res = self.ws.results
        a, b, nrm, live = np.empty((k, 2)), np.empty(k), np.empty(k), np.empty(k, dtype=bool)
        _qp_kernels.prepare(L, S, qp._c, qp._h, a, b, nrm, live)
        s = qp._cost_scale
        z = (res.x - qp._c) / qp._h
        y = np.where(live, res.z[:k] * nrm / s, 0.0)
        zb = res.z[k:] * qp._h / s
        gz = -qp._H @ ((u_ref - qp._c) / qp._h)
        if not np.all(np.isfinite(z)):
            return False
        ok = _qp_kernels.polish(
            qp._H, gz, a, b, live, z, y, zb, PRIMAL_TOL, qp._dual_tol, np.empty(2)
        )
        return bool(ok)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--groups", type=int, default=560, help="groups of 10 per family")
    parser.add_argument("--seed", type=int, default=2026)
    args = parser.parse_args(argv)
    rows: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))
    times, walls = [], []
    t0 = time.perf_counter()
    SafeSetQP(np.eye(2), -np.ones(2), np.ones(2), 1).solve(np.zeros(2), np.ones((1, 2)), [1.0])
    print(f"first solve (numba compile or cache load): {time.perf_counter() - t0:.2f} s\n")
    for grp in groups(args.seed, args.groups):
        qp = SafeSetQP(grp.Q, grp.lb, grp.ub, grp.problems[0].L.shape[0])
        raw = RawProxsuite(qp)
        r = rows[grp.family]
        for prob in grp.problems:
            gc.disable()  # the reference's garbage is not the solver's time
            t0, c0 = time.perf_counter(), time.thread_time()
            res = qp.solve(*prob)
            dt = (time.thread_time() - c0) * 1e6  # CPU time: a preempted solve is not slow
            walls.append((time.perf_counter() - t0) * 1e6)
            gc.enable()
            r["fallbacks"] += res.fallback  # of this solve, not of the retimings
            if dt > 500.0:  # shared machine: retime, keep the least (the solve's own cost)
                dt = min(dt, *(_cpu_us(qp, prob) for _ in range(3)))
            times.append(dt)
            if res.status == SOLVED:
                r["cert_fail_unscaled"] += not raw.certified(*prob)
            c = judge(grp.Q, grp.lb, grp.ub, prob, res)
            r["problems"] += 1
            r[c.kind] += 1
            r["wrong_status"] += c.wrong_status
            if c.kind != "band":
                r["off_1e-6"] += c.error > 1e-6 and not c.at_rounding
                r["lv_at_rounding"] += c.at_rounding
                if not c.at_rounding:
                    r["worst_err"] = max(r["worst_err"], c.error)
            r["viol_err_1e-6"] += c.violation_error > 1e-6
            r["out_of_box"] += not c.in_box
            r["worst_us"] = max(r["worst_us"], dt)
    cols = [
        "problems",
        "feasible",
        "infeasible",
        "band",
        "wrong_status",
        "off_1e-6",
        "lv_at_rounding",
        "worst_err",
        "viol_err_1e-6",
        "out_of_box",
        "fallbacks",
        "cert_fail_unscaled",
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
    for label, t in (("CPU", np.array(times)), ("wall", np.array(walls))):
        print(
            f"\nsolve {label} time: median {np.median(t):.1f} us, p99 {np.percentile(t, 99):.1f}"
            f" us, max {t.max():.1f} us over {t.size} solves (a workspace's first solve included)"
        )
    bad = total["wrong_status"] + total["off_1e-6"] + total["viol_err_1e-6"] + total["out_of_box"]
    return 0 if bad == 0 else 1


def _cpu_us(qp: SafeSetQP, prob) -> float:
    gc.disable()
    c0 = time.thread_time()
    qp.solve(*prob)
    dt = (time.thread_time() - c0) * 1e6
    gc.enable()
    return dt


def _fmt(col: str, v: float) -> str:
    if col == "worst_err":
        return f"{v:.1e}"
    if col == "worst_us":
        return f"{v:.0f}"
    return f"{int(v)}"


if __name__ == "__main__":
    raise SystemExit(main())
