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

from ..metadata import write_metadata
from ..outputs import OutputSet
from .budget import check_study_size
from .controllers import CONTROLLERS, Controller
from .inflow import generate_inflow
from .pairing import paired_table
from .report import summary_markdown
from .setup import PLANTS, _seed_runs, _study_parts
from .setup import make_controller, make_plant, window_direction_sd  # noqa: F401 (public here)
from .simulate import setpoint_robustness
from .store import drop_store, load_task, save_task, study_fingerprint, task_name

PERIODS_MIN = (12.5, 18.75, 25.0)
RATE_DEG_S = Controller.rate_deg_s     # the controllers' yaw drive (deg/s)

def _as_tuple(x, kind=str) -> tuple:
    return (kind(x),) if isinstance(x, (str, int, float)) else tuple(kind(a) for a in x)


def run_study(out, hours: float = 9.0, seeds=(0,), periods_min=PERIODS_MIN,
              controllers=CONTROLLERS, plant="floris", progress=True,
              advection_delay: bool = False, controller_power_exponent: float | None = None,
              floris_config="defaults", overwrite: bool = False, restart: bool = False,
              inputs: dict | None = None, workers: int = 1,
              turbulence_intensity=0.15, controller_options: dict | None = None,
              resume: bool = False, peer_cache=None) -> dict:
    """Run the study into ``out`` (an output set the command owns, committed at the end; an
    interrupted study leaves no result). Returns the tables and the summary text.

    ``plant``: one plant name or several (:data:`PLANTS`); ``turbulence_intensity``: one value
    or several (fractions): the study runs every plant at every turbulence intensity (the
    inflow's and the plant's), the same seeds in each. ``controller_power_exponent``: the
    ``cos^Pp`` yaw loss the controllers' model assumes; default: the plant's own (FLORIS
    turbine's ``cosine_loss_exponent_yaw``), a deliberate choice: the operator knows its
    turbine's yaw loss, the structural error left is the wake model. ``advection_delay``: the
    plant's wakes carry upstream yaw changes at the mean speed. ``floris_config``: the FLORIS
    plant's input (a FLORIS YAML, a ``FlorisModel`` or ``"defaults"``); the layout is the
    paper's with that turbine's rotor. ``workers``: run the (plant, turbulence, seed) tasks in
    parallel on a Dask local cluster of that many processes (each is independent: the same
    numbers as in-process; 1, the default: in-process). ``controller_options``: keyword
    arguments of every package controller (:class:`~casadi_wake.closedloop.Controller`, e.g.
    ``{"tracking": TrackingSettings(...)}``), recorded in the metadata. ``resume``: continue
    an interrupted study in ``out`` with the same settings: every (plant, turbulence, seed)
    task it finished is stored as it finishes (:mod:`~casadi_wake.closedloop.store`) and
    only the others run. ``peer_cache``: a folder in which the runs of ``aligned``,
    ``floris_table`` and ``oracle`` are stored and from which a later study with the same set-up
    reuses them (:mod:`~casadi_wake.closedloop.peer_cache`; default: none).
    """
    seeds = tuple(int(s) for s in seeds)
    plants = _as_tuple(plant)
    tis = _as_tuple(turbulence_intensity, float)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a whole number >= 1, got {workers}")
    if not seeds:
        raise ValueError("seeds must name at least one inflow seed, got none")
    if not periods_min:
        raise ValueError("periods_min must name at least one update period, got none")
    for p in periods_min:
        if not float(p) * 60.0 >= 2.0:
            raise ValueError(f"periods_min = {p:g}: an update period must be at least 2 s "
                             f"(0.0333 min)")
    if not hours > 0:
        raise ValueError(f"hours must be > 0, got {hours:g}")
    for p in plants:
        if p not in PLANTS:
            raise ValueError(f"unknown plant {p!r}; choose from {', '.join(PLANTS)}")
    for ti in tis:
        if not 0.0 < ti < 0.5:
            raise ValueError(f"turbulence_intensity must lie in (0, 0.5), got {ti:g}")
    for c in controllers:
        if c not in CONTROLLERS:
            raise ValueError(f"unknown controller {c!r}; choose from {', '.join(CONTROLLERS)}")
    previous = _previous_run(out)
    fingerprint = study_fingerprint(
        hours=hours, seeds=tuple(seeds), periods_min=tuple(periods_min),
        controllers=tuple(controllers), plants=plants, tis=tis, advection_delay=advection_delay,
        power_exponent=controller_power_exponent, options=controller_options,
        floris_config=floris_config)
    outputs = OutputSet(out, "closed-loop", resume=resume, restart=restart,
                        overwrite=overwrite, resumable=True, fingerprint=fingerprint,
                        inputs={**(inputs or {}), "--peer-cache": peer_cache})
    # (refused before any work; a peer cache inside --out too: a run may replace it)
    if peer_cache is not None:
        from .peer_cache import PeerCache

        PeerCache(peer_cache)                                  # a bad folder refused here
    check_study_size(hours, seeds, periods_min, controllers, plants, len(tis))
    with outputs as work:
        return _run_study(work, hours, seeds, tuple(periods_min), tuple(controllers), plants,
                          progress, advection_delay, controller_power_exponent, floris_config,
                          workers, tis, previous, controller_options, fingerprint, peer_cache)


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
    from ..floris import floris_model
    from ..progress import log

    n = len(floris_model(floris_config).layout_x)
    log.warning("closed-loop: the study runs on the paper's LES layout (%d turbines); the "
                "%d-turbine layout in %s is not used (its turbine, wake model and settings "
                "are)", farm.n_turbines, n, Path(floris_config).name)


