"""Plants for the closed loop: FLORIS (independent) or the project's own model (perfect model).

Both are evaluated for a whole control window at once (vectorised over its seconds) with the
turbines' actual yaw misalignments ``gamma_i(t) = alpha_i(t) - phi_i(t)``.

FLORIS takes one wind direction and speed per evaluation: the wakes are computed with the
farm-mean direction and speed of each second, every turbine's misalignment uses its own local
direction, and each turbine's power is scaled by ``(u_i / u_mean)^3`` for its local speed
fluctuation. Powers are returned in watts (FLORIS) or in free-stream-normalised units scaled by
``(u_i / U_ref)^3`` (own model); only ratios enter the metrics.
"""

from __future__ import annotations

import warnings

import numpy as np

from .._util.angles import circular_mean_deg
from ..wake.farm import WindFarm
from ..wake.model import LiftingLineModel


class ModelPlant:
    """The controller's own lifting-line model with (possibly time-varying) true parameters:
    the perfect-model plant.

    Parameters
    ----------
    farm : WindFarm
    model : LiftingLineModel, optional
        The plant's model (default options when None).
    kw, sigma0 : float, array (N,), or callable
        True wake parameters (dimensionless; rotor diameters), or callables of time (s,
        shape (T,)) returning (T,) or (T, N).
    """

    name = "model"

    def __init__(self, farm: WindFarm, model: LiftingLineModel | None = None, kw=0.06,
                 sigma0=0.25):
        self.farm = farm
        self.model = model or LiftingLineModel()
        self.kw, self.sigma0 = kw, sigma0

    @property
    def yaw_loss_exponent(self) -> float:
        return self.model.power_exponent

    def describe(self) -> str:
        return ("this package's own lifting-line model with a time-varying true kw (the "
                "perfect-model case: the controller's model is the plant)")

    def _param(self, p, t):
        val = p(t) if callable(p) else p
        val = np.asarray(val, float)
        if val.ndim == 1 and val.shape[0] == t.size and callable(p):
            val = np.repeat(val[:, None], self.farm.n_turbines, 1)
        return np.broadcast_to(val, (t.size, self.farm.n_turbines))

    def powers(self, time_s, direction_deg_tn, speed_ms_tn, gamma_deg_tn) -> np.ndarray:
        wd = circular_mean_deg(direction_deg_tn, axis=1)
        u = speed_ms_tn.mean(1)
        p = self.model.turbine_powers(self.farm, wd, u, np.clip(gamma_deg_tn, -89.0, 89.0),
                                      self._param(self.kw, time_s),
                                      self._param(self.sigma0, time_s))
        return p * (speed_ms_tn / u[:, None]) ** 3 * (u[:, None] / 8.0) ** 3


def floris_rotor_diameter(config="defaults") -> float:
    """Rotor diameter (m) of a FLORIS configuration's turbine (125.88 m for its NREL 5 MW)."""
    try:
        from ..bridges.floris import floris_model
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ValueError("the FLORIS plant needs FLORIS 4.x: pip install 'casadi-wake[floris]'"
                         ) from exc
    return float(floris_model(config).core.farm.turbine_definitions[0]["rotor_diameter"])


