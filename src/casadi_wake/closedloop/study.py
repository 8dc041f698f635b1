"""The paper's closed-loop study (its Tables 2-3 and Figs. 12-14) on the LES layout.

For every seed: one inflow; for every update period T and controller: one closed-loop run
against the plant. Outputs under ``out``: ``energy_ratio.csv`` / Table 3 analogue,
``robustness.csv`` / Table 2 analogue, ``runs.csv`` (per run: E_r, travel, saturation, wall
time), ``setpoints_<controller>.png`` (set-point vs update step per T), ``inflow.png``,
``summary.md`` and ``metadata.json``.
"""

from __future__ import annotations

import itertools
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ..farm import WindFarm
from ..metadata import write_metadata
from ..outputs import OutputSet
from ..model import LiftingLineModel
from .controllers import CONTROLLERS, Controller
from .inflow import InflowSpec, generate_inflow
from .plant import FlorisPlant, ModelPlant
from .simulate import setpoint_robustness, simulate

PERIODS_MIN = (12.5, 18.75, 25.0)


def make_plant(name: str, farm: WindFarm, kw: float = 0.06, sigma0: float = 0.25):
    if name == "floris":
        return FlorisPlant(farm)
    if name == "model":
        return ModelPlant(farm, LiftingLineModel(), kw=lambda t: kw * (1 + 0.2 * np.sin(
            2 * np.pi * t / 5400.0)), sigma0=sigma0)
    raise ValueError(f"unknown plant {name!r}; choose 'floris' or 'model'")


def run_study(out, hours: float = 9.0, seeds=(0,), periods_min=PERIODS_MIN,
              controllers=CONTROLLERS, plant: str = "floris", progress=True) -> dict:
    """Run the study into ``out`` (atomically: written to ``out.partial``, renamed at the end;
    an interrupted study leaves no ``out``). Returns the tables and the summary text."""
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ValueError("seeds must name at least one inflow seed, got none")
    if not periods_min:
        raise ValueError("periods_min must name at least one update period, got none")
    if not hours > 0:
        raise ValueError(f"hours must be > 0, got {hours!r}")
    with OutputSet(out, resumable=False) as work:
        return _run_study(work, hours, seeds, tuple(periods_min), tuple(controllers), plant,
                          progress)


