"""Synthetic SCADA with known truth, in the shipped La Haute Borne format.

The farm's true powers come from the lifting-line model with (possibly time-varying) true
``kw``/``sigma0``; speeds are Weibull, the wind direction either uniform over a sector or a
wandering AR(1) process, every turbine has a Gaussian yaw error (its vane reading), and each
10-min power carries multiplicative finite-average noise. Logged speeds are the rotor speeds
``U u_e`` and logged directions carry optional per-turbine northing offsets, so the whole
pipeline (QC, northing, binning, EnKF) runs on it unchanged.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .._util import validate as v


def _per_time(name, value, t_frac, n):
    if callable(value):
        out = np.asarray(value(t_frac), float)
        if out.ndim == 1:
            out = np.repeat(out[:, None], n, 1)
    else:
        out = np.broadcast_to(np.asarray(value, float), (n,))[None, :].repeat(t_frac.size, 0)
    if out.shape != (t_frac.size, n):
        raise ValueError(f"{name} must give (N,) or (T, N) values, got shape {out.shape}")
    return v.finite_array(name, out)


def synthetic_scada(model, farm, n_samples: int = 20000, seed: int = 0,
                    start: str = "2014-01-01", kw=0.05, sigma0=0.25,
                    weibull_shape: float = 3.8, weibull_scale_ms: float = 7.0,
                    speed_range_ms=(3.5, 11.0), direction_range_deg=None,
                    direction_mean_deg: float = 270.0, direction_wander_deg: float = 20.0,
                    direction_time_scale: float = 12.0, yaw_error_mean_deg: float = 0.4,
                    yaw_error_sd_deg: float = 5.6, power_noise_sd: float = 0.03,
                    direction_noise_sd_deg: float = 1.0, northing_offset_deg=0.0,
                    rated_power_kw: float = 2050.0, rated_speed_ms: float = 12.0,
                    turbulence_intensity=None, plant=None, static_misalignment_deg=0.0):
    """Generate ``(scada, truth)``.

    Parameters
    ----------
    model : LiftingLineModel
        The truth's model (unless ``plant`` is given).
    farm : WindFarm
    n_samples : int
        10-min samples, from ``start`` (an ISO date).
    seed : int
        Seed of every draw.
    weibull_shape, weibull_scale_ms : float
        The speeds' Weibull distribution (scale in m/s), truncated to ``speed_range_ms``.
    speed_range_ms : (lo, hi)
        Speeds drawn (m/s).
    yaw_error_sd_deg, yaw_error_mean_deg : float
        The yaw error's spread and mean (deg).
    power_noise_sd : float
        Relative noise of the logged powers.
    direction_noise_sd_deg : float
        Noise of the logged directions (deg).
    rated_power_kw, rated_speed_ms : float
        The power curve's rated power (kW) and speed (m/s).
    kw, sigma0 : float, (N,), or a callable of the time fraction ``t`` in [0, 1] (shape (T,))
        returning (T,) or (T, N): the true parameters.
    direction_range_deg : (lo, hi) for iid uniform directions over a sector (clockwise from lo
        to hi, so (330, 30) passes through north); otherwise an AR(1)
        process around ``direction_mean_deg`` with stationary sd ``direction_wander_deg`` and
        correlation time ``direction_time_scale`` samples.
    northing_offset_deg : float or (N,), added to every logged direction (the error a
        calibration must remove).
    turbulence_intensity : None, or a (lo, hi) range of TI (fraction): adds a
        ``wind_speed_std_ms`` column (TI drawn uniformly per sample, times the logged speed).
    static_misalignment_deg : float or (N,), a vane offset: the realised misalignment is the
        vane reading plus this (the turbine's yaw controller centres the vane, so its rotor
        sits this far off the wind on average, beyond ``yaw_error_mean_deg``).
    plant : None (the lifting-line ``model`` with the true ``kw``/``sigma0``), or an
        independent plant: a callable ``plant(wd (T,), u (T,), yaw (T, N), ti (T,) or None)``
        returning ``(power (T, N) normalised by a free-stream turbine, ue (T, N) rotor speed /
        U)``, e.g. ``casadi_wake.closedloop.plant.floris_scada_plant``. ``kw``/``sigma0``
        are then not used (the truth reports NaN for them).

    Returns
    -------
    scada : DataFrame in the La Haute Borne column format (``time_utc``, ``turbine``,
        ``power_kw``, ``wind_speed_ms``, ``wind_direction_deg``, ``nacelle_position_deg``,
        ``yaw_misalignment_deg``, ``pitch_deg``).
    truth : DataFrame per time stamp: the free-stream direction and speed (and
        ``turbulence_intensity`` when drawn), the true ``kw_<turbine>``, ``sigma0_<turbine>``,
        ``power_<turbine>`` (normalised, noise-free).
    """
    if n_samples < 1:
        raise ValueError(f"n_samples must be >= 1, got {n_samples!r}")
    rng = np.random.default_rng(seed)
    n = farm.n_turbines
    t_frac = np.linspace(0.0, 1.0, n_samples)
    kw_tn = _per_time("kw", kw, t_frac, n)
    sig_tn = _per_time("sigma0", sigma0, t_frac, n)
    lo, hi = speed_range_ms
    u = rng.weibull(weibull_shape, 4 * n_samples + 100) * weibull_scale_ms
    u = u[(u >= lo) & (u <= hi)]
    while u.size < n_samples:
        more = rng.weibull(weibull_shape, n_samples) * weibull_scale_ms
        u = np.concatenate([u, more[(more >= lo) & (more <= hi)]])
    u = u[:n_samples]
    if direction_range_deg is not None:
        lo_d, hi_d = map(float, direction_range_deg)
        hi_d = hi_d + 360.0 if hi_d < lo_d else hi_d      # a sector through north
        wd = rng.uniform(lo_d, hi_d, n_samples) % 360.0
    else:
        phi = np.exp(-1.0 / direction_time_scale)
        x = np.zeros(n_samples)
        x[0] = rng.normal(0.0, direction_wander_deg)
        innov = rng.normal(0.0, direction_wander_deg * np.sqrt(1 - phi**2), n_samples)
        for k in range(1, n_samples):
            x[k] = phi * x[k - 1] + innov[k]
        wd = (direction_mean_deg + x) % 360.0
    vane = rng.normal(yaw_error_mean_deg, yaw_error_sd_deg, (n_samples, n))
    yaw = vane + np.broadcast_to(np.asarray(static_misalignment_deg, float), (n,))[None, :]
    ti = (rng.uniform(turbulence_intensity[0], turbulence_intensity[1], n_samples)
          if turbulence_intensity is not None else None)
    if plant is None:
        out = model.evaluate(farm, wd, u, yaw, kw_tn, sig_tn)
        p_norm, ue = out["power"], out["ue"]
    else:
        p_norm, ue = (np.asarray(a, float) for a in plant(wd, u, yaw, ti))
        if p_norm.shape != (n_samples, n) or ue.shape != (n_samples, n):
            raise ValueError(f"plant must return two (T, N) = {(n_samples, n)} arrays, got "
                             f"{p_norm.shape} and {ue.shape}")
        kw_tn = np.full_like(kw_tn, np.nan)
        sig_tn = np.full_like(sig_tn, np.nan)
    p_free = rated_power_kw * np.minimum(u / rated_speed_ms, 1.0) ** 3
    power = p_free[:, None] * p_norm * (1.0 + rng.normal(0.0, power_noise_sd, (n_samples, n)))
    power = np.minimum(power, rated_power_kw)
    off = np.broadcast_to(np.asarray(northing_offset_deg, float), (n,))
    true_dir = wd[:, None] + rng.normal(0.0, direction_noise_sd_deg, (n_samples, n))
    nacelle = (true_dir - yaw + off) % 360.0
    logged_dir = (nacelle + vane) % 360.0
    times = pd.date_range(start, periods=n_samples, freq="10min")
    scada = pd.DataFrame({
        "time_utc": np.repeat(times.strftime("%Y-%m-%d %H:%M:%S"), n),
        "turbine": np.tile(np.array(farm.names), n_samples),
        "power_kw": np.round(power.ravel(), 2),
        "wind_speed_ms": np.round((u[:, None] * ue).ravel(), 2),
        "wind_direction_deg": np.round(logged_dir.ravel(), 2),
        "nacelle_position_deg": np.round(nacelle.ravel(), 2),
        "yaw_misalignment_deg": np.round(vane.ravel(), 2),
        "pitch_deg": 0.0,
    })
    if ti is not None:
        scada["wind_speed_std_ms"] = np.round((ti[:, None] * u[:, None] * ue).ravel(), 3)
    truth = pd.DataFrame({"time": times.tz_localize("UTC"), "wind_direction_deg": wd,
                          "wind_speed_ms": u})
    if ti is not None:
        truth["turbulence_intensity"] = ti
    for j, name in enumerate(farm.names):
        truth[f"kw_{name}"] = kw_tn[:, j]
        truth[f"sigma0_{name}"] = sig_tn[:, j]
        truth[f"power_{name}"] = p_norm[:, j]
    return scada, truth
