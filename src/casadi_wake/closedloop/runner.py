"""One seed's closed-loop runs: every (update period, controller) of one inflow seed, the
peers read from and stored in a peer cache where one is given."""

from __future__ import annotations

import itertools

from .controllers import REGISTRY, Controller, ModelController
from .inflow import generate_inflow
from .setup import peer_options
from .simulate import simulate


def make_controller(kind, farm, model, ref, seed, plant_obj, spec, floris_config="defaults",
                    options: dict | None = None):
    """One controller for one run; the peers get their plant (oracle) or their FLORIS table
    (built once per set-up and cached in the process)."""
    extra = dict(peer_options(kind, farm, ref, plant_obj, spec, floris_config))
    if issubclass(REGISTRY[kind], ModelController):
        extra.update(options or {})       # the package's controllers' own settings
    return Controller(kind, farm, model, ref, seed=seed, **extra)


def seed_runs(seed, farm, spec, plant_obj, model, ref, periods_min, controllers,
               advection_delay, progress=False, bar=None, floris_config="defaults",
               options=None, peers=None) -> dict:
    """Every (period, controller) run of one inflow seed: ``{(period, kind): LoopResult}``;
    ``peers``: ``(PeerCache, plant name)``, the runs of ``CACHED`` read from / stored in that cache."""
    from ..runs.progress import bar as make_bar
    from ..runs.progress import log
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
