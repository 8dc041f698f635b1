"""EnKF and calibration-pipeline benchmark (issue 4 targets, this 2-core machine).

    python benchmarks/bench_calibration.py [--repeats 10]

  one bin's 9 EnKF runs (4 turbines, 100 members, 10 iterations)   <= 0.2 s
  the whole La Haute Borne 2014 pipeline, raw file -> scenarios      <= 60 s
Also times the same 9 runs with the members evaluated one call per member (the Python loop the
batched design avoids), as the in-run reference. Writes ``calibration.json`` / ``.md``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from casadi_wake.estimation.calibration import calibrate, utility_model
from casadi_wake.data.scada import read_layout
from casadi_wake.estimation import EnKFSettings, estimate_parameters
from casadi_wake.runs.metadata import run_metadata
from _harness import Bench


def one_bin(model, farm):
    return estimate_parameters(model, farm, 335.0, 7.0, [0.5, -0.3, 0.2, 1.0],
                               [1.0, 0.98, 0.85, 0.45], [0.0, 0.1, 0.12, 0.15], n_scenarios=9,
                               seed=0, settings=EnKFSettings(n_members=100, n_iterations=10))


def looped_members(model, farm, n_members=100, n_iterations=10, runs=10):
    """The same number of model evaluations, one call per member (reference only)."""
    rng = np.random.default_rng(0)
    t = time.perf_counter()
    for _ in range(runs * n_iterations):
        for _ in range(n_members):
            model.turbine_powers(farm, 335.0, 7.0, [0.5, -0.3, 0.2, 1.0],
                                 np.abs(0.1 + 0.03 * rng.normal(size=4)), 0.25)
    return time.perf_counter() - t


def main(argv=None):
    bench = Bench("calibration", __doc__)
    ap = bench.parser
    ap.add_argument("--repeats", type=int, default=10)
    args = bench.parse(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model = utility_model()
    _, farm = read_layout()
    one_bin(model, farm)
    times = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        one_bin(model, farm)
        times.append(time.perf_counter() - t)
    t_bin = float(np.median(times))
    t_loop = looped_members(model, farm)
    t = time.perf_counter()
    cal = calibrate(model=model)
    t_pipe = time.perf_counter() - t
    res = dict(one_bin_9_runs_s=t_bin, one_bin_target_s=0.2, one_bin_met=t_bin <= 0.2,
               looped_members_reference_s=t_loop, batched_speedup=t_loop / t_bin,
               pipeline_s=t_pipe, pipeline_target_s=60.0, pipeline_met=t_pipe <= 60.0,
               pipeline_stages_s=cal.timings, n_bins=int(len(cal.conditions)),
               n_fitted=int((cal.conditions.fit_status == "fitted").sum()))
    meta = run_metadata(config=vars(args))
    (out / "calibration.json").write_text(json.dumps({"results": res, "metadata": meta},
                                                     indent=2, default=str) + "\n")
    st = ", ".join(f"{k[:-2]} {v:.1f} s" for k, v in cal.timings.items() if k != "total_s")
    lines = ["# Calibration benchmark", "",
             f"`python benchmarks/bench_calibration.py` (git {meta['git_revision']}), median of "
             f"{args.repeats} repeats.", "",
             "| job | time | target | met |", "|---|---|---|---|",
             f"| one bin, 9 EnKF runs (+ the z=0 fit), 4 turbines, 100 members, 10 iterations, "
             f"members batched | {t_bin:.3f} s | 0.2 s | {'yes' if res['one_bin_met'] else 'NO'} |",
             f"| same evaluations, one model call per member (reference) | {t_loop:.2f} s | | "
             f"({res['batched_speedup']:.0f}x slower) |",
             f"| La Haute Borne 2014, raw file to scenarios for every bin ({res['n_bins']} bins, "
             f"{res['n_fitted']} with wakes fitted) | {t_pipe:.1f} s | 60 s | "
             f"{'yes' if res['pipeline_met'] else 'NO'} |", "", f"Pipeline stages: {st}."]
    (out / "calibration.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
