"""The risk-aware objective in the closed loop: `stochastic_parameters` planning the CVaR of the
farm gain (``risk_alpha``) instead of its mean, against the mean-planning runs of the sweep.

    python studies/closed_loop_risk.py [--alpha 0.3] [--hours 3] [--seeds 10]
        [--sweep results/closed_loop] [--out results/closed_loop_risk] [--overwrite]

Runs ``aligned`` and ``stochastic_parameters`` with ``risk_alpha`` on the GCH and ``floris-cc``
plants at TI 6 and 15 % (the same seeds, inflows and plants as the sweep in ``--sweep``, so
every run pairs with the sweep's mean-planning run of the same seed), then writes
``risk_vs_mean.csv`` and appends the paired comparison to the study's ``summary.md``.
"""

import argparse
from pathlib import Path

import pandas as pd

from casadi_wake.closedloop.study import study_into
from casadi_wake.runs.outputs import OutputSet
from casadi_wake._util.statistics import paired_summary


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alpha", type=float, default=0.3)
    ap.add_argument("--hours", type=float, default=3.0)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--tis", type=float, nargs="+", default=[0.06, 0.15])
    ap.add_argument("--sweep", default="results/closed_loop")
    ap.add_argument("--out", default="results/closed_loop_risk")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--overwrite", action="store_true")
    args = ap.parse_args(argv)
    sweep = pd.read_csv(Path(args.sweep) / "runs.csv")
    with OutputSet(Path(args.out), "closed-loop-risk", overwrite=args.overwrite,
                   resumable=False) as work:
        res = study_into(work, dict(hours=args.hours, seeds=args.seeds, periods_min=[12.5],
                                    controllers=["aligned", "stochastic_parameters"],
                                    plant=["floris", "floris-cc"],
                                    turbulence_intensity=list(args.tis)),
                         controller_options={"risk_alpha": args.alpha}, workers=args.workers,
                         progress=False)
        table = _compare(res, sweep, args, Path(work))
    return table


def _compare(res, sweep, args, out: Path) -> pd.DataFrame:
    key = ["plant", "turbulence_intensity", "seed", "period_min"]
    risk = res["runs"][res["runs"].controller == "stochastic_parameters"].set_index(key)
    mean = sweep[sweep.controller == "stochastic_parameters"].set_index(key)
    al = sweep[sweep.controller == "aligned"].set_index(key)
    rows = []
    for (plant, ti), g in risk.groupby(level=[0, 1]):
        idx = [i for i in g.index if i in mean.index and i in al.index]
        d_mean = [100 * (risk.energy[i] / mean.energy[i] - 1) for i in idx]
        d_al = [100 * (risk.energy[i] / al.energy[i] - 1) for i in idx]
        m, a = paired_summary(d_mean), paired_summary(d_al)
        rows.append(dict(plant=plant, turbulence_intensity=ti, alpha=args.alpha,
                         seeds=m["n"], risk_vs_mean_pct=m["mean"],
                         risk_vs_mean_ci_low=m["ci_low"], risk_vs_mean_ci_high=m["ci_high"],
                         risk_vs_aligned_pct=a["mean"], risk_vs_aligned_ci_low=a["ci_low"],
                         risk_vs_aligned_ci_high=a["ci_high"]))
    table = pd.DataFrame(rows)
    table.to_csv(out / "risk_vs_mean.csv", index=False)
    lines = ["", f"## CVaR (alpha = {args.alpha:g}) against mean planning", "",
             f"`stochastic_parameters` with `risk_alpha = {args.alpha:g}` against the same "
             f"controller planning the mean in `{args.sweep}` (same seeds and inflows; "
             "non-reference energy, %, 95 % t-interval over seeds).", "",
             "| plant | TI | CVaR vs mean | CVaR vs aligned |", "|---|---|---|---|"]
    for r in table.itertuples():
        lines.append(f"| {r.plant} | {100 * r.turbulence_intensity:.0f} % | "
                     f"{r.risk_vs_mean_pct:+.3f} [{r.risk_vs_mean_ci_low:+.3f}, "
                     f"{r.risk_vs_mean_ci_high:+.3f}] | {r.risk_vs_aligned_pct:+.3f} "
                     f"[{r.risk_vs_aligned_ci_low:+.3f}, {r.risk_vs_aligned_ci_high:+.3f}] |")
    with open(out / "summary.md", "a") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    return table


if __name__ == "__main__":
    main()
