"""AEP and AEP gain of wake-steering strategies, in this model and in FLORIS, side by side.

    python studies/aep_study.py [--out results/aep] [--quick] [--scheduler local]

Two farms, each over the whole speed range (cut-in to cut-out), every set-point evaluated in
both models over the same wind rose (8,766 h/yr):

1. **La Haute Borne** (4 Senvion MM82): the empirical power curve by the method of bins on the
   January-August 2014 SCADA (thrust assumed: ``casadi_wake.data.power_curve``), the
   calibrated wake parameters of the same period (shrunk EnKF scenarios), and the SCADA wind
   rose of that period. FLORIS runs the same turbine (exported to FLORIS's format) at 15 %
   turbulence intensity, the value ``casadi-wake validate`` fits to the training period.
2. **3 x 3 NREL 5 MW and 3 x 3 IEA 15 MW at 7 D**: the turbines from FLORIS's own
   ``nrel_5MW.yaml`` / ``iea_15MW.yaml`` (read linearly between their speeds, as FLORIS reads
   them); this model with FLORIS's rotor averaging of its default shear (``shear_exponent
   0.12``, ``rotor_points 3``), so the free stream is FLORIS's; the wind rose binned **by
   FLORIS** (``TimeSeries.to_WindRose``) from the La Haute Borne 2014 record (the package's
   one real wind climate); FLORIS at 6 % TI; this model's ``kw, sigma0`` fitted by least
   squares to FLORIS's aligned-farm turbine powers at 8 m/s (all directions), so that both
   start from the same wake losses. Besides this model's strategies, FLORIS's own Serial
   Refine optimiser makes a table (the tool a FLORIS user would pick), brought in through the
   bridge's DataFrame format and evaluated in both models.

Both models average every bin over the same 5 x 3 Gauss nodes with its set-points held, and
both report the free-stream AEP (no wakes) beside the AEP, so a difference splits into free
stream and wake loss. Writes ``summary.md``, ``aep.csv`` (every farm x strategy x evaluating
model), the tables (``*/table``), ``*_fit.json`` and ``metadata.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.config.schema import load_config
from casadi_wake.energy import WindRose, aep_table, setpoints_from_table
from casadi_wake.bridges.floris import (evaluate_in_floris, floris_model_for, quiet,
                                table_from_floris)
from casadi_wake._util.mdtable import md_table
from casadi_wake.runs.metadata import write_metadata
from casadi_wake.tables.energy import bin_parameters, table_rose
from casadi_wake.tables.run import synthesize_table
from casadi_wake.tables.synthesis import build_tasks, farm_from_config
from casadi_wake.wake.turbine import Turbine, floris_library_yaml

TRAIN = ["2014-01-01", "2014-09-01"]
LHB_TI = 0.15        # FLORIS's TI fitted on the training period (results/validation)
NREL_TI = 0.06       # FLORIS's default
STRATEGIES_LHB = ["a0_det", "a0_param", "a5_det", "a5_param"]
STRATEGIES_NREL = ["a0_det", "a5_det"]
SHEAR = 0.12         # FLORIS's default wind_shear; its default rotor grid is 3 x 3 points
ROTOR_POINTS = 3
FLORIS_FARMS = {"nrel_5MW": "3x3 NREL 5 MW, 7 D", "iea_15MW": "3x3 IEA 15 MW, 7 D"}


def quick_directions(bearings, step=5.0, window=15.0):
    from casadi_wake._util.angles import wrap180

    dirs = np.arange(0.0, 360.0, step)
    near = np.min(np.abs(wrap180(dirs[:, None] - np.asarray(bearings)[None, :])), axis=1)
    return dirs[near <= window].tolist()


# ----------------------------------------------------------------------------- La Haute Borne
def lhb_config(quick: bool):
    bins = {"speeds_ms": "turbine", "speed_half_width_ms": 1.0, "direction_step_deg": 5.0}
    if quick:
        from casadi_wake.data.northing import aligned_pairs
        from casadi_wake.data.scada import read_layout

        bins["directions_deg"] = quick_directions(
            aligned_pairs(read_layout()[1], 10.5).bearing_deg.to_numpy(), window=5.0)
    return load_config({
        "farm": {"layout": "la_haute_borne", "turbine": "empirical"},
        "model": {"power_exponent": 2.0, "negative_kw": "allow"},
        "data": {"source": "calibration", "time_range": TRAIN},
        "bins": bins,
        "table": {"strategies": STRATEGIES_LHB[:2] if quick else STRATEGIES_LHB},
        "energy": {"wind_rose": "scada", "bootstrap": 50 if quick else 200}, "seed": 0})


def _table(cfg, out: Path, scheduler: str, overwrite: bool):
    """The study's table: its stored bins reused (``--resume``), or recomputed and the earlier
    table replaced (``--overwrite``, needed when the code changed what determines a bin)."""
    return synthesize_table(cfg, out / "table", scheduler=scheduler, resume=not overwrite,
                            overwrite=overwrite, progress=False)


def lhb_case(out: Path, quick: bool, scheduler: str, overwrite: bool = False
             ) -> tuple[pd.DataFrame, dict]:
    cfg = lhb_config(quick)
    table = _table(cfg, out, scheduler, overwrite)
    farm = farm_from_config(cfg)
    ours = pd.read_csv(out / "table" / "aep.csv").assign(model="casadi-wake")
    rose = table_rose(cfg, farm)
    with quiet():
        fm = floris_model_for(farm, "defaults", LHB_TI)
        fm.set(wind_shear=0.0)     # the empirical curve is against the hub (nacelle) speed
    fl = evaluate_in_floris(table, fm, rose, names=farm.names,
                            turbulence_intensity=LHB_TI).assign(model=f"FLORIS (TI {LHB_TI:.0%})")
    info = dict(turbine=farm.turbines[0].name, notes=list(farm.turbines[0].notes),
                rose=rose.source, outside=rose.outside,
                rated_kw=farm.turbines[0].rated_power_kw)
    return pd.concat([ours, fl], ignore_index=True).assign(farm="La Haute Borne"), info


# ----------------------------------------------------------------------------- 3 x 3 NREL 5 MW
def nrel_rose(dirs, speeds) -> tuple[WindRose, object]:
    """The La Haute Borne 2014 record binned by FLORIS, onto our table's bins."""
    import floris

    from casadi_wake.data.prepare import prepare_scada
    from casadi_wake.data.scada import read_layout

    from casadi_wake.energy.windrose import scada_records

    table, lhb = read_layout()
    prep = prepare_scada(None, lhb, table, None)
    # per time stamp: farm-mean northing-corrected direction and the most-upstream turbine's
    # speed (as WindRose.from_scada); FLORIS bins them
    wd, ws, times = scada_records(prep, lhb)
    ts = floris.TimeSeries(wind_directions=wd, wind_speeds=ws, turbulence_intensities=NREL_TI)
    fl_rose = ts.to_WindRose(wd_step=5.0, ws_step=1.0)
    rose = WindRose.from_floris(fl_rose).regrid(dirs, speeds, 2.5, 0.5)
    # the same records binned here keep their days, for the day-block interval (10-min
    # records are correlated; a multinomial over records would be far too narrow)
    ours = WindRose.from_samples(wd, ws, np.arange(0.0, 360.0, 5.0),
                                 np.arange(0.0, np.ceil(ws.max()) + 1.0), 2.5, 0.5,
                                 times=times).regrid(dirs, speeds, 2.5, 0.5)
    agree = float(np.abs(ours.freq_dv - rose.freq_dv).max())
    rose = WindRose(rose.wind_direction_deg, rose.wind_speed_ms, rose.freq_dv, 2.5, 0.5,
                    f"FLORIS TimeSeries.to_WindRose (5 deg x 1 m/s) of the La Haute Borne 2014 "
                    f"record ({wd.size} 10-min records, all turbines valid; the same records "
                    f"binned here differ by at most {agree:.1e} in a bin's frequency and give "
                    f"the days for the interval)", n_records=wd.size,
                    record_dv=ours.record_dv, record_day=ours.record_day)
    return rose, fl_rose