def _run_study(out: Path, hours, seeds, periods_min, controllers, plant, progress) -> dict:
    farm = WindFarm.les_layout()
    ref = farm.names.index("R")
    model = LiftingLineModel(negative_kw="allow")
    spec = InflowSpec(duration_s=int(round(hours * 3600)))
    runs, results = [], {}
    t_all = time.perf_counter()
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(seeds) * len(periods_min) * len(controllers), unit="run",
                   desc="closed loop", leave=False)
    for seed in seeds:
        inflow = generate_inflow(farm, spec, seed)
        pl = make_plant(plant, farm)
        if seed == seeds[0]:
            from ..plotting import plot_inflow

            plot_inflow(inflow, farm, out / "inflow.png")
        for period, kind in itertools.product(periods_min, controllers):
            ctl = Controller(kind, farm, model, ref, seed=seed)
            res = simulate(inflow, pl, ctl, period)
            results[(seed, period, kind)] = res
            runs.append(dict(seed=seed, period_min=period, controller=kind,
                             energy_ratio=res.energy_ratio(), yaw_travel_deg=res.yaw_travel_deg(),
                             rate_saturation=res.saturation_fraction(ctl.rate_deg_s),
                             updates=len(res.update_time_s), wall_time_s=res.wall_time_s))
            if bar:
                bar.update()
    if bar:
        bar.close()
    wall = time.perf_counter() - t_all
    runs = pd.DataFrame(runs)
    runs.to_csv(out / "runs.csv", index=False)
    base = runs[runs.controller == "aligned"].set_index(["seed", "period_min"]).energy_ratio
    runs["gain_vs_aligned_pct"] = [100 * (r.energy_ratio / base.loc[(r.seed, r.period_min)] - 1)
                                   if (r.seed, r.period_min) in base.index else np.nan
                                   for r in runs.itertuples()]
    er = runs.groupby(["controller", "period_min"]).agg(
        energy_ratio_mean=("energy_ratio", "mean"), energy_ratio_sd=("energy_ratio", "std"),
        gain_pct_mean=("gain_vs_aligned_pct", "mean"), gain_pct_sd=("gain_vs_aligned_pct", "std"),
        travel_deg=("yaw_travel_deg", "mean"), saturation=("rate_saturation", "mean"),
        n_seeds=("seed", "nunique")).reset_index()
    er.to_csv(out / "energy_ratio.csv", index=False)
    rob = []
    for kind in controllers:
        if kind == "aligned":
            continue
        for ta, tb in itertools.combinations(periods_min, 2):  # none for a single period
            vals = [setpoint_robustness(results[(s, ta, kind)], results[(s, tb, kind)])
                    for s in seeds]
            rob.append(dict(controller=kind, periods=f"{ta:g} vs {tb:g}",
                            dgamma_deg2_mean=_nan_stat(np.mean, vals),
                            dgamma_deg2_sd=_nan_stat(lambda x: np.std(x, ddof=1), vals, 2)))
    rob = pd.DataFrame(rob, columns=["controller", "periods", "dgamma_deg2_mean",
                                     "dgamma_deg2_sd"])
    rob.to_csv(out / "robustness.csv", index=False)
    from ..plotting import plot_setpoint_steps

    for kind in controllers:
        if kind != "aligned":
            plot_setpoint_steps({p: results[(seeds[0], p, kind)] for p in periods_min}, farm,
                                out / f"setpoints_{kind}.png", kind)
    write_metadata(out, config=dict(hours=hours, periods_min=list(periods_min),
                                    controllers=list(controllers), plant=plant,
                                    inflow=spec.__dict__, layout="les"),
                   seeds={"inflow": list(seeds)})
    summary = _summary(er, rob, runs, hours, seeds, plant, wall, spec)
    (out / "summary.md").write_text(summary)
    return dict(runs=runs, energy_ratio=er, robustness=rob, results=results, wall_s=wall,
                summary=summary)


def _nan_stat(fn, vals, need: int = 1) -> float:
    """``fn`` over the finite values, NaN (without a warning) when fewer than ``need``."""
    v = np.asarray(vals, float)
    v = v[np.isfinite(v)]
    return float(fn(v)) if v.size >= need else np.nan


PLANTS = {
    "floris": "FLORIS 4.x (GCH/Gauss), a steady engineering model independent of the "
              "controller's lifting-line model",
    "model": "this package's own lifting-line model with a time-varying true kw (the "
             "perfect-model case: the controller's model is the plant)"}


