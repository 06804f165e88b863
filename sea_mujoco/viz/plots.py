"""Figures of the paper from episode logs (matplotlib, no display needed)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sea_mujoco.config import (
    HUMAN_RADIUS,  # noqa: E402
    Config,  # noqa: E402
)
from sea_mujoco.control.safety import gamma_ellipse, ssa_equivalent_radius  # noqa: E402
from sea_mujoco.experiments.episode import EpisodeLog  # noqa: E402
from sea_mujoco.experiments.fig3 import Fig3Result  # noqa: E402
from sea_mujoco.files import atomic_path  # noqa: E402

_COLOURS = {"sea": "tab:blue", "ssa": "tab:orange", "none": "tab:gray"}


#: Steps of the rolling median that smooths a +-3 sigma band for reading.
BAND_WINDOW = 25


def rolling_median(x: np.ndarray, window: int = BAND_WINDOW) -> np.ndarray:
    """Centred rolling median of x over `window` steps (NaNs ignored; NaN where all are)."""
    x = np.asarray(x, dtype=float)
    half = window // 2
    padded = np.pad(x, half, mode="edge")
    view = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1)
    out = np.full(x.shape, np.nan)
    some = np.isfinite(view).any(axis=1)
    out[some] = np.nanmedian(view[some], axis=1)
    return out


def _band(ax, k: np.ndarray, sigma: np.ndarray, label: str) -> np.ndarray:
    """A +-3 sigma band, smoothed by a rolling median and outlined; returns its half-width."""
    bound = 3.0 * rolling_median(sigma)
    ax.fill_between(k, -bound, bound, color="g", alpha=0.18, lw=0, label=label)
    ax.plot(k, bound, "g", lw=0.9)
    ax.plot(k, -bound, "g", lw=0.9)
    return bound


def fig3(result: Fig3Result, path: str | Path) -> Path:
    """Fig. 3: A_hat, B_hat against A(k), B, and the one-step error with its 3 sigma bound.

    The bound sqrt(X(k|k-1)) changes step to step by an order of magnitude, so
    it is drawn as a band smoothed by a rolling median (`BAND_WINDOW` steps);
    the coverage in the title counts the raw bound.
    """
    k = np.arange(result.A.size)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    ax1.plot(k, result.A_hat, "b", label=r"$\hat A(k)$")
    ax1.plot(k, result.A, "b--", label="$A(k)$")
    ax1.plot(k, result.B_hat, "g", label=r"$\hat B(k)$")
    ax1.axhline(result.B, color="g", ls="--", label="$B$")
    ax1.set_ylim(0.0, 1.0)
    ax1.set_ylabel("parameter value")
    ax1.legend(ncol=4, fontsize=8, loc="lower right")
    ax1.set_title(f"MSEE propagation: 3-sigma coverage {100 * result.coverage():.1f}%")
    label = rf"$\pm 3\sigma$ (rolling median, {BAND_WINDOW} steps)"
    bound = _band(ax2, k, result.sigma, label)
    ax2.plot(k, result.error, "b", lw=0.7, label=r"$x(k)-\hat x(k|k-1)$")
    std = np.nanstd(result.error[1:])
    ax2.axhline(std, color="k", ls="--", lw=0.8, label="statistical std")
    ax2.axhline(-std, color="k", ls="--", lw=0.8)
    settled = k > BAND_WINDOW  # the first steps start from a vague prior
    top = max(np.nanmax(np.abs(result.error[settled])), np.nanmax(bound[settled]))
    ax2.set_ylim(-1.15 * top, 1.15 * top)
    ax2.set_ylabel("one-step prediction error")
    ax2.set_xlabel("k")
    ax2.legend(ncol=3, fontsize=8, loc="lower left")
    return _save(fig, path)


def trajectories(logs: Mapping[str, EpisodeLog], cfg: Config, path: str | Path) -> Path:
    """Fig. 5: robot and human paths, with Gamma(k) (SEA) or the SSA-equivalent circle.

    Robot (triangles, pointing along the heading) and human (discs) are drawn
    at the paper's steps k, lightest first, each labelled with its k; the
    start and the goal are marked.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    marks = [3, 52, 102, 206, 299]  # the paper's k = 3 ... 302, within our 300 steps
    fig, axes = plt.subplots(1, len(logs), figsize=(5.5 * len(logs), 7.0), squeeze=False)
    for ax, (name, log) in zip(axes[0], logs.items(), strict=True):
        ks = [k for k in marks if k < log.steps]
        colour = _COLOURS.get(name, "k")
        ax.plot(log.robot[:, 0], log.robot[:, 1], color=colour, lw=1)
        for j in range(log.humans.shape[1]):
            ax.plot(log.humans[:, j, 0], log.humans[:, j, 1], "r", lw=1)
        _label_steps(ax, log.robot[:, :2], ks, (6, -10))
        for j in range(log.humans.shape[1]):
            _label_steps(ax, log.humans[:, j, :2], ks, (7, 4))
        for i, k in enumerate(ks):
            shade = 1.0 - 0.7 * i / max(len(ks) - 1, 1)  # lightest (early) to darkest
            x, y = log.robot[k, :2]
            if log.robot.shape[1] == 4:  # the paper's x_R: the heading is its 4th entry
                th = log.robot[k, 3]
            else:  # another class: the marker points where the robot goes
                step = log.robot[min(k + 1, log.steps - 1), :2] - log.robot[max(k - 1, 0), :2]
                th = np.arctan2(step[1], step[0])
            ax.plot(x, y, marker=(3, 0, np.degrees(th) - 90), ms=10, color=(0, 0, shade))
            for j in range(log.humans.shape[1]):
                hx, hy = log.humans[k, j, :2]
                ax.add_patch(plt.Circle((hx, hy), HUMAN_RADIUS, color=(shade, 0, 0)))
                r = uncertainty_radius(log, k, j, cfg)
                if np.isfinite(r):
                    ax.add_patch(plt.Circle((hx, hy), r, color=(shade, 0, 0), alpha=0.15))
                    # where the body may be: the region grown by the body's radius,
                    # so a region smaller than the body (SSA's) still shows
                    grown = plt.Circle((hx, hy), r + HUMAN_RADIUS, fill=False, ls="--", lw=0.8)
                    ax.add_patch(grown)
        start, goal = log.robot[0, :2], log.meta.get("goal")
        ax.plot(*start, "s", color=colour, ms=9, mfc="none", mew=2)
        if goal is not None:
            ax.plot(*goal[:2], "*", color="tab:green", ms=16, mec="k", mew=0.5)
        ax.set_aspect("equal")
        ax.set_title(f"{name.upper()}: robot and human at k = {', '.join(map(str, ks))}")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        region = "Gamma(k), 3-sigma" if name == "sea" else "SSA-equivalent circle"
        handles = [
            Line2D([], [], color=colour, label=f"robot path ({name.upper()})"),
            Line2D([], [], color="r", label="human path"),
            Line2D([], [], marker="^", ls="", color="navy", label="robot at k (heading)"),
            Line2D([], [], marker="o", ls="", color="darkred", label="human at k"),
            Patch(color="r", alpha=0.15, label=region),
            Line2D([], [], color="k", ls="--", lw=0.8, label="the same, grown by the body"),
            Line2D([], [], marker="s", ls="", mfc="none", mew=2, color=colour, label="start"),
            Line2D([], [], marker="*", ls="", ms=12, color="tab:green", mec="k", label="goal"),
        ]
        ax.legend(
            handles=handles, fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.1)
        )
    return _save(fig, path)


