"""One closed-loop set-up and one seed's runs: the plant, the controllers' model, the
controllers (the peers with their plant or FLORIS table) and the loop over periods and
controllers (split from :mod:`casadi_wake.closedloop.study`, which orchestrates the study).

The runs of ``aligned``, ``floris_table`` and ``oracle`` are determined by this module, the
loop and the plant (a peer cache keys them by these modules' source:
:mod:`~casadi_wake.closedloop.peer_cache`).
"""

from __future__ import annotations

import itertools

import numpy as np

from ..farm import WindFarm
from ..model import LiftingLineModel
from .controllers import PACKAGE_CONTROLLERS, Controller
from .inflow import InflowSpec, generate_inflow
from .plant import FlorisPlant, ModelPlant, floris_rotor_diameter
from .simulate import simulate

PLANTS = ("floris", "floris-cc", "model")


def make_plant(name: str, farm: WindFarm, spec: InflowSpec, kw: float = 0.06,
               sigma0: float = 0.25, floris_config="defaults"):
    """The plant, set up like the inflow it is driven by (its turbulence intensity);
    ``floris_config``: a FLORIS input YAML, a ``FlorisModel`` or ``"defaults"``. ``floris``
    runs that configuration's wake model (FLORIS's defaults: GCH); ``floris-cc`` the same
    configuration with FLORIS's cumulative-curl velocity model."""
    if name in ("floris", "floris-cc"):
        return FlorisPlant(farm, turbulence_intensity=spec.turbulence_intensity,
                           config=floris_config,
                           velocity_model="cc" if name == "floris-cc" else None)
    if name == "model":
        return ModelPlant(farm, LiftingLineModel(), kw=lambda t: kw * (1 + 0.2 * np.sin(
            2 * np.pi * t / 5400.0)), sigma0=sigma0)
    raise ValueError(f"unknown plant {name!r}; choose from {', '.join(PLANTS)}")


def make_controller(kind, farm, model, ref, seed, plant_obj, spec, floris_config="defaults",
                    options: dict | None = None):
    """One controller for one run; the peers get their plant (oracle) or their FLORIS table
    (built once per set-up and cached in the process)."""
    extra = {}
    if kind in PACKAGE_CONTROLLERS:
        extra.update(options or {})
    if kind == "oracle":
        extra["plant"] = plant_obj
    elif kind == "floris_table":
        from .peers import floris_table

        # the FLORIS user's table: GCH defaults (of the plant's input file), the plant's TI,
        # wd_std = the inflow's 10-min spread of the farm-mean direction, directions over the
        # inflow's range
        half = 2.0 * np.ceil(2.0 * np.hypot(spec.drift_sd_deg, spec.direction_sd_deg))
        half = max(half, 20.0)
        extra["table"] = floris_table(
            farm, spec.turbulence_intensity, window_direction_sd(farm, spec), ref,
            directions_deg=np.arange(spec.mean_direction_deg - half,
                                     spec.mean_direction_deg + half + 1e-9, 2.0),
            config=floris_config)
    return Controller(kind, farm, model, ref, seed=seed, **extra)


def window_direction_sd(farm, spec: InflowSpec, window_s: int = 600) -> float:
    """The inflow's spread of the farm-mean direction within 10-min windows (deg, rms over the
    windows of 3 h of inflow seed 0): what a FLORIS user passes as ``wd_std`` (the farm turns
    together in ``UncertainFlorisModel``)."""
    from ..angles import circular_mean_deg, wrap180

    key = (farm.x_m.tobytes(), farm.y_m.tobytes(), spec, int(window_s))
    if key in _WINDOW_SD:           # one per set-up, not one per run
        return _WINDOW_SD[key]
    sample = generate_inflow(farm, InflowSpec(**{**spec.__dict__, "duration_s": 3 * 3600}), 0)
    fd = circular_mean_deg(sample.direction_deg_tn, 1)
    var = [np.var(wrap180(fd[a:a + window_s] - circular_mean_deg(fd[a:a + window_s])))
           for a in range(0, fd.size - window_s + 1, window_s)]
    _WINDOW_SD[key] = float(np.sqrt(np.mean(var)))
    return _WINDOW_SD[key]


_WINDOW_SD: dict = {}


def _seed_runs(seed, farm, spec, plant_obj, model, ref, periods_min, controllers,
               advection_delay, progress=False, bar=None, floris_config="defaults",
               options=None, peers=None) -> dict:
    """Every (period, controller) run of one inflow seed: ``{(period, kind): LoopResult}``;
    ``peers``: ``(PeerCache, plant name)``, the runs of :data:`~casadi_wake.closedloop.
    peer_cache.CACHED` read from / stored in that cache."""
    from ..progress import bar as make_bar
    from ..progress import log
    from .peer_cache import CACHED, peer_key

    inflow = generate_inflow(farm, spec, seed)
    out = {}
    for period, kind in itertools.product(periods_min, controllers):
        key = None
        if peers is not None and kind in CACHED:
            key = peer_key(peers[1], spec.turbulence_intensity, seed, period, kind,
                           spec.duration_s / 3600.0, advection_delay, model.power_exponent,
                           floris_config)
            hit = None if key is None else peers[0].load(
                key, kind=kind, period_min=period, n_seconds=int(inflow.time_s.size),
                n_turbines=farm.n_turbines)
            if hit is not None:
                hit.from_cache = True
                out[(period, kind)] = hit
                if bar is not None:
                    bar.update()
                continue
        ctl = make_controller(kind, farm, model, ref, seed, plant_obj, spec, floris_config,
                              options)
        inner = make_bar(int(inflow.time_s.size), f"{kind}, {period:g} min, seed {seed}",
                         "s", enabled=progress, position=1)
        res = simulate(inflow, plant_obj, ctl, period, advection_delay=advection_delay,
                       progress=lambda k, n, b=inner: b.update(max(0, k - b.n)))
        inner.close()
        log.debug("closed loop %s, %g min, seed %d: energy ratio %.4f (%.1f s)", kind,
                  period, seed, res.energy_ratio(), res.wall_time_s)
        out[(period, kind)] = res
        if key is not None:
            peers[0].store(key, res)
        if bar is not None:
            bar.update()
    return out


def _study_parts(hours, plant, floris_config, power_exponent=None, turbulence_intensity=0.15):
    """The study's farm, inflow spec, plant, controllers' model and reference index."""
    # the farm's rotor is the plant turbine's (FLORIS's NREL 5 MW: 125.88 m)
    farm = WindFarm.les_layout(floris_rotor_diameter(floris_config) if plant.startswith(
        "floris") else 126.0)
    spec = InflowSpec(duration_s=int(round(hours * 3600)),
                      turbulence_intensity=float(turbulence_intensity))
    plant_obj = make_plant(plant, farm, spec, floris_config=floris_config)
    pp = (plant_obj.yaw_loss_exponent if power_exponent is None else float(power_exponent))
    model = LiftingLineModel(negative_kw="allow", power_exponent=pp)
    return farm, spec, plant_obj, model, farm.names.index("R"), pp
