"""Northing calibration of logged wind directions (pandas/scipy; no casadi).

Nacelle-based wind directions carry a northing error that differs between turbines and drifts.
Calibration in three steps, per period (calendar month by default):

1. **Spells.** For every turbine and day, the median deviation of its direction from the
   median direction of all turbines (robust to one turbine far off); days deviating by more than ``spell_threshold_deg``
   from the turbine's 15-day running median, for ``spell_min_days`` or more days in a row, are a
   spell: excluded (reason ``northing spell`` in the QC report).
2. **Relative offsets** put every turbine into the reference turbine's frame: the median of the
   wrapped direction difference to the reference turbine over the period.
3. **Absolute offset** of the reference frame, from the wake dips of aligned pairs: the ratio
   ``P_down / P_up`` against the frame direction (speeds between ``speed_range_ms``), binned in
   3 deg bins within +-45 deg of each known bearing, is fitted with Gaussian dips sharing one
   centre per period. The offset is ``bearing - centre``; its standard error comes from the
   fit. Periods with too few dips take the linear interpolation of their neighbours (flagged).

``corrected = logged + relative_offset + absolute_offset`` (deg), per turbine and period.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from .._util.angles import wrap180


def aligned_pairs(farm, max_spacing_d: float = 12.0) -> pd.DataFrame:
    """Turbine pairs and the wind direction (deg) that puts ``down`` in ``up``'s wake."""
    rows = []
    for i in range(farm.n_turbines):
        for j in range(farm.n_turbines):
            if i == j:
                continue
            de, dn = farm.x_m[j] - farm.x_m[i], farm.y_m[j] - farm.y_m[i]
            spacing = np.hypot(de, dn) / farm.diameter_m
            if spacing > max_spacing_d:
                continue
            bearing = (np.degrees(np.arctan2(de, dn)) + 180.0) % 360.0
            rows.append(dict(up=farm.names[i], down=farm.names[j], bearing_deg=bearing,
                             spacing_d=spacing))
    return pd.DataFrame(rows)


def _circ_median(w: pd.DataFrame) -> pd.Series:
    """Per-timestamp median direction of all turbines (robust to one turbine far off)."""
    ref = w.bfill(axis=1).iloc[:, 0]
    dev = wrap180(w.sub(ref, axis=0))
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return (ref + np.nanmedian(dev, axis=1)) % 360.0


def find_spells(w: pd.DataFrame, threshold_deg: float, min_days: int) -> pd.DataFrame:
    """Multi-day spells where one turbine's direction is far off the others' (needs three or
    more turbines: with two, a deviation cannot be attributed)."""
    if w.shape[1] < 3:
        return pd.DataFrame(columns=["turbine", "start", "end", "days", "median_deviation_deg"])
    med = _circ_median(w)
    dev = pd.DataFrame(wrap180(w.to_numpy() - med.to_numpy()[:, None]), index=w.index,
                       columns=w.columns)
    daily = dev.groupby(dev.index.floor("D")).median()
    rows = []
    for t in daily.columns:
        d = daily[t].dropna()
        base = d.rolling(15, center=True, min_periods=3).median()
        far = (d - base).abs() > threshold_deg
        run = (far != far.shift()).cumsum()
        for _, days in d[far].groupby(run[far]):
            if len(days) >= min_days:
                rows.append(dict(turbine=t, start=days.index[0],
                                 end=days.index[-1] + pd.Timedelta(days=1),
                                 days=len(days), median_deviation_deg=float(days.median())))
    return pd.DataFrame(rows, columns=["turbine", "start", "end", "days", "median_deviation_deg"])


def _dip_residuals(theta, data, n_pairs):
    centre = theta[0]
    res = []
    for k, (x, y, wgt) in enumerate(data):
        c, a, s = theta[1 + 3 * k:4 + 3 * k]
        res.append(np.sqrt(wgt) * (c - a * np.exp(-((x - centre) ** 2) / (2 * s**2)) - y))
    return np.concatenate(res)


def fit_dip_centre(samples: list, min_samples: int = 100):
    """Shared dip centre (deg, relative to the bearings) of several pairs' ratio samples.

    ``samples``: list of ``(x_deg, ratio)`` arrays per pair-direction. Returns ``(centre, se,
    n_used_pairs)`` or ``None`` when fewer than two pairs have enough data."""
    data = []
    bins = np.arange(-45.0, 45.01, 3.0)
    for x, y in samples:
        if len(x) < min_samples:
            continue
        idx = np.digitize(x, bins) - 1
        ok = (idx >= 0) & (idx < len(bins) - 1)
        cnt = np.bincount(idx[ok], minlength=len(bins) - 1)
        tot = np.bincount(idx[ok], weights=y[ok], minlength=len(bins) - 1)
        keep = cnt >= 5
        if keep.sum() < 8:
            continue
        data.append((0.5 * (bins[:-1] + bins[1:])[keep], tot[keep] / cnt[keep],
                     cnt[keep] / cnt[keep].max()))
    if len(data) < 2:
        return None
    best = None
    for start in (-25.0, 0.0, 25.0):
        theta0 = [start] + [v for x, y, w in data
                            for v in (float(np.clip(np.max(y), 0.3, 2.9)), 0.4, 7.0)]
        lo = [-45.0] + [0.2, 0.05, 3.0] * len(data)
        hi = [45.0] + [3.0, 0.95, 20.0] * len(data)
        fit = least_squares(_dip_residuals, theta0, bounds=(lo, hi), args=(data, len(data)))
        if best is None or fit.cost < best.cost:
            best = fit
    dof = max(best.fun.size - best.x.size, 1)
    try:
        cov = np.linalg.pinv(best.jac.T @ best.jac) * (2 * best.cost / dof)
        se = float(np.sqrt(max(cov[0, 0], 0.0)))
    except np.linalg.LinAlgError:
        se = np.nan
    return float(best.x[0]), se, len(data)


