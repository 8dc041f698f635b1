"""Where the closed-loop sweep's time goes: the FLORIS plant's cost per call and per condition,
and the clairvoyant oracle's planning stride against the gain it realises.

    python benchmarks/bench_oracle.py [--plant floris] [--ti 0.10] [--seeds 3] [--hours 1.5]

The oracle plans every window by a serial refine in the plant over every ``stride``-th
second of the coming window; the realised gain is always measured on every second. Writes
``oracle.json`` / ``oracle.md`` (gain over aligned and wall time per stride, paired over
the same inflow seeds; the plant's cost per call of 25-2,750 conditions).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from casadi_wake.closedloop import Controller, generate_inflow, simulate
from casadi_wake.closedloop.setup import study_parts
from casadi_wake.runs.metadata import run_metadata
from _harness import Bench

STRIDES_S = (30, 60, 90)


def plant_costs(plant, n_turbines: int, sizes=(25, 275, 750, 2750), repeat: int = 5) -> list:
    """Wall time of one plant call (``set`` + run + powers) per batch size, and of FLORIS's
    ``set`` alone (its fixed cost)."""
    rng = np.random.default_rng(0)
    rows = []
    for n in sizes:
        wd = 270 + rng.normal(0, 5, (n, n_turbines))
        ws = 8 + rng.normal(0, 0.5, (n, n_turbines))
        g = rng.normal(0, 10, (n, n_turbines))
        plant.powers(np.arange(n), wd, ws, g)
        t0 = time.perf_counter()
        for _ in range(repeat):
            plant.powers(np.arange(n), wd, ws, g)
        call = (time.perf_counter() - t0) / repeat
        t0 = time.perf_counter()
        for _ in range(repeat):
            plant.fm.set(wind_directions=wd.mean(1), wind_speeds=ws.mean(1),
                         turbulence_intensities=np.full(n, plant.ti), yaw_angles=g)
        rows.append(dict(conditions=n, call_s=call, set_s=(time.perf_counter() - t0) / repeat,
                         per_condition_ms=1e3 * call / n))
    return rows


def main(argv=None):
    bench = Bench("oracle", __doc__)
    ap = bench.parser
    ap.add_argument("--plant", default="floris", choices=("floris", "floris-cc"))
    ap.add_argument("--ti", type=float, default=0.10)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--hours", type=float, default=1.5)
    args = bench.parse(argv)
    farm, spec, plant, model, ref, _ = study_parts(args.hours, args.plant, "defaults", None,
                                                    args.ti)
    costs = plant_costs(plant, farm.n_turbines)
    rows = []
    for seed in range(args.seeds):
        inflow = generate_inflow(farm, spec, seed)
        t0 = time.perf_counter()
        aligned = simulate(inflow, plant, Controller("aligned", farm, model, ref, seed=seed),
                           12.5)
        t_aligned = time.perf_counter() - t0
        for stride in STRIDES_S:
            ctl = Controller("oracle", farm, model, ref, seed=seed, plant=plant,
                             oracle_stride_s=stride)
            t0 = time.perf_counter()
            res = simulate(inflow, plant, ctl, 12.5)
            rows.append(dict(seed=seed, stride_s=stride, wall_s=time.perf_counter() - t0,
                             aligned_wall_s=t_aligned,
                             gain_pct=100 * (res.energy() / aligned.energy() - 1)))
    per = {s: [r for r in rows if r["stride_s"] == s] for s in STRIDES_S}
    summary = {s: dict(gain_pct=float(np.mean([r["gain_pct"] for r in v])),
                       wall_s=float(np.sum([r["wall_s"] for r in v]))) for s, v in per.items()}
    base = summary[STRIDES_S[0]]
    aligned_s = float(np.sum([r["aligned_wall_s"] for r in per[STRIDES_S[0]]]))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meta = run_metadata(config=vars(args))
    (out / "oracle.json").write_text(json.dumps(dict(results=dict(
        plant_costs=costs, runs=rows, summary=summary, aligned_wall_s=aligned_s),
        metadata=meta), indent=1, default=float))
    lines = ["# The closed loop's costs: the FLORIS plant and the oracle's planning stride", "",
             f"`python benchmarks/bench_oracle.py --plant {args.plant} --ti {args.ti:g} "
             f"--seeds {args.seeds} --hours {args.hours:g}` (git {meta.get('git_revision')}); "
             "one process, the other core idle.", "",
             "## One plant call (FLORIS `set` + `run` + turbine powers)", "",
             "| conditions | call (ms) | of it `set` (ms) | per condition (ms) |",
             "|---|---|---|---|"]
    lines += [f"| {c['conditions']} | {1e3 * c['call_s']:.1f} | {1e3 * c['set_s']:.1f} | "
              f"{c['per_condition_ms']:.3f} |" for c in costs]
    lines += ["", f"## The oracle's planning stride ({args.seeds} seeds x {args.hours:g} h, "
              f"T = 12.5 min, TI {100 * args.ti:.0f} %)", "",
              f"Aligned runs of the same seeds: {aligned_s:.1f} s in all (the plant alone).", "",
              "| stride (s) | oracle gain over aligned (%) | of the 30-s gain | oracle wall "
              "time (s) | of the 30-s time |", "|---|---|---|---|---|"]
    for s in STRIDES_S:
        v = summary[s]
        lines.append(f"| {s} | {v['gain_pct']:+.3f} | {v['gain_pct'] / base['gain_pct']:.3f} "
                     f"| {v['wall_s']:.1f} | {v['wall_s'] / base['wall_s']:.2f} |")
    (out / "oracle.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