def fit_to_floris(model, farm, fm) -> dict:
    """``kw, sigma0`` minimising the rms difference to FLORIS's aligned turbine powers at
    8 m/s over all directions (2 deg)."""
    from scipy import optimize

    wd = np.arange(0.0, 360.0, 2.0)
    with quiet():
        fm.set(wind_directions=wd, wind_speeds=np.full(wd.size, 8.0),
               turbulence_intensities=np.full(wd.size, NREL_TI),
               yaw_angles=np.zeros((wd.size, farm.n_turbines)))
        fm.run()
        target = np.asarray(fm.get_turbine_powers(), float) / 1e3
    rated = farm.turbines[0].rated_power_kw

    def resid(x):
        p = model.turbine_powers(farm, wd, 8.0, np.zeros((wd.size, farm.n_turbines)), x[0],
                                 x[1])
        return ((p - target) / rated).ravel()

    sol = optimize.least_squares(resid, [0.05, 0.25], bounds=([0.005, 0.1], [0.3, 1.0]))
    r0 = resid([0.05, 0.25])
    return dict(kw=float(sol.x[0]), sigma0=float(sol.x[1]),
                rmse_rated=float(np.sqrt(np.mean(sol.fun ** 2))),
                rmse_rated_at_prior=float(np.sqrt(np.mean(r0 ** 2))),
                floris_farm_efficiency=float(target.sum() / (farm.n_turbines * float(
                    farm.turbines[0].power(8.0)) * wd.size)))


