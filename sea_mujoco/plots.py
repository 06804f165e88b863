"""Figures of the paper from episode logs (matplotlib, no display needed)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sea_mujoco.config import Config  # noqa: E402
from sea_mujoco.episode import EpisodeLog  # noqa: E402
from sea_mujoco.fig3 import Fig3Result  # noqa: E402
from sea_mujoco.files import atomic_path  # noqa: E402
from sea_mujoco.safety import gamma_ellipse, ssa_equivalent_radius  # noqa: E402

_COLOURS = {"sea": "tab:blue", "ssa": "tab:orange", "none": "tab:gray"}


def fig3(result: Fig3Result, path: str | Path) -> Path:
    """Fig. 3: A_hat, B_hat against A(k), B, and the one-step error with its 3 sigma bound."""
    k = np.arange(result.A.size)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    ax1.plot(k, result.A_hat, "b", label=r"$\hat A(k)$")
    ax1.plot(k, result.A, "b--", label="$A(k)$")
    ax1.plot(k, result.B_hat, "g", label=r"$\hat B(k)$")
    ax1.axhline(result.B, color="g", ls="--", label="$B$")
    ax1.set_ylim(0.0, 1.0)
    ax1.legend(ncol=4, fontsize=8)
    ax1.set_title(f"MSEE propagation: 3-sigma coverage {100 * result.coverage():.1f}%")
    ax2.plot(k, result.error, "b", lw=0.7, label=r"$x(k)-\hat x(k|k-1)$")
    ax2.plot(k, 3 * result.sigma, "g", lw=0.8, label=r"$\pm 3\sigma$")
    ax2.plot(k, -3 * result.sigma, "g", lw=0.8)
    std = np.nanstd(result.error[1:])
    ax2.axhline(std, color="k", ls="--", lw=0.8, label="statistical std")
    ax2.axhline(-std, color="k", ls="--", lw=0.8)
    ax2.set_ylim(-0.1, 0.1)
    ax2.set_xlabel("k")
    ax2.legend(ncol=3, fontsize=8)
    return _save(fig, path)


def trajectories(logs: Mapping[str, EpisodeLog], cfg: Config, path: str | Path) -> Path:
    """Fig. 5: robot and human paths, with Gamma(k) (SEA) or the SSA-equivalent circle."""
    marks = [3, 52, 102, 206, 299]  # the paper's k = 3 ... 302, within our 300 steps
    fig, axes = plt.subplots(1, len(logs), figsize=(5 * len(logs), 5), squeeze=False)
    for ax, (name, log) in zip(axes[0], logs.items(), strict=True):
        ks = [k for k in marks if k < log.steps]
        ax.plot(log.robot[:, 0], log.robot[:, 1], color=_COLOURS.get(name, "k"), lw=1)
        for j in range(log.humans.shape[1]):
            ax.plot(log.humans[:, j, 0], log.humans[:, j, 1], "r", lw=1)
        for i, k in enumerate(ks):
            shade = 1.0 - 0.7 * i / max(len(ks) - 1, 1)  # lightest (early) to darkest
            x, y, _, th = log.robot[k]
            ax.plot(x, y, marker=(3, 0, np.degrees(th) - 90), ms=10, color=(0, 0, shade))
            for j in range(log.humans.shape[1]):
                hx, hy = log.humans[k, j, :2]
                ax.add_patch(plt.Circle((hx, hy), 0.3, color=(shade, 0, 0)))
                r = uncertainty_radius(log, k, j, cfg)
                if np.isfinite(r):
                    ax.add_patch(plt.Circle((hx, hy), r, color=(shade, 0, 0), alpha=0.15))
        ax.set_aspect("equal")
        ax.set_title(f"{name.upper()}: k = {', '.join(map(str, ks))}")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    return _save(fig, path)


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
    axes[2].set_ylabel(r"margin $\lambda$ (m$^2$/s)")
    axes[2].set_yscale("log")
    axes[2].set_xlabel("k")
    for ax in axes:
        ax.legend(fontsize=8)
    return _save(fig, path)


def prediction_error(log: EpisodeLog, path: str | Path, human: int = 0) -> Path:
    """Fig. 7: a-priori prediction error of the human's position with its 3 sigma bound."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    k = np.arange(log.steps)
    for i, (ax, label) in enumerate(zip(axes, ("$H_x$", "$H_y$"), strict=True)):
        ax.plot(k, log.error[:, human, i], "b", lw=0.8, label=f"error of {label} (m)")
        ax.plot(k, 3 * log.sigma[:, human, i], "g", lw=0.8, label=r"$\pm 3\sigma$")
        ax.plot(k, -3 * log.sigma[:, human, i], "g", lw=0.8)
        ax.legend(fontsize=8)
    axes[1].set_xlabel("k")
    axes[0].set_title(f"{log.algorithm.upper()}: a-priori MSEE as a bound of the prediction error")
    return _save(fig, path)


def _save(fig: plt.Figure, path: str | Path) -> Path:
    fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)
    return Path(path)
