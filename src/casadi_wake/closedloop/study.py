"""The paper's closed-loop study (its Tables 2-3 and Figs. 12-14) on the LES layout.

For every seed: one inflow; for every update period T and controller: one closed-loop run
against the plant. Outputs under ``out``: ``energy_ratio.csv`` / Table 3 analogue,
``robustness.csv`` / Table 2 analogue, ``runs.csv`` (per run: E_r, travel, saturation, wall
time), ``setpoints_<controller>.png`` (set-point vs update step per T), ``inflow.png``,
``summary.md`` and ``metadata.json``.
"""

from __future__ import annotations

import itertools
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ..runs.metadata import write_metadata
from ..runs.outputs import OutputSet
from .budget import check_study_size
from .controllers import RATE_DEG_S
from .inflow import generate_inflow
from .pairing import paired_table
from .report import summary_markdown
from .runner import make_controller, seed_runs  # noqa: F401 (make_controller: public here)
from .setup import PLANTS, make_plant, study_parts, window_direction_sd  # noqa: F401
from .simulate import setpoint_robustness
from .store import drop_store, load_task, save_task, study_fingerprint, task_name

def closed_loop_config(config=None, **keys):
    """The closed-loop section a study runs: ``config`` a
    ``ClosedLoopConfig`` (returned as it is), a
    ``RunConfig`` (its ``closed_loop``), a dict of
    ``[closed_loop]`` keys or None (the defaults), with ``keys`` replacing some of them;
    validated here, once (a ``ConfigError`` names the key)."""
    from ..config.schema import ClosedLoopConfig, RunConfig, parse

    if isinstance(config, RunConfig):
        config = config.closed_loop
    if isinstance(config, ClosedLoopConfig) and not keys:
        return config
    raw = config.model_dump() if isinstance(config, ClosedLoopConfig) else dict(config or {})
    return parse({"closed_loop": {**raw, **keys}}).closed_loop


def run_study(out, config=None, *, progress=True, overwrite: bool = False,
              restart: bool = False, resume: bool = False, inputs: dict | None = None,
              workers: int = 1, controller_options: dict | None = None,
              peer_cache=None) -> dict:
    """Run the study of ``config`` into ``out`` (an output set the command owns, committed at
    the end; an interrupted study leaves no result). Returns the tables and the summary text.

    ``config``: the ``[closed_loop]`` section (see ``closed_loop_config``: a
    ``ClosedLoopConfig``, a ``RunConfig``, a dict of its keys or None for the defaults),
    validated once: the plants (``PLANTS``) at every turbulence intensity (the inflow's
    and the plant's), the same seeds in each, every update period and controller; its
    ``controller_power_exponent`` is the ``cos^Pp`` yaw loss the controllers' model assumes
    (default: the plant's own, FLORIS turbine's ``cosine_loss_exponent_yaw``, a deliberate
    choice: the operator knows its turbine's yaw loss, the structural error left is the wake
    model); ``advection_delay``: the plant's wakes carry upstream yaw changes at the mean
    speed; ``floris``: the FLORIS plant's input (a FLORIS YAML or ``"defaults"``; the layout
    is the paper's with that turbine's rotor). ``workers``: run the (plant, turbulence, seed)
    tasks in parallel on a Dask local cluster of that many processes (each is independent:
    the same numbers as in-process; 1, the default: in-process). ``controller_options``:
    keyword arguments of every package controller (``
    ModelController``, e.g. ``{"tracking": TrackingSettings(...)}``), recorded in the
    metadata. ``resume``: continue an interrupted study in ``out`` with the same settings:
    every (plant, turbulence, seed) task it finished is stored as it finishes
    (``store``) and only the others run. ``peer_cache``: a folder
    in which the runs of ``aligned``, ``floris_table`` and ``oracle`` are stored and from
    which a later study with the same set-up reuses them
    (``peer_cache``; default: none). ``progress``: progress bars; ``overwrite``,
    ``restart``: the ``--overwrite`` / ``--restart`` flags of ``out`` (``OutputSet``);
    ``inputs``: ``{label: path}`` of the input files, refused inside ``out``.
    """
    cl = closed_loop_config(config)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a whole number >= 1, got {workers}")
    a = _arguments(cl)
    previous = _previous_run(out)
    fingerprint = study_fingerprint(
        hours=a["hours"], seeds=a["seeds"], periods_min=a["periods_min"],
        controllers=a["controllers"], plants=a["plants"], tis=a["tis"],
        advection_delay=a["advection_delay"], power_exponent=a["controller_power_exponent"],
        options=controller_options, floris_config=a["floris_config"])
    outputs = OutputSet(out, "closed-loop", resume=resume, restart=restart,
                        overwrite=overwrite, resumable=True, fingerprint=fingerprint,
                        inputs={**(inputs or {}), "--peer-cache": peer_cache})
    # (refused before any work; a peer cache inside --out too: a run may replace it)
    if peer_cache is not None:
        from .peer_cache import PeerCache

        PeerCache(peer_cache)                                  # a bad folder refused here
    check_study_size(a["hours"], a["seeds"], a["periods_min"], a["controllers"], a["plants"],
                     len(a["tis"]))
    with outputs as work:
        return _run_study(work, progress=progress, workers=workers, previous=previous,
                          options=controller_options, fingerprint=fingerprint,
                          peer_cache=peer_cache, **a)


