"""Benchmark of the core wake graph, side by side with FLORIS 4.x in the same run.

    python benchmarks/bench_model.py [--repeats 30] [--out results/benchmarks]

Targets (issue 2, this 2-core machine):
  A. 3x3 farm at 5 D, S = 2,500 scenarios: one objective evaluation + full gradient <= 10 ms
  B. 10x10 farm at 7 D, S = 1: objective + gradient <= 5 ms
  C. building the graph for 100 turbines <= 2 s

FLORIS (its default GCH/Gauss model, NREL 5 MW, D = 125.88 m) evaluates the same layouts in
metres for the same conditions; it computes no gradient, so the ratio compares our
evaluation-plus-gradient with its evaluation alone. Writes ``model.json`` and ``model.md``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.runs.metadata import run_metadata
from _harness import Bench


def median_time(fn, repeats):
    fn()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def problem(farm, s, seed=0):
    rng = np.random.default_rng(seed)
    wd = 270.0 + (rng.uniform(-5, 5, s) if s > 1 else np.zeros(1))
    yaw = rng.uniform(-25, 25, (s, farm.n_turbines))
    return wd, yaw


def ours(farm, s, repeats, jit=False):
    model = LiftingLineModel(jit=jit)
    wd, yaw = problem(farm, s)
    # the model's own preparation of these conditions: validation, the yaw-independent pair
    # terms and the graph it picks (the sector's pairs only for a large batch in one sector)
    t_pre = median_time(lambda: model._graph_call(farm, wd, 8.0, yaw, 0.05, 0.25),
                        max(3, repeats // 5))
    cond, _, graph, args = model._graph_call(farm, wd, 8.0, yaw, 0.05, 0.25)
    args = args[:5]
    w = np.full(s, 1.0 / s)
    t_grad = median_time(lambda: graph.objective_gradient(*args, w), repeats)
    t_eval = median_time(lambda: graph.evaluate(*args), repeats)
    t_api = median_time(lambda: model.turbine_powers(farm, wd, 8.0, yaw, 0.05, 0.25),
                        max(3, repeats // 5))
    return dict(objective_gradient_s=t_grad, evaluation_s=t_eval, yaw_independent_setup_s=t_pre,
                turbine_powers_api_s=t_api, graph_pairs=graph.n_pairs,
                dense_pairs=farm.n_turbines * (farm.n_turbines - 1) // 2)


def floris_time(farm, s, repeats):
    try:
        from floris import FlorisModel
    except ImportError:
        return None
    wd, yaw = problem(farm, s)
    fm = FlorisModel("defaults")
    fm.set(layout_x=farm.x_m, layout_y=farm.y_m, wind_directions=wd,
           wind_speeds=np.full(s, 8.0), turbulence_intensities=np.full(s, 0.06), yaw_angles=yaw)
    return dict(evaluation_s=median_time(fm.run, max(3, repeats // 3)))


def pywake_time(farm, s, repeats):
    """PyWake 2.6 on the same layout and conditions: Bastankhah Gaussian deficit (effective
    speed) with Jimenez deflection and linear sum, time-series mode with per-sample yaw
    (its V80 turbine; each tool uses its own model)."""
    try:
        from py_wake.deficit_models.gaussian import BastankhahGaussianDeficit
        from py_wake.deflection_models import JimenezWakeDeflection
        from py_wake.examples.data.hornsrev1 import V80
        from py_wake.site import UniformSite
        from py_wake.superposition_models import LinearSum
        from py_wake.wind_farm_models import PropagateDownwind
    except ImportError:
        return None
    wd, yaw = problem(farm, s)
    wfm = PropagateDownwind(UniformSite(ti=0.06), V80(),
                            BastankhahGaussianDeficit(use_effective_ws=True),
                            superpositionModel=LinearSum(),
                            deflectionModel=JimenezWakeDeflection())

    def run():
        return wfm(farm.x_m, farm.y_m, wd=wd, ws=np.full(s, 8.0), yaw=yaw.T, tilt=0, time=True)

    run()
    return dict(evaluation_s=median_time(run, max(3, repeats // 3)))


def build_time(n):
    side = int(round(np.sqrt(n)))
    farm = WindFarm.grid(side, side, 7.0)
    model = LiftingLineModel()
    t = time.perf_counter()
    graph = model.graph(farm.n_turbines)
    t_build = time.perf_counter() - t
    t = time.perf_counter()
    graph.scenario_gradient()
    t_grad = time.perf_counter() - t
    return dict(graph_build_s=t_build, gradient_function_build_s=t_grad,
                n_instructions=int(graph.function.n_instructions()))


def main(argv=None):
    bench = Bench("model", __doc__)
    ap = bench.parser
    ap.add_argument("--repeats", type=int, default=30)
    args = bench.parse(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    cases = {
        "A_3x3_5D_S2500": (WindFarm.grid(3, 3, 5.0), 2500, 10e-3),
        "B_10x10_7D_S1": (WindFarm.grid(10, 10, 7.0), 1, 5e-3),
    }
    results = {}
    for name, (farm, s, target) in cases.items():
        mine = ours(farm, s, args.repeats)
        mine_jit = ours(farm, s, args.repeats, jit=True) if farm.n_turbines <= 20 else None
        peer = floris_time(farm, s, args.repeats)
        pw = pywake_time(farm, s, args.repeats)
        row = dict(n_turbines=farm.n_turbines, n_scenarios=s, target_s=target, ours=mine,
                   ours_jit=mine_jit, floris=peer, pywake=pw,
                   target_met=mine["objective_gradient_s"] <= target,
                   fresh_target_met=mine["turbine_powers_api_s"] <= target)
        if pw:
            row["pywake_over_ours_fresh"] = pw["evaluation_s"] / mine["turbine_powers_api_s"]
        if peer:
            row["floris_eval_over_ours_eval_plus_grad"] = (peer["evaluation_s"]
                                                           / mine["objective_gradient_s"])
            row["floris_eval_over_ours_eval"] = peer["evaluation_s"] / mine["evaluation_s"]
        results[name] = row
        print(name, json.dumps(row, indent=1), flush=True)
    build = build_time(100)
    build.update(target_s=2.0, target_met=build["graph_build_s"] <= 2.0)
    results["C_build_100"] = build
    print("C_build_100", json.dumps(build, indent=1))

    meta = run_metadata(config=vars(args))
    (out / "model.json").write_text(json.dumps({"results": results, "metadata": meta},
                                               indent=2) + "\n")
    lines = ["# Core model benchmark", "",
             f"`python benchmarks/bench_model.py` on {meta['machine']['platform']} "
             f"(git {meta['git_revision']}), medians of {args.repeats} repeats. FLORIS "
             f"{meta['versions'].get('floris', 'not installed')} (defaults: GCH/Gauss, "
             "NREL 5 MW) evaluates the same layouts and conditions; it has no gradient.", "",
             "| case | ours: objective + gradient | target | met | ours: evaluation only | "
             "yaw-independent set-up (once per condition set) | FLORIS evaluation | "
             "FLORIS eval / ours eval+grad |",
             "|---|---|---|---|---|---|---|---|"]
    for name, r in results.items():
        if name.startswith("C_"):
            continue
        o, p = r["ours"], r["floris"]
        lines.append(
            f"| {name} | {o['objective_gradient_s'] * 1e3:.2f} ms | {r['target_s'] * 1e3:g} ms "
            f"| {'yes' if r['target_met'] else 'NO'} | {o['evaluation_s'] * 1e3:.2f} ms | "
            f"{o['yaw_independent_setup_s'] * 1e3:.1f} ms | "
            + (f"{p['evaluation_s'] * 1e3:.1f} ms | {r['floris_eval_over_ours_eval_plus_grad']:.1f}x |"
               if p else "n/a | n/a |"))
    for name, r in results.items():
        if r.get("ours_jit"):
            j = r["ours_jit"]
            lines.append(f"| {name}, `LiftingLineModel(jit=True)` | "
                         f"{j['objective_gradient_s'] * 1e3:.2f} ms | "
                         f"{r['target_s'] * 1e3:g} ms | "
                         f"{'yes' if j['objective_gradient_s'] <= r['target_s'] else 'NO'} | "
                         f"{j['evaluation_s'] * 1e3:.2f} ms | | | |")
    b = results["C_build_100"]
    lines += ["", f"Graph build for 100 turbines: {b['graph_build_s']:.3f} s (target 2 s, "
              f"{'met' if b['target_met'] else 'MISSED'}); its SX gradient function "
              f"{b['gradient_function_build_s']:.3f} s more; {b['n_instructions']} instructions.",
              "", "Notes: the yaw-independent set-up (validation, wind frame, ordering, "
              "footprint mask and deflection integral) runs once per set of conditions and "
              "parameters and is reused by every objective/gradient call of an optimisation; it "
              "is reported separately. Graph pairs per scenario: "
              + ", ".join(f"{n} {r['ours']['graph_pairs']} of {r['ours']['dense_pairs']}"
                          for n, r in results.items() if not n.startswith("C_"))
              + " (a batch of >= 256 conditions in one direction sector is evaluated on the "
              "sector's pairs only, with results equal to the dense graph's).",
              "`ours: objective + gradient` uses the SX reverse sweep of one scenario mapped "
              "over S scenarios on 2 threads, with zero-copy numpy buffers (CasADi's SX "
              "virtual machine, the default); the `jit=True` row compiles the same functions "
              "to C. The host is shared: single medians move by 10-30 % between runs."]
    lines += ["", "## Fresh conditions: the whole evaluation a user pays for", "",
              "`model.turbine_powers(farm, wd, ws, yaw, kw, sigma0)` with new directions and "
              "yaws every call: input validation + yaw-independent set-up + graph evaluation. "
              "PyWake " + meta["versions"].get("py_wake", meta["versions"].get("py-wake", "?"))
              + " (Bastankhah Gaussian + Jimenez deflection, linear sum, time-series mode with "
              "per-sample yaw, its V80 turbine) and FLORIS evaluate the same conditions.", "",
              "| case | ours | ours, jit=True | target (default / jit) | met | PyWake | "
              "PyWake / ours | FLORIS | FLORIS / ours |", "|---|---|---|---|---|---|---|---|---|"]
    for name, r in results.items():
        if name.startswith("C_"):
            continue
        o, j, pw, p = r["ours"], r.get("ours_jit"), r.get("pywake"), r["floris"]
        t = o["turbine_powers_api_s"]
        tj = j["turbine_powers_api_s"] if j else None
        met = t <= r["target_s"] and (tj is None or tj <= r["target_s"] / 2)
        lines.append(
            f"| {name} | {t * 1e3:.2f} ms | " + (f"{tj * 1e3:.2f} ms" if tj else "–")
            + f" | {r['target_s'] * 1e3:g} / {r['target_s'] * 5e2:g} ms | "
            + ("yes" if met else "NO") + " | "
            + (f"{pw['evaluation_s'] * 1e3:.1f} ms | {pw['evaluation_s'] / t:.1f}x" if pw
               else "not installed | –") + " | "
            + (f"{p['evaluation_s'] * 1e3:.1f} ms | {p['evaluation_s'] / t:.0f}x |" if p
               else "n/a | |"))
    missed = [n for n, r in results.items() if not r["target_met"]]
    if missed:
        lines += ["", f"**Targets missed:** {', '.join(missed)}."]
    (out / "model.md").write_text("\n".join(lines) + "\n")
    return 0 if not missed else 1


if __name__ == "__main__":
    sys.exit(main())
