"""Closed-loop wake steering on the paper's LES layout: the turbulence sweep and the update-period
study (issue 20), against FLORIS GCH and FLORIS cumulative curl.

    python studies/closed_loop.py [--hours 3] [--seeds 10] [--quick]
                                   [--out results/closed_loop] [--periods-out
                                   results/closed_loop_periods] [--overwrite]

1. The sweep: turbulence intensity 6, 10 and 15 % (inflow and plant), T = 12.5 min, on the
   GCH plant and on ``floris-cc`` (the plant no controller uses), the package's four
   controllers beside ``floris_table`` (a FLORIS user's table with hysteresis) and ``oracle``
   (clairvoyant, in the plant), every difference paired over the same seeds. Into ``--out``.
2. The update-period study: T = 12.5, 18.75 and 25 min at TI 15 % on the GCH plant (the paper's
   Tables 2-3), the package's four controllers. Into ``--periods-out``.

Each study's ``summary.md`` says what changed against the run it replaced (read from that
run's own files). ``--quick``: 0.25 h, 1 seed, TI 6 % only (a smoke run).
"""

import argparse

from casadi_wake.closedloop.controllers import PACKAGE_CONTROLLERS
from casadi_wake.closedloop import CONTROLLERS
from casadi_wake.closedloop.study import run_study


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=3.0)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--out", default="results/closed_loop")
    ap.add_argument("--periods-out", default="results/closed_loop_periods")
    ap.add_argument("--skip-periods", action="store_true", help="only the turbulence sweep")
    ap.add_argument("--quick", action="store_true", help="a smoke run (0.25 h, 1 seed, TI 6 %%)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--overwrite", action="store_true",
                    help="replace the finished studies in the output folders (only the files "
                    "they wrote)")
    args = ap.parse_args(argv)
    hours, seeds = (0.25, 1) if args.quick else (args.hours, args.seeds)
    tis = [0.06] if args.quick else [0.06, 0.10, 0.15]
    sweep = run_study(args.out, dict(hours=hours, seeds=seeds,
                                     periods_min=[7.5] if args.quick else [12.5],
                                     controllers=list(CONTROLLERS),
                                     plant=["floris", "floris-cc"], turbulence_intensity=tis),
                      overwrite=args.overwrite, workers=args.workers, progress=not args.quick)
    print(sweep["summary"])
    out = dict(sweep=sweep)
    if not args.skip_periods:
        periods = [5.0, 7.5] if args.quick else [12.5, 18.75, 25.0]
        out["periods"] = run_study(args.periods_out,
                                   dict(hours=hours, seeds=seeds, periods_min=periods,
                                        controllers=list(PACKAGE_CONTROLLERS), plant="floris",
                                        turbulence_intensity=0.15),
                                   overwrite=args.overwrite, workers=args.workers,
                                   progress=not args.quick)
        print(out["periods"]["summary"])
    return out


if __name__ == "__main__":
    main()
