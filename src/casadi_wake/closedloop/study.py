"""The paper's closed-loop study (its Tables 2-3 and Figs. 12-14) on the LES layout.

For every seed: one inflow; for every update period T and controller: one closed-loop run
against the plant. Outputs under ``out``: ``energy_ratio.csv`` / Table 3 analogue,
``robustness.csv`` / Table 2 analogue, ``runs.csv`` (per run: E_r, travel, saturation, wall
time), ``setpoints_<controller>.png`` (set-point vs update step per T), ``inflow.png``,
``summary.md`` and ``metadata.json``.
"""

from __future__ import annotations

import itertools
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ..farm import WindFarm
from ..metadata import write_metadata
from ..outputs import OutputSet
from ..statistics import paired_summary
from ..model import LiftingLineModel
from .controllers import CONTROLLERS, Controller
from .inflow import InflowSpec, generate_inflow
from .plant import FlorisPlant, ModelPlant, floris_rotor_diameter
from .report import summary_markdown
from .simulate import setpoint_robustness, simulate

PERIODS_MIN = (12.5, 18.75, 25.0)
RATE_DEG_S = Controller.rate_deg_s     # the controllers' yaw drive (deg/s)

#: Measured wall seconds per simulated hour of one run (one controller, one update period) on
#: a 2-core machine, in-process: FLORIS from a 4-seed x 3-h study at T = 12.5 min (git
#: 0a75e36, 179 s; FLORIS's numexpr and CasADi's mapped evaluations already use both cores,
#: which is why ``workers=2`` took 200 s there), the own model from a 1-h run. The estimate
#: before a long study is their sum over its runs.
SECONDS_PER_RUN_HOUR = {
    "floris": {"aligned": 2.3, "deterministic": 2.7, "stochastic_conditions": 3.2,
               "stochastic_parameters": 6.5},
    "model": {"aligned": 0.25, "deterministic": 0.5, "stochastic_conditions": 0.7,
              "stochastic_parameters": 4.3}}
ESTIMATE_SAY_S = 600.0        # a study estimated longer than this says so before it starts


def estimate_cost(hours: float, n_seeds: int, periods_min, controllers, plant: str,
                  n_turbines: int = 9) -> tuple[float, float]:
    """``(seconds, bytes)`` a study will take: wall time from :data:`SECONDS_PER_RUN_HOUR`
    and the memory of the 1-s arrays it keeps (the inflow of one seed, three (T, N) series per
    run of every seed, 8 bytes each) plus about 400 MB of libraries."""
    rates = SECONDS_PER_RUN_HOUR.get(plant, SECONDS_PER_RUN_HOUR["floris"])
    per_hour = sum(rates.get(c, 4.3) for c in controllers) * len(periods_min)
    seconds = 5.0 + hours * n_seeds * per_hour
    samples = hours * 3600.0 * n_turbines * 8.0
    runs = n_seeds * len(periods_min) * len(controllers)
    return seconds, 4.0e8 + samples * (2 + 3 * runs)


def _memory_bytes() -> float | None:
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def check_study_size(hours, seeds, periods_min, controllers, plant) -> tuple[float, float]:
    """Refuse a study in which no controller ever updates, or whose arrays would not fit in
    this machine's memory; say the estimate of one longer than :data:`ESTIMATE_SAY_S`."""
    shortest = min(periods_min)
    if hours * 60.0 < shortest:
        raise ValueError(f"--hours {hours:g} ({hours * 60:g} min) is shorter than the shortest "
                         f"update period ({shortest:g} min): no controller would ever update; "
                         f"give at least {shortest / 60:.3g} h")
    sec, mem = estimate_cost(hours, len(seeds), periods_min, controllers, plant)
    total = _memory_bytes()
    if total is not None and mem > 0.8 * total:
        raise ValueError(f"this study would keep about {mem / 1e9:.1f} GB of 1-s series "
                         f"({hours:g} h x {len(seeds)} seeds x {len(periods_min)} periods x "
                         f"{len(controllers)} controllers); the machine has "
                         f"{total / 1e9:.1f} GB: run fewer hours or seeds per study")
    if sec > ESTIMATE_SAY_S:
        from ..progress import log

        log.warning("closed-loop: estimated %.0f min and %.1f GB for %g h x %d seeds x %d "
                    "periods x %d controllers on the %s plant (Ctrl-C stops it)", sec / 60,
                    mem / 1e9, hours, len(seeds), len(periods_min), len(controllers), plant)
    return sec, mem


