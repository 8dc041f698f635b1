"""Compare IPOPT, the paper's Adam gradient ascent and scipy SLSQP (finite differences).

    python studies/compare_optimizers.py [--out results] [--quick]

Layouts: a 2-turbine pair (7 D), a 3-in-line row (5 D), a 3x3 farm (5 D), the paper's LES layout
and a 10x10 farm (7 D), all with the wind from 270 deg (aligned, the hardest case for a gradient
method started at zero yaw). Problems: deterministic; direction uniform over +-2.5/5/10 deg
(9 nodes); 9 EnKF-like parameter scenarios with Gaussian masses; Gaussian yaw error (mean 0.4,
sd 5.6 deg, 5 Gauss-Hermite nodes); and all three together (405 scenarios). Every method's
answer is scored on the same expected-power evaluation. Bounds +-30 deg; the rate column checks
a move from an aligned nacelle in one 30 s step at 0.5 deg/s (15 deg allowed), which IPOPT
respects by construction and the unconstrained ascent does not know about.

Writes ``optimizer_comparison.md``, ``.csv`` and ``.png`` under ``--out`` plus metadata.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy import optimize, stats  # noqa: E402

from casadi_wake import (LiftingLineModel, ScenarioSet, WindFarm, gradient_ascent,  # noqa: E402
                         solve_setpoints)
from casadi_wake.runs.metadata import write_metadata  # noqa: E402

KW, SIGMA0, WD, WS = 0.05, 0.25, 270.0, 8.0
BOUNDS = (-30.0, 30.0)
TIGHT = (-15.0, 15.0)
RATE_DEG_S, DT_S = 0.5, 30.0


def parameter_set():
    z = np.linspace(-1, 1, 9)
    edges = np.concatenate([[-1.125], 0.5 * (z[1:] + z[:-1]), [1.125]])
    mass = np.diff(stats.norm.cdf(edges))
    return ScenarioSet.parameters(KW + 0.02 * z, SIGMA0 + 0.03 * z, mass / mass.sum())


def problems(quick: bool, big: bool):
    p = {"deterministic": None,
         "direction +-2.5": ScenarioSet.uniform_direction(2.5, 9),
         "direction +-5": ScenarioSet.uniform_direction(5.0, 9),
         "direction +-10": ScenarioSet.uniform_direction(10.0, 9),
         "parameters (9)": parameter_set(),
         "yaw error (5)": ScenarioSet.gaussian_yaw_error(0.4, 5.6, 5)}
    if not big:
        p["all (405)"] = (ScenarioSet.uniform_direction(5.0, 9) * parameter_set()
                          * ScenarioSet.gaussian_yaw_error(0.4, 5.6, 5))
    p = {k: (sc, BOUNDS) for k, sc in p.items()}
    p["deterministic, bounds +-15"] = (None, TIGHT)
    if quick:
        p = {k: p[k] for k in ("deterministic", "direction +-5", "deterministic, bounds +-15")}
    return p


def layouts(quick: bool):
    d = 126.0
    out = {"pair 7D": WindFarm([0.0, 7 * d], [0.0, 0.0], d),
           "row 3 x 5D": WindFarm([0.0, 5 * d, 10 * d], [0.0, 0.0, 0.0], d)}
    if not quick:
        out.update({"3x3 5D": WindFarm.grid(3, 3, 5.0, d), "LES layout": WindFarm.les_layout(d),
                    "10x10 7D": WindFarm.grid(10, 10, 7.0, d)})
    return out


def scorer(model, farm, scen):
    """Expected power of a yaw vector (deg): the yaw-independent terms are computed once, each
    call evaluates the graph (the same numbers every method is scored on)."""
    sc = scen or ScenarioSet.deterministic()
    r = sc.resolve(farm.n_turbines, WD, WS, KW, SIGMA0)
    w = r["weights"] * r["speed_weight"]
    cond = model.conditions(farm, r["wind_direction_deg"], r["wind_speed_ms"],
                            np.zeros_like(r["kw"]), r["kw"], r["sigma0"])
    terms = model.pair_terms(farm, cond)
    graph = model.graph(farm.n_turbines)
    err = np.deg2rad(r["yaw_error_deg"])
    counter = {"n": 0}

    def expected(yaw_deg):
        counter["n"] += 1
        gamma = np.take_along_axis(np.deg2rad(np.asarray(yaw_deg))[None, :] + err,
                                   terms.order_sn, 1)
        out = graph.evaluate(gamma, terms.amp_sp, terms.inv_width_sp, terms.integral_sp,
                             terms.y_sp)
        return float(np.dot(w, out["power"].sum(1)))

    return expected, counter


def run_case(model, farm, scen, bounds=BOUNDS):
    expected, counter = scorer(model, farm, scen)
    n = farm.n_turbines
    base = expected(np.zeros(n))
    rows = []
    solve_setpoints(model, farm, WD, WS, KW, SIGMA0, scenarios=scen)  # build once
    t = time.perf_counter()
    ip = solve_setpoints(model, farm, WD, WS, KW, SIGMA0, scenarios=scen, yaw_bounds_deg=bounds)
    t_ip = time.perf_counter() - t
    t = time.perf_counter()
    ipr = solve_setpoints(model, farm, WD, WS, KW, SIGMA0, scenarios=scen, dt_s=DT_S,
                          rate_limit_deg_s=RATE_DEG_S, nacelle_deg=WD, yaw_bounds_deg=bounds)
    t_ipr = time.perf_counter() - t
    t = time.perf_counter()
    ga = gradient_ascent(model, farm, WD, WS, KW, SIGMA0, scenarios=scen)
    t_ga = time.perf_counter() - t
    t = time.perf_counter()
    gac = gradient_ascent(model, farm, WD, WS, KW, SIGMA0, scenarios=scen, clip_to_bounds=True,
                          yaw_bounds_deg=bounds)
    t_gac = time.perf_counter() - t
    counter["n"] = 0
    t = time.perf_counter()
    sl = optimize.minimize(lambda x: -expected(x) / n, np.full(n, 1.0), method="SLSQP",
                           bounds=[bounds] * n, options={"maxiter": 300, "ftol": 1e-10})
    t_sl = time.perf_counter() - t
    allowed = RATE_DEG_S * DT_S

    def row(method, yaw, wall, it, nf, ng, status, success, rate_viol=None):
        yaw = np.asarray(yaw, float)
        e = expected(yaw)
        return dict(method=method, expected_power=e, gain_pct=100 * (e / base - 1),
                    wall_s=wall, iterations=it, n_evals_f=nf, n_evals_grad=ng,
                    bound_violation_deg=float(max(np.max(np.abs(yaw)) - bounds[1], 0.0)),
                    rate_violation_deg=(float(max(np.max(np.abs(yaw)) - allowed, 0.0))
                                        if rate_viol is None else rate_viol),
                    max_abs_yaw_deg=float(np.max(np.abs(yaw))), status=status, success=success)

    rows.append(row("ipopt", ip.yaw_deg, t_ip, ip.iterations, ip.n_evals_f, ip.n_evals_grad,
                    ip.status, ip.success))
    rows.append(row("ipopt rate-limited (15 deg step)", ipr.yaw_deg, t_ipr, ipr.iterations,
                    ipr.n_evals_f, ipr.n_evals_grad, ipr.status, ipr.success,
                    rate_viol=ipr.rate_violation_deg))
    rows.append(row("adam (paper)", ga.yaw_deg, t_ga, ga.iterations, ga.n_evals_f,
                    ga.n_evals_grad, ga.status, ga.success))
    rows.append(row("adam clipped", gac.yaw_deg, t_gac, gac.iterations, gac.n_evals_f,
                    gac.n_evals_grad, gac.status, gac.success))
    rows.append(row("slsqp finite-diff", sl.x, t_sl, int(sl.nit), counter["n"], int(sl.njev),
                    str(sl.message), bool(sl.success)))
    for r in rows:
        r["baseline_power"] = base
    return rows


def reading(df: pd.DataFrame) -> list[str]:
    """Plain statements derived from the numbers."""
    lines = []
    for (lay, prob), g in df.groupby(["layout", "problem"], sort=False):
        m = g.set_index("method")
        ip, ga = m.loc["ipopt"], m.loc["adam (paper)"]
        gap = ga["gain_pct"] - ip["gain_pct"]
        notes = []
        if ga["status"] == "max_iter":
            notes.append("Adam hit its 1000-iteration cap")
        if gap < -0.1:
            notes.append(f"Adam stalls {-gap:.2f} points of gain below IPOPT")
        elif abs(gap) <= 0.01:
            notes.append("Adam is as good as IPOPT")
        elif gap > 0.01:
            notes.append(f"Adam beats IPOPT by {gap:.2f} points only by leaving the bounds"
                         if ga["bound_violation_deg"] > 0 else
                         f"Adam beats IPOPT by {gap:.2f} points (a better local optimum)")
        if ga["bound_violation_deg"] > 0:
            notes.append(f"Adam overshoots the +-{ga['bound_deg']:g} deg bounds by "
                         f"{ga['bound_violation_deg']:.1f} deg")
        if ga["rate_violation_deg"] > 0:
            notes.append(f"Adam asks for {ga['max_abs_yaw_deg']:.1f} deg in one 30 s step "
                         f"(limit 15 deg)")
        notes.append(f"wall time IPOPT {ip['wall_s']:.3f} s vs Adam {ga['wall_s']:.3f} s "
                     f"vs SLSQP-FD {m.loc['slsqp finite-diff', 'wall_s']:.3f} s")
        lines.append(f"- **{lay}, {prob}**: " + "; ".join(notes) + ".")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/optimizer_comparison")
    ap.add_argument("--quick", action="store_true", help="two small layouts, two problems")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model = LiftingLineModel()
    rows = []
    for lay, farm in layouts(args.quick).items():
        for prob, (scen, bounds) in problems(args.quick, farm.n_turbines > 20).items():
            for r in run_case(model, farm, scen, bounds):
                rows.append(dict(layout=lay, problem=prob, n_turbines=farm.n_turbines,
                                 n_scenarios=1 if scen is None else scen.n,
                                 bound_deg=bounds[1], **r))
            print(f"{lay:12s} {prob:18s} done", flush=True)
    df = pd.DataFrame(rows)
    df.to_csv(out / "optimizer_comparison.csv", index=False)
    figure(df, out / "optimizer_comparison.png")
    cols = ["layout", "problem", "n_scenarios", "method", "gain_pct", "wall_s", "iterations",
            "n_evals_f", "n_evals_grad", "bound_violation_deg", "rate_violation_deg", "status"]
    table = df[cols].copy()
    table["gain_pct"] = table["gain_pct"].map("{:+.3f}".format)
    table["wall_s"] = table["wall_s"].map("{:.3f}".format)
    for c in ("bound_violation_deg", "rate_violation_deg"):
        table[c] = table[c].map("{:.2f}".format)
    text = ["# Optimizer comparison: IPOPT vs the paper's Adam gradient ascent vs SLSQP (FD)", "",
            f"`python studies/compare_optimizers.py{' --quick' if args.quick else ''}`. Wind "
            f"from {WD:g} deg, kw = {KW}, sigma0 = {SIGMA0}, bounds +-30 deg (+-15 deg where the "
            "problem says so). `gain_pct`: "
            "expected farm power vs zero yaw, every answer scored on the same evaluation. "
            "`rate_violation_deg`: how far the answer exceeds a 15 deg move (0.5 deg/s over "
            "30 s) from an aligned nacelle; the rate-limited IPOPT row solves that transition.",
            "", "## Reading (generated from the numbers below)", "", *reading(df), "",
            "## All runs", "", _markdown(table), "",
            "Figure: `optimizer_comparison.png` (gain and wall time per method)."]
    (out / "optimizer_comparison.md").write_text("\n".join(text) + "\n")
    write_metadata(out, config={"study": "compare_optimizers", "quick": args.quick, "kw": KW,
                                "sigma0": SIGMA0, "wind_direction_deg": WD, "bounds": BOUNDS},
                   name="optimizer_comparison_metadata.json")
    return df


def _markdown(df: pd.DataFrame) -> str:
    head = "| " + " | ".join(df.columns) + " |"
    sep = "|" + "---|" * len(df.columns)
    body = ["| " + " | ".join(str(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join([head, sep, *body])


def figure(df: pd.DataFrame, path: Path):
    methods = ["ipopt", "adam (paper)", "adam clipped", "slsqp finite-diff"]
    cases = df[["layout", "problem"]].drop_duplicates().apply(" | ".join, axis=1).tolist()
    fig, axes = plt.subplots(1, 2, figsize=(13, max(4, 0.3 * len(cases))), sharey=True,
                             constrained_layout=True)
    y = np.arange(len(cases))
    for i, meth in enumerate(methods):
        sub = df[df.method == meth]
        axes[0].barh(y + 0.2 * i, sub["gain_pct"], height=0.2, label=meth)
        axes[1].barh(y + 0.2 * i, sub["wall_s"], height=0.2, label=meth)
    axes[0].set_yticks(y + 0.3, cases, fontsize=7)
    axes[0].set_xlabel("expected power gain vs zero yaw (%)")
    axes[1].set_xscale("log")
    axes[1].set_xlabel("wall time (s)")
    axes[0].legend(fontsize=7)
    axes[0].invert_yaxis()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
