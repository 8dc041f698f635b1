"""Hub-height flow field of the lifting-line model, for plots (numpy only).

Each wake is the model's Gaussian, ``du0 r(x)/d_w^2 / (8 sigma0^2) exp(-(y - y_c)^2 /
(2 sigma0^2 d_w^2))`` (whose rotor line average is the model's ``Delta u``), with the initial deficit
and deflection the graph computed for the turbine (superposition and secondary steering
included), summed linearly. The footprint option is a rotor-level rule and is not applied here.
"""

from __future__ import annotations

import numpy as np

from .farm import WindFarm
from .geometry import deflection_integral, ramp, wake_diameter, wind_frame


def hub_height_field(model, farm: WindFarm, wind_direction_deg: float, yaw_deg, kw=0.1,
                     sigma0=0.25, resolution_m: float | None = None, margin_d: float = 4.0):
    """Normalised speed ``u/U`` on a grid covering the farm.

    Parameters
    ----------
    model : LiftingLineModel
    farm : WindFarm
    wind_direction_deg : float, degrees
    yaw_deg : array (N,), degrees
    kw, sigma0 : float or array (N,)
    resolution_m : float, metres, optional (default D / 8)
    margin_d : float, rotor diameters of margin around the farm (15 D added downstream)

    Returns
    -------
    east_m (nx,), north_m (ny,), speed (ny, nx) as ``u/U``; and the model outputs dict.
    """
    out = model.evaluate(farm, wind_direction_deg, 8.0, yaw_deg, kw, sigma0)
    d = farm.diameter_m
    res = resolution_m or d / 8.0
    pad = margin_d * d
    a = np.deg2rad(wind_direction_deg)
    down_e, down_n = -np.sin(a), -np.cos(a)
    ext = 15.0 * d
    e_lo = min(farm.x_m.min() - pad, farm.x_m.min() + ext * min(down_e, 0) - pad)
    e_hi = max(farm.x_m.max() + pad, farm.x_m.max() + ext * max(down_e, 0) + pad)
    n_lo = min(farm.y_m.min() - pad, farm.y_m.min() + ext * min(down_n, 0) - pad)
    n_hi = max(farm.y_m.max() + pad, farm.y_m.max() + ext * max(down_n, 0) + pad)
    east = np.arange(e_lo, e_hi + res, res)
    north = np.arange(n_lo, n_hi + res, res)
    ge, gn = np.meshgrid(east, north)
    gx, gy = wind_frame(ge.ravel(), gn.ravel(), np.array([a]), d)
    tx, ty = wind_frame(farm.x_m, farm.y_m, np.array([a]), d)
    n = farm.n_turbines
    kw_n = np.broadcast_to(np.asarray(kw, float), (n,))
    sig_n = np.broadcast_to(np.asarray(sigma0, float), (n,))
    deficit = np.zeros(gx.shape[1])
    own = farm.diameter_n / d          # each wake in its own rotor's diameters
    for i in range(n):
        dx = (gx[0] - tx[0, i]) / own[i]
        dy = (gy[0] - ty[0, i]) / own[i]
        on = dx > 1e-6
        if not on.any():
            continue
        x = dx[on]
        dw = wake_diameter(x, kw_n[i])
        yc = (-out["tilt"][0, i] * model.deflection_gain
              * deflection_integral(x, np.full_like(x, kw_n[i])))
        sig = sig_n[i] * dw
        deficit[on] += (out["du0"][0, i] * ramp(x) / dw**2 / (8.0 * sig_n[i] ** 2)
                        * np.exp(-((dy[on] - yc) ** 2) / (2.0 * sig**2)))
    speed = (1.0 - deficit).reshape(ge.shape)
    return east, north, speed, out
