"""Closed-loop wake steering on the paper's LES layout against FLORIS (its Tables 2-3).

    python examples/closed_loop.py [--hours 3] [--seeds 10] [--plant floris|model]
                                   [--delay-seeds 3] [--out results/closed_loop]

Four controllers (yaw-aligned; deterministic; stochastic wind conditions; stochastic conditions
and EnKF parameter scenarios) for update periods of 12.5, 18.75 and 25 minutes, each seed one
turbulent 1-s inflow (direction time scale 90 s, speed 60 s, TI 15 %, slow drift, spatial
coherence), the plant at the inflow's turbulence. Differences between controllers are paired
over seeds. With ``--delay-seeds K`` the first K seeds are rerun at T = 12.5 min with the
plant's advection delay, and E_r with and without it is reported side by side. Writes the
Table 2/3 analogues, ``paired.csv``, figures, metadata and, when an earlier run is in
``--out``, what changed against it.
"""

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from casadi_wake.closedloop.study import study_into
from casadi_wake.outputs import OutputSet


def advection_section(base: pd.DataFrame, delayed: pd.DataFrame, seeds) -> list[str]:
    key = ["seed", "period_min", "controller"]
    a = base.set_index(key).energy_ratio
    b = delayed.set_index(key).energy_ratio
    rows = ["## Advection delay (plant option): E_r with and without it", "",
            f"Seeds {list(seeds)}, T = {delayed.period_min.iloc[0]:g} min; mean over seeds.", "",
            "| controller | E_r instantaneous wakes | E_r with advection delay | change (%) |",
            "|---|---|---|---|"]
    for ctl in delayed.controller.unique():
        ks = [k for k in b.index if k[2] == ctl and k in a.index]
        ea = np.mean([a[k] for k in ks])
        eb = np.mean([b[k] for k in ks])
        rows.append(f"| {ctl} | {ea:.4f} | {eb:.4f} | {100 * (eb / ea - 1):+.3f} |")
    return rows


def changes_section(previous: pd.DataFrame | None, er: pd.DataFrame) -> list[str]:
    if previous is None:
        return []
    old = previous.set_index(["controller", "period_min"]).energy_ratio_mean
    new = er.set_index(["controller", "period_min"]).energy_ratio_mean
    rows = ["## What changed against the previous run", "",
            "Previous: the run before this one (plant at 6 % turbulence while the inflow had "
            "15 %, condition scenarios that kept the misalignment fixed relative to the wind, "
            "3 seeds of 9 h, unpaired spreads). E_r, mean over seeds:", "",
            "| controller | T (min) | previous | now |", "|---|---|---|---|"]
    rows += [f"| {c} | {t:g} | {old[(c, t)]:.4f} | {new[(c, t)]:.4f} |"
             for c, t in new.index if (c, t) in old.index]
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=3.0)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--plant", default="floris", choices=("floris", "model"))
    ap.add_argument("--delay-seeds", type=int, default=0,
                    help="rerun the first K seeds at T = 12.5 min with the advection delay")
    ap.add_argument("--out", default="results/closed_loop")
    ap.add_argument("--overwrite", action="store_true",
                    help="replace the finished study in OUT (only the files it wrote)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    prev_file = out / "energy_ratio.csv"
    previous = pd.read_csv(prev_file) if prev_file.exists() else None
    with OutputSet(out, "closed-loop", overwrite=args.overwrite, resumable=False) as work:
        res = study_into(work, hours=args.hours, seeds=tuple(range(args.seeds)),
                         plant=args.plant)
        extra = changes_section(previous, res["energy_ratio"])
        if args.delay_seeds:
            seeds = tuple(range(min(args.delay_seeds, args.seeds)))
            dl = study_into(work / "advection_delay", hours=args.hours, seeds=seeds,
                            periods_min=(12.5,), plant=args.plant, advection_delay=True)
            extra = advection_section(res["runs"], dl["runs"], seeds) + [""] + extra
        if extra:
            with open(work / "summary.md", "a") as fh:
                fh.write("\n" + "\n".join(extra) + "\n")
        text = (work / "summary.md").read_text()
    print(text)
    return res


if __name__ == "__main__":
    main()
