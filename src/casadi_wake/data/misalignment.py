"""Static yaw misalignment per turbine from the vane (numpy/pandas/scipy; no casadi).

The method of OpenOA's ``StaticYawMisalignment``: for each wind-speed bin below rated, the
turbine's power coefficient ``P / U_ref^3`` (normalised by the bin's median, which removes the
within-bin spread of ``U^3``) is averaged in vane-angle bins and
fitted with a cosine-exponent curve ``a cos^p(v - v0)``; ``v0`` is the vane reading at which
the rotor faces the wind, so the turbine's mean true misalignment is ``mean(v) - v0``. The
speed bins are combined weighted by their sample counts. ``U_ref`` is the mean of the *other*
turbines' anemometers: a nacelle anemometer reads differently when its own rotor is misaligned,
which on La Haute Borne turns the turbine's own power coefficient into a monotone function of
the vane over +-15 deg (no peak), while against the others' speed every turbine shows a clear
peak near zero. Only samples in which the turbine is
free-stream (no other turbine within ``wake_margin_deg`` of upstream) are used, so wakes do not
bias the power. The interval comes from a bootstrap over calendar days (10-min samples are
correlated in time); the estimate is **significant** when the interval excludes zero.

Sign: a positive static misalignment means the rotor normal sits counter-clockwise of the wind
when the vane reads zero, i.e. the realised misalignment is ``gamma_vane + s``; a set-point
``-s`` corrects it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from .._util.angles import wrap180


_LO, _HI = np.array([0.0, -20.0, 0.5]), np.array([10.0, 20.0, 8.0])


def _cos_fit(v: np.ndarray, p: np.ndarray, w: np.ndarray, x0=None) -> np.ndarray:
    """``(a, v0, q)`` of ``a cos^q(v - v0)`` fitted to binned powers (``v0`` the peak, deg),
    with the analytic Jacobian; ``x0`` a start (default: from the data's peak)."""
    sw = np.sqrt(w)

    def parts(x):
        a, v0, q = x
        r = np.radians(v - v0)
        c = np.cos(r)
        return a, q, r, c, c ** q

    def resid(x):
        a, _, _, _, cq = parts(x)
        return sw * (a * cq - p)

    def jac(x):
        a, q, r, c, cq = parts(x)
        return np.column_stack([sw * cq, sw * a * q * cq * np.tan(r) * (np.pi / 180.0),
                                sw * a * cq * np.log(c)])

    if x0 is None:
        x0 = [float(p.max()), float(v[np.argmax(p)]), 2.0]
    x0 = np.clip(np.asarray(x0, float), _LO + 1e-9, _HI - 1e-9)
    return least_squares(resid, x0, jac=jac, bounds=(_LO, _HI)).x


def _estimate(vane, power, speed_bin, vane_edges, starts: dict | None = None) -> float:
    """The count-weighted misalignment over speed bins; ``starts`` (speed bin -> fit) is
    used as the fits' initial guesses when given, and filled with the fits when empty."""
    centres = 0.5 * (vane_edges[1:] + vane_edges[:-1])
    num = den = 0.0
    for b in np.unique(speed_bin):
        m = speed_bin == b
        if m.sum() < 50:
            continue
        pn = power[m] / np.median(power[m])
        idx = np.digitize(vane[m], vane_edges) - 1
        ok = (idx >= 0) & (idx < centres.size)
        cnt = np.bincount(idx[ok], minlength=centres.size)
        mean = np.bincount(idx[ok], weights=pn[ok], minlength=centres.size) / np.maximum(cnt, 1)
        use = cnt >= 5
        if use.sum() < 5:
            continue
        x0 = None if starts is None else starts.get(b)
        x = _cos_fit(centres[use], mean[use], cnt[use].astype(float), x0)
        if starts is not None and b not in starts:
            starts[b] = x
        num += m.sum() * (vane[m].mean() - x[1])
        den += m.sum()
    return num / den if den else np.nan


def free_stream_mask(farm, turbine: str, direction_deg: np.ndarray, max_spacing_d: float = 20.0,
                     wake_margin_deg: float = 30.0) -> np.ndarray:
    """True where no other turbine within ``max_spacing_d`` lies within ``wake_margin_deg`` of
    the direction the wind comes from (seen from ``turbine``)."""
    j = list(farm.names).index(turbine)
    ok = np.ones(direction_deg.shape, bool)
    for i in range(farm.n_turbines):
        if i == j:
            continue
        dx, dy = farm.x_m[i] - farm.x_m[j], farm.y_m[i] - farm.y_m[j]
        if np.hypot(dx, dy) / farm.diameter_m > max_spacing_d:
            continue
        bearing = np.degrees(np.arctan2(dx, dy)) % 360.0     # direction towards turbine i
        ok &= np.abs(wrap180(direction_deg - bearing)) > wake_margin_deg
    return ok


def static_misalignment(samples: pd.DataFrame, farm, speed_bins_ms=(4.0, 5.0, 6.0, 7.0, 8.0,
                                                                      9.0),
                        vane_range_deg: float = 15.0, n_boot: int = 200, seed: int = 0,
                        confidence: float = 0.95) -> pd.DataFrame:
    """Per turbine: ``static_misalignment_deg`` with its bootstrap interval, ``significant``,
    the number of free-stream samples used and the vane spread ``vane_sd_deg``.

    ``samples``: the per-timestamp wide table of ``casadi_wake.data.binning.wide_samples``
    (``P_<t>``, ``U_<t>``, ``yaw_<t>`` (vane), ``wd_<t>``; time index) of the ``farm``'s
    turbines; ``speed_bins_ms``: the speed-bin edges (m/s); ``vane_range_deg``: the vane
    range binned (deg); ``n_boot`` day-block bootstrap draws with ``seed`` give the
    ``confidence`` interval."""
    edges = np.arange(-vane_range_deg, vane_range_deg + 1e-9, 1.0)
    rng = np.random.default_rng(seed)
    day = pd.DatetimeIndex(samples.index).floor("D").to_numpy() if isinstance(
        samples.index, pd.DatetimeIndex) else np.arange(len(samples)) // 144
    rows = []
    for t in farm.names:
        wd = samples[f"wd_{t}"].to_numpy(float)
        free = free_stream_mask(farm, t, wd)
        vane = samples[f"yaw_{t}"].to_numpy(float)[free]
        power = samples[f"P_{t}"].to_numpy(float)[free]
        others = [f"U_{o}" for o in farm.names if o != t] or [f"U_{t}"]
        speed = samples[others].to_numpy(float).mean(1)[free]
        sb = np.digitize(speed, speed_bins_ms)
        keep = (sb > 0) & (sb < len(speed_bins_ms)) & (power > 0) & (speed > 0)
        vane, sb, d = vane[keep], sb[keep], day[free][keep]
        power = power[keep] / speed[keep] ** 3                     # power coefficient, unscaled
        starts: dict = {}   # the full sample's fits start the bootstrap replicates' fits
        est = _estimate(vane, power, sb, edges, starts) if vane.size else np.nan
        boot = []
        labels, inv = np.unique(d, return_inverse=True)
        groups = [np.flatnonzero(inv == k) for k in range(labels.size)]
        for _ in range(n_boot if np.isfinite(est) and labels.size > 1 else 0):
            pick = np.concatenate([groups[k] for k in rng.integers(0, labels.size,
                                                                    labels.size)])
            boot.append(_estimate(vane[pick], power[pick], sb[pick], edges, starts))
        boot = np.asarray(boot, float)
        boot = boot[np.isfinite(boot)]
        lo, hi = (np.quantile(boot, [0.5 - confidence / 2, 0.5 + confidence / 2])
                  if boot.size >= 20 else (np.nan, np.nan))
        rows.append(dict(turbine=t, static_misalignment_deg=est, ci_low_deg=lo, ci_high_deg=hi,
                         significant=bool(np.isfinite(lo) and (lo > 0 or hi < 0)),
                         n_samples=int(vane.size), n_days=int(labels.size),
                         vane_sd_deg=float(vane.std(ddof=1)) if vane.size > 1 else np.nan))
    return pd.DataFrame(rows)
