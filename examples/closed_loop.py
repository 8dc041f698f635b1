"""Closed-loop wake steering on the paper's LES layout against FLORIS (its Tables 2-3).

    python examples/closed_loop.py [--hours 9] [--seeds 3] [--plant floris|model]
                                   [--out results/closed_loop]

Four controllers (yaw-aligned; deterministic; stochastic wind conditions; stochastic conditions
and EnKF parameter scenarios) for update periods of 12.5, 18.75 and 25 minutes, each seed one
turbulent 1-s inflow (direction time scale 90 s, speed 60 s, TI 15 %, slow drift, spatial
coherence). Writes the Table 2/3 analogues, figures and metadata.
"""

import argparse

from casadi_wake.closedloop.study import run_study


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=9.0)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--plant", default="floris", choices=("floris", "model"))
    ap.add_argument("--out", default="results/closed_loop")
    args = ap.parse_args(argv)
    res = run_study(args.out, hours=args.hours, seeds=tuple(range(args.seeds)),
                    plant=args.plant)
    print(res["summary"])
    return res


if __name__ == "__main__":
    main()
