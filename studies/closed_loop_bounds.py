"""How much of the clairvoyant oracle's gain a causal controller can reach (issue 20): the
oracle's gain over aligned split into what it knows and what it steers.

    python studies/closed_loop_bounds.py [--reference results/closed_loop] [--peer-cache DIR]
                                      [--plants ...] [--seeds N] [--workers 2]
                                      [--out results/closed_loop_bounds]

The closed-loop study's ``oracle`` (`casadi_wake.closedloop.peers.oracle_offsets`) sets each
nacelle at the *coming* window's mean direction and optimises the offsets in the plant over the
coming window's 1-s inflow. A causal controller knows neither. On the reference study's set-up
(same inflow seeds, plant, TI, period, actuation) two more controllers run here:

- ``oracle_aligned``: nacelle at the coming window's mean, no offsets: the part of the oracle's
  gain that is alignment knowledge of the future, which no steering can earn;
- ``causal_plant``: the oracle's search, in the plant itself (a perfect model), over what the
  package's stochastic controllers know when they plan: the last window's per-turbine mean
  directions, its 1-s farm-direction deviations widened by the persistence error of the
  window-mean direction, and its speeds (the same 9 x 3 quantile nodes), nacelle at the last
  window's mean. What a controller without model error reaches with causal information.

``aligned`` is rerun (or read from ``--peer-cache``) and must equal the reference's energy,
which proves the set-up is the reference's; ``oracle``, ``floris_table`` and
``stochastic_parameters`` are read from the reference's ``runs.csv`` (blank where it did not
run them). Paired over seeds: every
gain over aligned (95 % Student-t), and the shares ``stochastic_parameters / oracle``,
``stochastic_parameters / (oracle - oracle_aligned)``, ``causal_plant / oracle`` and
``stochastic_parameters / causal_plant``.

Writes ``bounds.csv`` (one row per plant, TI, seed), ``summary.md`` and ``metadata.json``
(refusing a folder whose files of those names it did not write).
Each finished (plant, TI, seed) is kept in ``parts/`` (keyed by the reference's revision, the
hours, the period and the source of what computes it): an interrupted run resumes where it
stopped. A reference whose inflow, wake transport or controllers' yaw-loss exponent is not the
default is refused before any work.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from casadi_wake.closedloop import Controller, generate_inflow, simulate
from casadi_wake.closedloop.bounds import CausalPlant, OracleAligned
from casadi_wake.closedloop.setup import study_parts
from casadi_wake.closedloop.study import chosen_plants
from casadi_wake.runs.metadata import run_metadata

NEW = ("aligned", "oracle_aligned", "causal_plant")
FROM_REFERENCE = ("oracle", "floris_table", "stochastic_parameters")
COMMAND = "bench-bounds"


_PARTS: dict = {}


def _parts(hours, plant, ti):
    key = (hours, plant, ti)
    if key not in _PARTS:
        _PARTS[key] = study_parts(hours, plant, "defaults", None, ti)
    return _PARTS[key]


def run_task(task: dict) -> dict:
    """The three new runs of one (plant, TI, seed): energies (non-reference turbines)."""
    farm, spec, plant_obj, model, ref, pp = _parts(task["hours"], task["plant"], task["ti"])
    inflow = generate_inflow(farm, spec, task["seed"])
    out = dict(plant=task["plant"], turbulence_intensity=task["ti"], seed=task["seed"])
    period = task["period_min"]
    for kind in NEW:
        t0 = time.perf_counter()
        res = None
        if kind == "aligned" and task.get("peer_cache"):
            from casadi_wake.closedloop.peer_cache import PeerCache, peer_key

            key = peer_key(task["plant"], task["ti"], task["seed"], period, "aligned",
                           task["hours"], False, pp, "defaults")
            res = PeerCache(task["peer_cache"]).load(key)
        if res is None:
            if kind == "aligned":
                ctl = Controller("aligned", farm, model, ref, seed=task["seed"])
            elif kind == "oracle_aligned":
                ctl = OracleAligned(farm, model, ref, seed=task["seed"])
            else:
                ctl = CausalPlant(farm, model, ref, seed=task["seed"], plant=plant_obj)
            res = simulate(inflow, plant_obj, ctl, period, advection_delay=False)
        out[f"energy_{kind}"] = res.energy()
        out[f"wall_s_{kind}"] = time.perf_counter() - t0
    return out


def _code_digest() -> str:
    """The source of what computes a part: this file's task and every module the bounds, the
    loop and the set-up import (from the package's import graph); the report's code is left
    out, so changing the report keeps the parts."""
    import inspect

    from casadi_wake._util.layers import closure, import_graph, module_path

    h = hashlib.sha256()
    for obj in (_parts, run_task):
        h.update(inspect.getsource(obj).encode())
    roots = ("casadi_wake.closedloop.bounds", "casadi_wake.closedloop.simulate",
             "casadi_wake.closedloop.setup", "casadi_wake.closedloop.controllers")
    for mod in sorted(closure(roots, import_graph())):
        h.update(module_path(mod).read_bytes())
    return h.hexdigest()[:16]


def _non_default_setup(cfg: dict) -> str:
    """What in a study's set-up differs from the one this benchmark reruns ('' if nothing):
    the inflow apart from its length and TI, the wake transport, the controllers' exponent."""
    from casadi_wake.closedloop.inflow import InflowSpec

    base = InflowSpec().__dict__
    for key, val in cfg.get("inflow", {}).items():
        if key not in ("duration_s", "turbulence_intensity") and base.get(key) != val:
            return f"inflow {key} = {val} (default {base.get(key)})"
    for name, setup in cfg.get("setups", {}).items():
        if setup.get("advection_delay"):
            return f"set-up {name}: advection delay on"
        if setup.get("controller_power_exponent") != setup.get("plant_yaw_loss_exponent"):
            return (f"set-up {name}: controller yaw-loss exponent "
                    f"{setup.get('controller_power_exponent')} (the plant's is "
                    f"{setup.get('plant_yaw_loss_exponent')})")
    return ""


def _ci(x) -> tuple[float, float, float]:
    x = np.asarray(x, float)
    m = float(x.mean())
    if x.size < 2:
        return m, float("nan"), float("nan")
    h = float(stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / np.sqrt(x.size))
    return m, m - h, m + h


def _fmt(ci) -> str:
    return f"{ci[0]:+.3f} [{ci[1]:+.3f}, {ci[2]:+.3f}]"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", default="results/closed_loop")
    ap.add_argument("--peer-cache", default=None, metavar="DIR",
                    help="read the aligned runs from this peer cache where it has them")
    ap.add_argument("--plants", nargs="+", default=None)
    ap.add_argument("--seeds", type=int, default=None, help="the first N seeds of the reference")
    ap.add_argument("--hours", type=float, default=None,
                    help="shorter runs than the reference's (smoke tests; then only the "
                         "controllers run here are compared)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="results/closed_loop_bounds")
    args = ap.parse_args(argv)
    ref = Path(args.reference)
    for name in ("metadata.json", "runs.csv"):
        if not (ref / name).is_file():
            print(f"bench_bounds: --reference {ref}: no {name}", file=sys.stderr)
            return 2
    ref_meta = json.loads((ref / "metadata.json").read_text())
    cfg = ref_meta["config"]
    if cfg.get("floris", "defaults") != "defaults" or len(cfg["periods_min"]) != 1:
        print(f"bench_bounds: --reference {ref}: needs FLORIS's defaults and one period",
              file=sys.stderr)
        return 2
    odd = _non_default_setup(cfg)
    if odd:
        print(f"bench_bounds: --reference {ref}: {odd}; this benchmark reruns the default "
              "inflow, wake transport and yaw-loss exponent only", file=sys.stderr)
        return 2
    plants = chosen_plants("bench_bounds", args.plants, cfg)
    if plants is None:
        return 2
    ref_runs = pd.read_csv(ref / "runs.csv")
    seeds = sorted(ref_runs.seed.unique().tolist())[: args.seeds]
    hours = float(args.hours or cfg["hours"])
    full = hours == float(cfg["hours"])
    out = Path(args.out)
    mine = ("bounds.csv", "summary.md", "metadata.json")
    if any((out / n).exists() for n in mine):
        try:
            ours = json.loads((out / "metadata.json").read_text()).get("command") == COMMAND
        except (OSError, ValueError):
            ours = False
        if not ours:
            held = ", ".join(n for n in mine if (out / n).exists())
            print(f"bench_bounds: --out {out}: holds {held} not written by bench_bounds; "
                  "choose another folder", file=sys.stderr)
            return 2
    parts = out / "parts"
    parts.mkdir(parents=True, exist_ok=True)
    tag = hashlib.sha256(json.dumps([ref_meta.get("git_revision"), _code_digest(), hours,
                                     float(cfg["periods_min"][0])],
                                    sort_keys=True).encode()).hexdigest()[:12]
    tasks = [dict(plant=p, ti=float(t), seed=int(s), hours=hours,
                  period_min=float(cfg["periods_min"][0]), peer_cache=args.peer_cache)
             for p in plants for t in cfg["turbulence_intensities"] for s in seeds]

    def part_path(t):
        return parts / f"{t['plant']}_ti{t['ti']:g}_seed{t['seed']}_{tag}.json"

    todo = [t for t in tasks if not part_path(t).is_file()]
    t0 = time.perf_counter()
    print(f"bench_bounds: {len(tasks)} set-ups x seeds, {len(tasks) - len(todo)} already "
          f"done in {parts}", flush=True)
    with ProcessPoolExecutor(max(1, args.workers)) as pool:
        for task, row in zip(todo, pool.map(run_task, todo)):
            part_path(task).write_text(json.dumps(row) + "\n")   # written only when finished
            print(f"  {task['plant']} TI {task['ti']:g} seed {task['seed']}: done", flush=True)
    wall = time.perf_counter() - t0
    df = pd.DataFrame([json.loads(part_path(t).read_text()) for t in tasks])
    pivot = ref_runs.pivot_table(index=["plant", "turbulence_intensity", "seed"],
                                 columns="controller", values="energy").reset_index()
    pivot.columns = [c if c in ("plant", "turbulence_intensity", "seed") else f"ref_{c}"
                     for c in pivot.columns]
    df = df.merge(pivot, on=["plant", "turbulence_intensity", "seed"], how="left")
    for c in FROM_REFERENCE:                  # blank where the reference did not run it
        if f"ref_{c}" not in df:
            df[f"ref_{c}"] = np.nan
    if full:
        rel = np.abs(df.energy_aligned / df.ref_aligned - 1)
        if not np.all(rel < 1e-6):
            print(f"bench_bounds: aligned energies differ from {ref} by up to "
                  f"{rel.max():.1e}: not the reference's set-up or code", file=sys.stderr)
            return 1
    gains = {"oracle_aligned": df.energy_oracle_aligned, "causal_plant": df.energy_causal_plant}
    if full:
        for c in FROM_REFERENCE:
            gains[c] = df[f"ref_{c}"]
    for c, e in gains.items():
        df[f"gain_{c}_pct"] = 100 * (e / df.energy_aligned - 1)
    df.to_csv(out / "bounds.csv", index=False)
    meta = run_metadata(config=dict(vars(args), reference_revision=ref_meta.get("git_revision"),
                                    reference_config=cfg, seeds=seeds, hours=hours),
                        seeds=dict(inflow=seeds), command=COMMAND)
    (out / "metadata.json").write_text(json.dumps(meta, indent=2) + "\n")
    lines = [
        "# How much of the oracle's gain a causal controller can reach", "",
        f"`python studies/closed_loop_bounds.py` (git {meta['git_revision']}; reference "
        f"`{ref}` at git {ref_meta.get('git_revision')}), {hours:g} h x {len(seeds)} seeds per "
        f"plant and TI, T = {cfg['periods_min'][0]:g} min. Compute per run (mean over the "
        f"parts, {args.workers} worker(s)): oracle_aligned {df.wall_s_oracle_aligned.mean():.0f}"
        f" s, causal_plant {df.wall_s_causal_plant.mean():.0f} s; this run computed "
        f"{len(todo)} of the {len(tasks)} (plant, TI, seed) parts in {wall:.0f} s, the others "
        "were finished parts (keyed by the code that computes them). Gains over aligned, % of the "
        "non-reference energy, 95 % Student-t over seeds (paired on the same inflow).", "",
        "- `oracle_aligned`: nacelle at the coming window's mean, no offsets (the oracle's "
        "knowledge of the future mean alone);",
        "- `oracle - oracle_aligned`: the oracle's steering part;",
        "- `causal_plant`: the oracle's search in the plant itself over what the package's "
        "stochastic controllers know when they plan (the last window, widened by the "
        "persistence error): no model error, causal information.", ""]
    if full:
        lines += ["| plant | TI | oracle | oracle_aligned | oracle steering part | causal_plant "
                  "| floris_table | stochastic_parameters | sp / oracle | sp / steering part | "
                  "causal_plant / oracle | sp / causal_plant |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    else:
        lines += ["| plant | TI | oracle_aligned | causal_plant |", "|---|---|---|---|"]
    for (p, ti), g in df.groupby(["plant", "turbulence_intensity"], sort=False):
        oa, cp = _ci(g.gain_oracle_aligned_pct), _ci(g.gain_causal_plant_pct)
        if not full:
            lines.append(f"| {p} | {100 * ti:g} % | {_fmt(oa)} | {_fmt(cp)} |")
            continue
        orc, ft, sp = (_ci(g[f"gain_{c}_pct"]) for c in FROM_REFERENCE)
        steer = _ci(g.gain_oracle_pct - g.gain_oracle_aligned_pct)
        lines.append(f"| {p} | {100 * ti:g} % | {_fmt(orc)} | {_fmt(oa)} | {_fmt(steer)} | "
                     f"{_fmt(cp)} | {_fmt(ft)} | {_fmt(sp)} | {sp[0] / orc[0]:.0%} | "
                     f"{sp[0] / steer[0]:.0%} | {cp[0] / orc[0]:.0%} | {sp[0] / cp[0]:.0%} |")
    if full and df["ref_floris_table"].notna().all():
        lines += ["", "Paired against the FLORIS table controller (% of `floris_table`'s "
                  "non-reference energy; issue 20 asks of `stochastic_parameters` a 95 % "
                  "interval whose lower end is above -0.1 point):", "",
                  "| plant | TI | causal_plant vs floris_table | stochastic_parameters vs "
                  "floris_table |", "|---|---|---|---|"]
        for (p, ti), g in df.groupby(["plant", "turbulence_intensity"], sort=False):
            cp = _ci(100 * (g.energy_causal_plant / g.ref_floris_table - 1))
            sp = _ci(100 * (g.ref_stochastic_parameters / g.ref_floris_table - 1))
            lines.append(f"| {p} | {100 * ti:g} % | {_fmt(cp)} | {_fmt(sp)} |")
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