def make_plant(name: str, farm: WindFarm, spec: InflowSpec, kw: float = 0.06,
               sigma0: float = 0.25, floris_config="defaults"):
    """The plant, set up like the inflow it is driven by (its turbulence intensity);
    ``floris_config``: a FLORIS input YAML, a ``FlorisModel`` or ``"defaults"``."""
    if name == "floris":
        return FlorisPlant(farm, turbulence_intensity=spec.turbulence_intensity,
                           config=floris_config)
    if name == "model":
        return ModelPlant(farm, LiftingLineModel(), kw=lambda t: kw * (1 + 0.2 * np.sin(
            2 * np.pi * t / 5400.0)), sigma0=sigma0)
    raise ValueError(f"unknown plant {name!r}; choose 'floris' or 'model'")


def run_study(out, hours: float = 9.0, seeds=(0,), periods_min=PERIODS_MIN,
              controllers=CONTROLLERS, plant: str = "floris", progress=True,
              advection_delay: bool = False, controller_power_exponent: float | None = None,
              floris_config="defaults", overwrite: bool = False, restart: bool = False,
              inputs: dict | None = None, workers: int = 1) -> dict:
    """Run the study into ``out`` (an output set the command owns, committed at the end; an
    interrupted study leaves no result). Returns the tables and the summary text.

    ``controller_power_exponent``: the ``cos^Pp`` yaw loss the controllers' model assumes;
    default: the plant's own (FLORIS turbine's ``cosine_loss_exponent_yaw``), a deliberate
    choice: the operator knows its turbine's yaw loss, the structural error left is the wake
    model. ``advection_delay``: the plant's wakes carry upstream yaw changes at the mean speed.
    ``floris_config``: the FLORIS plant's input (a FLORIS YAML, a ``FlorisModel`` or
    ``"defaults"``); the layout is the paper's with that turbine's rotor. ``workers``: run the
    seeds in parallel on a Dask local cluster of that many processes (each seed is
    independent: the same numbers as in-process; 1, the default: in-process).
    """
    seeds = tuple(int(s) for s in seeds)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a whole number >= 1, got {workers}")
    if not seeds:
        raise ValueError("seeds must name at least one inflow seed, got none")
    if not periods_min:
        raise ValueError("periods_min must name at least one update period, got none")
    if not hours > 0:
        raise ValueError(f"hours must be > 0, got {hours:g}")
    outputs = OutputSet(out, "closed-loop", restart=restart, overwrite=overwrite,
                        resumable=False, inputs=inputs)        # refused before any work
    check_study_size(hours, seeds, periods_min, controllers, plant)
    with outputs as work:
        return _run_study(work, hours, seeds, tuple(periods_min), tuple(controllers), plant,
                          progress, advection_delay, controller_power_exponent, floris_config,
                          workers)


def _say_layout_ignored(plant, floris_config, farm) -> None:
    """The study runs on the paper's LES layout: a FLORIS YAML's own layout is not used (its
    turbine, wake model and settings are), and the user is told so."""
    if plant != "floris" or not isinstance(floris_config, (str, Path)) or \
            str(floris_config) == "defaults":
        return
    from ..floris import floris_model
    from ..progress import log

    n = len(floris_model(floris_config).layout_x)
    log.warning("closed-loop: the study runs on the paper's LES layout (%d turbines); the "
                "%d-turbine layout in %s is not used (its turbine, wake model and settings "
                "are)", farm.n_turbines, n, Path(floris_config).name)


def study_into(work, hours: float = 9.0, seeds=(0,), periods_min=PERIODS_MIN,
               controllers=CONTROLLERS, plant: str = "floris", progress=True,
               advection_delay: bool = False, controller_power_exponent: float | None = None,
               floris_config="defaults", workers: int = 1) -> dict:
    """The study's files written into the folder ``work`` of an output set the caller owns
    (:class:`~casadi_wake.outputs.OutputSet`): for scripts that add to the study's folder."""
    seeds = tuple(int(s) for s in seeds)
    check_study_size(hours, seeds, periods_min, controllers, plant)
    Path(work).mkdir(parents=True, exist_ok=True)
    return _run_study(Path(work), hours, seeds, tuple(periods_min), tuple(controllers), plant,
                      progress, advection_delay, controller_power_exponent, floris_config,
                      workers)


