"""The demo job (the README's first command): the whole main job on the embedded La Haute
Borne 2014 data.

QC -> northing -> bins -> EnKF parameter scenarios (training January-August) -> robust lookup
tables for the paper's seven strategies -> open-loop case study on September-December ->
``summary.md`` with figures, plus a flow-field picture of the paper's LES layout.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from .._util.angles import wrap180
from ..data.northing import aligned_pairs
from ..data.scada import read_layout
from ..wake.farm import WindFarm
from ..runs.metadata import write_metadata
from ..wake.model import LiftingLineModel
from ..plots.figures import plot_flow_field

MODEL_OPTS = {"power_exponent": 2.0, "negative_kw": "allow"}
TRAIN = ("2014-01-01", "2014-09-01")
TEST = ("2014-09-01", "2015-01-01")


def _flow_figures(out: Path) -> list[str]:
    farm = WindFarm.les_layout()
    model = LiftingLineModel()
    from ..control.setpoints import solve_setpoints

    res = solve_setpoints(model, farm, 270.0, 8.0, 0.07, 0.25)
    lines = []
    for case, yaw in (("aligned", np.zeros(farm.n_turbines)), ("optimised", res.yaw_deg)):
        p = model.turbine_powers(farm, 270.0, 8.0, yaw, 0.07, 0.25)
        plot_flow_field(model, farm, 270.0, yaw, out / f"flow_{case}.png", 0.07, 0.25,
                        title=f"LES layout, {case}: farm power {p.sum():.3f} free-stream "
                              f"turbine powers")
        lines.append(f"| {case} | " + " | ".join(f"{g:.1f}" for g in yaw) + f" | {p.sum():.4f} |")
    head = ("| LES layout, 270 deg: yaw (deg) | " + " | ".join(farm.names)
            + " | farm power (free-stream turbine powers) |\n|---|"
            + "---|" * (farm.n_turbines + 1))
    return [head] + lines


def _correction_lines(case_dir: Path, cfg, test: pd.DataFrame) -> list[str]:
    """The static-misalignment correction, its own line: the training estimate (what the
    table's ``static_correction_deg`` applies) and ``test``, the test period's own estimate."""
    from ..tables.correction import correction_markdown, correction_table

    train = pd.read_csv(case_dir / "calibration" / "misalignment.csv")
    corr = correction_table(train, test, cfg.model.power_exponent)
    corr.to_csv(case_dir / "static_correction.csv", index=False)
    applied = cfg.data.static_misalignment == "significant"
    farm_row = corr[corr.turbine == "farm"].iloc[0]
    return [
        "Not wake steering: the vane correction `-s` of a significant static misalignment `s` "
        "(OpenOA's method on free-stream samples; `static_correction_deg` in the table, "
        + ("applied" if applied else "not applied: `data.static_misalignment = 'none'`")
        + "). Gains are of each turbine's own power (the farm row averages them).", "",
        *correction_markdown(corr), "",
        f"If the training estimate held, the correction would add "
        f"{farm_row.gain_if_estimate_holds_pct:+.2f} % of power; with the test period's own "
        f"estimate it would realise {farm_row.gain_in_test_period_pct:+.2f} % there"
        + (" — the estimate did not carry over to the test period, so this line is not a gain "
           "to bank on." if farm_row.gain_in_test_period_pct < 0.5 *
           farm_row.gain_if_estimate_holds_pct else "."), ""]


def demo_config(quick: bool = False):
    """The demo's configuration (a ``RunConfig``)."""
    from ..config.schema import load_config

    _, farm = read_layout()
    bins = {"speeds_ms": [7.0]}
    cfg = {"model": MODEL_OPTS, "data": {"source": "calibration"}, "bins": bins, "seed": 0,
           "case_study": {"name": "la_haute_borne", "train": list(TRAIN), "test": list(TEST)}}
    if quick:
        bearings = aligned_pairs(farm, 10.5).bearing_deg.to_numpy()
        dirs = np.arange(0.0, 360.0, 5.0)
        near = np.min(np.abs(wrap180(dirs[:, None] - bearings[None, :])), axis=1) <= 15
        bins["directions_deg"] = dirs[near].tolist()
        cfg["table"] = {"strategies": ["a0_det", "a0_param", "a5_param"]}
        cfg["case_study"]["max_test_samples"] = 300
    return load_config(cfg)


ENERGY_STRATEGIES = ["a0_det", "a0_param"]


def energy_config(quick: bool = False):
    """The demo's energy table: La Haute Borne's empirical MM82 curve, calibrated on the
    training period at 5-15 m/s (the MM82 reaches rated at about 14 m/s; above, steering has
    zero set-points and the energy estimate runs the bins at zero yaw), two strategies, the
    SCADA wind rose of the training period."""
    from ..config.schema import load_config

    cfg = demo_config(quick)
    bins = {"speeds_ms": [5.0, 7.0, 9.0, 11.0, 13.0, 15.0], "speed_half_width_ms": 1.0}
    if quick:
        bins["directions_deg"] = list(cfg.bins.directions_deg)
    return load_config({**cfg.section_dump(["model", "seed"]),
                        "farm": {"layout": "la_haute_borne", "turbine": "empirical"},
                        "data": {"source": "calibration", "time_range": list(TRAIN)},
                        "bins": bins, "table": {"strategies": ENERGY_STRATEGIES},
                        "energy": {"wind_rose": "scada", "bootstrap": 200}})


def _energy_lines(work: Path, cfg, calibration, quick: bool, resume: bool) -> list[str]:
    from ..runs.progress import log
    from ..tables.run import synthesize_into

    log.info("demo: energy table (%s, 5-15 m/s) and AEP", ", ".join(ENERGY_STRATEGIES))
    # a small table: solved in this process (a few seconds of solves; a Dask cluster would
    # take longer to start)
    synthesize_into(cfg, work / "energy", calibration=calibration, scheduler="inprocess",
                    resume=resume, progress=True)
    aep = pd.read_csv(work / "energy" / "aep.csv")
    best = aep.loc[aep.aep_gain_mwh.idxmax()]
    return [f"AEP of wake steering over the training period's wind rose, from tables over "
            f"5-15 m/s for {', '.join(ENERGY_STRATEGIES)} (calibrated at every speed bin; "
            "higher speeds at zero yaw). Best: "
            f"**{best.strategy}, {best.aep_gain_mwh:+,.0f} MWh/yr "
            f"[{best.aep_gain_low_mwh:+,.0f}, {best.aep_gain_high_mwh:+,.0f}]** "
            f"({best.aep_gain_pct:+.2f} % of {best.aep_baseline_mwh:,.0f} MWh/yr).", "",
            (work / "energy" / "aep.md").read_text().strip(), "",
            "The interval resamples the days of the wind record (its sampling), not the "
            "model; `python studies/aep_study.py` sets this model beside FLORIS "
            "(`results/aep/summary.md`). Files: `energy/aep.csv`, `energy/table.csv`, "
            "`energy/wind_rose.csv`.", ""]


def run_demo(out: Path, quick: bool = False, scheduler: str = "local", resume: bool = False,
             restart: bool = False, overwrite: bool = False) -> str:
    """Run the demo into ``out`` (an output set the command owns): the whole report is
    ``out/summary.md``; returns its headline (a few lines: what the command prints)."""
    from ..runs.outputs import OutputSet
    from ..tables.case_study import run_case, table1_markdown
    from ..tables.run import table_summary

    from ..runs.messages import words
    from ..runs.progress import counter, log
    from ..tables.run import calibration_for

    t0 = time.perf_counter()
    cfg = demo_config(quick)
    ecfg = energy_config(quick)
    with OutputSet(out, "demo", resume=resume, restart=restart, overwrite=overwrite) as work:
        flow = _flow_figures(work)
        # one calibration of the training period at 5-15 m/s serves the 7 m/s case-study
        # tables and the energy table
        log.info("demo: calibrating on %s to %s at 5-15 m/s", *TRAIN)
        update, close = counter(0, "EnKF bins", "bin")
        cal = calibration_for(ecfg, progress=update)
        close()
        res = run_case("la_haute_borne", cfg, work, scheduler=scheduler, resume=resume,
                       test_misalignment=True, progress=True, calibration=cal)
        case_dir = work / "la_haute_borne"
        table = pd.read_csv(case_dir / "table" / "table.csv")
        energy = _energy_lines(work, ecfg, cal, quick, resume)
        rmse = pd.read_csv(case_dir / "calibration" / "alignment_rmse.csv")
        elapsed = time.perf_counter() - t0
        lines = [
            "# casadi-wake demo: La Haute Borne 2014", "",
            f"Training {TRAIN[0]} to {TRAIN[1]}, testing {TEST[0]} to {TEST[1]} (UTC); model "
            f"{words(MODEL_OPTS)}; {'quick mode, ' if quick else ''}run time {elapsed:.0f} s.", "",
            "## 1. Calibration (QC, northing, bins, EnKF scenarios) on the training period", "",
            "Bins of 5-15 m/s (+-1 m/s) and 5 deg; the case-study tables use its 7 m/s bins, "
            "the energy table all of them.", "",
            f"In-sample pooled RMSE of the calibrated model against the binned mean power ratio "
            f"within 15 deg of alignment at 6-8 m/s: {rmse.rmse.iloc[-1]:.3f} (bin targets "
            f"shrunk toward a per-turbine pooled fit, k = {cfg.data.shrinkage_samples} samples; "
            "out-of-sample skill: `casadi-wake validate`, `results/validation/summary.md`). "
            "Details: "
            "`la_haute_borne/calibration/summary.md`; Fig. 5-style pair fits: "
            "`la_haute_borne/calibration/pair_*.png`.", "",
            "## 2. Lookup tables (one robust IPOPT solve per bin and strategy)", "",
            "`failed` counts solver failures only; `empty` bins had no training samples.", "",
            "```", table_summary(table).to_string(), "```", "",
            "Figure: `la_haute_borne/table/setpoints_vs_direction.png`. The expected gains are "
            "wake steering only: bins where no wake reaches any turbine get zero set-points and "
            "zero gain.", "",
            "### Static yaw misalignment correction (reported apart from wake steering)", "",
            *_correction_lines(case_dir, cfg, res.test_misalignment),
            "## 3. Open-loop case study on the test period (Table 1 analogue)", "",
            table1_markdown([res]), "",
            "Figure: `la_haute_borne/time_averaged_power.png` (paired changes against "
            "aligned operation with day-block intervals).", "",
            "## 4. Energy: AEP gain in MWh/yr", "", *energy,
            "## 5. Flow field of the paper's LES layout (deterministic optimum)", "", *flow, "",
            "Figures: `flow_aligned.png`, `flow_optimised.png`.", ""]
        summary = "\n".join(lines)
        (work / "summary.md").write_text(summary)
        headline = _headline(out, elapsed, table, res, work)
        write_metadata(work, config={**cfg.section_dump(), "quick": quick,
                                     "scheduler": scheduler}, seeds={"enkf": cfg.seed},
                       command="demo")
    return headline


def _headline(out: Path, elapsed: float, table: pd.DataFrame, res, work: Path) -> str:
    """The few lines the command prints: where the summary is and its headline numbers."""
    from ..tables.run import table_summary

    ts = table_summary(table)
    best = ts.mean_expected_gain_pct.idxmax()
    summ = res.summary.set_index("strategy")
    aep = pd.read_csv(work / "energy" / "aep.csv")
    top = aep.loc[aep.aep_gain_mwh.idxmax()]
    lines = [f"casadi-wake demo: La Haute Borne 2014 in {elapsed:.0f} s",
             f"  tables: {len(ts)} strategies x {int(ts.bins.iloc[0])} bins at 7 m/s "
             f"({int(ts.failed.sum())} failed solves); largest mean expected gain {best} "
             f"{ts.mean_expected_gain_pct.max():+.2f} %",
             f"  open-loop test Sep-Dec ({res.n_samples} samples): power change vs aligned "
             + ", ".join(f"{k} {summ.loc[k, 'power_change_pct']:+.2f} %"
                         for k in summ.index[:3]) + (" ..." if len(summ) > 3 else ""),
             f"  AEP gain: {top.strategy} {top.aep_gain_mwh:+,.0f} MWh/yr "
             f"[{top.aep_gain_low_mwh:+,.0f}, {top.aep_gain_high_mwh:+,.0f}] "
             f"({top.aep_gain_pct:+.2f} %)",
             f"  the whole summary, figures and tables: {Path(out) / 'summary.md'}"]
    return "\n".join(lines)
