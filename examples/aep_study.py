"""AEP and AEP gain of wake-steering strategies, in this model and in FLORIS, side by side.

    python examples/aep_study.py [--out results/aep] [--quick] [--scheduler local]

Two farms, each over the whole speed range (cut-in to cut-out), every set-point evaluated in
both models over the same wind rose (8,766 h/yr):

1. **La Haute Borne** (4 Senvion MM82): the empirical power curve by the method of bins on the
   January-August 2014 SCADA (thrust assumed: ``casadi_wake.data.power_curve``), the
   calibrated wake parameters of the same period (shrunk EnKF scenarios), and the SCADA wind
   rose of that period. FLORIS runs the same turbine (exported to FLORIS's format) at 15 %
   turbulence intensity, the value ``casadi-wake validate`` fits to the training period.
2. **3 x 3 NREL 5 MW at 7 D**: the turbine from FLORIS's own ``nrel_5MW.yaml``; the wind rose
   binned **by FLORIS** (``TimeSeries.to_WindRose``) from the La Haute Borne 2014 record (the
   package's one real wind climate); FLORIS at 6 % TI; this model's ``kw, sigma0`` fitted by
   least squares to FLORIS's aligned-farm turbine powers at 8 m/s (all directions), so that
   both start from the same wake losses. Besides this model's strategies, FLORIS's own Serial
   Refine optimiser makes a table (the tool a FLORIS user would pick), brought in through the
   bridge's DataFrame format and evaluated in both models.

Writes ``summary.md``, ``aep.csv`` (every farm x strategy x evaluating model), the tables
(``*/table``), ``nrel_fit.json`` and ``metadata.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.config import load_config
from casadi_wake.energy import WindRose, aep_table, setpoints_from_table
from casadi_wake.floris import (evaluate_in_floris, floris_model_for, quiet,
                                table_from_floris)
from casadi_wake.mdtable import md_table
from casadi_wake.metadata import write_metadata
from casadi_wake.tables.energy import bin_parameters, table_rose
from casadi_wake.tables.run import synthesize_table
from casadi_wake.tables.synthesis import build_tasks, farm_from_config
from casadi_wake.turbine import Turbine, floris_library_yaml

TRAIN = ["2014-01-01", "2014-09-01"]
LHB_TI = 0.15        # FLORIS's TI fitted on the training period (results/validation)
NREL_TI = 0.06       # FLORIS's default
STRATEGIES_LHB = ["a0_det", "a0_param", "a5_det", "a5_param"]
STRATEGIES_NREL = ["a0_det", "a5_det"]


def quick_directions(bearings, step=5.0, window=15.0):
    from casadi_wake.angles import wrap180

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


def nrel_case(out: Path, quick: bool, scheduler: str, overwrite: bool = False
              ) -> tuple[pd.DataFrame, dict]:
    turbine = Turbine.from_floris_yaml(floris_library_yaml("nrel_5MW"))
    farm = WindFarm.grid(3, 3, 7.0, turbine=turbine)
    model = LiftingLineModel(power_exponent=1.88, negative_kw="allow")
    with quiet():
        fm = floris_model_for(farm, "defaults", NREL_TI)
    fit = fit_to_floris(model, farm, fm)
    (out / "nrel_fit.json").parent.mkdir(parents=True, exist_ok=True)
    (out / "nrel_fit.json").write_text(json.dumps(fit, indent=2) + "\n")
    dirs = (quick_directions([90.0, 270.0], window=5.0) if quick
            else np.arange(0.0, 360.0, 5.0).tolist())
    speeds = np.arange(3.0, 26.0) if not quick else np.arange(4.0, 16.0, 2.0)
    rose, _ = nrel_rose(dirs, speeds)
    rose_csv = rose.to_csv(out / "wind_rose.csv")
    cfg = load_config({
        "farm": {"grid": {"rows": 3, "cols": 3, "spacing_d": 7.0}, "turbine": "floris:nrel_5MW"},
        "model": {"power_exponent": 1.88, "negative_kw": "allow"},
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
                outside=rose.outside, fit=fit, rated_kw=turbine.rated_power_kw)
    return pd.concat([ours, fl], ignore_index=True).assign(farm="3x3 NREL 5 MW, 7 D"), info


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


def summary(res: pd.DataFrame, infos: dict, elapsed: float, quick: bool) -> str:
    lines = ["# AEP and AEP gain: this model and FLORIS side by side", "",
             f"`python examples/aep_study.py{' --quick' if quick else ''}` ({elapsed:.0f} s). "
             "Every strategy's set-points are evaluated in both models over the same wind rose "
             "(8,766 h/yr); each bin's power is averaged over its direction and speed width "
             "with its set-points held; bins without a set-point run at zero yaw. The interval "
             "is the paired 5-95 % range over day-block bootstrap replicates of the wind rose "
             "(sampling of the record, not model error).", ""]
    for farm, g in res.groupby("farm", sort=False):
        info = infos[farm]
        base_ours = g[g.model == "casadi-wake"].aep_baseline_mwh.iloc[0]
        base_fl = g[g.model != "casadi-wake"].aep_baseline_mwh.iloc[0]
        lines += [f"## {farm}", "",
                  f"Turbine {info['turbine']} ({info['rated_kw']:.0f} kW): "
                  + "; ".join(info["notes"]) + ".", "",
                  f"Wind rose: {info['rose']}; {100 * info['outside']:.1f} % of the record "
                  "outside the table's speed bins.", ""]
        if "fit" in info:
            f = info["fit"]
            lines += [f"This model's kw = {f['kw']:.4f}, sigma0 = {f['sigma0']:.3f}: least "
                      f"squares to FLORIS's aligned turbine powers at 8 m/s over all directions "
                      f"(rms {100 * f['rmse_rated']:.2f} % of rated; "
                      f"{100 * f['rmse_rated_at_prior']:.2f} % at kw 0.05, sigma0 0.25).", ""]
        lines += [f"Zero-yaw AEP: this model {base_ours:,.0f} MWh/yr, FLORIS {base_fl:,.0f} "
                  f"MWh/yr ({100 * (base_ours / base_fl - 1):+.1f} %).", "",
                  md_table(side_by_side(g)), ""]
    lines += ["## Reading it", "",
              "- The gains are small fractions of the AEP because most of the year's energy "
              "comes from directions where no wake reaches a turbine, and above rated "
              "steering costs (the tables carry zero set-points there).",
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
    lhb, lhb_info = lhb_case(out / "la_haute_borne", args.quick, args.scheduler,
                             args.overwrite)
    nrel, nrel_info = nrel_case(out / "nrel_3x3", args.quick, args.scheduler, args.overwrite)
    res = pd.concat([lhb, nrel], ignore_index=True)
    res.to_csv(out / "aep.csv", index=False)
    text = summary(res, {"La Haute Borne": lhb_info, "3x3 NREL 5 MW, 7 D": nrel_info},
                   time.perf_counter() - t0, args.quick)
    (out / "summary.md").write_text(text)
    write_metadata(out, config={"quick": args.quick, "train": TRAIN, "lhb_ti": LHB_TI,
                                "nrel_ti": NREL_TI, "strategies_lhb": STRATEGIES_LHB,
                                "strategies_nrel": STRATEGIES_NREL},
                   seeds={"enkf": 0, "bootstrap": 0})
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