def _seed_runs(seed, farm, spec, plant_obj, model, ref, periods_min, controllers,
               advection_delay, progress=False, bar=None) -> dict:
    """Every (period, controller) run of one inflow seed: ``{(period, kind): LoopResult}``."""
    from ..progress import bar as make_bar
    from ..progress import log

    inflow = generate_inflow(farm, spec, seed)
    out = {}
    for period, kind in itertools.product(periods_min, controllers):
        ctl = Controller(kind, farm, model, ref, seed=seed)
        inner = make_bar(int(inflow.time_s.size), f"{kind}, {period:g} min, seed {seed}",
                         "s", enabled=progress, position=1)
        res = simulate(inflow, plant_obj, ctl, period, advection_delay=advection_delay,
                       progress=lambda k, n, b=inner: b.update(max(0, k - b.n)))
        inner.close()
        log.debug("closed loop %s, %g min, seed %d: energy ratio %.4f (%.1f s)", kind,
                  period, seed, res.energy_ratio(), res.wall_time_s)
        out[(period, kind)] = res
        if bar is not None:
            bar.update()
    return out


def _study_parts(hours, plant, floris_config, power_exponent=None):
    """The study's farm, inflow spec, plant, controllers' model and reference index."""
    # the farm's rotor is the plant turbine's (FLORIS's NREL 5 MW: 125.88 m)
    farm = WindFarm.les_layout(floris_rotor_diameter(floris_config) if plant == "floris"
                               else 126.0)
    spec = InflowSpec(duration_s=int(round(hours * 3600)))
    plant_obj = make_plant(plant, farm, spec, floris_config=floris_config)
    pp = (plant_obj.yaw_loss_exponent if power_exponent is None else float(power_exponent))
    model = LiftingLineModel(negative_kw="allow", power_exponent=pp)
    return farm, spec, plant_obj, model, farm.names.index("R"), pp


def seed_task(job: dict, seed: int) -> dict:
    """One seed's runs on a worker (everything rebuilt there from plain arguments), on one
    thread: the workers share the machine's cores."""
    one_thread_per_worker()
    farm, spec, plant_obj, model, ref, _ = _study_parts(job["hours"], job["plant"],
                                                        job["floris_config"],
                                                        job["power_exponent"])
    return _seed_runs(seed, farm, spec, plant_obj, model, ref, job["periods_min"],
                      job["controllers"], job["advection_delay"])


def one_thread_per_worker() -> None:
    """CasADi's mapped evaluations and FLORIS's numexpr on one thread each."""
    from ..graph import wake

    wake.MAX_THREADS = 1
    try:
        import numexpr

        numexpr.set_num_threads(1)
    except ImportError:  # pragma: no cover - FLORIS brings it
        pass


