"""The set-point solver's robustness grid (issue 24), run by ``bench_scaling.py --grid``.

Every cell is a cold solve a user would pay for: a fresh model and optimizer (graph, NLP
build and IPOPT) for one case of

    N = 100, 225, 400 (square grids at 7 D) x S = 1, 9 (directions uniform over +-5 deg)
    x direction 270, 283, 301.7, 315 deg x yaw-loss exponent p = 1.88, 2.0, 2.5
    x yaw bounds +-25, +-30 deg, at 8 m/s, kw 0.05, sigma0 0.25,

under the package's settings (``current``) and under last round's (``previous``: SR1
updates with IPOPT's 6-pair memory, the mean-power objective unscaled, tolerance 1e-9 /
acceptable 1e-6), in the same run. The cells of one (settings, N, S, p) run in one fresh process: the peak memory reported
is that process's (the largest of its cells).
"""

from __future__ import annotations

import itertools
import json
import os
import resource
import time

import numpy as np

SIZES = {100: 10, 225: 15, 400: 20}
ROWS = {9: 3, 25: 5, **SIZES}      # smaller grids for a smoke run (``--grid-sizes 9``)
SCENARIOS = (1, 9)
DIRECTIONS = (270.0, 283.0, 301.7, 315.0)
EXPONENTS = (1.88, 2.0, 2.5)
BOUNDS = (25.0, 30.0)
SETTINGS = {
    "current": None,
    "previous": {"limited_memory_update_type": "sr1", "tol": 1e-9, "acceptable_tol": 1e-6,
                 "obj_scaling_factor": 1.0, "limited_memory_max_history": 6},
}


def run_group(settings: str, n: int, s: int, p: float) -> list[dict]:
    """The 8 cells (directions x bounds) of one group, each cold."""
    from casadi_wake import LiftingLineModel, ScenarioSet, SetpointOptimizer, WindFarm

    rows = ROWS[n]
    sc = ScenarioSet.deterministic() if s == 1 else ScenarioSet.uniform_direction(5.0, s)
    out = []
    for wd, b in itertools.product(DIRECTIONS, BOUNDS):
        farm = WindFarm.grid(rows, rows, 7.0, 126.0)
        t = time.perf_counter()
        opt = SetpointOptimizer(LiftingLineModel(power_exponent=p), farm, s,
                                ipopt_options=SETTINGS[settings])
        r = opt.solve(wd, 8.0, 0.05, 0.25, sc, yaw_bounds_deg=(-b, b))
        out.append(dict(settings=settings, n=n, s=s, p=p, direction_deg=wd, bound_deg=b,
                        iterations=int(r.iterations), cold_s=time.perf_counter() - t,
                        status=r.status, success=bool(r.success),
                        solved=r.status == "Solve_Succeeded",
                        gain_pct=100.0 * (r.expected_power / r.baseline_power - 1.0)))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    for row in out:
        row["group_peak_rss_mb"] = peak
    return out


def groups(sizes=tuple(SIZES)):
    for settings in SETTINGS:
        for n, s, p in itertools.product(sizes, SCENARIOS, EXPONENTS):
            yield settings, n, s, p


def load() -> dict:
    """The host's load averages (1, 5, 15 min) and core count."""
    return dict(loadavg=list(os.getloadavg()), cpus=os.cpu_count())


def summary(rows: list[dict]) -> list[str]:
    """Markdown: the per-settings distribution, the 20x20 x 9 cold times, and every cell."""
    lines = []
    for settings in SETTINGS:
        g = [r for r in rows if r["settings"] == settings]
        if not g:
            continue
        it = np.array([r["iterations"] for r in g])
        big = [r["cold_s"] for r in g if r["n"] == 400 and r["s"] == 9]
        lines.append(
            f"| {settings} | {len(g)} | {sum(r['solved'] for r in g)} | "
            f"{sum(r['success'] for r in g)} | {it.min()} / {np.median(it):g} / {it.max()} | "
            f"{int((it > 100).sum())} | "
            + (f"{np.median(big):.2f} / {max(big):.2f} s" if big else "–") + " | "
            f"{max(r['group_peak_rss_mb'] for r in g):.0f} MB |")
    head = ["| settings | cells | Solve_Succeeded | success (incl. acceptable) | iterations "
            "min / median / max | cells > 100 it | 20x20 x 9 cold median / max | peak RSS |",
            "|" + "---|" * 8]
    cells = ["", "Every cell (cold: graph, NLP build and solve):", "",
             "| settings | N | S | p | dir | bound | it | cold | status | gain | peak RSS |",
             "|" + "---|" * 11]
    for r in rows:
        cells.append(f"| {r['settings']} | {r['n']} | {r['s']} | {r['p']:g} | "
                     f"{r['direction_deg']:g} | +-{r['bound_deg']:g} | {r['iterations']} | "
                     f"{r['cold_s']:.2f} s | {r['status']} | {r['gain_pct']:+.3f} % | "
                     f"{r['group_peak_rss_mb']:.0f} MB |")
    return head + lines + cells


def same_optimum(rows: list[dict]) -> str:
    """How the two settings' gains compare cell by cell (percentage points)."""
    key = lambda r: (r["n"], r["s"], r["p"], r["direction_deg"], r["bound_deg"])  # noqa: E731
    cur = {key(r): r for r in rows if r["settings"] == "current"}
    prev = {key(r): r for r in rows if r["settings"] == "previous"}
    both = [k for k in cur if k in prev]
    if not both:
        return ""
    d = np.array([cur[k]["gain_pct"] - prev[k]["gain_pct"] for k in both])
    return (f"Gain, current minus previous, over the {len(both)} cells: min {d.min():+.3f}, "
            f"median {np.median(d):+.4f}, max {d.max():+.3f} points (a positive value: the "
            f"current settings found the better optimum; previous settings that stopped at "
            f"the iteration limit return their fallback, zero yaw).")


if __name__ == "__main__":      # one group, as a fresh process: settings n s p
    import sys

    a = sys.argv[1:]
    print(json.dumps(run_group(a[0], int(a[1]), int(a[2]), float(a[3]))))