def _summary(er, rob, runs, hours, seeds, plant, wall, spec=None) -> str:
    lines = ["# Closed-loop wake steering on the LES layout", "",
             f"{hours:g} h of 1-s inflow per seed (seeds {list(seeds)}), plant `{plant}`, yaw "
             f"drives at 0.5 deg/s, reference turbine R aligned. Wall time {wall:.0f} s.", "",
             "## Energy ratio E_r (Table 3 analogue; mean ± sd over seeds)", "",
             "| controller | " + " | ".join(f"T = {p:g} min" for p in
                                           sorted(er.period_min.unique())) + " |",
             "|---|" + "---|" * er.period_min.nunique()]
    for kind, g in er.groupby("controller", sort=False):
        cells = []
        for r in g.sort_values("period_min").itertuples():
            sd = "" if np.isnan(r.energy_ratio_sd) else f" ± {r.energy_ratio_sd:.4f}"
            gsd = "" if np.isnan(r.gain_pct_sd) else f" ± {r.gain_pct_sd:.2f}"
            gain = "" if kind == "aligned" else f" ({r.gain_pct_mean:+.2f}{gsd} %)"
            cells.append(f"{r.energy_ratio_mean:.4f}{sd}{gain}")
        lines.append(f"| {kind} | " + " | ".join(cells) + " |")
    lines += ["", "Gain in brackets: relative to the aligned controller in the same inflow (mean "
              "± sd over seeds: the seed-to-seed spread to compare differences against).", "",
              "## Set-point robustness Δγ_s between update periods (Table 2 analogue, deg²)", ""]
    if rob.empty:
        lines.append("Not applicable: Δγ_s compares two update periods; this run has one.")
    else:
        lines += ["| controller | " + " | ".join(rob.periods.unique()) + " |",
                  "|---|" + "---|" * rob.periods.nunique()]
    for kind, g in rob.groupby("controller", sort=False):
        cells = [f"{r.dgamma_deg2_mean:.1f}" + ("" if np.isnan(r.dgamma_deg2_sd)
                                                 else f" ± {r.dgamma_deg2_sd:.1f}")
                 for r in g.itertuples()]
        lines.append(f"| {kind} | " + " | ".join(cells) + " |")
    lines += ["", "## Yaw activity", "",
              "| controller | T (min) | travel per turbine (deg) | time at the rate limit |",
              "|---|---|---|---|"]
    for r in er.itertuples():
        lines.append(f"| {r.controller} | {r.period_min:g} | {r.travel_deg:.0f} | "
                     f"{100 * r.saturation:.2f} % |")
    lines += ["", "## Reading (generated from the numbers)", "", *reading(er, rob), "",
              "Δγ_s averages the 8 non-reference turbines (the paper used turbines 1-6); the "
              "paper's Table 2 has 11.8-13.9 (deterministic), 8.5-9.9 (stochastic conditions) "
              "and 6.9-8.0 deg² (conditions and parameters), and its LES showed no significant "
              "E_r difference because the aligned baseline's efficiency varied by about 20 %. "
              f"The plant here is {PLANTS.get(plant, plant)}, under a synthetic inflow, so its "
              "power varies far less than an LES of a convective boundary layer."]
    return "\n".join(lines) + "\n"


def reading(er: pd.DataFrame, rob: pd.DataFrame) -> list[str]:
    """Orderings and significance statements derived from the tables."""
    out = []
    if rob.empty or rob.dgamma_deg2_mean.isna().all():
        out.append("- Set-point robustness Δγ_s: not applicable (it compares the set-points of "
                   "two update periods over their common update times; this run has "
                   + ("a single update period" if rob.empty else
                      "no common update time, i.e. runs shorter than the longer period")
                   + ").")
        return out + _gain_reading(er)
    mean_rob = rob.groupby("controller", sort=False).dgamma_deg2_mean.mean().sort_values()
    order = " < ".join(f"{k} ({v:.1f})" for k, v in mean_rob.items())
    out.append(f"- Set-point robustness to T (mean Δγ_s over the period pairs, deg²): {order}. "
               + ("Accounting for parameter uncertainty makes the set-points the most robust to "
                  "the update period, as in the paper." if mean_rob.index[0] ==
                  "stochastic_parameters" else "The paper's ordering is not reproduced."))
    return out + _gain_reading(er)


def _gain_reading(er: pd.DataFrame) -> list[str]:
    out = []
    steer = er[er.controller != "aligned"]
    if steer.gain_pct_sd.notna().any():
        sig = steer[steer.gain_pct_mean > 2 * steer.gain_pct_sd]
        out.append(f"- Gain over aligned control: {steer.gain_pct_mean.min():+.2f} to "
                   f"{steer.gain_pct_mean.max():+.2f} %, seed-to-seed sd "
                   f"{steer.gain_pct_sd.min():.2f}-{steer.gain_pct_sd.max():.2f}; "
                   f"{len(sig)} of {len(steer)} steering runs exceed twice their spread.")
        for p, g in steer.groupby("period_min"):
            best = g.sort_values("gain_pct_mean").iloc[-1]
            gap = best.gain_pct_mean - g.gain_pct_mean.min()
            spread = g.gain_pct_sd.max()
            out.append(f"- T = {p:g} min: best `{best.controller}` ({best.gain_pct_mean:+.2f} "
                       f"%); the strategies differ by {gap:.2f} points, "
                       + ("within" if gap <= spread else "beyond")
                       + f" the seed-to-seed spread ({spread:.2f}).")
    return out
