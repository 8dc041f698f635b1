"""The FLORIS user's study: tables judged inside FLORIS, on farms a FLORIS user brings.

    python studies/floris_user.py [--out results/floris_user] [--quick] [--cases a,b]

For each farm (a FLORIS v4 YAML: FLORIS's GCH defaults with a library turbine and a grid
layout) and turbulence intensity, in one run on one machine:

- this package's tables, built by ``casadi-wake table`` with ``[farm] floris`` (so the model
  is fitted to the farm, ``model.fit = "floris"``, and the turbine's yaw loss comes from the
  YAML): ``a0_det`` (deterministic), ``a5_det`` (direction uncertainty, uniform +-5 deg) and
  ``a5_det_rate`` (the same with at most 5 deg of set-point change between neighbouring 5 deg
  direction bins);
- FLORIS's own: ``YawOptimizationSR`` on the ``FlorisModel`` (``floris_sr``), on an
  ``UncertainFlorisModel`` with ``wd_std`` 3 deg (``floris_usr``), and each with hycon-style
  static rate limits for the same actuation (5 deg per 5 deg bin along the direction, hycon's
  default 10 deg per m/s along the speed; ``*_rate``: hycon's ``apply_static_rate_limits``,
  re-implemented here because hycon pins pandas 2.0);
- every table judged in FLORIS with FLORIS's ``get_farm_AEP`` at the wind rose's bin centres:
  nominal (``FlorisModel``) and under 3 deg direction noise (``UncertainFlorisModel``,
  ``wd_std`` 3, ``fix_yaw_to_nominal_direction=True``: the nacelle holds while the wind moves,
  as a table's yaw controller does between updates);
- the build time of each table on the same machine in the same run (this package's including
  its fit; FLORIS's optimiser alone) and the fit's report (wake loss of both models).

The wind rose: 72 directions (5 deg) x 4 speeds (6, 8, 10, 12 m/s), a prevailing westerly
(von Mises, kappa 2, over a uniform floor) times Weibull (k 2, A 9 m/s) speed weights.
Writes ``summary.md``, ``results.csv`` (one row per case and table), ``fits.csv`` and
``metadata.json`` under ``--out``; the tables themselves under ``--work`` (default
``.cache/floris_user``, not a results folder), which also lets an interrupted run resume.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parents[1]
BASE_YAML = ROOT / "examples" / "configs" / "floris_farm.yaml"

#: name -> (FLORIS library turbine, rows, columns, spacing in rotor diameters)
FARMS = {
    "iea15_3x4_7d": ("iea_15MW", 3, 4, 7.0),
    "nrel5_5x5_6d": ("nrel_5MW", 5, 5, 6.0),
    "iea10_row6_5d": ("iea_10MW", 1, 6, 5.0),
}
TIS = (0.06, 0.10)
DIRECTIONS = np.arange(0.0, 360.0, 5.0)
SPEEDS = np.array([6.0, 8.0, 10.0, 12.0])
BOUND_DEG = 25.0
NOISE_DEG = 3.0
RATE_PER_BIN_DEG = 5.0          # set-point change between neighbouring 5 deg bins
#: the one case the package's FLORIS-farm choices were developed on (issue 37)
DEVELOPMENT_CASE = "iea10_row6_5d_ti6"
WS_RATE_DEG_PER_MS = 10.0       # hycon's default along the speed


def rose_frequencies(directions=DIRECTIONS, speeds=SPEEDS) -> np.ndarray:
    """(D, V) frequencies summing to 1: von Mises (kappa 2) about 270 deg over a uniform
    floor, times Weibull (k 2, A 9 m/s) densities at the speeds."""
    th = np.deg2rad(directions - 270.0)
    fd = 0.5 + np.exp(2.0 * (np.cos(th) - 1.0))
    k, a = 2.0, 9.0
    fv = (k / a) * (speeds / a) ** (k - 1) * np.exp(-(speeds / a) ** k)
    f = np.outer(fd, fv)
    return f / f.sum()


def farm_yaml(name: str, ti: float, folder: Path) -> Path:
    """A FLORIS input YAML for the case (GCH defaults of the example farm)."""
    turbine, rows, cols, spacing = FARMS[name]
    from casadi_wake.wake.turbine import floris_library_yaml

    d_m = float(yaml.safe_load(floris_library_yaml(turbine).read_text())["rotor_diameter"])
    cfg = yaml.safe_load(BASE_YAML.read_text())
    x, y = np.meshgrid(np.arange(cols) * spacing * d_m, np.arange(rows) * spacing * d_m)
    cfg["farm"]["layout_x"] = x.ravel().tolist()
    cfg["farm"]["layout_y"] = y.ravel().tolist()
    cfg["farm"]["turbine_type"] = [turbine]
    cfg["flow_field"]["turbulence_intensities"] = [float(ti)]
    cfg["flow_field"]["wind_directions"] = [270.0]
    cfg["flow_field"]["wind_speeds"] = [8.0]
    cfg["flow_field"]["reference_wind_height"] = -1     # the free stream at the hub height
    path = folder / f"{name}_ti{int(round(100 * ti))}.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


def write_rose(folder: Path) -> Path:
    f = rose_frequencies()
    wd, ws = np.meshgrid(DIRECTIONS, SPEEDS, indexing="ij")
    path = folder / "rose.csv"
    pd.DataFrame({"wind_direction_deg": wd.ravel(), "wind_speed_ms": ws.ravel(),
                  "frequency": f.ravel()}).to_csv(path, index=False)
    return path


def table_config(yaml_path: Path, rose: Path, strategies, rate: bool) -> dict:
    table = {"strategies": list(strategies), "yaw_bounds_deg": [-BOUND_DEG, BOUND_DEG]}
    if rate:
        table.update(rate_aware_step_limit_deg=RATE_PER_BIN_DEG,
                     rate_aware_strategies=["a5_det"])
    return {"seed": 0, "farm": {"floris": str(yaml_path)}, "data": {"source": "prescribed"},
            "bins": {"speeds_ms": SPEEDS.tolist(), "speed_half_width_ms": 1.0,
                     "direction_step_deg": 5.0, "direction_half_width_deg": 2.5},
            "table": table, "energy": {"wind_rose": str(rose), "bootstrap": 0}}


def our_tables(yaml_path: Path, rose: Path, work: Path, quick: bool) -> tuple[dict, dict, dict]:
    """``({table: (D, V, N) yaw}, {table: build s}, fit row)`` of this package's tables."""
    from casadi_wake.config.schema import load_config
    from casadi_wake.tables.run import synthesize_table

    yaws, times = {}, {}
    groups = [(("a0_det",), False), (("a5_det",), True)]
    for strategies, rate in groups:
        cfg = load_config(table_config(yaml_path, rose, strategies, rate))
        if quick:
            cfg = cfg.replace(bins={"speeds_ms": [8.0]})
        out = work / ("_".join(strategies) + ("_rate" if rate else ""))
        t0 = time.perf_counter()
        # built afresh every time (an earlier table of the case is replaced, its own files
        # only): a resumed table's time would not be its build time
        table = synthesize_table(cfg, out, overwrite=(out / "manifest.json").exists(),
                                 restart=(out / ".casadi-wake-partial").exists(),
                                 progress=False)
        seconds = time.perf_counter() - t0
        for s in table.strategy.unique():
            yaws[s] = table_yaw(table[table.strategy == s])
            times[s] = seconds
    fit = pd.read_csv(work / "a0_det" / "fit.csv").iloc[0].to_dict()
    return yaws, times, fit


