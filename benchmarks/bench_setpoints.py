"""Time to a set-point answer: casadi_wake IPOPT vs FLORIS 4.x YawOptimizationSR, in one run.

    python benchmarks/bench_setpoints.py [--repeats 5] [--skip-floris-10x10]

Same layouts (metres), diameter 126 m (FLORIS default turbine 125.88 m) and yaw bounds +-30 deg;
each tool uses its own wake model. Targets (issue 3, this 2-core machine):
  3x3 at 5 D, deterministic, one condition         <= 0.05 s   (FLORIS SR ~ 1 s)
  3x3 robust, 405 scenarios (9 dir x 9 param x 5 yaw error)  <= 0.08 s, >= 20x FLORIS's
                                                    uncertain SR (issue 12; issue 3 had 0.2 s)
  10x10 at 7 D, deterministic                       <= 3 s     (FLORIS SR ~ 156 s)
Ours: median wall time of a full ``SetpointOptimizer.solve`` (scenario numbers + IPOPT) after
the one-off build, which is reported separately; also with the NLP JIT-compiled to C.
Writes ``setpoints.json`` and ``setpoints.md`` to results/benchmarks/.
"""

from __future__ import annotations

import json
import shutil
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from casadi_wake import LiftingLineModel, ScenarioSet, SetpointOptimizer, WindFarm
from casadi_wake.runs.metadata import run_metadata
from _harness import Bench

BOUNDS = (-30.0, 30.0)


def robust_set():
    return (ScenarioSet.uniform_direction(3.0, 9)
            * ScenarioSet.parameters(np.linspace(0.03, 0.07, 9), np.linspace(0.22, 0.28, 9))
            * ScenarioSet.gaussian_yaw_error(0.4, 5.6, 5))