def calibrate_northing(clean: pd.DataFrame, farm, reference: str | None = None,
                       period: str = "MS", speed_range_ms=(4.5, 10.0),
                       spell_threshold_deg: float = 15.0, spell_min_days: int = 2):
    """Estimate per-turbine, per-period northing offsets (see the module docstring):
    ``clean`` quality-controlled long SCADA of the ``farm``'s turbines; ``reference`` the
    turbine whose offset is taken as known (default the first); ``period`` the pandas
    frequency of the periods (``"MS"``: months); ``speed_range_ms`` the speeds (m/s) used;
    spells of ``spell_min_days`` days or more whose median deviation exceeds
    ``spell_threshold_deg`` (deg) are excluded.

    Returns ``(offsets, spells)``: ``offsets`` has ``turbine, period_start, period_end,
    relative_deg, absolute_deg, offset_deg, offset_se_deg, n_pairs, source``; ``spells`` the
    excluded spells (``turbine, start, end, days, median_deviation_deg``).
    """
    ref = reference or farm.names[0]
    if ref not in farm.names:
        raise ValueError(f"reference turbine {ref!r} is not in the layout {farm.names}")
    w = clean.pivot(index="time", columns="turbine", values="wind_direction_deg")
    p = clean.pivot(index="time", columns="turbine", values="power_kw")
    u = clean.pivot(index="time", columns="turbine", values="wind_speed_ms")
    spells = find_spells(w, spell_threshold_deg, spell_min_days)
    w = mask_spells(w, spells)
    starts = pd.date_range(w.index.min().floor("D"), w.index.max(), freq=period,
                           tz="UTC")
    if len(starts) == 0 or starts[0] > w.index.min():
        starts = starts.insert(0, w.index.min().floor("D"))
    ends = list(starts[1:]) + [w.index.max() + pd.Timedelta(seconds=1)]
    pairs = aligned_pairs(farm)
    rows = []
    for a, b in zip(starts, ends):
        sel = (w.index >= a) & (w.index < b)
        wp, pp, up = w[sel], p[sel], u[sel]
        rel = {t: float(np.nanmedian(wrap180(wp[ref] - wp[t]))) if wp[t].notna().sum() > 20
               else np.nan for t in farm.names}
        frame = pd.DataFrame({t: (wp[t] + rel[t]) % 360.0 for t in farm.names})
        samples = []
        for pr in pairs.itertuples():
            x = wrap180(frame[pr.up] - pr.bearing_deg)
            y = pp[pr.down] / pp[pr.up]
            ok = (np.abs(x) < 45) & y.notna() & (up[pr.up] > speed_range_ms[0]) & (
                up[pr.up] < speed_range_ms[1])
            samples.append((np.asarray(x[ok]), np.asarray(y[ok])))
        fit = fit_dip_centre(samples)
        for t in farm.names:
            rows.append(dict(turbine=t, period_start=a, period_end=b, relative_deg=rel[t],
                             absolute_deg=np.nan if fit is None else -fit[0],
                             offset_se_deg=np.nan if fit is None else fit[1],
                             n_pairs=0 if fit is None else fit[2],
                             source="fit" if fit is not None else "interpolated"))
    off = pd.DataFrame(rows)
    off = _interpolate_periods(off)
    off["offset_deg"] = off["relative_deg"] + off["absolute_deg"]
    return off, spells


def _interpolate_periods(off: pd.DataFrame) -> pd.DataFrame:
    periods = off.drop_duplicates("period_start")[["period_start", "absolute_deg"]]
    good = periods["absolute_deg"].notna()
    if not good.any():
        raise ValueError("northing calibration found no usable wake dips in any period; "
                         "need data near the aligned-pair bearings")
    x = periods["period_start"].astype("int64").to_numpy(float)
    filled = np.interp(x, x[good], periods["absolute_deg"][good])
    fill = dict(zip(periods["period_start"], filled))
    off["absolute_deg"] = off["period_start"].map(fill)
    for col in ("relative_deg",):
        off[col] = off.groupby("turbine")[col].transform(lambda s: s.interpolate().bfill().ffill())
    return off


def mask_spells(w: pd.DataFrame, spells: pd.DataFrame) -> pd.DataFrame:
    w = w.copy()
    for sp in spells.itertuples():
        w.loc[(w.index >= sp.start) & (w.index < sp.end), sp.turbine] = np.nan
    return w


def apply_northing(clean: pd.DataFrame, offsets: pd.DataFrame, spells: pd.DataFrame | None = None):
    """Add ``wind_direction_cal_deg`` (corrected) to ``clean`` (long SCADA) from the
    ``offsets`` of ``calibrate_northing``, and drop rows inside its ``spells``.

    Returns ``(table, removed)`` where ``removed`` counts the spell rows per turbine."""
    df = clean.copy()
    df["wind_direction_cal_deg"] = np.nan
    for o in offsets.itertuples():
        m = (df.turbine == o.turbine) & (df.time >= o.period_start) & (df.time < o.period_end)
        df.loc[m, "wind_direction_cal_deg"] = (df.loc[m, "wind_direction_deg"] + o.offset_deg) % 360
    drop = pd.Series(False, index=df.index)
    if spells is not None:
        for sp in spells.itertuples():
            drop |= (df.turbine == sp.turbine) & (df.time >= sp.start) & (df.time < sp.end)
    removed = (df.loc[drop].groupby("turbine").size().rename("n_removed").reset_index()
               .assign(reason="northing spell"))
    return df.loc[~drop].reset_index(drop=True), removed[["reason", "turbine", "n_removed"]]