class FlorisPlant:
    """FLORIS 4.x on the same layout (install the ``floris`` extra), set up like the world it
    simulates: the inflow's turbulence intensity and the farm's turbines.

    ``config``: a ``FlorisModel``, a FLORIS input YAML or ``"defaults"`` (its GCH/Gauss wake
    model). A farm with turbine curves puts its own turbines into the FLORIS model
    (``casadi_wake.bridges.floris.floris_model_for``); an abstract farm uses the configuration's
    turbine, whose rotor must be the farm's (an error otherwise).

    ``yaw_loss_exponent`` is the plant's true ``cos^p`` yaw loss (FLORIS's
    ``cosine_loss_exponent_yaw`` of its turbine: 1.88 for the NREL 5 MW).

    Parameters
    ----------
    farm : WindFarm
    turbulence_intensity : float
        The plant's ambient turbulence intensity (fraction), set like the inflow's.
    config : FlorisModel, str
        A FLORIS input YAML, a ``FlorisModel`` or ``"defaults"``.
    velocity_model : str, optional
        Replace the configuration's velocity model (``"cc"``: cumulative curl, the
        ``floris-cc`` plant).
    """

    name = "floris"

    def __init__(self, farm: WindFarm, turbulence_intensity: float, config="defaults",
                 velocity_model: str | None = None):
        try:
            from ..bridges.floris import floris_model_for
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ValueError("the FLORIS plant needs FLORIS 4.x: pip install 'casadi-wake[floris]'"
                             ) from exc
        if not 0.0 < turbulence_intensity < 1.0:
            raise ValueError(f"turbulence_intensity must lie in (0, 1), got "
                             f"{turbulence_intensity!r}")
        self.farm = farm
        if velocity_model is not None:        # e.g. "cc": the cumulative-curl plant
            from ..bridges.floris import floris_input_dict

            config = floris_input_dict(config)
            config["wake"]["model_strings"]["velocity_model"] = str(velocity_model)
            self.name = f"floris-{velocity_model}"
        if farm.has_turbines:
            self.fm = floris_model_for(farm, config, turbulence_intensity)
        else:
            from ..bridges.floris import floris_model

            self.fm = floris_model(config)
            self.fm.set(layout_x=farm.x_m, layout_y=farm.y_m)
        turbine = self.fm.core.farm.turbine_definitions[0]
        d = float(turbine["rotor_diameter"])
        if abs(d - farm.diameter_m) > 1e-6 * d:
            raise ValueError(f"the FLORIS turbine's rotor ({d:g} m) is not the farm's "
                             f"({farm.diameter_m:g} m): give a matching turbine")
        self.turbine_name = str(turbine.get("turbine_type", "?"))
        self.yaw_loss_exponent = float(turbine["power_thrust_table"].get(
            "cosine_loss_exponent_yaw", 1.88))
        self.ti = float(turbulence_intensity)

    def wake_label(self) -> str:
        """The FLORIS wake set-up in words (GCH = Gauss velocity and deflection with
        secondary steering and yaw-added recovery, FLORIS's defaults)."""
        w = self.fm.core.wake
        vel, defl = w.model_strings["velocity_model"], w.model_strings["deflection_model"]
        gch = w.enable_secondary_steering and w.enable_yaw_added_recovery
        name = {"cc": "cc (cumulative-curl)"}.get(vel, vel)
        if vel == "gauss" and defl == "gauss" and gch:
            return "GCH (gauss velocity and deflection, secondary steering, yaw-added recovery)"
        return (f"{name} velocity, {defl} deflection" + (", secondary steering and yaw-added "
                                                          "recovery" if gch else ""))

    def describe(self) -> str:
        return (f"FLORIS {self.wake_label()} wake model, turbine "
                f"{self.turbine_name} (D = {self.farm.diameter_m:g} m, yaw loss cos^"
                f"{self.yaw_loss_exponent:g}), turbulence intensity {100 * self.ti:.0f} % (the "
                f"inflow's)")

    def powers(self, time_s, direction_deg_tn, speed_ms_tn, gamma_deg_tn) -> np.ndarray:
        wd = circular_mean_deg(direction_deg_tn, axis=1)
        u = speed_ms_tn.mean(1)
        self.fm.set(wind_directions=wd, wind_speeds=u,
                    turbulence_intensities=np.full(wd.size, self.ti),
                    yaw_angles=np.clip(gamma_deg_tn, -89.0, 89.0))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.fm.run()
        p = np.asarray(self.fm.get_turbine_powers(), float)
        return p * (speed_ms_tn / u[:, None]) ** 3


def advection_views(farm: WindFarm, direction_deg: float, speed_ms: float):
    """Groups of turbines that see the same delayed upstream state: ``[(turbines, delay_s_n)]``
    where ``delay_s_n[i]`` is the whole-second advection delay ``x'_ij D / U`` from turbine i
    to the group (0 for turbines not upstream). One plant evaluation per group."""
    from ..wake.geometry import wind_frame

    xp, _ = wind_frame(farm.x_m, farm.y_m, np.radians([direction_deg]), farm.diameter_m)
    xp = xp[0] * farm.diameter_m
    groups: dict[tuple, list[int]] = {}
    for j in range(farm.n_turbines):
        delay = np.rint(np.maximum(xp[j] - xp, 0.0) / speed_ms).astype(int)
        groups.setdefault(tuple(delay), []).append(j)
    return [(np.array(js), np.array(key)) for key, js in groups.items()]


def floris_scada_plant(farm: WindFarm, config="defaults", chunk: int = 5000):
    """FLORIS as the independent truth of synthetic SCADA (see
    ``casadi_wake.data.synthetic.synthetic_scada``): ``plant(wd, u, yaw, ti)`` returns
    FLORIS's turbine powers normalised by its free-stream turbine power at the same speed and
    its rotor-averaged speeds / U. The farm's rotor must be the FLORIS turbine's."""
    try:
        from floris import FlorisModel
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ValueError("the FLORIS plant needs FLORIS 4.x: pip install 'casadi-wake[floris]'"
                         ) from exc
    fm = FlorisModel(config)
    turbine = fm.core.farm.turbine_definitions[0]
    d = float(turbine["rotor_diameter"])
    if abs(d - farm.diameter_m) > 1e-6 * d:
        raise ValueError(f"the FLORIS turbine's rotor ({d:g} m) is not the farm's "
                         f"({farm.diameter_m:g} m)")
    fm.set(layout_x=farm.x_m, layout_y=farm.y_m)
    free = FlorisModel(config)
    free.set(layout_x=[0.0], layout_y=[0.0])

    def plant(wd, u, yaw, ti):
        ti = np.full(wd.size, 0.06) if ti is None else np.asarray(ti, float)
        p_out, ue_out = [], []
        for a in range(0, wd.size, chunk):
            sl = slice(a, a + chunk)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                fm.set(wind_directions=wd[sl], wind_speeds=u[sl], turbulence_intensities=ti[sl],
                       yaw_angles=np.clip(yaw[sl], -89.0, 89.0))
                fm.run()
                free.set(wind_directions=wd[sl], wind_speeds=u[sl],
                         turbulence_intensities=ti[sl])
                free.run()
            p_free = np.asarray(free.get_turbine_powers(), float)[:, :1]
            p_out.append(np.asarray(fm.get_turbine_powers(), float) / np.maximum(p_free, 1e-9))
            ue_out.append(np.asarray(fm.turbine_average_velocities, float) / u[sl, None])
        return np.concatenate(p_out), np.concatenate(ue_out)

    return plant
