"""Lookup-table benchmark, side by side with FLORIS 4.x in one run (issue 5 targets).

    python benchmarks/bench_tables.py [--skip-lhb]

  3x3 farm (5 D), 72 direction bins x 1 speed, direction scenarios +-3 deg (9 nodes):
      whole table <= 2 s on 2 cores     (FLORIS UncertainFlorisModel wd_std 3 + SR ~ 18 s)
  the full La Haute Borne table (3 speeds x 72 directions x 7 strategies, EnKF parameter
      scenarios per bin): timed and reported.
Ours is timed in-process, on a cold Dask local cluster (start-up included) and on a warm one
(workers already started, as in a long batch run). Writes ``tables.json`` / ``tables.md``.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from casadi_wake.runs.metadata import run_metadata
from casadi_wake.tables import synthesize_table
from _harness import Bench

GRID = {"farm": {"grid": {"rows": 3, "cols": 3, "spacing_d": 5.0, "diameter_m": 126.0}},
        "model": {"power_exponent": 2.0},
        "data": {"source": "prescribed", "kw": 0.05, "sigma0": 0.25},
        "bins": {"speeds_ms": [8.0]},
        "table": {"strategies": [{"name": "a3_det", "half_width_deg": 3.0, "parameters": False,
                                  "n_direction": 9}]}}


LARGE = {"farm": {"grid": {"rows": 10, "cols": 10, "spacing_d": 7.0, "diameter_m": 126.0}},
         "model": {"power_exponent": 2.0},
         "data": {"source": "prescribed", "kw": 0.05, "sigma0": 0.25},
         "bins": {"speeds_ms": [6.0, 8.0, 10.0]},
         "table": {"strategies": ["a0_det", {"name": "a3_det", "half_width_deg": 3.0,
                                              "parameters": False, "n_direction": 9}]}}


def large_table(workers: int) -> dict:
    """The 100-turbine table on a fresh local cluster of ``workers`` processes (cold: worker
    start-up and every NLP build included)."""
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        dt, table = timed(LARGE, cluster.scheduler_address)
        warm, _ = timed(LARGE, cluster.scheduler_address)     # NLPs already built
    bins = table.drop_duplicates("key")
    return dict(workers=workers, wall_s=dt, warm_s=warm, bins=int(len(bins)),
                per_bin_s=dt / len(bins) * workers, warm_per_bin_s=warm / len(bins) * workers,
                failed=int((~bins.success).sum()),
                mean_gain_pct=float(100 * bins.expected_gain.mean()))


def timed(cfg, scheduler, calibration=None):
    tmp = Path(tempfile.mkdtemp())
    t = time.perf_counter()
    table = synthesize_table(cfg, tmp, calibration=calibration, scheduler=scheduler,
                             progress=False)
    dt = time.perf_counter() - t
    shutil.rmtree(tmp, ignore_errors=True)
    return dt, table


def warm_vs_cold() -> dict:
    """The 10x10 table (72 directions x 3 speeds x 2 strategies) in-process, every bin cold
    and then warm-started from its direction neighbour (``table.warm_start``): iterations,
    wall time and how far the two tables' results lie apart."""
    from casadi_wake.runs.cache import CACHE

    out = {}
    tables = {}
    for mode in (False, True):
        cfg = dict(LARGE, table=dict(LARGE["table"], warm_start=mode))
        CACHE.clear()              # each table builds its own NLPs: both pay the same set-up
        dt, table = timed(cfg, "inprocess")
        bins = table.drop_duplicates("key").set_index("key")
        tables[mode] = table.set_index(["key", "turbine"]).sort_index()
        out["warm" if mode else "cold"] = dict(
            wall_s=dt, iterations=int(bins.iterations.sum()), bins=int(len(bins)),
            solved=int(bins.status.eq("Solve_Succeeded").sum()),
            failed=int((~bins.success).sum()),
            mean_gain_pct=float(100 * bins.expected_gain.mean()),
            warm_started=int(bins.warm_start.sum()))
    c, w = tables[False], tables[True]
    gain_c = c.groupby(level=0).expected_gain.first()
    gain_w = w.groupby(level=0).expected_gain.first()
    d_gain = (gain_w - gain_c) * 100
    out["max_abs_yaw_diff_deg"] = float((w.yaw_deg - c.yaw_deg).abs().max())
    # bins whose set-points differ at the same gain: another of a symmetric layout's equal
    # optima (the mirror image of the farm or of some of its rows)
    moved = (w.yaw_deg - c.yaw_deg).abs().groupby(level=0).max() > 1e-3
    same = d_gain.abs() <= 1e-6
    out["bins_equal_gain_other_setpoints"] = int((moved & same).sum())
    out["max_abs_gain_diff_pct"] = float(d_gain.abs().max())
    out["bins_gain_differs"] = int((d_gain.abs() > 1e-6).sum())
    out["bins_warm_better"] = int((d_gain > 1e-6).sum())
    out["bins_cold_better"] = int((d_gain < -1e-6).sum())
    return out