def ours(farm, scen, repeats, jit=False):
    model = LiftingLineModel()
    s = 1 if scen is None else scen.n
    opts = {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O2"]}} if jit else None
    t = time.perf_counter()
    opt = SetpointOptimizer(model, farm, s, ipopt_options=opts)
    res = opt.solve(270.0, 8.0, 0.05, 0.25, scen, BOUNDS)
    first = time.perf_counter() - t
    times = []
    for i in range(repeats):
        t = time.perf_counter()
        res = opt.solve(270.0 + 0.01 * i, 8.0, 0.05, 0.25, scen, BOUNDS)
        times.append(time.perf_counter() - t)
    base = model.turbine_powers(farm, 270.0, 8.0, np.zeros(farm.n_turbines), 0.05, 0.25).sum()
    return dict(solve_s=float(np.median(times)), first_call_s=first, iterations=res.iterations,
                status=res.status, success=bool(res.success), expected_power=res.expected_power,
                pruned=bool(res.info.get("pruned")), graph_pairs=res.info.get("n_pairs"),
                gain_vs_aligned_deterministic=res.expected_power / base - 1.0 if scen is None
                else None, yaw_deg=np.round(res.yaw_deg, 2).tolist())


def floris_sr(farm, uncertain, repeats):
    try:
        from floris import FlorisModel, UncertainFlorisModel
        from floris.optimization.yaw_optimization.yaw_optimizer_sr import YawOptimizationSR
    except ImportError:
        return None
    fm = UncertainFlorisModel("defaults", wd_std=3.0) if uncertain else FlorisModel("defaults")
    fm.set(layout_x=farm.x_m, layout_y=farm.y_m, wind_directions=[270.0], wind_speeds=[8.0],
           turbulence_intensities=[0.06])
    times, df = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            df = YawOptimizationSR(fm, minimum_yaw_angle=BOUNDS[0],
                                   maximum_yaw_angle=BOUNDS[1]).optimize(print_progress=False)
        times.append(time.perf_counter() - t)
    row = df.iloc[0]
    return dict(solve_s=float(np.median(times)), repeats=repeats,
                gain=float(row["farm_power_opt"] / row["farm_power_baseline"] - 1.0),
                yaw_deg=np.round(np.asarray(row["yaw_angles_opt"]), 2).tolist())


def main(argv=None):
    bench = Bench("setpoints", __doc__)
    ap = bench.parser
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--skip-floris-10x10", action="store_true",
                    help="skip FLORIS on the 10x10 farm (about 2.5 minutes)")
    ap.add_argument("--no-floris", action="store_true", help="skip FLORIS (a smoke run)")
    ap.add_argument("--no-jit", action="store_true", help="skip the JIT-compiled NLP")
    args = bench.parse(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    have_cc = shutil.which("gcc") or shutil.which("cc")
    cases = {
        "3x3_5D_deterministic": (WindFarm.grid(3, 3, 5.0), None, 0.05, False),
        "3x3_5D_robust_405": (WindFarm.grid(3, 3, 5.0), robust_set(), 0.08, True),
        "10x10_7D_deterministic": (WindFarm.grid(10, 10, 7.0), None, 3.0, False),
    }
    results = {}
    for name, (farm, scen, target, uncertain) in cases.items():
        row = dict(target_s=target, ours=ours(farm, scen, args.repeats))
        if have_cc and farm.n_turbines <= 9 and not args.no_jit:
            row["ours_jit"] = ours(farm, scen, args.repeats, jit=True)
        skip = args.no_floris or (name.startswith("10x10") and args.skip_floris_10x10)
        row["floris_sr"] = None if skip else floris_sr(farm, uncertain,
                                                       1 if name.startswith("10x10") else 3)
        row["target_met"] = row["ours"]["solve_s"] <= target
        if row["floris_sr"]:
            row["floris_over_ours"] = row["floris_sr"]["solve_s"] / row["ours"]["solve_s"]
        results[name] = row
        print(name, json.dumps(row), flush=True)
    meta = run_metadata(config=vars(args))
    (out / "setpoints.json").write_text(json.dumps({"results": results, "metadata": meta},
                                                   indent=2) + "\n")
    lines = ["# Set-point solve benchmark", "",
             f"`python benchmarks/bench_setpoints.py` (git {meta['git_revision']}, "
             f"{meta['machine']['platform']}); FLORIS {meta['versions'].get('floris', 'absent')} "
             "`YawOptimizationSR` (defaults: GCH/Gauss, NREL 5 MW), same layouts and bounds "
             "+-30 deg, each with its own wake model. Ours: median of a full re-solve "
             "(scenario numbers + IPOPT, L-BFGS Hessian) of an optimizer built once.", "",
             "| case | ours | target | met | ours, JIT-compiled NLP | ours first call (build + "
             "solve) | FLORIS SR | FLORIS / ours |", "|---|---|---|---|---|---|---|---|"]
    for name, r in results.items():
        o, f, j = r["ours"], r["floris_sr"], r.get("ours_jit")
        lines.append(
            f"| {name} | {o['solve_s']:.3f} s ({o['iterations']} it, {o['graph_pairs']} "
            f"pairs) | {r['target_s']} s | "
            f"{'yes' if r['target_met'] else 'NO'} | "
            + (f"{j['solve_s']:.3f} s (compile+first {j['first_call_s']:.1f} s)" if j else "–")
            + f" | {o['first_call_s']:.2f} s | "
            + (f"{f['solve_s']:.2f} s | {r['floris_over_ours']:.0f}x |" if f else "not run | |"))
    lines += ["", "Expected-power gains are not comparable across tools (different wake models); "
              "they are in `setpoints.json` with the set-points.",
              "JIT needs a C compiler at run time; the default (no JIT) works everywhere.",
              "`pairs`: the graph's pairs per scenario — a problem with >= 10,000 scenarios x "
              "pairs (the robust 3x3) or >= 25 turbines holds only the pairs that can interact "
              "in its direction sector (identical results; 36 pairs dense for 3x3)."]
    missed = [n for n, r in results.items() if not r["target_met"]]
    if missed:
        lines += ["", f"**Targets missed:** {', '.join(missed)}."]
    (out / "setpoints.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