def table_yaw(sub: pd.DataFrame) -> np.ndarray:
    """(D, V, N) yaw (deg) of one strategy's tidy table on the study's bins: its df_opt
    (``table_to_floris``: direction-major, 0 where a bin has no solved set-point)."""
    from casadi_wake.bridges.floris import table_to_floris

    names = sorted(sub.turbine.unique(), key=lambda s: int(s[1:]))
    df = table_to_floris(sub, names=names)
    return np.vstack(df.yaw_angles_opt.to_numpy()).reshape(DIRECTIONS.size, -1, len(names))


def floris_tables(fm, speeds, ti: float) -> tuple[dict, dict]:
    """FLORIS SR and uncertain SR over the bin centres: ``({table: (D, V, N)}, {table: s})``."""
    from floris import TimeSeries, UncertainFlorisModel
    from floris.optimization.yaw_optimization.yaw_optimizer_sr import YawOptimizationSR

    from casadi_wake.bridges.floris import quiet

    wd, ws = np.meshgrid(DIRECTIONS, speeds, indexing="ij")
    ts = TimeSeries(wind_directions=wd.ravel(), wind_speeds=ws.ravel(),
                    turbulence_intensities=np.full(wd.size, ti))
    n = len(fm.layout_x)
    yaws, times = {}, {}
    for name in ("floris_sr", "floris_usr"):
        with quiet():
            t0 = time.perf_counter()
            model = fm.copy() if name == "floris_sr" else UncertainFlorisModel(
                fm.core.as_dict(), wd_std=NOISE_DEG)
            model.set(wind_data=ts)
            with contextlib.redirect_stdout(io.StringIO()):     # its progress lines
                df = YawOptimizationSR(model, minimum_yaw_angle=-BOUND_DEG,
                                       maximum_yaw_angle=BOUND_DEG).optimize()
            times[name] = time.perf_counter() - t0
        yaws[name] = np.vstack(df.yaw_angles_opt.to_numpy()).reshape(wd.shape + (n,))
    return yaws, times