def _label_steps(ax, xy: np.ndarray, ks: list[int], offset: tuple[int, int]) -> None:
    """Write k beside each marked position; positions within 0.3 m share one label."""
    groups: list[list[int]] = []
    for k in ks:
        near = [g for g in groups if np.linalg.norm(xy[g[0]] - xy[k]) < 0.3]
        near[0].append(k) if near else groups.append([k])
    for g in groups:
        text = ", ".join(map(str, g))
        ax.annotate(text, tuple(xy[g[0]]), offset, textcoords="offset points", fontsize=7)


def uncertainty_radius(log: EpisodeLog, k: int, j: int, cfg: Config) -> float:
    """Radius (m) of the disk drawn for human j at step k.

    SEA: the major semi-axis of Gamma(k) (22) in 2D (`safety.gamma_ellipse`);
    SSA: the constant equivalent circle (`safety.ssa_equivalent_radius`).
    """
    if log.algorithm == "ssa":
        return ssa_equivalent_radius(cfg)
    block = log.X_pred[k, j, :2, :2]
    if not np.all(np.isfinite(block)):
        return float("nan")
    return float(gamma_ellipse(block)[0][0])


def profiles(logs: Mapping[str, EpisodeLog], cfg: Config, path: str | Path) -> Path:
    """Figs. 6 and the margin: distance, speed and margin lambda against k."""
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    for name, log in logs.items():
        k = np.arange(log.steps)
        c = _COLOURS.get(name, "k")
        axes[0].plot(k, log.distance.min(axis=1), color=c, label=name.upper())
        axes[1].plot(k, log.robot[:, 2], color=c, label=name.upper())
        known = np.isfinite(log.margin)
        lam = np.where(known.any(axis=1), np.where(known, log.margin, -np.inf).max(axis=1), np.nan)
        axes[2].plot(k, lam, color=c, label=name.upper())
    axes[0].axhline(cfg.d_min, color="k", ls="--", lw=0.8, label="$d_{min}$")
    axes[0].set_ylabel("distance (m)")
    axes[1].set_ylabel("speed v (m/s)")
    unit = "m" if cfg.index == "approach" else "m$^2$/s"
    axes[2].set_ylabel(rf"margin $\lambda$ ({unit})")
    axes[2].set_yscale("log")
    axes[2].set_xlabel("k")
    for ax in axes:
        ax.legend(fontsize=8)
    return _save(fig, path)


