"""Figures of the closed-loop study's estimator: the filter's parameter trajectory and the
model-predicted against the realised gain of every update (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..plots.figures import plt

HEADLINE = "stochastic_parameters"


def plot_filter_trajectory(updates: pd.DataFrame, path, controller: str = HEADLINE) -> Path:
    """``kw``, ``sigma0`` and the deflection gain the controller planned with, per update
    (median over seeds, shaded: the seeds' 10-90 % range), one line per plant and TI at the
    shortest update period."""
    path = Path(path)
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.2), constrained_layout=True)
    u = updates[updates.controller == controller]
    if len(u):
        u = u[u.period_min == u.period_min.min()]
    for j, ((plant, ti), g) in enumerate(u.groupby(["plant", "turbulence_intensity"])):
        for ax, col in zip(axes, ("kw", "sigma0", "deflection_gain")):
            q = g.groupby("time_s")[col].quantile([0.1, 0.5, 0.9]).unstack()
            t = q.index.to_numpy() / 3600.0
            ax.plot(t, q[0.5], color=f"C{j}", label=f"{plant}, TI {100 * ti:.0f} %")
            ax.fill_between(t, q[0.1], q[0.9], color=f"C{j}", alpha=0.15, lw=0)
    for ax, name in zip(axes, ("k_w", "σ_0 (D)", "deflection gain")):
        ax.set_xlabel("time (h)")
        ax.set_title(name, fontsize=9)
    if len(u):
        axes[0].legend(fontsize=7)
    else:
        axes[0].text(0.5, 0.5, f"no {controller} updates", ha="center",
                     transform=axes[0].transAxes)
    fig.suptitle(f"{controller}: the filter's parameters over time (median and 10-90 % of "
                 "the seeds)", fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_predicted_vs_realised(updates: pd.DataFrame, path) -> Path:
    """Scatter of the model-predicted against the realised gain (%) of every update, one
    panel per solving controller, with the correlation in the title."""
    path = Path(path)
    solved = updates[np.isfinite(updates.predicted_gain_pct)]
    kinds = list(dict.fromkeys(solved.controller)) or ["none"]
    fig, axes = plt.subplots(1, len(kinds), figsize=(3.6 * len(kinds), 3.4),
                             constrained_layout=True, squeeze=False)
    for ax, kind in zip(axes[0], kinds):
        g = solved[solved.controller == kind]
        for j, ((plant, ti), h) in enumerate(g.groupby(["plant", "turbulence_intensity"])):
            ax.scatter(h.predicted_gain_pct, h.realised_gain_pct, s=6, alpha=0.5, color=f"C{j}",
                       label=f"{plant}, TI {100 * ti:.0f} %")
        ok = g[np.isfinite(g.realised_gain_pct)]
        r = (np.corrcoef(ok.predicted_gain_pct, ok.realised_gain_pct)[0, 1]
             if len(ok) > 2 and ok.predicted_gain_pct.std() > 0 else np.nan)
        lim = [min(-1.0, float(np.nanmin(g[["predicted_gain_pct", "realised_gain_pct"]].values,
                                         initial=0))),
               max(1.0, float(np.nanmax(g[["predicted_gain_pct", "realised_gain_pct"]].values,
                                        initial=0)))] if len(g) else [-1, 1]
        ax.plot(lim, lim, "k:", lw=0.8)
        ax.axhline(0, color="0.6", lw=0.6)
        ax.set_title(f"{kind}: r = {r:+.2f}", fontsize=9)
        ax.set_xlabel("predicted gain (%)")
        ax.set_ylabel("realised gain (%)")
        if len(g):
            ax.legend(fontsize=6)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