def static_rate_limits(yaw_dvn: np.ndarray, per_bin_deg: float, ws_step: float,
                       ws_rate: float = WS_RATE_DEG_PER_MS) -> np.ndarray:
    """hycon's ``apply_static_rate_limits`` on a (D, V, N) table: along the direction, a pass
    forward and a pass backward each clip the change between neighbouring bins to
    ``per_bin_deg``, and their mean is kept; then the same along the speed with
    ``ws_rate * ws_step``."""
    def limit(a, axis, step):
        a = np.moveaxis(a, axis, 0)
        fwd, bwd = a.copy(), a.copy()
        for i in range(1, a.shape[0]):
            fwd[i] = fwd[i - 1] + np.clip(fwd[i] - fwd[i - 1], -step, step)
        for i in range(a.shape[0] - 2, -1, -1):
            bwd[i] = bwd[i + 1] + np.clip(bwd[i] - bwd[i + 1], -step, step)
        return np.moveaxis(0.5 * (fwd + bwd), 0, axis)

    out = limit(yaw_dvn, 0, per_bin_deg)
    return limit(out, 1, ws_rate * ws_step) if yaw_dvn.shape[1] > 1 else out


def aep_in_floris(fm, yaws: dict, speeds, ti: float, freq_dv) -> pd.DataFrame:
    """FLORIS's ``get_farm_AEP`` (MWh/yr, 8766 h) of every table at the bin centres, nominal
    and under 3 deg direction noise (nacelle held), against zero yaw."""
    from floris import TimeSeries, UncertainFlorisModel

    from casadi_wake.bridges.floris import quiet

    wd, ws = np.meshgrid(DIRECTIONS, speeds, indexing="ij")
    ts = TimeSeries(wind_directions=wd.ravel(), wind_speeds=ws.ravel(),
                    turbulence_intensities=np.full(wd.size, ti))
    n = len(fm.layout_x)
    freq = freq_dv.ravel()
    rows = {}
    t0 = time.perf_counter()
    with quiet():
        noisy = UncertainFlorisModel(fm.core.as_dict(), wd_std=NOISE_DEG,
                                     fix_yaw_to_nominal_direction=True)
        for label, model in (("nominal", fm.copy()), ("noise", noisy)):
            def aep(yaw):
                model.set(wind_data=ts, yaw_angles=yaw.reshape(-1, n))
                model.run()
                return float(model.get_farm_AEP(freq=freq, hours_per_year=8766.0)) / 1e6
            base = aep(np.zeros(wd.shape + (n,)))
            for name, yaw in yaws.items():
                a = aep(yaw)
                rows.setdefault(name, {})[f"gain_{label}_pct"] = 100.0 * (a / base - 1.0)
                rows[name][f"aep_{label}_mwh"] = a
            rows.setdefault("_base", {})[f"aep_{label}_mwh"] = base
    seconds = time.perf_counter() - t0
    base = rows.pop("_base")
    df = pd.DataFrame([{"table": k, **v} for k, v in rows.items()])
    df["aep_zero_yaw_nominal_mwh"] = base["aep_nominal_mwh"]
    df["aep_zero_yaw_noise_mwh"] = base["aep_noise_mwh"]
    df.attrs["seconds"] = seconds
    return df


