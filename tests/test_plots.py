import dataclasses

import matplotlib.pyplot as plt
import numpy as np

from sea_mujoco.cli import main
from sea_mujoco.config import Config
from sea_mujoco.experiments.episode import saved_config
from sea_mujoco.experiments.experiment import run_paper
from sea_mujoco.experiments.fig3 import simulate_fig3
from sea_mujoco.viz import plots


def test_rolling_median_smooths_spikes_and_keeps_a_level():
    x = np.full(101, 0.1)
    x[::2] = 0.5  # a bound that jumps step to step, as Fig. 3's
    x[50] = np.nan
    smooth = plots.rolling_median(x, 5)
    assert smooth.shape == x.shape and np.all(np.isfinite(smooth))
    assert np.all((smooth == 0.1) | (smooth == 0.5) | (smooth == 0.3))
    np.testing.assert_array_equal(plots.rolling_median(np.arange(9.0), 3)[1:-1], np.arange(1, 8))


def _figures(monkeypatch):
    """Keep each figure plots draws, instead of closing it."""
    made = []
    monkeypatch.setattr(plots.plt, "close", made.append)
    return made


def test_fig3_band_is_smooth_and_the_axes_show_the_error(tmp_path, monkeypatch):
    made = _figures(monkeypatch)
    result = simulate_fig3(0)
    plots.fig3(result, tmp_path / "f3.png")
    ax1, ax2 = made[0].axes
    assert ax1.get_ylabel() and ax2.get_ylabel()
    top = ax2.get_ylim()[1]
    assert top >= np.nanmax(np.abs(result.error[30:]))  # no error clipped after the start
    bound = 3 * plots.rolling_median(result.sigma)
    raw = 3 * result.sigma
    assert np.nanmedian(np.abs(np.diff(bound))) < 0.2 * np.nanmedian(np.abs(np.diff(raw)))
    plt.close("all")


def test_fig7_symlog_shows_both_the_prior_and_the_settled_errors(tmp_path, monkeypatch):
    made = _figures(monkeypatch)
    log = run_paper(Config(), "sea")
    plots.prediction_error(log, tmp_path / "f7.png")
    for i, ax in enumerate(made[0].axes):
        assert ax.get_yscale() == "symlog" and "error (m)" in ax.get_ylabel()
        lo, hi = ax.get_ylim()
        assert hi >= np.nanmax(3 * log.sigma[:, 0, i])  # the ~30 m prior fits
        settled = np.abs(log.error[50:, 0, i])
        assert ax.yaxis.get_transform().linthresh >= np.nanmax(settled)  # errors on linear part
    plt.close("all")


def test_fig5_has_a_legend_start_goal_and_k_labels(tmp_path, monkeypatch):
    made = _figures(monkeypatch)
    cfg = Config()
    logs = {a: run_paper(cfg, a) for a in ("sea", "ssa")}
    plots.trajectories(logs, cfg, tmp_path / "f5.png")
    for ax in made[0].axes:
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert {"start", "goal", "human path"} <= set(labels)
        texts = [t.get_text() for t in ax.texts]
        assert any("3" == t.split(",")[0] for t in texts)  # k labels beside the markers
    plt.close("all")


def test_plot_uses_the_config_stored_in_the_log(tmp_path, monkeypatch):
    cfg = dataclasses.replace(Config(), d_min=1.5)
    path = run_paper(cfg, "ssa", duration=2.0).save(tmp_path / "e.npz", cfg)
    assert saved_config(path).d_min == 1.5
    seen = []
    real = plots.profiles
    monkeypatch.setattr(plots, "profiles", lambda logs, c, p: seen.append(c) or real(logs, c, p))
    assert main(["plot", str(path)]) == 0
    assert seen[0].d_min == 1.5
    override = tmp_path / "c.toml"
    override.write_text("d_min = 2.5\n")
    assert main(["plot", str(path), "--config", str(override)]) == 0
    assert seen[1].d_min == 2.5


def test_a_log_without_a_config_plots_with_the_defaults(tmp_path):
    path = run_paper(Config(), "sea", duration=1.0).save(tmp_path / "e.npz")
    assert saved_config(path) is None
    assert main(["plot", str(path), "--out", str(tmp_path / "figs")]) == 0
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == [
        "e_prediction_error.png",
        "e_profiles.png",
    ]
