"""The paper's open-loop case studies (its Table 1 and Fig. 9), on synthetic clusters and on
La Haute Borne 2014.

    python examples/open_loop_case_studies.py [--out results/open_loop] [--scheduler local]
                                              [--quick]

Cases: (1) a Cluster B approximation at low turbulence (lower kw), (2) the same at higher
turbulence (higher kw), (3) a Cluster A approximation (northerly flow, 4-5 D), all synthetic
SCADA with known, time-varying truth (training and test from different seeds); (4) La Haute
Borne 2014, training January-August, testing September-December. Writes ``table1.md``,
``table1.csv``, per-case folders (calibration, tables, per-sample powers, figures) and
``metadata.json`` under ``--out``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from casadi_wake import LiftingLineModel
from casadi_wake.data.synthetic import synthetic_scada
from casadi_wake.metadata import write_metadata
from casadi_wake.tables.case_study import (cluster_a, cluster_b, run_case, table1_markdown,
                                           write_layout)

MODEL_OPTS = {"power_exponent": 2.0, "negative_kw": "allow"}
# rate-aware variants of the deterministic and the parameter-scenario tables: neighbouring
# 5-deg bins may differ by at most 5 deg of set-point
RATE_AWARE = {"rate_aware_step_limit_deg": 5.0, "rate_aware_strategies": ["a0_det", "a0_param"]}


def synthetic_case(name, farm, kw, sector, centre, out, n_train, n_test, scheduler, seed):
    model = LiftingLineModel(**MODEL_OPTS)
    layout = write_layout(farm, Path(out) / name / "turbines.csv")

    def truth(t):  # slowly varying wake growth: the table must cope with a spread of kw
        return kw * (1.0 + 0.35 * np.sin(2 * np.pi * 37 * t) * np.sin(2 * np.pi * 5.3 * t))

    common = dict(kw=truth, sigma0=0.25, direction_range_deg=sector, yaw_error_sd_deg=4.0,
                  power_noise_sd=0.04, weibull_scale_ms=7.5)
    train, _ = synthetic_scada(model, farm, n_samples=n_train, seed=seed, start="2014-01-01",
                               **common)
    test, _ = synthetic_scada(model, farm, n_samples=n_test, seed=seed + 100,
                              start="2015-01-01", **common)
    scada = pd.concat([train, test], ignore_index=True)
    grid = np.arange(0.0, 360.0, 5.0)   # the calibration's direction bin centres
    dirs = grid[np.abs((grid - centre + 180.0) % 360.0 - 180.0) <= 30.0].tolist()
    cfg = {"farm": {"layout": str(layout)}, "model": MODEL_OPTS,
           "data": {"source": "calibration", "northing": False},
           "bins": {"speeds_ms": [7.0], "directions_deg": dirs}, "seed": seed,
           "table": RATE_AWARE,
           "case_study": {"name": name, "train": ["2014-01-01", "2015-01-01"],
                          "test": ["2015-01-01", "2016-01-01"],
                          "sector_deg": [centre - 25.0, centre + 25.0]}}
    return run_case(name, cfg, out, scada=scada, scheduler=scheduler)


def lhb_case(out, scheduler, seed, max_test):
    cs = {"name": "la_haute_borne", "train": ["2014-01-01", "2014-09-01"],
          "test": ["2014-09-01", "2015-01-01"]}
    if max_test:
        cs["max_test_samples"] = max_test
    cfg = {"model": MODEL_OPTS, "data": {"source": "calibration"},
           "bins": {"speeds_ms": [7.0]}, "seed": seed, "table": RATE_AWARE, "case_study": cs}
    return run_case("la_haute_borne", cfg, out, scheduler=scheduler)


def reading(summary: pd.DataFrame) -> list[str]:
    """Statements derived from the numbers: where parameter uncertainty helps or not."""
    out = []
    for case, g in summary.groupby("case", sort=False):
        m = g.set_index("strategy")
        det = m.loc["a0_det", "power_change_pct"]
        best = m.power_change_pct.idxmax()
        p = m.loc["a0_param"]
        if p.diff_ci_low_pct > 0:
            verdict = (f"parameter scenarios raise the gain by {p.diff_vs_det_pct:+.2f} points "
                       f"(paired CI [{p.diff_ci_low_pct:+.2f}, {p.diff_ci_high_pct:+.2f}]"
                       + (", KS-significant" if p.ks_significant else ", not KS-significant")
                       + ")")
        elif p.diff_ci_high_pct < 0:
            verdict = (f"parameter scenarios lower the gain by {p.diff_vs_det_pct:+.2f} points "
                       f"(paired CI [{p.diff_ci_low_pct:+.2f}, {p.diff_ci_high_pct:+.2f}])")
        else:
            verdict = "parameter scenarios make no detectable difference"
        wide = m.loc["a10_param"]
        rate = (f"; the rate-aware deterministic table changes the gain by "
                f"{m.loc['a0_det_rate', 'diff_vs_det_pct']:+.2f} points"
                if "a0_det_rate" in m.index else "")
        out.append(f"- **{case}** (n = {int(m.n_samples.iloc[0])}): deterministic tables gain "
                   f"{det:+.2f} %; {verdict}; the best strategy is `{best}` "
                   f"({m.loc[best, 'power_change_pct']:+.2f} %); +-10 deg direction "
                   f"uncertainty costs {wide.diff_vs_det_pct:+.2f} points{rate}.")
    return out


PAPER = ("The paper (Table 1) found parameter uncertainty significantly better in its "
         "low-turbulence Cluster B case (+3.8 % vs +2.3 %), no significant effect at higher "
         "turbulence and in Cluster A, +-2.5 deg direction uncertainty neutral, and +-5/+-10 deg "
         "harmful at low turbulence (significantly lower with +-10 deg in Cases 1, 3, 5), but "
         "helpful in relative terms at higher turbulence.")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/open_loop")
    ap.add_argument("--scheduler", default="local", help="local | inprocess | ADDRESS")
    ap.add_argument("--quick", action="store_true", help="one small synthetic case")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    out = Path(args.out)
    n_train, n_test = (4000, 300) if args.quick else (30000, 1500)
    results = [synthetic_case("cluster_b_low_ti", cluster_b(), 0.03, (230.0, 290.0), 260.0,
                              out, n_train, n_test, args.scheduler, args.seed)]
    if not args.quick:
        results.append(synthetic_case("cluster_b_high_ti", cluster_b(), 0.07, (230.0, 290.0),
                                      260.0, out, n_train, n_test, args.scheduler, args.seed + 1))
        results.append(synthetic_case("cluster_a", cluster_a(), 0.04, (330.0, 30.0), 357.5,
                                      out, n_train, n_test, args.scheduler, args.seed + 2))
        results.append(lhb_case(out, args.scheduler, args.seed, None))
    summary = pd.concat([r.summary for r in results], ignore_index=True)
    summary.to_csv(out / "table1.csv", index=False)
    text = ["# Open-loop case studies: Table 1 analogue", "",
            "Mean farm-power change against yaw-aligned control per strategy. In brackets, for "
            "each strategy against the deterministic one (`a0_det`): the paired mean "
            "difference (percentage points of aligned power) with its 95 % paired-bootstrap "
            "interval, and the two-sided two-sample KS p-value; **higher**/**lower** marks "
            "significance at 5 % (the paper's test).", "",
            table1_markdown(results), "", "## Reading (generated from the numbers)", "",
            *reading(pd.concat([r.summary for r in results], ignore_index=True)), "",
            "**Against the paper.** " + PAPER + " Here the synthetic clusters are built with "
            "the controller's own model, so the tables face no structural error; the parameter "
            "spread comes only from finite-average noise and a slowly varying true `kw`, and "
            "the per-sample fits absorb it. Only where the paired intervals exclude zero is an "
            "effect claimed; the KS test, which ignores the pairing, is kept for comparison "
            "with the paper and is far less sensitive.", "",
            f"`python examples/open_loop_case_studies.py{' --quick' if args.quick else ''}`; "
            "per-case folders hold the calibration, the tables, the per-sample powers and the "
            "time-averaged power figure."]
    (out / "table1.md").write_text("\n".join(text) + "\n")
    write_metadata(out, config={"study": "open_loop_case_studies", "quick": args.quick,
                                "model": MODEL_OPTS}, seeds={"base": args.seed})
    print("\n".join(text))
    return results


if __name__ == "__main__":
    main()
