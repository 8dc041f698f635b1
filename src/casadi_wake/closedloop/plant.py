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

from ..angles import circular_mean_deg
from ..farm import WindFarm
from ..model import LiftingLineModel


class ModelPlant:
    """The controller's own lifting-line model with (possibly time-varying) true parameters.

    ``kw``, ``sigma0``: float, (N,), or callables of time (s, shape (T,)) returning (T,) or
    (T, N)."""

    name = "model"

    def __init__(self, farm: WindFarm, model: LiftingLineModel | None = None, kw=0.06,
                 sigma0=0.25):
        self.farm = farm
        self.model = model or LiftingLineModel()
        self.kw, self.sigma0 = kw, sigma0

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


class FlorisPlant:
    """FLORIS 4.x (its default GCH/Gauss model) on the same layout (install the ``floris``
    extra)."""

    name = "floris"

    def __init__(self, farm: WindFarm, turbulence_intensity: float = 0.06, config="defaults"):
        try:
            from floris import FlorisModel
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ValueError("the FLORIS plant needs FLORIS 4.x: pip install 'casadi-wake[floris]'"
                             ) from exc
        self.farm = farm
        self.fm = FlorisModel(config)
        self.fm.set(layout_x=farm.x_m, layout_y=farm.y_m)
        self.ti = turbulence_intensity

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
