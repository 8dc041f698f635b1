"""The validation's summary (markdown) and its Fig. 5-style figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .._util.mdtable import md_table
from .methods import make_method


def _kind(name: str) -> str:
    return make_method(name.split(" + ")[0]).kind if not name.startswith("shrunk EnKF") \
        else "tables' realisation"


def summary_markdown(val) -> str:
    c = val.config
    allp = val.scores[val.scores.up == "all"].set_index("method")
    cv = val.cv.set_index("method")
    chosen = val.chosen
    pers = allp.loc["persistence"]
    floris = [m for m in allp.index if m.startswith("floris")]
    table = allp[["n_cells", "n_samples", "rmse_weighted", "rmse", "bias", "coverage_50",
                  "coverage_80", "coverage_90", "crps", "discrepancy_sd"]].join(
        cv[["rmse_weighted", "crps"]].rename(columns={"rmse_weighted": "cv_rmse_weighted",
                                                      "crps": "cv_crps"}), how="left")
    table.insert(0, "kind", [_kind(m) for m in table.index])
    table = table.sort_values("cv_crps", na_position="last").reset_index()
    mine = allp.loc[chosen]
    verdict = [f"- CRPS: {chosen} {mine['crps']:.4f} vs persistence {pers['crps']:.4f} -> "
               f"{'below' if mine['crps'] < pers['crps'] else '**not below**'} persistence's",
               f"- coverage of the test cells: 50 % interval {100 * mine['coverage_50']:.0f} %, "
               f"80 % interval {100 * mine['coverage_80']:.0f} %, 90 % interval "
               f"{100 * mine['coverage_90']:.0f} % (nominal 50 / 80 / 90; the test period's "
               f"{int(mine['n_cells'])} cells give a binomial error of about "
               f"±{100 * np.sqrt(0.85 * 0.15 / max(mine['n_cells'], 1)):.0f} points at 85 %)"]
    if "coverage_80" in cv.columns and chosen in cv.index:
        pooled = _pooled_coverage(val, chosen)
        verdict.append(f"- pooled over the test period and the cross-validation folds: 80 % "
                       f"interval {100 * pooled[0]:.0f} %, 90 % interval {100 * pooled[1]:.0f} %")
    for ref in ["persistence", *floris]:
        r = allp.loc[ref]
        for col, label in (("rmse_weighted", "weighted"), ("rmse", "unweighted")):
            better = mine[col] < r[col]
            verdict.append(f"- {label} RMSE: {chosen} {mine[col]:.4f} vs {ref} {r[col]:.4f} -> "
                           f"{'beats' if better else 'does NOT beat'} {ref} "
                           f"({100 * (mine[col] / r[col] - 1):+.1f} %)")
    per_pair = val.scores[val.scores.method.isin(
        [chosen, "persistence", *floris]) & (val.scores.up != "all")]
    pp = per_pair.pivot_table(index=["up", "down", "spacing_d"], columns="method",
                              values="rmse_weighted").reset_index()
    ncell = per_pair.drop_duplicates(["up", "down"]).set_index(["up", "down"]).n_cells
    pp.insert(3, "n_cells", [int(ncell.loc[(u, d)]) for u, d in zip(pp.up, pp.down)])
    mis = val.misalignment.pivot(index="turbine", columns="period",
                                 values=["static_misalignment_deg", "ci_low_deg",
                                         "ci_high_deg", "significant"])
    mis_lines = [f"| {t} | {mis.loc[t, ('static_misalignment_deg', 'train')]:+.2f} "
                 f"[{mis.loc[t, ('ci_low_deg', 'train')]:+.2f}, "
                 f"{mis.loc[t, ('ci_high_deg', 'train')]:+.2f}] | "
                 f"{mis.loc[t, ('static_misalignment_deg', 'test')]:+.2f} "
                 f"[{mis.loc[t, ('ci_low_deg', 'test')]:+.2f}, "
                 f"{mis.loc[t, ('ci_high_deg', 'test')]:+.2f}] |" for t in mis.index]
    lines = [
        "# Out-of-sample validation of the calibration", "",
        f"Training {c['train'][0]} .. {c['train'][1]}, test {c['test'][0]} .. {c['test'][1]} "
        f"(UTC). Scored: the downstream turbine of every aligned pair within "
        f"{c['window_deg']:g} deg of its bearing, {', '.join(f'{s:g}' for s in c['eval_speeds_ms'])}"
        f" +- 1 m/s bins present in both periods ({int(pers.n_cells)} cells, "
        f"{int(pers.n_samples)} test samples; {c['n_untrained_test_cells']} test cells without "
        f"a training bin are left out). Run time {val.timings['total_s']:.0f} s.", "",
        "Score: RMSE of the predicted `P_down / P_ref` against the test bins' means, weighted by "
        "each bin's test samples (`rmse_weighted`); unweighted RMSE and bias beside it. The noise "
        f"floor — the weighted rms standard error of the test means themselves — is "
        f"**{val.noise_floor['weighted']:.4f}** (unweighted: "
        f"{val.noise_floor['unweighted']:.4f}): no forecast can be expected below it.", "",
        "Predictive distributions (`coverage_*`, `crps`, `pit.png`): every method's "
        "prediction with its own variance (persistence: the training bin's standard error), a "
        "model-discrepancy term fitted on the training period's cross-validated errors by "
        "minimum CRPS "
        "(`discrepancy_sd`) and the test bin's own sampling noise; coverage and CRPS are "
        "weighted by the test samples like the RMSE.", "",
        f"## Chosen by {c['folds']}-fold cross-validated CRPS over training months: **{chosen}**",
        "", *verdict, "",
        *([f"The lookup tables' realisation of it (per-bin EnKF fits of the shrunk targets, "
           f"`{val.realisation}`): weighted RMSE "
           f"{allp.loc[val.realisation, 'rmse_weighted']:.4f}, unweighted "
           f"{allp.loc[val.realisation, 'rmse']:.4f}.", ""] if val.realisation else []),
        "The choice uses only the training period: each method is fitted on the other blocks "
        "of months and scored on the held-out block (`cv_rmse_weighted`). Whether to apply the "
        "static yaw misalignment is decided the same way (variant `... + static "
        "misalignment`: every vane mean shifted by the training estimate of turbines whose "
        "interval excludes 0).", "",
        "## All methods (sorted by the cross-validated score)", "",
        md_table(table, "{:.4f}"), "",
        *([f"Not run: " + "; ".join(f"{k} ({v})" for k, v in c["not_run"].items()) + ".", ""]
          if c.get("not_run") else []),
        *_enkf_vs_mcmc(allp, cv), "## Per pair (weighted RMSE on the test period)", "",
        md_table(pp, "{:.4f}"), "",
        f"## Per pair: predictive scores of {chosen} and persistence on the test period", "",
        md_table(val.scores[val.scores.method.isin([chosen, "persistence"])
                            & (val.scores.up != "all")][
            ["method", "up", "down", "spacing_d", "n_cells", "coverage_50", "coverage_80",
             "coverage_90", "crps"]].reset_index(drop=True), "{:.4f}"), "",
        "## Fitted on the whole training period", "",
        *[f"- **{k}**: {v}" for k, v in val.descriptions.items() if v], "",
        "## Static yaw misalignment per turbine (deg, 95 % day-block bootstrap interval)", "",
        "| turbine | training period | test period |", "|---|---|---|", *mis_lines, "",
        "Figures: `predicted_vs_observed.png` (test bins at the first scored speed, per pair), "
        "`pit.png` (PIT histograms of the test cells). "
        "Per-cell predictions of every method: `validation.csv`; cross-validation per fold: "
        "`cross_validation.csv`.", ""]
    return "\n".join(lines)


def _enkf_vs_mcmc(allp, cv) -> list[str]:
    """The ensemble Kalman filter's calibrations beside the MCMC posterior: coverage, CRPS
    and the wall time of fitting on the training period and predicting the test period."""
    rows = [m for m in allp.index if "EnKF" in m or m.startswith("posterior")]
    if not rows or "fit_time_s" not in allp.columns:
        return []
    t = allp.loc[rows, ["coverage_50", "coverage_80", "coverage_90", "crps",
                        "fit_time_s"]].join(cv[["crps"]].rename(columns={"crps": "cv_crps"}),
                                            how="left").reset_index()
    return ["## EnKF and MCMC side by side (test period; time: fit on the training period and "
            "predictive distribution of the test cells, this machine)", "",
            md_table(t, "{:.4f}"), ""]


def _pooled_coverage(val, method) -> tuple[float, float]:
    """Sample-weighted 80 and 90 % coverage pooled over the test cells and the cross-validated
    cells of the training folds (the folds' counts from ``cv``)."""
    cv = val.cv.set_index("method").loc[method]
    te = val.scores[(val.scores.up == "all")].set_index("method").loc[method]
    w_cv, w_te = float(cv["n_samples"]), float(te["n_samples"])
    return tuple((cv[f"coverage_{q}"] * w_cv + te[f"coverage_{q}"] * w_te) / (w_cv + w_te)
                 for q in (80, 90))


def plot_pit(val, path: Path, methods=None) -> Path:
    """PIT histograms (10 bins, uniform when the predictive distribution is calibrated) of the
    chosen method, persistence and the FLORIS baselines on the test cells."""
    import matplotlib.pyplot as plt

    names = methods or [m for m in dict.fromkeys([val.chosen, "persistence", *[
        m for m in val.cells.method.unique() if str(m).startswith("floris")]])
        if m in set(val.cells.method)]
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 2.8), squeeze=False,
                             constrained_layout=True)
    for ax, name in zip(axes[0], names):
        c = val.cells[val.cells.method == name]
        ax.hist(c.pit, bins=np.linspace(0, 1, 11), weights=c.n / c.n.sum() * 10,
                color="C0", alpha=0.8)
        ax.axhline(1.0, color="k", ls=":", lw=0.8)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("PIT")
    axes[0][0].set_ylabel("density (sample-weighted)")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_predicted_vs_observed(val, path: Path) -> Path:
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from .._util.angles import wrap180

    speed = val.config["eval_speeds_ms"][0]
    cells = val.cells[val.cells.wind_speed_ms == speed]
    pairs = val.scores[(val.scores.up != "all")].drop_duplicates(["up", "down"])
    pairs = pairs[pairs.n_cells > 0]
    shown = [val.chosen, "persistence"] + [m for m in val.cells.method.unique()
                                           if m.startswith("floris")][:1]
    ncol = 4
    nrow = max(1, int(np.ceil(len(pairs) / ncol)))
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.2 * ncol, 2.6 * nrow), squeeze=False,
                             constrained_layout=True)
    for ax in axes.ravel()[len(pairs):]:
        ax.set_visible(False)
    for ax, pr in zip(axes.ravel(), pairs.itertuples()):
        sel = cells[(cells.turbine == pr.down)
                    & cells.upstream.str.split(";").apply(lambda u, up=pr.up: up in u)]
        obs = sel[sel.method == "persistence"]
        x = pr.bearing_deg + wrap180(obs.wind_direction_deg.to_numpy() - pr.bearing_deg)
        o = np.argsort(x)
        ax.errorbar(x[o], obs.observed.to_numpy()[o], yerr=1.96 * obs.observed_se.to_numpy()[o],
                    fmt="ko", ms=3, capsize=2, lw=0.8, label="test bins (95 % of the mean)")
        for k, name in enumerate(shown):
            s = sel[sel.method == name]
            xs = pr.bearing_deg + wrap180(s.wind_direction_deg.to_numpy() - pr.bearing_deg)
            oo = np.argsort(xs)
            ax.plot(xs[oo], s.predicted.to_numpy()[oo], ["C0-", "C1--", "C2:"][k], lw=1.5,
                    label=name)
        ax.set_title(f"{pr.up} → {pr.down}, {pr.spacing_d:.1f} D", fontsize=8)
        ax.set_xlabel("wind direction (deg)", fontsize=7)
        ax.set_ylabel(f"P({pr.down}) / P(ref)", fontsize=7)
        ax.tick_params(labelsize=7)
        ax.xaxis.set_major_locator(MaxNLocator(5, integer=True))
    axes.ravel()[0].legend(fontsize=6, loc="lower left")
    fig.suptitle(f"Test period, {speed:g} ± 1 m/s: observed vs predicted", fontsize=9)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
