"""Scaling with farm size: N = 9, 25, 100, 225, 400 turbines (square grids at 7 D), one run.

    python benchmarks/bench_scaling.py [--sizes 9 25 100 225 400] [--floris-timeout 600]

Per N, deterministic and 9 direction scenarios (uniform over +-5 deg), each case in a fresh
process (so peak memory is the case's own): model evaluation and gradient for the case's
scenarios (dense graph), graph build (dense and the pruned sector graph), the whole user path of
a set-point solve (optimizer set-up + scenario numbers + IPOPT, cold) and a warm re-solve at a
direction 1 deg away, iterations, success and peak resident memory; exact Hessian and L-BFGS.
FLORIS 4.x ``YawOptimizationSR`` (deterministic; defaults GCH/Gauss, NREL 5 MW) is timed in the
same run for every N where it finishes within ``--floris-timeout`` s (stopped beyond; sizes
after the first that does not finish are not started). Then the robustness grid
(:mod:`robustness_grid`: N x S x direction x exponent x bounds, cold, under the current and
the previous solver settings; ``--no-grid`` skips it). Writes ``scaling.json``,
``scaling.md`` and ``scaling.png`` (log-log time against N) to results/benchmarks/.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from _harness import Bench

GRIDS = {9: 3, 25: 5, 100: 10, 225: 15, 400: 20}
SPACING_D = 7.0
DIAMETER_M = 126.0


def _case(n: int, scenarios: int, hessian: str) -> dict:
    from casadi_wake import LiftingLineModel, ScenarioSet, SetpointOptimizer, WindFarm
    from casadi_wake.wake.graph.wake import WakeGraph
    from casadi_wake.wake.pairs import sector_key, sector_structure

    rows = GRIDS[n]
    farm = WindFarm.grid(rows, rows, SPACING_D, DIAMETER_M)
    model = LiftingLineModel(power_exponent=2.0)
    sc = ScenarioSet.deterministic() if scenarios == 1 else ScenarioSet.uniform_direction(
        5.0, scenarios)
    out = dict(n=n, scenarios=scenarios, hessian=hessian)
    wd = 270.0 + (np.linspace(-5, 5, scenarios) if scenarios > 1 else np.zeros(1))
    t = time.perf_counter()
    WakeGraph(n, model.graph_options())
    out["graph_build_dense_s"] = time.perf_counter() - t
    t = time.perf_counter()
    st = sector_structure(farm.x_m, farm.y_m, farm.diameter_m, sector_key(wd, 0.06))
    WakeGraph(n, model.graph_options(), st)
    out["graph_build_pruned_s"] = time.perf_counter() - t
    out["pairs_dense"], out["pairs_pruned"] = n * (n - 1) // 2, st.n_pairs
    yaw = np.full((wd.size, n), 5.0)
    reps = 5 if n <= 100 else 2
    for name, fn in (("evaluate_s", model.turbine_powers),
                     ("gradient_s", model.farm_power_gradient)):
        fn(farm, wd, 8.0, yaw, 0.06, 0.25)                        # builds the dense graph
        ts = []
        for _ in range(reps):
            t = time.perf_counter()
            fn(farm, wd, 8.0, yaw, 0.06, 0.25)
            ts.append(time.perf_counter() - t)
        out[name] = float(np.median(ts))
    t = time.perf_counter()
    opt = SetpointOptimizer(model, farm, sc.n, hessian=hessian)
    res = opt.solve(270.0, 8.0, 0.06, 0.25, sc)
    out["cold_solve_s"] = time.perf_counter() - t
    out.update(cold_iterations=res.iterations, cold_success=bool(res.success),
               cold_status=res.status, gain=res.expected_power / res.baseline_power - 1,
               pruned=bool(res.info.get("pruned")))
    t = time.perf_counter()
    res2 = opt.solve(271.0, 8.0, 0.06, 0.25, sc, yaw_prev_deg=res.yaw_deg)
    out["warm_solve_s"] = time.perf_counter() - t
    out.update(warm_iterations=res2.iterations, warm_success=bool(res2.success),
               nlps_built=opt.n_built)
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out


def _floris(n: int) -> dict:
    from floris import FlorisModel
    from floris.optimization.yaw_optimization.yaw_optimizer_sr import YawOptimizationSR

    from casadi_wake import WindFarm

    farm = WindFarm.grid(GRIDS[n], GRIDS[n], SPACING_D, DIAMETER_M)
    fm = FlorisModel("defaults")
    fm.set(layout_x=farm.x_m, layout_y=farm.y_m, wind_directions=[270.0], wind_speeds=[8.0],
           turbulence_intensities=[0.06])
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        df = YawOptimizationSR(fm, minimum_yaw_angle=-30.0,
                               maximum_yaw_angle=30.0).optimize(print_progress=False)
    row = df.iloc[0]
    return dict(n=n, solve_s=time.perf_counter() - t,
                gain=float(row["farm_power_opt"] / row["farm_power_baseline"] - 1.0),
                peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)


def _sub(args: list[str], timeout: float):
    t = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, __file__, *args], capture_output=True, text=True,
                              timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"timeout_s": timeout, "wall_s": time.perf_counter() - t}
    if proc.returncode != 0:
        return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr else "failed"}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _sub_grid(group, timeout: float) -> list[dict]:
    """One robustness-grid group in a fresh process (its peak memory its own)."""
    script = Path(__file__).with_name("robustness_grid.py")
    settings, n, s, p = group
    try:
        proc = subprocess.run([sys.executable, str(script), settings, str(n), str(s), str(p)],
                              capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return [dict(settings=settings, n=n, s=s, p=p, error=f"stopped after {timeout:.0f} s")]
    if proc.returncode != 0:
        tail = proc.stderr.strip().splitlines()[-1] if proc.stderr else "failed"
        return [dict(settings=settings, n=n, s=s, p=p, error=tail)]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _fmt(x, unit="s"):
    return "–" if x is None else f"{x:.3g} {unit}"


def main(argv=None):
    bench = Bench("scaling", __doc__)
    ap = bench.parser
    ap.add_argument("--sizes", type=int, nargs="+", default=list(GRIDS))
    ap.add_argument("--floris-timeout", type=float, default=600.0)
    ap.add_argument("--case-timeout", type=float, default=900.0)
    ap.add_argument("--no-floris", action="store_true")
    ap.add_argument("--no-grid", action="store_true", help="skip the robustness grid")
    ap.add_argument("--grid-sizes", type=int, nargs="+", default=[100, 225, 400],
                    help="farm sizes of the robustness grid (9, 25, 100, 225, 400)")
    ap.add_argument("--exact-max-n", type=int, default=225,
                    help="largest N solved with the exact Hessian as well (its symbolic "
                    "build grows steeply: 225 turbines x 9 scenarios take minutes and GBs)")
    ap.add_argument("--case", nargs=3, metavar=("N", "S", "HESSIAN"), help=argparse.SUPPRESS)
    ap.add_argument("--floris-case", type=int, help=argparse.SUPPRESS)
    args = bench.parse(argv)
    if args.case:
        print(json.dumps(_case(int(args.case[0]), int(args.case[1]), args.case[2])))
        return 0
    if args.floris_case:
        print(json.dumps(_floris(args.floris_case)))
        return 0
    from casadi_wake.runs.metadata import run_metadata

    bad = [n for n in args.sizes if n not in GRIDS]
    if bad:
        ap.error(f"--sizes must be among {list(GRIDS)}, got {bad}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, floris = [], {}
    floris_on = not args.no_floris
    for n in args.sizes:
        for s in (1, 9):
            for hessian in ("limited-memory", "exact"):
                if hessian == "exact" and n > args.exact_max_n:
                    rows.append(dict(n=n, scenarios=s, hessian=hessian,
                                     error=f"not run (N > --exact-max-n {args.exact_max_n})"))
                    continue
                r = _sub(["--case", str(n), str(s), hessian], args.case_timeout)
                r.update(n=n, scenarios=s, hessian=hessian)
                rows.append(r)
                print(json.dumps(r), flush=True)
        if floris_on:
            floris[n] = _sub(["--floris-case", str(n)], args.floris_timeout)
            print("floris", n, json.dumps(floris[n]), flush=True)
            if "timeout_s" in floris[n] or "error" in floris[n]:
                floris_on = False            # larger farms take longer still
    grid, loads = [], []
    if not args.no_grid:
        import robustness_grid as rg

        loads.append(rg.load())
        bad = [n for n in args.grid_sizes if n not in rg.ROWS]
        if bad:
            ap.error(f"--grid-sizes must be among {list(rg.ROWS)}, got {bad}")
        for group in rg.groups(tuple(args.grid_sizes)):
            cells = _sub_grid(group, args.case_timeout)
            grid += cells
            print(json.dumps({"group": group, "cells": len(cells)}), flush=True)
        loads.append(rg.load())
    meta = run_metadata(config={k: v for k, v in vars(args).items()
                                if k not in ("case", "floris_case")})
    (out / "scaling.json").write_text(json.dumps({"cases": rows, "floris": floris,
                                                  "grid": grid, "load": loads,
                                                  "metadata": meta}, indent=2) + "\n")
    _markdown(rows, floris, meta, out / "scaling.md", grid, loads)
    _plot(rows, floris, out / "scaling.png")
    return 0


def _markdown(rows, floris, meta, path, grid=(), loads=()):
    lines = ["# Scaling with farm size", "",
             f"`python benchmarks/bench_scaling.py` (git {meta['git_revision']}, "
             f"{meta['machine']['platform']}); square grids at {SPACING_D:g} D, D = "
             f"{DIAMETER_M:g} m, 270 deg, 8 m/s, kw 0.06, sigma0 0.25, yaw bounds +-30 deg; "
             "9 scenarios = 9 directions uniform over +-5 deg. Each case in a fresh process "
             "(peak RSS is the case's own). `cold` = optimizer set-up + scenario numbers + first "
             "IPOPT solve (the whole path a user pays for); `warm` = re-solve at 271 deg warm-"
             "started from the 270-deg set-points. `pairs` = pairs in the pruned graph the "
             "solver uses for N >= 25 (`pairs='auto'`) / all pairs. Evaluation and gradient use "
             "the dense graph over the case's scenarios.", "",
             "| N | S | Hessian | eval | gradient | graph build dense / pruned | pairs | cold "
             "solve (it) | warm (it) | success | peak RSS |", "|" + "---|" * 11]
    for r in rows:
        if "error" in r or "timeout_s" in r:
            lines.append(f"| {r['n']} | {r['scenarios']} | {r['hessian']} | "
                         + (f"stopped after {r['timeout_s']:.0f} s" if "timeout_s" in r
                            else f"error: {r['error']}") + " |" * 8)
            continue
        lines.append(
            f"| {r['n']} | {r['scenarios']} | {r['hessian']} | {_fmt(r['evaluate_s'])} | "
            f"{_fmt(r['gradient_s'])} | {r['graph_build_dense_s']:.3g} / "
            f"{r['graph_build_pruned_s']:.3g} s | {r['pairs_pruned']} / {r['pairs_dense']} | "
            f"{r['cold_solve_s']:.3g} s ({r['cold_iterations']}) | {r['warm_solve_s']:.3g} s "
            f"({r['warm_iterations']}) | {'yes' if r['cold_success'] and r['warm_success'] else 'NO'}"
            f" | {r['peak_rss_mb']:.0f} MB |")
    lines += ["", "## FLORIS SR (deterministic, same layout, same run)", "",
              "| N | FLORIS SR | ours, deterministic cold (best Hessian) | FLORIS / ours |",
              "|---|---|---|---|"]
    for n, f in floris.items():
        ours = [r["cold_solve_s"] for r in rows if r["n"] == n and r["scenarios"] == 1
                and "cold_solve_s" in r and r["cold_success"]]
        best = min(ours) if ours else None
        if "solve_s" in f:
            lines.append(f"| {n} | {f['solve_s']:.3g} s | {_fmt(best)} | "
                         + (f"{f['solve_s'] / best:.0f}x |" if best else "– |"))
        else:
            what = (f"not finished in {f['timeout_s']:.0f} s" if "timeout_s" in f
                    else f"error: {f.get('error')}")
            ratio = f"> {f['timeout_s'] / best:.0f}x" if best and "timeout_s" in f else "–"
            lines.append(f"| {n} | {what} | {_fmt(best)} | {ratio} |")
    if grid:
        import robustness_grid as rg

        ok = [r for r in grid if "error" not in r]
        bad = [r for r in grid if "error" in r]
        load = "; ".join(f"load average {', '.join(f'{x:.2f}' for x in d['loadavg'])} on "
                         f"{d['cpus']} cores" for d in loads)
        lines += ["", "## Robustness grid (issue 24), current and previous settings in one run",
                  "", rg.__doc__.split("\n\n", 1)[1].strip(), "",
                  f"Host before / after the grid: {load}.", ""] + rg.summary(ok)
        lines += ["", rg.same_optimum(ok)]
        if bad:
            lines += ["", "Groups that did not finish: " + "; ".join(
                f"{r['settings']} N={r['n']} S={r['s']} p={r['p']}: {r['error']}" for r in bad)]
    path.write_text("\n".join(lines) + "\n")


def _plot(rows, floris, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    ok = [r for r in rows if "cold_solve_s" in r]
    for (s, h), style in {(1, "limited-memory"): "C0o-", (1, "exact"): "C0s--",
                          (9, "limited-memory"): "C1o-", (9, "exact"): "C1s--"}.items():
        pts = sorted((r["n"], r["cold_solve_s"]) for r in ok if r["scenarios"] == s
                     and r["hessian"] == h)
        if pts:
            ax.loglog(*zip(*pts), style, label=f"ours cold, S={s}, {h}")
    pts = sorted((r["n"], r["evaluate_s"]) for r in ok if r["scenarios"] == 9
                 and r["hessian"] == "exact")
    if pts:
        ax.loglog(*zip(*pts), "C2^:", label="ours evaluation, S=9")
    fp = sorted((n, f["solve_s"]) for n, f in floris.items() if "solve_s" in f)
    if fp:
        ax.loglog(*zip(*fp), "k*-", label="FLORIS SR, deterministic")
    ax.set_xlabel("turbines N")
    ax.set_ylabel("wall time (s)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