def prediction_error(log: EpisodeLog, path: str | Path, human: int = 0) -> Path:
    """Fig. 7: a-priori prediction error of the human's position with its 3 sigma bound.

    The bound starts near the prior's ~30 m and settles below 1 m, so the y axis
    is symmetric-log: linear within +-`linthresh` (set from the settled errors),
    logarithmic beyond, and both the first steps and the errors stay readable.
    """
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    k = np.arange(log.steps)
    err = log.error[:, human, :2]
    settled = np.abs(err[k >= min(50, log.steps // 2)])
    linthresh = float(np.nanmax(settled)) if np.isfinite(settled).any() else 1.0
    linthresh = max(linthresh, 0.05)
    for i, (ax, label) in enumerate(zip(axes, ("$H_x$", "$H_y$"), strict=True)):
        band = 3.0 * log.sigma[:, human, i]
        ax.fill_between(k, -band, band, color="g", alpha=0.18, lw=0, label=r"$\pm 3\sigma$")
        ax.plot(k, band, "g", lw=0.8)
        ax.plot(k, -band, "g", lw=0.8)
        ax.plot(k, err[:, i], "b", lw=0.8, label=f"error of {label}")
        ax.set_yscale("symlog", linthresh=linthresh)
        top = float(np.nanmax(np.abs(band))) if np.isfinite(band).any() else 1.0
        decades = [10.0**e for e in range(int(np.ceil(np.log10(linthresh * 3))), 3)]
        ticks = [t for t in decades if t <= 1.5 * top]
        ticks = [-t for t in ticks[::-1]] + [-linthresh, 0.0, linthresh] + ticks
        ax.set_yticks(ticks, [f"{t:.2g}" for t in ticks])
        ax.axhspan(-linthresh, linthresh, color="0.5", alpha=0.06, lw=0)
        ax.set_ylabel(f"{label} error (m)\nlinear within $\\pm${linthresh:.2g}")
        ax.legend(fontsize=8, loc="upper right")
    axes[1].set_xlabel("k")
    axes[0].set_title(f"{log.algorithm.upper()}: a-priori MSEE as a bound of the prediction error")
    return _save(fig, path)


def _save(fig: plt.Figure, path: str | Path) -> Path:
    fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight")
    finally:
        plt.close(fig)
    return Path(path)
