"""Closed-loop benchmark: 9 h of 1-s simulated time on the LES layout, 4 controllers x 3 update
periods, against the FLORIS plant, <= 10 minutes on this 2-core machine (issue 6).

    python benchmarks/bench_closed_loop.py [--hours 9] [--plant floris]

Writes ``closed_loop.json`` / ``closed_loop.md`` with the total and per-run wall times.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

from casadi_wake.closedloop.controllers import PACKAGE_CONTROLLERS
from casadi_wake.closedloop.study import run_study
from casadi_wake.runs.metadata import run_metadata
from _harness import Bench


def main(argv=None):
    bench = Bench("closed_loop", __doc__)
    ap = bench.parser
    ap.add_argument("--hours", type=float, default=9.0)
    ap.add_argument("--plant", default="floris")
    args = bench.parse(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    res = run_study(tempfile.mkdtemp(), dict(hours=args.hours, plant=args.plant,
                                             controllers=list(PACKAGE_CONTROLLERS)),
                    progress=False)
    total = time.perf_counter() - t
    runs = res["runs"]
    meta = run_metadata(config=vars(args))
    data = dict(total_s=total, target_s=600.0, met=total <= 600.0,
                runs=runs[["controller", "period_min", "wall_time_s", "updates"]]
                .to_dict("records"))
    (out / "closed_loop.json").write_text(json.dumps({"results": data, "metadata": meta},
                                                     indent=2) + "\n")
    by = runs.groupby("controller").wall_time_s.sum()
    lines = ["# Closed-loop benchmark", "",
             f"`python benchmarks/bench_closed_loop.py` (git {meta['git_revision']}): "
             f"{args.hours:g} h of 1-s time, LES layout (9 turbines), 4 controllers x 3 update "
             f"periods, plant `{args.plant}`.", "",
             f"Total wall time: **{total:.0f} s** (target 600 s: "
             f"{'met' if total <= 600 else 'MISSED'}).", "",
             "| controller | wall time, 3 periods |", "|---|---|"]
    lines += [f"| {k} | {v:.0f} s |" for k, v in by.items()]
    (out / "closed_loop.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
