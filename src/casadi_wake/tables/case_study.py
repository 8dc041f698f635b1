"""Open-loop case studies (paper section 3.3, its Table 1 and Fig. 9).

Train: calibrate on the training SCADA and synthesise one lookup table per strategy. Test, on
a distinct period: for every test sample, fit the parameters that best explain that sample's
normalised power (the EnKF of all samples in lockstep), then evaluate the model's farm power
with each strategy's interpolated table set-points and with zero yaw. Report the mean power
change against yaw-aligned control, the two-sided two-sample Kolmogorov-Smirnov test at 5 %
against the deterministic strategy (as the paper) and, since the samples are paired, a paired
bootstrap confidence interval of the mean difference (both from scipy on the stored
per-sample powers).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from .._util.angles import wrap180
from ..data.binning import bin_scada
from ..data.northing import aligned_pairs
from ..data.prepare import prepare_scada
from ..runs.metadata import write_metadata
from ..runs.outputs import OutputSet
from .._util.statistics import block_bootstrap
from ..estimation.enkf import fit_samples
from ..wake.farm import WindFarm
from ..wake.model import LiftingLineModel
from .config import load_config
from .lookup import LookupTable
from .run import calibration_for, layout_source, synthesize_into
from .strategies import DETERMINISTIC, STRATEGIES


@dataclass
class CaseResult:
    name: str
    summary: pd.DataFrame      # one row per strategy
    samples: pd.DataFrame      # per test sample and strategy: farm power
    n_samples: int
    truth: pd.DataFrame | None = None   # evaluation in the data's own plant, where known
    test_misalignment: pd.DataFrame | None = None   # static misalignment on the test period


def case_samples(cfg, scada, farm, layout_table, sector_deg=None, max_samples=None, seed=0,
                 time_range=None):
    """Test-period samples: the one preparation path (period, QC, northing calibrated on the
    test period's own data: a measurement correction, not a model fit), then level-corrected
    ratios ``P_j / P_ref``.

    Keeps samples in the configured speed bins and, if given, within the direction ``sector_deg``
    ``(lo, hi)`` (deg, may wrap through north); else within 20 deg of an aligned-pair bearing.
    Returns ``(samples, ratio, yaw, all_samples)``: the kept wide samples, their ratios and vane
    readings (K, N), and every binned sample of the period (for free-stream statistics)."""
    from .run import bin_spec

    spec = bin_spec(cfg)
    prep = prepare_scada(scada, farm, layout_table, time_range=time_range,
                         northing=cfg.data.northing, what="case_study.test")
    clean, col = prep.clean, prep.direction_column
    binned = bin_scada(clean, farm, spec, direction_column=col, fit_weibull=False)
    s = binned.samples
    s = s[(s.speed_bin >= 0) & (s.dir_bin >= 0)].copy()
    wd = s.wind_direction_deg.to_numpy()
    if sector_deg is not None:
        lo, hi = sector_deg
        keep = wrap180(wd - lo) % 360 <= (hi - lo) % 360
    else:
        bearings = aligned_pairs(farm, 10.5).bearing_deg.to_numpy()
        keep = np.min(np.abs(wrap180(wd[:, None] - bearings[None, :])), axis=1) <= 20.0
    s = s[keep]
    if max_samples and len(s) > max_samples:
        s = s.sample(max_samples, random_state=seed).sort_index()
    lev = binned.levels.set_index(["wind_speed_ms", "wind_direction_deg"]) if len(
        binned.levels) else None
    speeds = np.asarray(spec.speed_centres_ms)
    centres = spec.direction_centres()
    names = list(farm.names)
    ratio = np.empty((len(s), len(names)))
    for k, (si, di, ref) in enumerate(zip(s.speed_bin, s.dir_bin, s.reference)):
        level = (lev.loc[(speeds[si], centres[di]), names].to_numpy(float)
                 if lev is not None and (speeds[si], centres[di]) in lev.index
                 else np.ones(len(names)))
        ratio[k] = s.iloc[k][[f"P_{t}" for t in names]].to_numpy(float) / s.iloc[k][
            f"P_{ref}"] / level
    yaw = s[[f"yaw_{t}" for t in names]].to_numpy(float)
    return s, ratio, yaw, binned.samples


WAKED_LOSS = 0.005   # a sample is waked when wakes cost at least 0.5 % of the farm's power


def evaluate_case(name, cfg, table, farm, model, samples, ratio, yaw, seed=0,
                  n_boot=2000) -> CaseResult:
    """Per-sample fits and strategy evaluation (see the module docstring).

    Statistics against the deterministic strategy: the paired mean difference with a block
    bootstrap over calendar days (10-min samples are correlated in time) and its sign-flip
    p-value; the paper's two-sample KS test on the **waked** samples only (unwaked samples,
    where no strategy changes anything, would only dilute it); the power change over all,
    waked and unwaked samples; and the table read at the nearest bin as the paper did beside
    the interpolated reading. Powers are energy-weighted (normalised powers times U^3, i.e.
    time-averaged power, as the paper's Table 1)."""
    wd = samples.wind_direction_deg.to_numpy()
    ws = samples.U_ref.to_numpy()
    kw, sig, pred, err = fit_samples(model, farm, wd, float(np.median(ws)), yaw, ratio, seed=seed)
    n = farm.n_turbines
    # farm powers in units of a free-stream turbine at 1 m/s: the normalised model powers
    # times U^3, so means over samples are energy-weighted (time-averaged power)
    energy = ws ** 3
    norm = model.turbine_powers(farm, wd, ws, np.zeros((wd.size, n)), kw, sig).sum(1)
    waked = norm < n * (1.0 - WAKED_LOSS)
    base = norm * energy
    day = pd.DatetimeIndex(samples.index).floor("D").to_numpy() if isinstance(
        samples.index, pd.DatetimeIndex) else np.arange(wd.size) // 144
    powers, nearest = {"aligned": base}, {}
    present = list(table.strategy.unique())
    order = [k for k in STRATEGIES if k in present] + sorted(set(present) - set(STRATEGIES))
    for st in order:
        lut = LookupTable(table, st, farm.names)
        powers[st] = energy * model.turbine_powers(farm, wd, ws, lut.setpoints(wd, ws), kw,
                                                   sig).sum(1)
        nearest[st] = energy * model.turbine_powers(farm, wd, ws, lut.setpoints(wd, ws,
                                                                                 "nearest"),
                                                    kw, sig).sum(1)
    det = powers.get(DETERMINISTIC)
    rows = []
    for st, p in powers.items():
        if st == "aligned":
            continue
        row = dict(case=name, strategy=st, n_samples=wd.size, n_waked=int(waked.sum()),
                   power_change_pct=100 * (p.mean() / base.mean() - 1.0),
                   power_change_waked_pct=100 * (p[waked].mean() / base[waked].mean() - 1.0)
                   if waked.any() else np.nan,
                   power_change_unwaked_pct=100 * (p[~waked].mean() / base[~waked].mean() - 1)
                   if (~waked).any() else np.nan,
                   power_change_nearest_pct=100 * (nearest[st].mean() / base.mean() - 1.0))
        if det is not None and st != DETERMINISTIC:
            boot = block_bootstrap(p - det, day, n_boot=n_boot, seed=seed,
                                   scale=100.0 / base.mean())
            if waked.sum() >= 2:
                with warnings.catch_warnings():   # scipy notes its exact-p fallback
                    warnings.filterwarnings("ignore", "ks_2samp: Exact calculation")
                    ks = stats.ks_2samp(p[waked], det[waked])
                ks_stat, ks_p = ks.statistic, ks.pvalue
            else:
                ks_stat = ks_p = np.nan
            row.update(ks_statistic=ks_stat, ks_pvalue=ks_p,
                       ks_significant=bool(ks_p < 0.05) if np.isfinite(ks_p) else False,
                       diff_vs_det_pct=boot["mean"], diff_ci_low_pct=boot["ci_low"],
                       diff_ci_high_pct=boot["ci_high"], diff_pvalue=boot["pvalue"],
                       n_days=boot["n_blocks"])
        rows.append(row)
    per = pd.DataFrame({"time": samples.index, "wind_direction_deg": wd, "wind_speed_ms": ws,
                        "waked": waked, "fit_error": err,
                        **{f"P_{k}": v for k, v in powers.items()},
                        **{f"Pnearest_{k}": v for k, v in nearest.items()}})
    return CaseResult(name, pd.DataFrame(rows), per, int(wd.size))


def run_case(name, cfg, out, scada=None, scheduler="inprocess", progress=False,
             resume=False, test_misalignment=False, calibration=None) -> CaseResult:
    """Train (calibration + tables on ``cfg.case_study.train``) and test (on
    ``cfg.case_study.test``) one case; writes under ``out/name`` (the caller owns the atomic
    output set). ``scada``: path or DataFrame (default ``cfg.data.scada``, else the shipped
    file); ``test_misalignment``: also estimate the static misalignment on the test period
    (``test_misalignment.csv``; the check of the training estimate's correction);
    ``calibration``: a calibration of the training period to use instead of running one (it
    must hold the table's speed bins; its settings join the table store's key)."""
    from ..data.scada import read_layout

    cfg = load_config(cfg)
    cs = cfg.case_study
    out = Path(out) / name
    out.mkdir(parents=True, exist_ok=True)
    scada = scada if scada is not None else cfg.data.scada
    from ..runs.progress import counter, log

    if calibration is None:
        log.info("case %s: calibrating on %s to %s", name, *cs.train)
        update, close = counter(0, "EnKF bins", "bin", enabled=progress)
        cal = calibration_for(cfg, out / "calibration", scada=scada, time_range=cs.train,
                              progress=update)
        close()
    else:
        from .run import write_calibration_outputs

        cal = calibration
        have = set(map(float, cal.config.get("spec", {}).get("speed_centres_ms", ())))
        from .synthesis import speed_centres

        missing = sorted(set(speed_centres(cfg)) - have)
        if missing:
            raise ValueError(f"case {name}: the calibration passed in has no speed bins "
                             f"{missing} m/s (it bins {sorted(have)})")
        write_calibration_outputs(cal, out / "calibration")
    log.info("case %s: lookup tables", name)
    table = synthesize_into(cfg, out / "table", calibration=cal, scada=scada,
                            time_range=cs.train, scheduler=scheduler, resume=resume,
                            progress=progress)
    model = LiftingLineModel(**cfg.model.options())
    farm = cal.farm
    layout_table = read_layout(layout_source(cfg))[0]
    samples, ratio, yaw, all_samples = case_samples(cfg, scada, farm, layout_table,
                                                    cs.sector_deg, cs.max_test_samples,
                                                    cfg.seed, time_range=cs.test)
    if len(samples) < 10:
        raise ValueError(f"case {name}: only {len(samples)} test samples in the conditions of "
                         f"interest")
    log.info("case %s: testing on %d samples of %s to %s", name, len(samples), *cs.test)
    res = evaluate_case(name, cfg, table, farm, model, samples, ratio, yaw, cfg.seed)
    if test_misalignment:
        from ..data.misalignment import static_misalignment

        res.test_misalignment = static_misalignment(all_samples, farm, n_boot=100,
                                                    seed=cfg.seed)
        res.test_misalignment.to_csv(out / "test_misalignment.csv", index=False)
    res.samples.to_csv(out / "per_sample_powers.csv", index=False)
    res.summary.to_csv(out / "summary.csv", index=False)
    from ..plots.figures import plot_case_powers

    plot_case_powers(res, out / "time_averaged_power.png")
    return res


def case_study(cfg, out, scheduler="local", progress=False, resume=False,
               restart=False, overwrite=False, config_path=None) -> CaseResult:
    """``casadi-wake case-study``: one case into ``out`` (an output set the command owns),
    with ``table1.md``."""
    from .run import config_inputs

    cfg = load_config(cfg)
    from ..data.scada import set_naive_timezone, set_time_format

    set_naive_timezone(cfg.data.timezone)
    set_time_format(cfg.data.time_format)
    with OutputSet(out, "case-study", resume=resume, restart=restart, overwrite=overwrite,
                   inputs=config_inputs(cfg, config_path)) as work:
        res = run_case(cfg.case_study.name, cfg, work, scheduler=scheduler, progress=progress,
                       resume=resume)
        (work / cfg.case_study.name / "table1.md").write_text(table1_markdown([res]) + "\n")
        write_metadata(work, config=cfg.section_dump(), seeds={"enkf": cfg.seed},
                       command="case-study")
    return res


def significant(row, alpha: float = 0.05, prefix: str = "") -> bool:
    """A paired difference is claimed when its day-block interval excludes zero and the
    sign-flip test over days rejects 'no difference' at ``alpha``. ``prefix`` selects the
    columns (``"truth_"`` for an evaluation in the data's own plant)."""
    lo, hi = row[f"{prefix}diff_ci_low_pct"], row[f"{prefix}diff_ci_high_pct"]
    return bool((lo > 0 or hi < 0) and row[f"{prefix}diff_pvalue"] < alpha)


def table1_markdown(results: list[CaseResult], notes: dict | None = None) -> str:
    """The Table 1 analogue: power change vs yaw-aligned per strategy (rows) and case.

    Each cell: the change over all test samples (interpolated table; in brackets the
    nearest-bin reading and the change over waked samples), then, against ``a0_det``, the
    paired difference with its day-block bootstrap interval and sign-flip p, and the KS p on
    waked samples (**higher**/**lower**: see ``significant``)."""
    strategies = [s for s in results[0].summary.strategy]
    lines = ["| strategy | " + " | ".join(f"{r.name} (n={r.n_samples}, waked "
                                          f"{int(r.summary.n_waked.iloc[0])})" for r in results)
             + " |", "|---|" + "---|" * len(results)]
    for st in strategies:
        cells = []
        for r in results:
            row = r.summary.set_index("strategy").loc[st] if st in set(r.summary.strategy) else None
            if row is None:
                cells.append("–")
                continue
            cell = (f"{row.power_change_pct:+.2f} % (nearest {row.power_change_nearest_pct:+.2f}, "
                    f"waked {row.power_change_waked_pct:+.2f})")
            if st != DETERMINISTIC and not pd.isna(row.get("diff_vs_det_pct", np.nan)):
                mark = ""
                if significant(row):
                    mark = " **higher**" if row.diff_vs_det_pct > 0 else " **lower**"
                ks = "–" if pd.isna(row.ks_pvalue) else f"{row.ks_pvalue:.2g}"
                cell += (f"; Δ {row.diff_vs_det_pct:+.2f} [{row.diff_ci_low_pct:+.2f}, "
                         f"{row.diff_ci_high_pct:+.2f}] p={row.diff_pvalue:.2g}, KS(waked) "
                         f"p={ks}{mark}")
            cells.append(cell)
        lines.append(f"| {st} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def cluster_b(diameter_m: float = 100.0) -> WindFarm:
    """Approximation of the paper's Cluster B: four turbines, wakes on B2-B4 in westerly flow,
    B2 about 5 D from B1 with its strongest loss near 260 deg; not directly aligned."""
    d = diameter_m
    pts = np.array([[0.0, 0.0], [4.92, 0.87], [10.0, 1.25], [15.0, 2.1]]) * d
    return WindFarm(pts[:, 0], pts[:, 1], d, ("B1", "B2", "B3", "B4"))


def cluster_a(diameter_m: float = 100.0) -> WindFarm:
    """Approximation of Cluster A: northerly flow, A3 and A4 waked at 4-5 D by A1 and A2
    (strongest loss for A3 near -2.5 deg)."""
    d = diameter_m
    pts = np.array([[0.0, 0.0], [3.0, 0.2], [0.2, -4.5], [3.2, -4.8]]) * d
    return WindFarm(pts[:, 0], pts[:, 1], d, ("A1", "A2", "A3", "A4"))


def write_layout(farm: WindFarm, path: Path, rated_power_kw: float = 2050.0) -> Path:
    """A turbine table for a synthetic farm, in the shipped layout format."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    pd.DataFrame({"turbine": farm.names, "x_m": farm.x_m, "y_m": farm.y_m,
                  "rotor_diameter_m": farm.diameter_m,
                  "rated_power_kw": rated_power_kw}).to_csv(path, index=False)
    return path
