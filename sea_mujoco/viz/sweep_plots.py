"""Figures of a sweep (matplotlib, no display): the safety-efficiency ROC and per-cell bars.

Both read the cells of `sea_mujoco.experiments.sweep.summarize`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sea_mujoco.files import atomic_path  # noqa: E402

_COLOURS = {"sea": "tab:blue", "ssa": "tab:orange", "none": "tab:gray"}


def _colour(algo: str, i: int) -> str:
    return _COLOURS.get(algo, f"C{i + 3}")


def _values_label(params: Mapping[str, Any]) -> str:
    return ", ".join(str(v) for v in params.values())


def _panels(cells: Sequence[Mapping[str, Any]]) -> list[tuple[str, str]]:
    return list(dict.fromkeys((c["robot"], c["task"]) for c in cells))


def roc(cells: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Collision rate (Wilson 95% bars) against median time to goal, one panel per robot/task.

    Each algorithm is one curve through its grid points, in grid order, each
    point labelled with its parameters (as the safety-efficiency plots of the
    BIS benchmark). Cells whose episodes never reached the goal have no time
    to goal and are left out (the bars figure shows their success rate).
    """
    panels = _panels(cells)
    cols = {2: 2, 4: 2, 8: 4}.get(len(panels), min(len(panels), 3))
    rows = -(-len(panels) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.6 * rows), squeeze=False)
    algos = list(dict.fromkeys(c["algorithm"] for c in cells))
    for ax, (robot, task) in zip(axes.flat, panels, strict=False):
        for i, algo in enumerate(algos):
            mine = [
                c
                for c in cells
                if (c["robot"], c["task"], c["algorithm"]) == (robot, task, algo)
                and c["time_to_goal_s"] is not None
            ]
            if not mine:
                continue
            x = np.array([c["time_to_goal_s"] for c in mine])
            y = np.array([c["collision"]["rate"] for c in mine])
            lo = np.array([c["collision"]["ci95"][0] for c in mine])
            hi = np.array([c["collision"]["ci95"][1] for c in mine])
            ax.errorbar(
                x,
                100 * y,
                yerr=100 * np.vstack([y - lo, hi - y]),
                color=_colour(algo, i),
                marker="o",
                capsize=3,
                label=algo,
            )
            if algo != "none":  # the unfiltered robot ignores the safety parameters
                for c, xi, yi in zip(mine, x, y, strict=True):
                    ax.annotate(
                        _values_label(c["params"]),
                        (xi, 100 * yi),
                        textcoords="offset points",
                        xytext=(4, 4),
                        fontsize=7,
                        color=_colour(algo, i),
                    )
        ax.set_title(f"{robot} / {task}", fontsize=10)
        ax.set_xlabel("median time to goal (s) of the episodes that reached it")
        ax.set_ylabel("collision rate (%)")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(panels) :]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8)
    grid = list(cells[0]["params"]) if cells else []
    if grid:
        fig.suptitle(f"points labelled by {', '.join(grid)}; Wilson 95% bars", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def bars(cells: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Success and collision rates per cell (Wilson 95% bars), one bar per algorithm.

    One row of axes per (robot, metric); the groups along x are task and grid point.
    """
    robots = list(dict.fromkeys(c["robot"] for c in cells))
    groups = list(dict.fromkeys((c["task"], tuple(c["params"].items())) for c in cells))
    algos = list(dict.fromkeys(c["algorithm"] for c in cells))
    by = {(c["robot"], c["task"], tuple(c["params"].items()), c["algorithm"]): c for c in cells}
    width = 0.8 / len(algos)
    rows = [(robot, metric) for robot in robots for metric in ("success", "collision")]
    fig, axes = plt.subplots(
        len(rows),
        1,
        figsize=(max(6.0, 0.3 * len(groups) * len(algos)), 2.6 * len(rows) + 0.8),
        squeeze=False,
    )
    for ax, (robot, metric) in zip(axes[:, 0], rows, strict=True):
        for i, algo in enumerate(algos):
            xs, ys, errs = [], [], [[], []]
            for g, (task, params) in enumerate(groups):
                c = by.get((robot, task, params, algo))
                if c is None or c[metric]["rate"] is None:
                    continue
                r, (lo, hi) = c[metric]["rate"], c[metric]["ci95"]
                xs.append(g + (i - (len(algos) - 1) / 2) * width)
                ys.append(100 * r)
                errs[0].append(100 * (r - lo))
                errs[1].append(100 * (hi - r))
            ax.bar(xs, ys, width, yerr=errs, capsize=2, color=_colour(algo, i), label=algo)
        ax.set_ylabel(f"{robot}\n{metric} rate (%)", fontsize=9)
        ax.set_ylim(0, 105)
        ax.set_xticks(range(len(groups)))
        labels = [f"{task}\n{_values_label(dict(p))}" if p else task for task, p in groups]
        ax.set_xticklabels(labels, fontsize=7)
        ax.grid(axis="y", alpha=0.3)
    axes[0, 0].legend(fontsize=8, ncol=len(algos))
    n = sorted({c["episodes"] for c in cells})
    count = str(n[0]) if n[0] == n[-1] else f"{n[0]}-{n[-1]}"
    grid = list(cells[0]["params"]) if cells else []
    under = f"; x: task and {', '.join(grid)}" if grid else ""
    fig.suptitle(f"per cell, {count} episodes each, Wilson 95% intervals{under}", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path