def _arguments(cl) -> dict:
    """The study's settings from its validated section, as the runs take them."""
    return dict(hours=float(cl.hours), seeds=tuple(int(s) for s in cl.seed_list),
                periods_min=tuple(float(p) for p in cl.periods_min),
                controllers=tuple(cl.controllers), plants=tuple(cl.plant),
                tis=tuple(float(t) for t in cl.turbulence_intensity),
                advection_delay=bool(cl.advection_delay),
                controller_power_exponent=(None if cl.controller_power_exponent is None
                                           else float(cl.controller_power_exponent)),
                floris_config=cl.floris)


def _previous_run(out) -> dict | None:
    """The run a new study replaces (its paired table and metadata), to say what changed."""
    path = Path(out) / "paired.csv"
    if not path.is_file():
        return None
    try:
        import json

        meta = json.loads((Path(out) / "metadata.json").read_text())
        return dict(paired=pd.read_csv(path), metadata=meta)
    except (OSError, ValueError):
        return None


def _say_layout_ignored(plant, floris_config, farm) -> None:
    """The study runs on the paper's LES layout: a FLORIS YAML's own layout is not used (its
    turbine, wake model and settings are), and the user is told so."""
    if not plant.startswith("floris") or not isinstance(floris_config, (str, Path)) or \
            str(floris_config) == "defaults":
        return
    from ..bridges.floris import floris_model
    from ..runs.progress import log

    n = len(floris_model(floris_config).layout_x)
    log.warning("closed-loop: the study runs on the paper's LES layout (%d turbines); the "
                "%d-turbine layout in %s is not used (its turbine, wake model and settings "
                "are)", farm.n_turbines, n, Path(floris_config).name)


def study_into(work, config=None, *, progress=True, workers: int = 1,
               controller_options: dict | None = None) -> dict:
    """The study's files written into the folder ``work`` of an output set the caller owns
    (``OutputSet``): for scripts that add to the study's folder
    (``config`` as in ``run_study``)."""
    a = _arguments(closed_loop_config(config))
    check_study_size(a["hours"], a["seeds"], a["periods_min"], a["controllers"], a["plants"],
                     len(a["tis"]))
    Path(work).mkdir(parents=True, exist_ok=True)
    return _run_study(Path(work), progress=progress, workers=workers, previous=None,
                      options=controller_options, **a)


def seed_task(job: dict, plant: str, ti: float, seed: int) -> dict:
    """One seed's runs on a worker (everything rebuilt there from plain arguments), on one
    thread: the workers share the machine's cores."""
    one_thread_per_worker()
    farm, spec, plant_obj, model, ref, _ = study_parts(job["hours"], plant,
                                                        job["floris_config"],
                                                        job["power_exponent"], ti)
    peers = _peers(job["peer_cache"], plant)
    return seed_runs(seed, farm, spec, plant_obj, model, ref, job["periods_min"],
                      job["controllers"], job["advection_delay"],
                      floris_config=job["floris_config"], options=job["options"], peers=peers)


def _peers(folder, plant: str):
    """``(PeerCache, plant)`` for ``seed_runs``, or None without a cache folder."""
    if folder is None:
        return None
    from .peer_cache import PeerCache

    return PeerCache(folder), plant


def one_thread_per_worker() -> None:
    """CasADi's mapped evaluations and FLORIS's numexpr on one thread each."""
    from ..wake.graph import wake

    wake.MAX_THREADS = 1
    try:
        import numexpr

        numexpr.set_num_threads(1)
    except ImportError:  # pragma: no cover - FLORIS brings it
        pass


