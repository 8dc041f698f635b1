"""SCADA -> QC -> northing -> bins -> EnKF parameter scenarios (the calibration pipeline).

``calibrate`` runs every stage on a SCADA file (the shipped La Haute Borne copy by
default) and returns tidy tables; ``write_calibration`` writes them (``bins.csv``,
``scenarios.csv``, ``conditions.csv``, ``northing.csv``, ``qc.csv``, ``skipped.csv``,
``metadata.json``). A bin that cannot be fitted is reported in ``skipped`` with its reason and
the run goes on.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..data.binning import BinSpec, Bins, bin_scada
from ..data.misalignment import static_misalignment as estimate_misalignment
from ..data.prepare import prepare_scada
from ..data.scada import read_layout
from .enkf import EnKFSettings, EstimationError, estimate_parameters
from .pooling import shrink_power_table
from .._util.mdtable import md_table
from ..runs.metadata import write_metadata
from ..wake.model import LiftingLineModel


DEFAULT_SHRINKAGE_SAMPLES = 30.0


def apply_misalignment(binned: Bins, misalignment: pd.DataFrame) -> Bins:
    """``binned`` with the vane means of turbines whose static misalignment is significant
    shifted by it (``yaw_mean_deg = vane + s``; the vane means stay as ``vane_mean_deg``)."""
    sig = misalignment[misalignment.significant].set_index("turbine").static_misalignment_deg
    power = binned.power.copy()
    power["vane_mean_deg"] = power.yaw_mean_deg
    power["yaw_mean_deg"] = power.yaw_mean_deg + power.turbine.map(sig).fillna(0.0)
    return replace(binned, power=power)


def utility_model() -> LiftingLineModel:
    """The paper's utility-scale model settings (``Pp = 2``)."""
    return LiftingLineModel(ct=0.75, power_exponent=2.0)


@dataclass
class Calibration:
    bins: pd.DataFrame          # per bin and turbine: statistics, deterministic fit
    scenarios: pd.DataFrame     # per bin, scenario and turbine: kw, sigma0, weight, predicted
    conditions: pd.DataFrame    # per bin: condition distributions and fit status
    northing: pd.DataFrame
    spells: pd.DataFrame
    qc: pd.DataFrame
    skipped: pd.DataFrame
    binned: Bins
    farm: object
    misalignment: pd.DataFrame = field(default_factory=pd.DataFrame)  # static, per turbine
    timings: dict = field(default_factory=dict)
    config: dict = field(default_factory=dict)