def study_into(work, hours: float = 9.0, seeds=(0,), periods_min=PERIODS_MIN,
               controllers=CONTROLLERS, plant="floris", progress=True,
               advection_delay: bool = False, controller_power_exponent: float | None = None,
               floris_config="defaults", workers: int = 1, turbulence_intensity=0.15,
               controller_options: dict | None = None) -> dict:
    """The study's files written into the folder ``work`` of an output set the caller owns
    (:class:`~casadi_wake.outputs.OutputSet`): for scripts that add to the study's folder."""
    seeds = tuple(int(s) for s in seeds)
    plants, tis = _as_tuple(plant), _as_tuple(turbulence_intensity, float)
    check_study_size(hours, seeds, periods_min, controllers, plants, len(tis))
    Path(work).mkdir(parents=True, exist_ok=True)
    return _run_study(Path(work), hours, seeds, tuple(periods_min), tuple(controllers), plants,
                      progress, advection_delay, controller_power_exponent, floris_config,
                      workers, tis, None, controller_options)


def seed_task(job: dict, plant: str, ti: float, seed: int) -> dict:
    """One seed's runs on a worker (everything rebuilt there from plain arguments), on one
    thread: the workers share the machine's cores."""
    one_thread_per_worker()
    farm, spec, plant_obj, model, ref, _ = _study_parts(job["hours"], plant,
                                                        job["floris_config"],
                                                        job["power_exponent"], ti)
    peers = _peers(job["peer_cache"], plant)
    return _seed_runs(seed, farm, spec, plant_obj, model, ref, job["periods_min"],
                      job["controllers"], job["advection_delay"],
                      floris_config=job["floris_config"], options=job["options"], peers=peers)


def _peers(folder, plant: str):
    """``(PeerCache, plant)`` for :func:`_seed_runs`, or None without a cache folder."""
    if folder is None:
        return None
    from .peer_cache import PeerCache

    return PeerCache(folder), plant


def one_thread_per_worker() -> None:
    """CasADi's mapped evaluations and FLORIS's numexpr on one thread each."""
    from ..graph import wake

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

    from ..tables.engine import _client

    cluster, client = _client("local", workers)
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
    from ..plotting import plot_inflow
    from ..progress import bar as make_bar
    from .analysis import update_table
    from .figures import plot_filter_trajectory, plot_predicted_vs_realised

    parts = {(p, ti): _study_parts(hours, p, floris_config, controller_power_exponent, ti)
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
    from ..progress import log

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
            fresh[(p, ti, s)] = _seed_runs(s, farm, spec, plant_obj, model, ref,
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
    from ..plotting import plot_setpoint_steps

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