def _on_workers(job: dict, seeds, workers: int, bar) -> dict:
    """The seeds' runs on a Dask local cluster of ``workers`` single-threaded processes (each
    seed is independent, so the results equal the in-process ones)."""
    from ..tables.engine import _client

    cluster, client = _client("local", workers)
    try:
        futures = {seed: client.submit(seed_task, job, seed, pure=False) for seed in seeds}
        out = {}
        for seed, fut in futures.items():
            out[seed] = fut.result()
            if bar is not None:
                bar.update(len(out[seed]))
        return out
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _run_study(out: Path, hours, seeds, periods_min, controllers, plant, progress,
               advection_delay=False, controller_power_exponent=None,
               floris_config="defaults", workers: int = 1) -> dict:
    farm, spec, plant_obj, model, ref, pp = _study_parts(hours, plant, floris_config,
                                                         controller_power_exponent)
    _say_layout_ignored(plant, floris_config, farm)
    setup = dict(plant=plant_obj.describe(), plant_yaw_loss_exponent=plant_obj.yaw_loss_exponent,
                 controller_power_exponent=pp, advection_delay=advection_delay,
                 inflow_turbulence_intensity=spec.turbulence_intensity,
                 actuation="nacelle held between updates (realised misalignment follows the "
                           "wind); yaw drive 0.5 deg/s")
    runs, results = [], {}
    t_all = time.perf_counter()
    from ..progress import bar as make_bar

    bar = make_bar(len(seeds) * len(periods_min) * len(controllers), "closed loop", "run",
                   enabled=progress, position=0)
    from ..plotting import plot_inflow

    plot_inflow(generate_inflow(farm, spec, seeds[0]), farm, out / "inflow.png")
    job = dict(hours=hours, periods_min=periods_min, controllers=controllers, plant=plant,
               advection_delay=advection_delay, power_exponent=pp,
               floris_config=floris_config)
    if workers > 1 and len(seeds) > 1:
        per_seed = _on_workers(job, seeds, workers, bar)
    else:
        per_seed = {}
        for seed in seeds:
            per_seed[seed] = _seed_runs(seed, farm, spec, plant_obj, model, ref, periods_min,
                                        controllers, advection_delay, progress, bar)
    for seed in seeds:
        for (period, kind), res in per_seed[seed].items():
            results[(seed, period, kind)] = res
            runs.append(dict(seed=seed, period_min=period, controller=kind,
                             energy_ratio=res.energy_ratio(), yaw_travel_deg=res.yaw_travel_deg(),
                             rate_saturation=res.saturation_fraction(RATE_DEG_S),
                             updates=len(res.update_time_s), wall_time_s=res.wall_time_s))
    bar.close()
    wall = time.perf_counter() - t_all
    runs = pd.DataFrame(runs)
    runs.to_csv(out / "runs.csv", index=False)
    base = runs[runs.controller == "aligned"].set_index(["seed", "period_min"]).energy_ratio
    runs["gain_vs_aligned_pct"] = [100 * (r.energy_ratio / base.loc[(r.seed, r.period_min)] - 1)
                                   if (r.seed, r.period_min) in base.index else np.nan
                                   for r in runs.itertuples()]
    er = runs.groupby(["controller", "period_min"]).agg(
        energy_ratio_mean=("energy_ratio", "mean"), energy_ratio_sd=("energy_ratio", "std"),
        gain_pct_mean=("gain_vs_aligned_pct", "mean"), gain_pct_sd=("gain_vs_aligned_pct", "std"),
        travel_deg=("yaw_travel_deg", "mean"), saturation=("rate_saturation", "mean"),
        n_seeds=("seed", "nunique")).reset_index()
    er.to_csv(out / "energy_ratio.csv", index=False)
    rob = []
    for kind in controllers:
        if kind == "aligned":
            continue
        for ta, tb in itertools.combinations(periods_min, 2):  # none for a single period
            vals = [setpoint_robustness(results[(s, ta, kind)], results[(s, tb, kind)])
                    for s in seeds]
            rob.append(dict(controller=kind, periods=f"{ta:g} vs {tb:g}",
                            dgamma_deg2_mean=_nan_stat(np.mean, vals),
                            dgamma_deg2_sd=_nan_stat(lambda x: np.std(x, ddof=1), vals, 2)))
    rob = pd.DataFrame(rob, columns=["controller", "periods", "dgamma_deg2_mean",
                                     "dgamma_deg2_sd"])
    rob.to_csv(out / "robustness.csv", index=False)
    paired = paired_table(runs)
    paired.to_csv(out / "paired.csv", index=False)
    from ..plotting import plot_setpoint_steps

    for kind in controllers:
        if kind != "aligned":
            plot_setpoint_steps({p: results[(seeds[0], p, kind)] for p in periods_min}, farm,
                                out / f"setpoints_{kind}.png", kind)
    write_metadata(out, config=dict(hours=hours, periods_min=list(periods_min),
                                    controllers=list(controllers), plant=plant,
                                    inflow=spec.__dict__, layout="les", setup=setup),
                   seeds={"inflow": list(seeds)}, command="closed-loop")
    summary = summary_markdown(er, rob, runs, paired, setup, hours, seeds, wall)
    (out / "summary.md").write_text(summary)
    return dict(runs=runs, energy_ratio=er, robustness=rob, results=results, wall_s=wall,
                summary=summary, paired=paired, setup=setup)


PAIRS = (("deterministic", "aligned"), ("stochastic_conditions", "aligned"),
         ("stochastic_parameters", "aligned"), ("stochastic_conditions", "deterministic"),
         ("stochastic_parameters", "deterministic"),
         ("stochastic_parameters", "stochastic_conditions"))


def paired_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Paired differences of E_r between controllers in the same inflow (same seed and T), in
    percent of the second controller's E_r: mean, 95 % t-interval, paired t and Wilcoxon
    p-values over seeds."""
    rows = []
    er = runs.set_index(["seed", "period_min", "controller"]).energy_ratio
    for period in sorted(runs.period_min.unique()):
        for a, b in PAIRS:
            seeds = [s for s in runs.seed.unique() if (s, period, a) in er.index
                     and (s, period, b) in er.index]
            if not seeds:
                continue
            d = [100 * (er[(s, period, a)] / er[(s, period, b)] - 1) for s in seeds]
            rows.append(dict(period_min=period, controller=a, versus=b,
                             **{f"diff_pct_{k}" if k not in ("n",) else "n_seeds": v
                                for k, v in paired_summary(d).items()}))
    return pd.DataFrame(rows)


def _nan_stat(fn, vals, need: int = 1) -> float:
    """``fn`` over the finite values, NaN (without a warning) when fewer than ``need``."""
    v = np.asarray(vals, float)
    v = v[np.isfinite(v)]
    return float(fn(v)) if v.size >= need else np.nan