def _on_workers(job: dict, tasks, workers: int, bar, done=None) -> dict:
    """The (plant, TI, seed) tasks on a Dask local cluster of ``workers`` single-threaded
    processes (each task is independent, so the results equal the in-process ones);
    ``done(task, runs)`` is called as each one finishes."""
    from dask.distributed import as_completed

    from ..runs.dask import client as dask_client

    cluster, client = dask_client("local", workers)
    try:
        futures = {client.submit(seed_task, job, *t, pure=False): t for t in tasks}
        out = {}
        for fut in as_completed(futures):
            t = futures[fut]
            out[t] = fut.result()
            if done is not None:
                done(t, out[t])
            if bar is not None:
                bar.update(len(out[t]))
        return {t: out[t] for t in tasks}
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _run_study(out: Path, hours, seeds, periods_min, controllers, plants, progress,
               advection_delay=False, controller_power_exponent=None,
               floris_config="defaults", workers: int = 1, tis=(0.15,), previous=None,
               options=None, fingerprint: str = "", peer_cache=None) -> dict:
    """The study's runs and files in ``out`` (the settings validated by the caller)."""
    from ..plots.figures import plot_inflow
    from ..runs.progress import bar as make_bar
    from .analysis import update_table
    from .figures import plot_filter_trajectory, plot_predicted_vs_realised

    parts = {(p, ti): study_parts(hours, p, floris_config, controller_power_exponent, ti)
             for p in plants for ti in tis}
    setups = {}
    for (p, ti), (farm, spec, plant_obj, model, ref, pp) in parts.items():
        _say_layout_ignored(p, floris_config, farm)
        setups[(p, ti)] = dict(plant=plant_obj.describe(),
                               plant_yaw_loss_exponent=plant_obj.yaw_loss_exponent,
                               controller_power_exponent=pp, advection_delay=advection_delay,
                               inflow_turbulence_intensity=spec.turbulence_intensity,
                               actuation="nacelle held between updates (realised misalignment "
                                         "follows the wind); yaw drive 0.5 deg/s")
    t_all = time.perf_counter()
    tasks = [(p, ti, s) for p in plants for ti in tis for s in seeds]
    bar = make_bar(len(tasks) * len(periods_min) * len(controllers), "closed loop", "run",
                   enabled=progress, position=0)
    farm0, spec0 = parts[(plants[0], tis[0])][:2]
    plot_inflow(generate_inflow(farm0, spec0, seeds[0]), farm0, out / "inflow.png")
    job = dict(hours=hours, periods_min=periods_min, controllers=controllers,
               advection_delay=advection_delay, power_exponent=controller_power_exponent,
               floris_config=floris_config, options=options, peer_cache=peer_cache)
    from ..runs.progress import log

    stored = {t: load_task(out, task_name(*t), fingerprint) for t in tasks}
    stored = {t: r for t, r in stored.items() if r is not None}
    if stored:
        log.info("closed loop: %d of %d tasks resumed from the store", len(stored), len(tasks))
        bar.update(sum(len(r) for r in stored.values()))
    todo = [t for t in tasks if t not in stored]

    def done(t, runs):
        save_task(out, task_name(*t), runs, fingerprint)

    if workers > 1 and len(todo) > 1:
        fresh = _on_workers(job, todo, workers, bar, done)
    else:
        fresh = {}
        for p, ti, s in todo:
            farm, spec, plant_obj, model, ref, _ = parts[(p, ti)]
            fresh[(p, ti, s)] = seed_runs(s, farm, spec, plant_obj, model, ref,
                                           periods_min, controllers, advection_delay,
                                           progress, bar, floris_config, options,
                                           _peers(peer_cache, p))
            done((p, ti, s), fresh[(p, ti, s)])
    per_task = {t: stored[t] if t in stored else fresh[t] for t in tasks}
    runs, results = [], {}
    for (p, ti, seed), runs_of_seed in per_task.items():
        for (period, kind), res in runs_of_seed.items():
            results[(p, ti, seed, period, kind)] = res
            runs.append(dict(plant=p, turbulence_intensity=ti, seed=seed, period_min=period,
                             controller=kind, energy=res.energy(),
                             energy_ratio=res.energy_ratio(), yaw_travel_deg=res.yaw_travel_deg(),
                             rate_saturation=res.saturation_fraction(RATE_DEG_S),
                             updates=len(res.update_time_s), wall_time_s=res.wall_time_s,
                             from_peer_cache=res.from_cache))
    bar.close()
    drop_store(out)                 # the per-second arrays are not part of the result
    wall = time.perf_counter() - t_all
    runs = pd.DataFrame(runs)
    keys = ["plant", "turbulence_intensity", "seed", "period_min"]
    base = runs[runs.controller == "aligned"].set_index(keys)
    for metric in ("energy", "energy_ratio"):
        runs[f"{metric}_gain_vs_aligned_pct"] = [
            100 * (getattr(r, metric) / base[metric].loc[tuple(getattr(r, k) for k in keys)] - 1)
            if tuple(getattr(r, k) for k in keys) in base.index else np.nan
            for r in runs.itertuples()]
    runs.to_csv(out / "runs.csv", index=False)
    group = ["plant", "turbulence_intensity", "controller", "period_min"]
    er = runs.groupby(group, sort=False).agg(
        energy_ratio_mean=("energy_ratio", "mean"), energy_ratio_sd=("energy_ratio", "std"),
        gain_pct_mean=("energy_gain_vs_aligned_pct", "mean"),
        gain_pct_sd=("energy_gain_vs_aligned_pct", "std"),
        travel_deg=("yaw_travel_deg", "mean"), saturation=("rate_saturation", "mean"),
        n_seeds=("seed", "nunique")).reset_index()
    er.to_csv(out / "energy_ratio.csv", index=False)
    rob = []
    for (p, ti) in parts:
        for kind in controllers:
            if kind == "aligned":
                continue
            for ta, tb in itertools.combinations(periods_min, 2):  # none for a single period
                vals = [setpoint_robustness(results[(p, ti, s, ta, kind)],
                                            results[(p, ti, s, tb, kind)]) for s in seeds]
                rob.append(dict(plant=p, turbulence_intensity=ti, controller=kind,
                                periods=f"{ta:g} vs {tb:g}",
                                dgamma_deg2_mean=_nan_stat(np.mean, vals),
                                dgamma_deg2_sd=_nan_stat(lambda x: np.std(x, ddof=1), vals, 2)))
    rob = pd.DataFrame(rob, columns=["plant", "turbulence_intensity", "controller", "periods",
                                     "dgamma_deg2_mean", "dgamma_deg2_sd"])
    rob.to_csv(out / "robustness.csv", index=False)
    paired = paired_table(runs)
    paired.to_csv(out / "paired.csv", index=False)
    updates = update_table(results)
    updates.to_csv(out / "updates.csv", index=False)
    from ..plots.figures import plot_setpoint_steps

    for kind in controllers:
        if kind != "aligned":
            p, ti = plants[0], tis[0]
            plot_setpoint_steps({per: results[(p, ti, seeds[0], per, kind)]
                                 for per in periods_min}, farm0, out / f"setpoints_{kind}.png",
                                kind)
    plot_filter_trajectory(updates, out / "filter_trajectory.png")
    plot_predicted_vs_realised(updates, out / "predicted_vs_realised.png")
    setup = setups[(plants[0], tis[0])]
    write_metadata(out, config=dict(hours=hours, periods_min=list(periods_min),
                                    controllers=list(controllers), plants=list(plants),
                                    turbulence_intensities=list(tis), inflow=spec0.__dict__,
                                    layout="les", setups={f"{p} TI {ti:g}": v for (p, ti), v
                                                          in setups.items()},
                                    floris=str(floris_config),
                                    controller_options={k: repr(v) for k, v in
                                                        (options or {}).items()},
                                    peer_cache=None if peer_cache is None else str(peer_cache),
                                    runs_from_peer_cache=int(runs.from_peer_cache.sum())),
                   seeds={"inflow": list(seeds), "filter": "the inflow seed of each run"},
                   command="closed-loop")
    summary = summary_markdown(er, rob, runs, paired, setups, hours, seeds, wall, updates,
                               previous)
    (out / "summary.md").write_text(summary)
    return dict(runs=runs, energy_ratio=er, robustness=rob, results=results, wall_s=wall,
                summary=summary, paired=paired, setup=setup, updates=updates)


def _nan_stat(fn, vals, need: int = 1) -> float:
    """``fn`` over the finite values, NaN (without a warning) when fewer than ``need``."""
    v = np.asarray(vals, float)
    v = v[np.isfinite(v)]
    return float(fn(v)) if v.size >= need else np.nan


def chosen_plants(tool: str, requested, cfg: dict) -> list | None:
    """The plants a tool that reruns a finished study (``bench_sweep``, ``closed_loop_bounds``)
    reruns: ``requested`` (``--plants``) or all of the study's (``cfg``, its
    metadata's config); None after a one-line error naming those not in the study."""
    import sys

    plants = list(requested or cfg["plants"])
    unknown = sorted(set(plants) - set(cfg["plants"]))
    if unknown:
        print(f"{tool}: --plants {' '.join(unknown)}: not in the reference's plants "
              f"({', '.join(cfg['plants'])})", file=sys.stderr)
        return None
    return plants
