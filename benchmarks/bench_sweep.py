"""The closed-loop sweep's wall time per plant, rerun with the peer cache (issue 24).

    python benchmarks/bench_sweep.py --peer-cache DIR [--reference results/closed_loop]
                                     [--workers 2] [--out results/benchmarks]

The reference is a finished study (by default the committed sweep, ``casadi-wake closed-loop
... --peer-cache DIR``), whose runs of ``aligned``, ``floris_table`` and ``oracle`` are in the
cache. Each of its plants is rerun here as a study of its own with the reference's set-up
(hours, seeds, turbulence intensities, periods, controllers) reading the same cache: the
package controllers are computed, the peers reused. Reports per plant the measured wall time
of the rerun against the 30-min target, the reference's first-run cost of that plant (its
runs' compute over the workers: an estimate, the reference ran both plants in one study) and
whether every run's energy equals the reference's (the cache gives the numbers of a fresh
computation). Writes ``sweep.json`` and ``sweep.md`` (``sweep_<plants>.*`` with ``--plants``).
"""

from __future__ import annotations

import json
import os
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from casadi_wake.closedloop.study import run_study
from casadi_wake.closedloop.study import chosen_plants
from casadi_wake.runs.metadata import run_metadata
from _harness import Bench

TARGET_S = 1800.0


def main(argv=None):
    bench = Bench("sweep", __doc__)
    ap = bench.parser
    ap.add_argument("--peer-cache", required=True, metavar="DIR")
    ap.add_argument("--reference", default="results/closed_loop")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--plants", nargs="+", default=None,
                    help="rerun only these plants of the reference (default: all of them)")
    pre = ap.parse_args(argv)
    args = bench.parse(argv, stems=[f"sweep_{p}" for p in
                                    (pre.plants or ("floris", "floris-cc", "model"))])
    ref = Path(args.reference)
    for name in ("metadata.json", "runs.csv", "summary.md"):
        if not (ref / name).is_file():
            print(f"bench_sweep: --reference {ref}: no {name} (run the sweep first)",
                  file=sys.stderr)
            return 2
    cfg = json.loads((ref / "metadata.json").read_text())["config"]
    ref_runs = pd.read_csv(ref / "runs.csv")
    m = re.search(r"Wall time (\d+) s", (ref / "summary.md").read_text())
    ref_wall = float(m.group(1)) if m else float("nan")
    seeds = sorted(ref_runs.seed.unique().tolist())
    rows = []
    load = os.getloadavg()[0]
    plants = chosen_plants("bench_sweep", args.plants, cfg)
    if plants is None:
        return 2
    for plant in plants:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            if seeds != list(range(seeds[0], seeds[0] + len(seeds))):
                raise ValueError(f"the reference's seeds {seeds} are not one range")
            res = run_study(Path(tmp) / plant,
                            dict(hours=cfg["hours"], first_seed=seeds[0], seeds=len(seeds),
                                 periods_min=list(cfg["periods_min"]),
                                 controllers=list(cfg["controllers"]), plant=plant,
                                 turbulence_intensity=list(cfg["turbulence_intensities"])),
                            progress=False, workers=args.workers, peer_cache=args.peer_cache)
            wall = time.perf_counter() - t0
        runs = res["runs"]
        keys = ["plant", "turbulence_intensity", "seed", "period_min", "controller"]
        both = runs.merge(ref_runs[ref_runs.plant == plant], on=keys, suffixes=("", "_ref"))
        diff = float(np.max(np.abs(both.energy / both.energy_ref - 1))) if len(both) else \
            float("nan")
        first = ref_runs[ref_runs.plant == plant]
        rows.append(dict(plant=plant, rerun_wall_s=wall, target_s=TARGET_S,
                         met=bool(wall <= TARGET_S), runs=int(len(runs)),
                         reused=int(runs.from_peer_cache.sum()),
                         matched_runs=int(len(both)), max_energy_rel_diff=diff,
                         first_run_compute_s=float(first.wall_time_s.sum()),
                         first_run_wall_estimate_s=float(first.wall_time_s.sum()
                                                         / max(args.workers, 1))))
    meta = run_metadata(config=dict(vars(args), reference_config=cfg))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = "sweep" if args.plants is None else "sweep_" + "_".join(plants)
    (out / f"{stem}.json").write_text(json.dumps(dict(results=rows, reference_wall_s=ref_wall,
                                                    load_average_1min=load, metadata=meta),
                                               indent=2) + "\n")
    lines = ["# The closed-loop sweep's wall time, rerun with the peer cache", "",
             f"`python benchmarks/bench_sweep.py --peer-cache DIR` (git {meta['git_revision']}, "
             f"{args.workers} workers, 1-min load average {load:.2f} at the start): each plant "
             f"of `{ref}` ({cfg['hours']:g} h x {len(seeds)} seeds x TI "
             f"{', '.join(f'{100 * t:g}' for t in cfg['turbulence_intensities'])} % x "
             f"{len(cfg['controllers'])} controllers, T = "
             f"{', '.join(f'{p:g}' for p in cfg['periods_min'])} min) rerun as a study of its "
             "own, the runs of aligned, floris_table and oracle read from the peer cache (filled "
             "by an earlier run of those controllers on the same set-up and code). The "
             f"reference's own wall time, both plants in one study: "
             f"{ref_wall:.0f} s ({ref_wall / 60:.1f} min).", "",
             "| plant | rerun wall time | target | runs (reused) | same energy as the reference "
             "| first run: compute / workers (estimate) |", "|---|---|---|---|---|---|"]
    for r in rows:
        same = ("yes, every run" if r["matched_runs"] == r["runs"] and
                r["max_energy_rel_diff"] == 0.0 else
                f"max relative difference {r['max_energy_rel_diff']:.1e} over "
                f"{r['matched_runs']} of {r['runs']} runs")
        lines.append(f"| {r['plant']} | **{r['rerun_wall_s'] / 60:.1f} min** | 30 min: "
                     f"{'met' if r['met'] else 'MISSED'} | {r['runs']} ({r['reused']}) | {same} "
                     f"| {r['first_run_wall_estimate_s'] / 60:.1f} min |")
    lines += ["", "A first run computes every controller; only a rerun with the same set-up, "
              "code of the peers' modules and versions reuses the peers (the cache's key: "
              "`casadi_wake.closedloop.peer_cache`)."]
    (out / f"{stem}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0 if all(r["matched_runs"] == r["runs"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