def floris_table():
    try:
        from floris import UncertainFlorisModel
        from floris.optimization.yaw_optimization.yaw_optimizer_sr import YawOptimizationSR
    except ImportError:
        return None
    from casadi_wake import WindFarm

    farm = WindFarm.grid(3, 3, 5.0, 126.0)
    wd = np.arange(0.0, 360.0, 5.0)
    ufm = UncertainFlorisModel("defaults", wd_std=3.0)
    ufm.set(layout_x=farm.x_m, layout_y=farm.y_m, wind_directions=wd,
            wind_speeds=np.full(wd.size, 8.0), turbulence_intensities=np.full(wd.size, 0.06))
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        YawOptimizationSR(ufm, minimum_yaw_angle=-30.0, maximum_yaw_angle=30.0).optimize(
            print_progress=False)
    return time.perf_counter() - t


def main(argv=None):
    bench = Bench("tables", __doc__)
    ap = bench.parser
    ap.add_argument("--skip-lhb", action="store_true")
    ap.add_argument("--report-only", action="store_true",
                    help="rewrite tables.md from the numbers in tables.json (no timing)")
    ap.add_argument("--skip-large", action="store_true",
                    help="skip the 100-turbine table on 1 and 2 workers (about 5 minutes)")
    ap.add_argument("--warm-start-only", action="store_true",
                    help="time only the cold and warm-started 100-turbine tables and add them "
                    "to the numbers in tables.json")
    args = bench.parse(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.report_only:
        data = json.loads((out / "tables.json").read_text())
        return write_report(data["results"], data["metadata"], out)
    if args.warm_start_only:
        data = json.loads((out / "tables.json").read_text())
        data["results"]["warm_start"] = warm_vs_cold()
        data["warm_start_metadata"] = run_metadata(config=vars(args))
        (out / "tables.json").write_text(json.dumps(data, indent=2) + "\n")
        return write_report(data["results"], data["metadata"], out,
                            data["warm_start_metadata"])
    from dask.distributed import LocalCluster

    res = {}
    res["grid_inprocess_s"], table = timed(GRID, "inprocess")
    res["grid_local_cold_s"], _ = timed(GRID, "local")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        timed(GRID, cluster.scheduler_address)               # warm the workers' solvers
        res["grid_local_warm_s"], _ = timed(GRID, cluster.scheduler_address)
        if not args.skip_lhb:
            from casadi_wake.tables import load_config
            from casadi_wake.tables.run import calibration_for

            cfg = load_config({"data": {"source": "calibration"}})
            t = time.perf_counter()
            cal = calibration_for(cfg)
            res["lhb_calibration_s"] = time.perf_counter() - t
            res["lhb_table_s"], lhb = timed(cfg, cluster.scheduler_address, cal)
            res["lhb_bins"] = int(lhb.drop_duplicates("key").shape[0])
            res["lhb_empty_bins"] = int((lhb.drop_duplicates("key").status == "empty bin").sum())
    if not args.skip_large:
        res["large"] = [large_table(w) for w in (1, 2)]
        res["warm_start"] = warm_vs_cold()
    res["floris_uncertain_sr_s"] = floris_table()
    res["grid_bins"] = int(table.drop_duplicates("key").shape[0])
    best = min(res["grid_inprocess_s"], res["grid_local_warm_s"])
    res["target_s"] = 2.0
    res["target_met"] = best <= 2.0
    meta = run_metadata(config=vars(args))
    (out / "tables.json").write_text(json.dumps({"results": res, "metadata": meta}, indent=2)
                                     + "\n")
    return write_report(res, meta, out)


def write_report(res: dict, meta: dict, out: Path, warm_meta: dict | None = None) -> int:
    best = min(res["grid_inprocess_s"], res["grid_local_warm_s"])
    f = res["floris_uncertain_sr_s"]
    lines = ["# Lookup-table benchmark", "",
             f"`python benchmarks/bench_tables.py` (git {meta['git_revision']}); FLORIS "
             f"{meta['versions'].get('floris', 'absent')} `UncertainFlorisModel(wd_std=3)` + "
             "`YawOptimizationSR` over the same 72 directions, its own wake model.", "",
             "| job | time | target |", "|---|---|---|",
             f"| 3x3, 72 bins, +-3 deg (9 nodes), in-process | {res['grid_inprocess_s']:.2f} s "
             "| 2 s |",
             f"| same, Dask local cluster, 2 workers, cold (start-up included) | "
             f"{res['grid_local_cold_s']:.2f} s | |",
             f"| same, Dask local cluster, 2 workers, warm | {res['grid_local_warm_s']:.2f} s | "
             "|",
             "| FLORIS uncertain SR, 72 directions | "
             + (f"{f:.1f} s ({f / best:.0f}x ours) |" if f else "not installed |") + " |"]
    if "lhb_table_s" in res:
        lines.append(f"| La Haute Borne full table: {res['lhb_bins']} bins (3 speeds x 72 "
                     f"directions x 7 strategies, {res['lhb_empty_bins']} empty), warm local "
                     f"cluster | {res['lhb_table_s']:.1f} s (+ calibration "
                     f"{res['lhb_calibration_s']:.1f} s) | reported |")
    if "large" in res:
        one, two = res["large"]
        lines += ["", "## A 100-turbine table on the local cluster", "",
                  "10x10 grid at 7 D (D = 126 m), 72 directions x 3 speeds (6, 8, 10 m/s) x 2 "
                  "strategies (`a0_det`; `a3_det`: +-3 deg, 9 direction nodes) = "
                  f"{one['bins']} bins, prescribed kw 0.05 / sigma0 0.25; pruned pair graphs "
                  "(one NLP per 15-deg sector structure and scenario count, built on first use "
                  "in each worker). Cold: a fresh cluster (worker start-up and every NLP build "
                  "included); warm: the same table again on that cluster (its workers' NLPs "
                  "built).", "",
                  "| workers | cold wall time | cold per bin (worker-s) | warm wall time | warm "
                  "per bin (worker-s) | failed | speed-up cold / warm |",
                  "|---|---|---|---|---|---|---|",
                  f"| 1 | {one['wall_s']:.1f} s | {one['per_bin_s']:.3f} s | {one['warm_s']:.1f} s "
                  f"| {one['warm_per_bin_s']:.3f} s | {one['failed']} | 1 / 1 |",
                  f"| 2 | {two['wall_s']:.1f} s | {two['per_bin_s']:.3f} s | {two['warm_s']:.1f} s "
                  f"| {two['warm_per_bin_s']:.3f} s | {two['failed']} | "
                  f"{one['wall_s'] / two['wall_s']:.2f}x / {one['warm_s'] / two['warm_s']:.2f}x |",
                  "", "Why not 2x: one worker already keeps both cores partly busy (the mapped "
                  "9-scenario evaluations inside its NLPs run on 2 threads), so a second "
                  "worker adds less than a core; cold, every worker also builds the NLP of "
                  "each sector structure it meets (up to 48 here: 24 sectors x 2 scenario "
                  "counts). Pinning sectors to workers would save builds but defeats Dask's "
                  "queuing and its dead-worker accounting (tried: tasks pinned to a worker "
                  "that dies all count as suspicious at once), so it is not done.",
                  "With constant Ct the normalised set-points do not depend on speed, so the "
                  "three speeds repeat the same problems (timed, not skipped)."]
    if "warm_start" in res:
        ws = res["warm_start"]
        c, w = ws["cold"], ws["warm"]
        rev = (warm_meta or meta)["git_revision"]
        lines += ["", "## Warm starts (issue 24)", "",
                  f"The same 10x10 table ({c['bins']} bins) in-process, every bin started cold "
                  f"(`table.warm_start = false`) and warm-started (the default: every bin solved "
                  f"from the set-points of the previous direction bin of its strategy and speed "
                  f"*and* from the default start, the better optimum kept, so a warm table "
                  f"never loses to the cold one and pays the second solve; chains "
                  f"fixed by the configuration, so Dask and a resumed run give the same bins; "
                  f"git {rev}).", "",
                  "| start | wall time | IPOPT iterations (all bins) | bins warm-started | "
                  "Solve_Succeeded | failed | mean expected gain |", "|---|---|---|---|---|---|---|",
                  f"| cold | {c['wall_s']:.1f} s | {c['iterations']} | {c['warm_started']} | "
                  f"{c['solved']} | {c['failed']} | {c['mean_gain_pct']:+.4f} % |",
                  f"| warm | {w['wall_s']:.1f} s | {w['iterations']} | {w['warm_started']} | "
                  f"{w['solved']} | {w['failed']} | {w['mean_gain_pct']:+.4f} % |", "",
                  f"Warm / cold: time {w['wall_s'] / c['wall_s']:.2f}, iterations "
                  f"{w['iterations'] / max(c['iterations'], 1):.2f} (each table builds its "
                  f"own NLPs: the solver cache is cleared before each). Results: the largest "
                  f"gain difference is {ws['max_abs_gain_diff_pct']:.3g} points; "
                  f"{ws.get('bins_equal_gain_other_setpoints', 0)} bins hold other set-points "
                  f"at the same gain (up to {ws['max_abs_yaw_diff_deg']:.3g} deg apart: another "
                  f"of the symmetric grid's equal optima, the mirror image of the farm or of "
                  f"some of its rows); "
                  f"{ws['bins_gain_differs']} bins differ by more than 1e-6 points "
                  f"({ws['bins_warm_better']} better warm, {ws['bins_cold_better']} better "
                  f"cold). Where a neighbour's start alone is a trap: "
                  f"`tests/test_tables.py::test_a_neighbours_start_alone_would_lose_where_the_"
                  f"optimum_flips` (Cluster B, 265 deg: -9 % from the neighbour, +53 % cold)."]
    lines += ["", "Target " + ("met" if res["target_met"] else "MISSED") + f" (best "
              f"{best:.2f} s). A cold local cluster spends about a second starting worker "
              "processes and importing CasADi before the first bin; that start-up is paid once "
              "per run."]
    (out / "tables.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