def floris_serial_refine(fm, rose: WindRose, names, speeds_max: float) -> pd.DataFrame:
    """FLORIS's Serial Refine table over the rose's populated bins up to ``speeds_max``."""
    import floris
    from floris.optimization.yaw_optimization.yaw_optimizer_sr import YawOptimizationSR

    dd, uu = np.meshgrid(rose.wind_direction_deg, rose.wind_speed_ms, indexing="ij")
    keep = (rose.freq_dv > 0) & (uu <= speeds_max)
    wd, ws = dd[keep], uu[keep]
    import contextlib
    import io

    with quiet(), contextlib.redirect_stdout(io.StringIO()):   # SR prints every pass
        fm.set(wind_data=floris.TimeSeries(wind_directions=wd, wind_speeds=ws,
                                           turbulence_intensities=NREL_TI),
               yaw_angles=np.zeros((wd.size, len(names))))
        df = YawOptimizationSR(fm, minimum_yaw_angle=-30.0, maximum_yaw_angle=30.0).optimize()
        fm.reset_operation()
    return table_from_floris(df, names, strategy="floris_sr")


def floris_turbine_case(name: str, out: Path, quick: bool, scheduler: str,
                        overwrite: bool = False) -> tuple[pd.DataFrame, dict]:
    turbine = Turbine.from_floris_yaml(floris_library_yaml(name))
    farm = WindFarm.grid(3, 3, 7.0, turbine=turbine)
    model_opts = {"power_exponent": 1.88, "negative_kw": "allow", "shear_exponent": SHEAR,
                  "rotor_points": ROTOR_POINTS}
    model = LiftingLineModel(**model_opts)
    with quiet():
        fm = floris_model_for(farm, "defaults", NREL_TI)
    fit = fit_to_floris(model, farm, fm)
    out.mkdir(parents=True, exist_ok=True)
    (out / "fit.json").write_text(json.dumps(fit, indent=2) + "\n")
    dirs = (quick_directions([90.0, 270.0], window=5.0) if quick
            else np.arange(0.0, 360.0, 5.0).tolist())
    speeds = np.arange(3.0, 26.0) if not quick else np.arange(4.0, 16.0, 2.0)
    rose, _ = nrel_rose(dirs, speeds)
    rose_csv = rose.to_csv(out / "wind_rose.csv")
    cfg = load_config({
        "farm": {"grid": {"rows": 3, "cols": 3, "spacing_d": 7.0}, "turbine": f"floris:{name}"},
        "model": model_opts,
        "data": {"source": "prescribed", "kw": fit["kw"], "sigma0": fit["sigma0"]},
        "bins": {"speeds_ms": speeds.tolist(), "speed_half_width_ms": 0.5,
                 "directions_deg": dirs},
        "table": {"strategies": STRATEGIES_NREL, "yaw_error": "none"},
        "energy": {"wind_rose": str(rose_csv), "bootstrap": 50 if quick else 200}, "seed": 0})
    table = _table(cfg, out, scheduler, overwrite)
    sr = floris_serial_refine(fm, rose, list(farm.names), float(speeds.max()))
    sr.to_csv(out / "floris_sr_table.csv", index=False)
    both = pd.concat([table[["strategy", "wind_speed_ms", "wind_direction_deg", "turbine",
                             "yaw_deg"]], sr[["strategy", "wind_speed_ms", "wind_direction_deg",
                                              "turbine", "yaw_deg"]]], ignore_index=True)
    yaw, missing = setpoints_from_table(both, rose, list(farm.names))
    tasks = build_tasks(cfg)
    kw, sg = bin_parameters(tasks, rose, farm.n_turbines)
    ours = aep_table(model, farm, rose, yaw, kw, sg, n_boot=cfg.energy.bootstrap, seed=0,
                     missing=missing).assign(model="casadi-wake")
    fl = evaluate_in_floris(both, fm, rose, names=farm.names,
                            turbulence_intensity=NREL_TI).assign(model=f"FLORIS (TI {NREL_TI:.0%})")
    info = dict(turbine=turbine.name, notes=list(turbine.notes), rose=rose.source,
                outside=rose.outside, fit=fit, rated_kw=turbine.rated_power_kw,
                rotor=f"shear exponent {SHEAR}, {ROTOR_POINTS} x {ROTOR_POINTS} rotor points "
                      f"(rotor speed factor {model.rotor_factors(farm)[0]:.5f})")
    return pd.concat([ours, fl], ignore_index=True).assign(farm=FLORIS_FARMS[name]), info