def case_key(yaml_path: Path, rose: Path, quick: bool) -> str:
    """sha256 of everything that determines a case: its FLORIS YAML and wind rose, this
    script, the package's sources and the versions of the numerical libraries."""
    import hashlib

    from casadi_wake.runs.metadata import versions

    h = hashlib.sha256()
    for path in [yaml_path, rose, Path(__file__)] + sorted(
            (ROOT / "src" / "casadi_wake").rglob("*.py")):
        h.update(path.read_bytes())
    v = versions()
    h.update(json.dumps({k: v.get(k) for k in ("casadi", "numpy", "scipy", "floris")},
                        sort_keys=True).encode() + bytes([quick]))
    return h.hexdigest()


def run_case(name: str, ti: float, work: Path, quick: bool) -> tuple[pd.DataFrame, dict]:
    """One farm at one TI: its tables, FLORIS's, and every table's AEP in FLORIS. A finished
    case is kept in its work folder (``case.csv``, ``case_fit.json``, keyed by
    ``case_key``) and reused by a later run; an interrupted one is never stored."""
    case = f"{name}_ti{int(round(100 * ti))}"
    folder = work / case
    folder.mkdir(parents=True, exist_ok=True)
    yaml_path = farm_yaml(name, ti, folder)
    rose = write_rose(folder)
    key = case_key(yaml_path, rose, quick)
    stored, stored_fit = folder / "case.csv", folder / "case_fit.json"
    if stored.exists() and stored_fit.exists():
        rec = json.loads(stored_fit.read_text())
        if rec.get("key") == key:
            print(f"{case}: reused from {stored}", flush=True)
            return pd.read_csv(stored), rec["fit"]
    res, fit_row = _compute_case(name, case, ti, folder, yaml_path, rose, quick)
    tmp = stored.with_suffix(".tmp")
    res.to_csv(tmp, index=False)
    tmp.replace(stored)
    stored_fit.write_text(json.dumps({"key": key, "fit": fit_row}, default=float))
    return res, fit_row


def _compute_case(name, case, ti, folder, yaml_path, rose, quick):
    from casadi_wake.bridges.floris import floris_model

    speeds = np.array([8.0]) if quick else SPEEDS
    freq = rose_frequencies(DIRECTIONS, speeds)
    ours, our_s, fit = our_tables(yaml_path, rose, folder, quick)
    fm = floris_model(str(yaml_path))
    theirs, their_s = floris_tables(fm, speeds, ti)
    step = float(speeds[1] - speeds[0]) if speeds.size > 1 else 1.0
    for k in list(theirs):
        theirs[k + "_rate"] = static_rate_limits(theirs[k], RATE_PER_BIN_DEG, step)
        their_s[k + "_rate"] = their_s[k]
    res = aep_in_floris(fm, {**ours, **theirs}, speeds, ti, freq)
    res["build_s"] = res.table.map({**our_s, **their_s})
    res.insert(0, "case", case)
    res.insert(1, "farm", name)
    res.insert(2, "turbulence_intensity", ti)
    res["n_turbines"] = len(fm.layout_x)
    res["n_bins"] = DIRECTIONS.size * speeds.size
    res["floris_evaluation_s"] = res.attrs["seconds"]
    fit_row = {"case": case, **{k: fit[k] for k in ("kw", "sigma0", "deflection_gain",
                                                      "rms_held_out", "rms_held_out_default",
                                                      "wake_loss_model_pct",
                                                      "wake_loss_floris_pct",
                                                      "wake_loss_default_pct", "seconds")}}
    return res, fit_row


