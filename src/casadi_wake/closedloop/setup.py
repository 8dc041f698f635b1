"""One closed-loop set-up: the plant, the controllers' model, the peers' set-up (the oracle's
plant, the FLORIS user's table). The runs of one seed are ``runner``'s.

The runs of ``aligned``, ``floris_table`` and ``oracle`` are determined by this module, the
loop, the plant and the peers (a peer cache keys them by the source of every module these
import: ``peer_cache``); nothing here imports the package's own
controllers.
"""

from __future__ import annotations

import numpy as np

from ..wake.farm import WindFarm
from ..wake.model import LiftingLineModel
from .inflow import InflowSpec, generate_inflow
from .plant import FlorisPlant, ModelPlant, floris_rotor_diameter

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


def peer_options(kind: str, farm, ref: int, plant_obj, spec: InflowSpec,
                 floris_config="defaults") -> dict:
    """The set-up a peer needs (the oracle its plant, the FLORIS user's table its table; built
    once per set-up and cached in the process); {} for the package's controllers."""
    if kind == "oracle":
        return {"plant": plant_obj}
    if kind == "floris_table":
        from .peers import floris_table

        # the FLORIS user's table: GCH defaults (of the plant's input file), the plant's TI,
        # wd_std = the inflow's 10-min spread of the farm-mean direction, directions over the
        # inflow's range
        half = 2.0 * np.ceil(2.0 * np.hypot(spec.drift_sd_deg, spec.direction_sd_deg))
        half = max(half, 20.0)
        return {"table": floris_table(
            farm, spec.turbulence_intensity, window_direction_sd(farm, spec), ref,
            directions_deg=np.arange(spec.mean_direction_deg - half,
                                     spec.mean_direction_deg + half + 1e-9, 2.0),
            config=floris_config)}
    return {}


def window_direction_sd(farm, spec: InflowSpec, window_s: int = 600) -> float:
    """The inflow's spread of the farm-mean direction within 10-min windows (deg, rms over the
    windows of 3 h of inflow seed 0): what a FLORIS user passes as ``wd_std`` (the farm turns
    together in ``UncertainFlorisModel``)."""
    from .._util.angles import circular_mean_deg, wrap180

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


def study_parts(hours, plant, floris_config, power_exponent=None,
                turbulence_intensity=0.15):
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