def calibrate(scada=None, layout=None, model: LiftingLineModel | None = None,
              spec: BinSpec | None = None, n_scenarios: int = 9, seed: int = 0,
              northing: bool = True, level_correction: bool = True,
              settings: EnKFSettings | None = None, columns: dict | None = None,
              rated_power_kw: float | None = None, period: str = "MS",
              time_range=None, progress=None,
              shrinkage_samples: float | None = DEFAULT_SHRINKAGE_SAMPLES,
              static_misalignment: str = "significant") -> Calibration:
    """Run the pipeline. ``scada``: path or DataFrame (default: shipped 2014 file);
    ``layout``: turbine table path (default: shipped); ``time_range``: optional
    ``(start, end)`` UTC strings selecting a period (e.g. a training period).

    ``shrinkage_samples`` ``k``: each bin's mean power ratios are shrunk toward a per-turbine
    pooled fit with weight ``n / (n + k)`` before the per-bin EnKF
    (``casadi_wake.estimation.pooling``); None fits the raw bin means. ``static_misalignment``
    ``"significant"``: the vane means of turbines whose static misalignment is significant are
    shifted by it (the realised misalignment is ``vane + s``) before fitting; ``"none"``:
    not. The defaults are what ``casadi-wake validate`` chose by cross-validation on La Haute
    Borne (``results/validation/summary.md``).

    The rest: ``model`` the lifting-line model fitted (default: the utility-scale model);
    ``spec`` the bins (``BinSpec``); ``n_scenarios`` parameter scenarios per bin drawn with
    ``seed``; ``northing`` calibrate the nacelle directions first; ``level_correction``
    correct each turbine's power level from its unwaked sectors; ``settings`` the EnKF's
    (``EnKFSettings``); ``columns`` standard name -> source column of the SCADA;
    ``rated_power_kw`` overrides the layout's (kW); ``period`` the northing periods (a pandas
    frequency); ``progress(done, total)`` is called per bin."""
    if static_misalignment not in ("significant", "none"):
        raise ValueError(f"static_misalignment must be 'significant' or 'none', got "
                         f"{static_misalignment!r}")
    t0 = time.perf_counter()
    timings = {}
    table, farm = read_layout(layout)
    model = model or utility_model()
    spec = spec or BinSpec(speed_centres_ms=(5.0, 7.0, 9.0))
    prep = prepare_scada(scada, farm, table, time_range=time_range, northing=northing,
                         columns=columns, rated_power=rated_power_kw, period=period)
    clean, report, offsets, spells = prep.clean, prep.report, prep.offsets, prep.spells
    direction_column, rated = prep.direction_column, prep.rated_power_kw
    timings["prepare_s"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    binned = bin_scada(clean, farm, spec, direction_column=direction_column,
                       level_correction=level_correction)
    report.add(binned.removed)
    timings["binning_s"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    misalignment = estimate_misalignment(binned.samples, farm, n_boot=100, seed=seed)
    timings["misalignment_s"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    pooled = {}
    if static_misalignment == "significant":
        binned = apply_misalignment(binned, misalignment)
    if shrinkage_samples is not None:
        power, pooled = shrink_power_table(model, farm, binned.power, binned.conditions,
                                           shrinkage_samples)
        binned = replace(binned, power=power)
    bins, scen, cond, skipped = fit_bins(model, farm, binned, n_scenarios, seed, settings,
                                         progress)
    timings["enkf_s"] = time.perf_counter() - t1
    timings["total_s"] = time.perf_counter() - t0
    qc = report.table.copy()
    qc.attrs["n_input"] = report.n_input
    config = dict(model=model.options(), spec=spec.__dict__, n_scenarios=n_scenarios,
                  seed=seed, northing=northing, level_correction=level_correction,
                  settings=(settings or EnKFSettings()).__dict__, period=period,
                  time_range=time_range, rated_power_kw=rated,
                  shrinkage_samples=shrinkage_samples, static_misalignment=static_misalignment,
                  pooled=pooled)
    return Calibration(bins, scen, cond, offsets, spells, qc, skipped, binned, farm,
                       misalignment, timings, config)


def fit_bins(model, farm, binned: Bins, n_scenarios=9, seed=0, settings=None, progress=None):
    """EnKF every bin. Bins without any wake interaction keep the prior (``fit_status``
    ``no wake``); bins that fail are reported in ``skipped``."""
    names = list(farm.names)
    st = settings or EnKFSettings()
    rows, scen_rows, cond_rows = [], [], []
    skipped = [binned.skipped.assign(stage="binning")] if len(binned.skipped) else []
    groups = binned.power.groupby(["wind_speed_ms", "wind_direction_deg"], sort=True)
    cond_idx = binned.conditions.set_index(["wind_speed_ms", "wind_direction_deg"])
    for k, ((ws, wd), g) in enumerate(groups):
        g = g.set_index("turbine").loc[names]
        c = cond_idx.loc[(ws, wd)]
        label = f"bin {ws:g} m/s, {wd:g} deg"
        status, est = "fitted", None
        try:
            est = estimate_parameters(model, farm, float(c.direction_mean_deg),
                                      float(c.speed_mean_ms), g.yaw_mean_deg.to_numpy(),
                                      g.power_ratio_mean.to_numpy(),
                                      g.power_ratio_std.to_numpy(), n_scenarios=n_scenarios,
                                      seed=seed + k, settings=st, bin_label=label)
        except EstimationError as exc:
            status = "no wake" if "no turbine's wake" in str(exc) else "failed"
            if status == "failed":
                skipped.append(pd.DataFrame([dict(wind_speed_ms=ws, wind_direction_deg=wd,
                                                  n=int(c.n), reason=str(exc),
                                                  stage="enkf")]))
        if est is None:
            prior = model.turbine_powers(farm, float(c.direction_mean_deg), float(ws),
                                         g.yaw_mean_deg.to_numpy(), st.prior_kw,
                                         st.prior_sigma0)
            kw_m, sg_m, pred = np.full(len(names), st.prior_kw), np.full(
                len(names), st.prior_sigma0), prior
        else:
            kw_m, sg_m, pred = est.kw_mean, est.sigma0_mean, est.predicted_mean
            for p in range(est.z.size):
                for j, t in enumerate(names):
                    scen_rows.append(dict(wind_speed_ms=ws, wind_direction_deg=wd, scenario=p,
                                          z=est.z[p], weight=est.weights[p], turbine=t,
                                          kw=est.kw[p, j], sigma0=est.sigma0[p, j],
                                          target=est.targets[p, j],
                                          predicted=est.predicted[p, j]))
        for j, t in enumerate(names):
            rows.append(dict(wind_speed_ms=ws, wind_direction_deg=wd, turbine=t,
                             reference=g.reference.iloc[0], n=int(g.n.iloc[j]),
                             power_ratio_mean=g.power_ratio_mean.iloc[j],
                             power_ratio_observed=g.get("power_ratio_observed",
                                                        g.power_ratio_mean).iloc[j],
                             power_ratio_std=g.power_ratio_std.iloc[j],
                             yaw_mean_deg=g.yaw_mean_deg.iloc[j],
                             vane_mean_deg=g.get("vane_mean_deg", g.yaw_mean_deg).iloc[j],
                             model_power_ratio=pred[j],
                             kw=kw_m[j], sigma0=sg_m[j],
                             estimated=bool(est.estimated[j]) if est is not None else False,
                             fit_status=status))
        cond_rows.append(dict(c.to_dict(), wind_speed_ms=ws, wind_direction_deg=wd,
                              fit_status=status,
                              fit_error=np.nan if est is None else est.error_mean))
        if progress is not None:
            progress(k + 1, groups.ngroups)
    skip = (pd.concat(skipped, ignore_index=True) if skipped else
            pd.DataFrame(columns=["wind_speed_ms", "wind_direction_deg", "n", "reason", "stage"]))
    return pd.DataFrame(rows), pd.DataFrame(scen_rows), pd.DataFrame(cond_rows), skip


def write_calibration(cal: Calibration, out: Path) -> dict:
    """Write the calibration tables and metadata to ``out``; returns the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, df in (("bins", cal.bins), ("scenarios", cal.scenarios),
                     ("conditions", cal.conditions), ("northing", cal.northing),
                     ("spells", cal.spells), ("qc", cal.qc), ("skipped", cal.skipped),
                     ("misalignment", cal.misalignment)):
        paths[name] = out / f"{name}.csv"
        df.to_csv(paths[name], index=False)
    paths["metadata"] = write_metadata(out, config={**cal.config, "timings": cal.timings},
                                       seeds={"enkf": cal.config["seed"]}, command="calibrate")
    paths["summary"] = out / "summary.md"
    paths["summary"].write_text(summary_markdown(cal))
    return paths


def summary_markdown(cal: Calibration) -> str:
    """A readable report of one calibration run."""
    qc = cal.qc.pivot_table(index="reason", columns="turbine", values="n_removed",
                            aggfunc="sum", fill_value=0)
    qc["total"] = qc.sum(axis=1)
    if len(cal.northing):
        off = cal.northing.pivot(index="period_start", columns="turbine", values="offset_deg")
        off.index = [str(i)[:10] for i in off.index]
        absd = cal.northing.drop_duplicates("period_start").set_index("period_start")
        off["frame (abs) +- se"] = [f"{a:.1f} +- {e:.1f} ({src})" for a, e, src in zip(
            absd.absolute_deg, absd.offset_se_deg, absd.source)]
        north = md_table(off.reset_index().rename(columns={"index": "period"}), "{:.1f}")
    else:
        north = "Not calibrated (northing disabled)."
    rmse = alignment_rmse(cal)
    status = cal.conditions.fit_status.value_counts()
    lines = ["# Calibration summary", "",
             f"Input rows: {cal.qc.attrs.get('n_input', 'n/a')}; removed: "
             f"{int(cal.qc.n_removed.sum())}. Bins: {len(cal.conditions)} "
             + ", ".join(f"{k}: {v}" for k, v in status.items())
             + f"; skipped: {len(cal.skipped)}. Time: {cal.timings['total_s']:.1f} s.", "",
             "## Rows removed by quality control (every removed row, by first reason)", "",
             md_table(qc.reset_index(), "{:.0f}"), "",
             "## Northing offsets (deg, corrected = logged + offset)", "",
             north, "",
             f"Spells excluded: {len(cal.spells)}"
             + ("" if cal.spells.empty else "\n\n" + md_table(cal.spells)), "",
             "## Calibrated model vs binned mean power ratio", "",
             "RMSE of the deterministic per-bin fit against the SCADA bin means, downstream "
             "turbine of each aligned pair, bins within 15 deg of alignment at 6-8 m/s:", "",
             md_table(rmse, "{:.3f}"), "",
             "## Static yaw misalignment per turbine", "",
             "OpenOA's method (cosine fit of the power coefficient against the vane, free-stream "
             "samples, day-block bootstrap; `casadi_wake.data.misalignment`). "
             + ("Applied: the fit's yaw is vane + s for the significant turbines; the tables "
                "report the correction -s as its own column, never as wake-steering gain."
                if cal.config.get("static_misalignment") == "significant" else
                "Not applied (`static_misalignment = 'none'`)."), "",
             *([f"Bin targets shrunk toward a per-turbine pooled fit (k = "
                f"{cal.config['shrinkage_samples']:g} samples; pooled kw "
                + ", ".join(f"{k:.3f}" for k in cal.config["pooled"]["kw"]) + "; sigma0 "
                + ", ".join(f"{k:.3f}" for k in cal.config["pooled"]["sigma0"]) + ")"
                + _bound_note(cal.config["pooled"]) + ".", ""]
               if cal.config.get("pooled") else []),
             md_table(cal.misalignment, "{:.2f}") if len(cal.misalignment) else "none", ""]
    return "\n".join(lines) + "\n"


def alignment_rmse(cal: Calibration, speed_range=(6.0, 8.0), window_deg=15.0,
                   max_spacing_d=10.5) -> pd.DataFrame:
    """RMSE (in sample) of the calibrated model vs the binned mean power ratio observed (not the
    shrunk target), per aligned pair, over
    bins within ``window_deg`` of the pair's alignment (downstream turbine, 6-8 m/s); the last
    row (``up == "all"``) pools every pair."""
    from .._util.angles import wrap180
    from ..data.northing import aligned_pairs

    pairs = aligned_pairs(cal.farm, max_spacing_d=max_spacing_d)
    b = cal.bins[(cal.bins.wind_speed_ms >= speed_range[0])
                 & (cal.bins.wind_speed_ms <= speed_range[1])]
    rows = []
    for pr in pairs.itertuples():
        sel = b[(b.turbine == pr.down)
                & (np.abs(wrap180(b.wind_direction_deg - pr.bearing_deg)) <= window_deg)]
        if sel.empty:
            continue
        err = sel.model_power_ratio - sel.power_ratio_observed
        rows.append(dict(up=pr.up, down=pr.down, bearing_deg=pr.bearing_deg,
                         spacing_d=pr.spacing_d, n_bins=len(sel),
                         rmse=float(np.sqrt(np.mean(err**2))), sq_sum=float(np.sum(err**2))))
    out = pd.DataFrame(rows)
    if len(out):
        out.loc[len(out)] = dict(up="all", down="all", bearing_deg=np.nan, spacing_d=np.nan,
                                 n_bins=int(out.n_bins.sum()),
                                 rmse=float(np.sqrt(out.sq_sum.sum() / out.n_bins.sum())),
                                 sq_sum=float(out.sq_sum.sum()))
    return out.drop(columns="sq_sum")


def _bound_note(pooled: dict) -> str:
    """`` -- at a bound: ...`` when a pooled value sits at the fit's bounds, else ''."""
    from .pooling import at_bounds

    pinned = at_bounds(pooled["kw"], pooled["sigma0"])
    return f"; **at a bound**: {', '.join(pinned)}" if pinned else ""