def verdicts(res: pd.DataFrame) -> list[str]:
    """The issue's targets, case by case, from the numbers."""
    out = []
    for case, g in res.groupby("case", sort=False):
        t = g.set_index("table")
        a0, sr = t.loc["a0_det"], t.loc["floris_sr"]
        best_unc = t.loc[["a5_det", "a5_det_rate"]].gain_noise_pct.max()
        share = a0.gain_nominal_pct / sr.gain_nominal_pct if sr.gain_nominal_pct > 0 \
            else float("nan")
        out.append(
            f"- `{case}`: a0_det {a0.gain_nominal_pct:+.2f} % nominal = {100 * share:.0f} % of "
            f"FLORIS SR's {sr.gain_nominal_pct:+.2f} % (target >= 97 %); best uncertainty-"
            f"aware table under noise {best_unc:+.2f} % vs uncertain SR "
            f"{t.loc['floris_usr'].gain_noise_pct:+.2f} %; rate-aware "
            f"{t.loc['a5_det_rate'].gain_nominal_pct:+.2f} / "
            f"{t.loc['a5_det_rate'].gain_noise_pct:+.2f} % vs SR + rate limits "
            f"{t.loc['floris_sr_rate'].gain_nominal_pct:+.2f} / "
            f"{t.loc['floris_sr_rate'].gain_noise_pct:+.2f} % (nominal / noise); build "
            f"a0_det {a0.build_s:.0f} s vs SR {sr.build_s:.0f} s "
            f"({sr.build_s / a0.build_s:.2f}x), a5 tables {t.loc['a5_det'].build_s:.0f} s vs "
            f"uncertain SR {t.loc['floris_usr'].build_s:.0f} s "
            f"({t.loc['floris_usr'].build_s / t.loc['a5_det'].build_s:.2f}x); FLORIS's "
            f"evaluation of every table (AEP, nominal and noise) "
            f"{g.floris_evaluation_s.iloc[0]:.0f} s"
            + (" (development case)" if case == DEVELOPMENT_CASE else ""))
    return out


def summary(res: pd.DataFrame, fits: pd.DataFrame, elapsed: float, quick: bool,
            argv: list[str] | None = None) -> str:
    from casadi_wake._util.mdtable import md_table

    cols = ["case", "table", "gain_nominal_pct", "gain_noise_pct", "build_s"]
    done = set(res.case)
    missing = [f"`{n}` at TI {ti:g}" for n in FARMS for ti in TIS
               if f"{n}_ti{int(round(100 * ti))}" not in done]
    lines = ["# A FLORIS user's tables, judged inside FLORIS", "",
             f"`python studies/floris_user.py{''.join(' ' + a for a in (argv or []))}` "
             f"({elapsed / 60:.0f} "
             "min on this machine). Every table in FLORIS with FLORIS's `get_farm_AEP` at the "
             "wind rose's bin centres (72 directions x "
             f"{res.n_bins.iloc[0] // 72} speeds), nominal and under {NOISE_DEG:g} deg "
             "direction noise (`UncertainFlorisModel`, nacelle held). Gains against zero yaw "
             "in the same model. Build times on the same machine in the same run: this "
             "package's through `casadi-wake table` (the fit to the farm included, Dask's "
             "local cluster on the machine's cores), FLORIS's optimiser alone.", "",
             *([f"Not in this run (`--cases`, `--tis`): {', '.join(missing)}.", ""]
               if missing else []),
             f"Development case: `{DEVELOPMENT_CASE}` (the fit's steering weight, the tie "
             "rule of two equal optima and the wide second start were chosen looking at it "
             "alone); every other case was judged only after those choices were fixed.", "",
             "## Against the targets", "", *verdicts(res), "",
             "## Every table", "", md_table(res[cols], floatfmt="{:+.3f}"), "",
             "## The fits (held-out conditions; `fit.md` of each case)", "",
             md_table(fits, floatfmt="{:.4g}"), ""]
    return "\n".join(lines)


OUTPUTS = ("summary.md", "results.csv", "fits.csv", "metadata.json")
FIT_REPORTS = ("fit.md", "fit.csv", "steering_check.csv")