# ----------------------------------------------------------------------------- report
def side_by_side(res: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for (farm, strategy), g in res.groupby(["farm", "strategy"], sort=False):
        ours = g[g.model == "casadi-wake"].iloc[0]
        fl = g[g.model != "casadi-wake"].iloc[0]
        ci = (f"[{ours.aep_gain_low_mwh:+,.0f}, {ours.aep_gain_high_mwh:+,.0f}]"
              if np.isfinite(ours.aep_gain_low_mwh) else "n/a")
        rows.append([strategy, f"{ours.aep_mwh:,.0f}", f"{ours.aep_gain_mwh:+,.0f} ({ours.aep_gain_pct:+.2f} %)",
                     ci, f"{fl.aep_mwh:,.0f}", f"{fl.aep_gain_mwh:+,.0f} ({fl.aep_gain_pct:+.2f} %)"])
    return pd.DataFrame(rows, columns=["strategy", "AEP, this model (MWh/yr)",
                                       "gain, this model (MWh/yr)",
                                       "gain 5-95 % (day bootstrap of the rose)",
                                       "AEP, FLORIS (MWh/yr)", "gain, FLORIS (MWh/yr)"])


def split(g: pd.DataFrame) -> pd.DataFrame:
    """Zero-yaw AEP of the two models, split into free stream and wake loss."""
    ours = g[g.model == "casadi-wake"].iloc[0]
    fl = g[g.model != "casadi-wake"].iloc[0]
    rows = []
    for label, a, b in (("free stream (no wakes)", ours.aep_free_stream_mwh,
                         fl.aep_free_stream_mwh),
                        ("wake loss", ours.aep_free_stream_mwh - ours.aep_baseline_mwh,
                         fl.aep_free_stream_mwh - fl.aep_baseline_mwh),
                        ("zero-yaw AEP", ours.aep_baseline_mwh, fl.aep_baseline_mwh)):
        rows.append([label, f"{a:,.0f}", f"{b:,.0f}", f"{a - b:+,.0f}",
                     f"{100 * (a / b - 1):+.3f} %"])
    rows.append(["wake loss, % of free stream", f"{ours.wake_loss_pct:.2f} %",
                 f"{fl.wake_loss_pct:.2f} %", f"{ours.wake_loss_pct - fl.wake_loss_pct:+.2f} "
                 "points", ""])
    return pd.DataFrame(rows, columns=["part", "this model (MWh/yr)", "FLORIS (MWh/yr)",
                                       "difference (MWh/yr)", "relative"])


def changes(res: pd.DataFrame, previous: pd.DataFrame | None) -> list[str]:
    """What moved against the run this one replaced (its aep.csv, read before writing)."""
    if previous is None or previous.empty:
        return ["No earlier run in this folder to compare with.", ""]
    key = ["farm", "strategy", "model"]
    m = res.merge(previous, on=key, how="left", suffixes=("", "_before"))
    rows = []
    for r in m.itertuples(index=False):
        before_b = getattr(r, "aep_baseline_mwh_before")
        before_g = getattr(r, "aep_gain_mwh_before")
        rows.append([r.farm, r.strategy, r.model,
                     "new" if pd.isna(before_b) else f"{before_b:,.0f} -> {r.aep_baseline_mwh:,.0f}",
                     "new" if pd.isna(before_g) else f"{before_g:+,.0f} -> {r.aep_gain_mwh:+,.0f}"])
    gone = previous.merge(res[key], on=key, how="left", indicator=True)
    gone = gone[gone["_merge"] == "left_only"]
    lines = ["Against the run this one replaced (its `aep.csv`, read before writing):", "",
             md_table(pd.DataFrame(rows, columns=["farm", "strategy", "evaluated in",
                                                  "zero-yaw AEP (MWh/yr)",
                                                  "gain (MWh/yr)"])), ""]
    if len(gone):
        lines += ["Rows of the earlier run no longer computed: "
                  + ", ".join(f"{r.farm} / {r.strategy} / {r.model}"
                              for r in gone.itertuples(index=False)) + ".", ""]
    return lines


def summary(res: pd.DataFrame, infos: dict, elapsed: float, quick: bool,
            previous: pd.DataFrame | None = None) -> str:
    lines = ["# AEP and AEP gain: this model and FLORIS side by side", "",
             f"`python studies/aep_study.py{' --quick' if quick else ''}` ({elapsed:.0f} s). "
             "Every strategy's set-points are evaluated in both models over the same wind rose "
             "(8,766 h/yr) at the **same quadrature**: each bin's power averaged over 5 x 3 "
             "Gauss nodes across its direction and speed width, its set-points held; bins "
             "without a set-point run at zero yaw; the rose's frequencies as they are (the "
             "share outside its bins counts at zero power in both). The interval is the paired "
             "5-95 % range over day-block bootstrap replicates of the wind rose (sampling of "
             "the record, not model error).", ""]
    for farm, g in res.groupby("farm", sort=False):
        info = infos[farm]
        lines += [f"## {farm}", "",
                  f"Turbine {info['turbine']} ({info['rated_kw']:.0f} kW): "
                  + "; ".join(info["notes"]) + ".", ""]
        if "rotor" in info:
            lines += [f"Free stream in both models: FLORIS's rotor averaging ({info['rotor']}); "
                      "FLORIS's linear reading of the turbine table.", ""]
        else:
            lines += ["Free stream in both models at the hub speed (FLORIS's shear set to 0: "
                      "the empirical curve is against the nacelle speed); this model reads the "
                      "empirical table by PCHIP, FLORIS linearly.", ""]
        lines += [f"Wind rose: {info['rose']}; {100 * info['outside']:.1f} % of the record "
                  "outside the table's speed bins.", ""]
        if "fit" in info:
            f = info["fit"]
            lines += [f"This model's kw = {f['kw']:.4f}, sigma0 = {f['sigma0']:.3f}: least "
                      f"squares to FLORIS's aligned turbine powers at 8 m/s over all directions "
                      f"(rms {100 * f['rmse_rated']:.2f} % of rated; "
                      f"{100 * f['rmse_rated_at_prior']:.2f} % at kw 0.05, sigma0 0.25).", ""]
        lines += ["Zero yaw, like for like (the difference splits into the free stream, which "
                  "no wake model touches, and the wake loss):", "", md_table(split(g)), "",
                  md_table(side_by_side(g)), ""]
    lines += ["## What changed", ""] + changes(res, previous)
    lines += ["## Reading it", "",
              "- The gains are small fractions of the AEP because most of the year's energy "
              "comes from directions where no wake reaches a turbine, and above rated "
              "steering costs (the tables carry zero set-points there).",
              "- With the free stream equal, the zero-yaw difference is the wake loss alone: "
              "the lifting-line wake against FLORIS's GCH wake at the fitted kw, sigma0.",
              "- Where the two models disagree in sign for a strategy, its gain rests on this "
              "model's wake physics alone; the FLORIS column is the independent check.",
              "- FLORIS evaluates yaw loss on the rotor speed (`cosine-loss`), this model on "
              "the power (`P(U) cos^p`); below rated they agree, above rated FLORIS loses "
              "less to yaw.", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--out", default="results/aep", help="output folder")
    ap.add_argument("--quick", action="store_true",
                    help="a few waking directions and speeds (smoke test)")
    ap.add_argument("--scheduler", default="local",
                    help="'local' (Dask cluster), 'inprocess' or a scheduler address")
    ap.add_argument("--overwrite", action="store_true",
                    help="recompute the tables and replace the earlier ones (default: reuse "
                    "their stored bins)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    previous = pd.read_csv(out / "aep.csv") if (out / "aep.csv").is_file() else None
    lhb, lhb_info = lhb_case(out / "la_haute_borne", args.quick, args.scheduler,
                             args.overwrite)
    parts, infos = [lhb], {"La Haute Borne": lhb_info}
    for name, folder in (("nrel_5MW", "nrel_3x3"), ("iea_15MW", "iea15_3x3")):
        res_t, info_t = floris_turbine_case(name, out / folder, args.quick, args.scheduler,
                                            args.overwrite)
        parts.append(res_t)
        infos[FLORIS_FARMS[name]] = info_t
    res = pd.concat(parts, ignore_index=True)
    res.to_csv(out / "aep.csv", index=False)
    text = summary(res, infos, time.perf_counter() - t0, args.quick, previous)
    (out / "summary.md").write_text(text)
    write_metadata(out, config={"quick": args.quick, "train": TRAIN, "lhb_ti": LHB_TI,
                                "nrel_ti": NREL_TI, "strategies_lhb": STRATEGIES_LHB,
                                "shear_exponent": SHEAR, "rotor_points": ROTOR_POINTS,
                                "quadrature": "5x3 Gauss nodes per bin, both models",
                                "strategies_nrel": STRATEGIES_NREL},
                   seeds={"enkf": 0, "bootstrap": 0})
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