def copy_fit_reports(work: Path, out: Path, cases) -> None:
    """Each case's fit report (what ``casadi-wake table`` wrote beside its ``a0_det`` table
    in the work folder) into ``out/<case>/``: the files this study writes there."""
    import shutil

    for name, ti in cases:
        case = f"{name}_ti{int(round(100 * ti))}"
        src, dst = work / case / "a0_det", out / case
        dst.mkdir(parents=True, exist_ok=True)
        for f in FIT_REPORTS:
            shutil.copyfile(src / f, dst / f)


def foreign_files(out: Path) -> str:
    """Why the study may not write into ``out`` ('' if it may): one of its files is there
    but ``metadata.json`` does not say this study wrote it."""
    present = [n for n in OUTPUTS if (out / n).exists()]
    if not present:
        return ""
    try:
        meta = json.loads((out / "metadata.json").read_text())
        if meta.get("config", {}).get("study") == "floris_user":
            return ""
    except (OSError, ValueError, AttributeError):
        pass
    return f"{present[0]} was not written by this study"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "results" / "floris_user"))
    ap.add_argument("--work", default=str(ROOT / ".cache" / "floris_user"),
                    help="where the tables are built (resumable; not a results folder)")
    ap.add_argument("--quick", action="store_true", help="one farm, one TI, 8 m/s only")
    ap.add_argument("--cases", default=None, help="comma-separated farm names")
    ap.add_argument("--tis", type=float, nargs="+", default=list(TIS),
                    help="turbulence intensities (fractions)")
    ap.add_argument("--report-only", action="store_true",
                    help="rewrite summary.md from the results.csv, fits.csv and metadata.json "
                    "of an earlier run in --out")
    args = ap.parse_args(argv)
    given = list(sys.argv[1:] if argv is None else argv)
    shown = [a for i, a in enumerate(given) if a != "--report-only" and not a.startswith(
        "--work") and not (i and given[i - 1] == "--work")]
    if args.report_only:
        out = Path(args.out)
        meta = json.loads((out / "metadata.json").read_text())
        cfg = meta["config"]
        (out / "summary.md").write_text(summary(
            pd.read_csv(out / "results.csv"), pd.read_csv(out / "fits.csv"),
            cfg["elapsed_s"], cfg["quick"], cfg.get("argv", [])))
        return 0
    out, work = Path(args.out), Path(args.work) / ("quick" if args.quick else "full")
    why = foreign_files(out)
    if why:
        print(f"floris_user.py: error: --out {out}: {why}; choose another --out",
              file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    names = args.cases.split(",") if args.cases else list(FARMS)
    unknown = [n for n in names if n not in FARMS]
    if unknown:
        ap.error(f"unknown farm(s) {', '.join(unknown)}; known: {', '.join(FARMS)}")
    cases = [(n, ti) for n in names for ti in args.tis]
    if args.quick:
        cases = [("iea10_row6_5d", 0.06)]
    t0 = time.perf_counter()
    parts, fits = [], []
    for name, ti in cases:
        res, fit = run_case(name, ti, work, args.quick)
        parts.append(res)
        fits.append(fit)
        print(f"{name} TI {ti:g}: done ({time.perf_counter() - t0:.0f} s)", flush=True)
    res, fits = pd.concat(parts, ignore_index=True), pd.DataFrame(fits)
    copy_fit_reports(work, out, cases)
    res.to_csv(out / "results.csv", index=False)
    fits.to_csv(out / "fits.csv", index=False)
    elapsed = time.perf_counter() - t0
    (out / "summary.md").write_text(summary(res, fits, elapsed, args.quick, shown))
    from casadi_wake.runs.metadata import write_metadata

    write_metadata(out, config={"study": "floris_user", "quick": args.quick,
                                "farms": {n: FARMS[n] for n in names}, "tis": args.tis,
                                "noise_deg": NOISE_DEG, "bound_deg": BOUND_DEG,
                                "rate_per_bin_deg": RATE_PER_BIN_DEG,
                                "elapsed_s": elapsed, "argv": shown}, name="metadata.json")
    print(json.dumps({"cases": len(cases), "elapsed_s": round(elapsed)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
