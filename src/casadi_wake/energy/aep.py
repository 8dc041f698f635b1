"""Annual energy production of set-point strategies over a wind rose.

``AEP = H sum_b f_b <P_farm>_b`` with ``H = 8766 h/yr`` (365.25 days), ``f_b`` the rose's bin
frequencies and ``<P_farm>_b`` the farm power (kW, turbine curves required) averaged over the
bin: uniform in direction over its width and in speed over its width (Gauss-Legendre nodes),
with the bin's set-points held (a lookup table applies one set-point per bin). Every strategy
and the zero-yaw baseline are evaluated with the same model, parameters and nodes, so their
difference is the AEP gain. Bins without a set-point (no table entry, an empty or failed bin)
run at zero yaw and are reported.

The interval is paired: each bootstrap replicate of the rose (``WindRose.bootstrap``, whole
days resampled) re-weights strategy and baseline alike; it states how much the gain depends on
which days the record happened to hold, not model error (the validation study measures that).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .windrose import WindRose

HOURS_PER_YEAR = 8766.0
"""Hours of the AEP's year (365.25 days)."""


def _per_bin(name: str, value, d: int, u: int, n: int) -> np.ndarray:
    arr = np.asarray(value, float)
    if arr.ndim == 0 or arr.shape == (n,):
        return np.broadcast_to(arr, (d, u, n)).copy()
    if arr.shape != (d, u, n):
        raise ValueError(f"{name} has shape {arr.shape}; expected a scalar, ({n},) or "
                         f"({d}, {u}, {n}) (directions x speeds x turbines)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} has non-finite values")
    return arr


def bin_nodes(rose: WindRose, nodes: tuple[int, int] = (5, 3), mask_dv=None):
    """The quadrature of a bin average.

    Parameters
    ----------
    rose : WindRose
    nodes : (int, int)
        Gauss-Legendre points across the direction and the speed width; ``(1, 1)`` is the
        bin centre.
    mask_dv : array (D, V) of bool, optional
        The bins to evaluate (default: the populated ones).

    Returns
    -------
    di, ui : array (B,)
        Direction and speed index of each evaluated bin.
    wd : array (B, Q)
        Direction nodes (deg).
    ws : array (B, Q)
        Speed nodes (m/s, floored at 0.05).
    w : array (Q,)
        Their weights (sum 1).
    """
    nd, ns = (int(n) for n in nodes)
    if nd < 1 or ns < 1:
        raise ValueError(f"nodes must be two whole numbers >= 1, got {nodes}")
    mask = rose.freq_dv > 0 if mask_dv is None else np.asarray(mask_dv, bool)
    xd, wdw = np.polynomial.legendre.leggauss(nd)
    xs, wsw = np.polynomial.legendre.leggauss(ns)
    di, ui = np.nonzero(mask)
    wd = (rose.wind_direction_deg[di][:, None, None]
          + rose.direction_half_width_deg * xd[None, :, None]) + 0 * xs[None, None, :]
    ws = (rose.wind_speed_ms[ui][:, None, None]
          + rose.speed_half_width_ms * xs[None, None, :]) + 0 * xd[None, :, None]
    w = (wdw[:, None] * wsw[None, :]).ravel() / 4.0
    q = nd * ns             # explicit: a mask without bins gives (0, Q), not an error
    return di, ui, wd.reshape(di.size, q), np.maximum(ws, 0.05).reshape(di.size, q), w


def free_stream_power(model, farm, rose: WindRose, nodes: tuple[int, int] = (5, 3),
                      mask_dv=None) -> np.ndarray:
    """(D, V) farm power (kW) with no wake, every turbine aligned in the free stream, averaged
    over each bin as ``bin_mean_power`` averages it: ``sum_j P_j(c_j U)`` with ``c_j``
    the model's rotor-averaged shear factor (``LiftingLineModel.rotor_factors``) and the
    interpolant the graph uses. The AEP it gives is the part of a comparison that no wake
    model touches; the rest is the wake loss.

    Parameters
    ----------
    model : LiftingLineModel
    farm : WindFarm
        A farm with turbine curves.
    rose : WindRose
    nodes : (int, int)
        Quadrature points per bin (``bin_nodes``).
    mask_dv : array (D, V) of bool, optional
        Bins to evaluate (others are 0).
    """
    if not farm.has_turbines:
        raise ValueError("energy in kWh needs turbine curves")
    d, u = rose.freq_dv.shape
    di, ui, _, ws, w = bin_nodes(rose, nodes, mask_dv)
    out = np.zeros((d, u))
    if di.size == 0:
        return out
    counts = np.bincount(farm.type_index, minlength=len(farm.turbine_types))
    p = np.zeros(ws.shape)
    for t, c, k in zip(farm.turbine_types, model.rotor_factors(farm), counts):
        p += k * t.power_curve.of_scaled_speed(c)(ws)
    out[di, ui] = p @ w
    return out


def bin_mean_power(model, farm, rose: WindRose, yaw_dvn, kw=0.05, sigma0=0.25,
                   nodes: tuple[int, int] = (5, 3), mask_dv=None) -> np.ndarray:
    """(D, V) farm power (kW) averaged over each bin of ``rose`` with set-points held.

    Parameters
    ----------
    model : LiftingLineModel
    farm : WindFarm
        A farm with turbine curves (powers in kW).
    rose : WindRose
        The bins to average over.
    yaw_dvn : array (D, V, N)
        Set-points per bin (deg).
    kw, sigma0 : float, array (N,) or (D, V, N)
        Wake parameters (dimensionless; rotor diameters).
    nodes : (int, int)
        Quadrature points per bin (``bin_nodes``).
    mask_dv : array (D, V) of bool, optional
        Bins to evaluate (others are 0).
    """
    if not farm.has_turbines:
        raise ValueError("energy in kWh needs turbine curves: build the WindFarm with "
                         "turbines=Turbine(...) (the abstract farm's powers are normalised)")
    d, u = rose.freq_dv.shape
    n = farm.n_turbines
    yaw = np.asarray(yaw_dvn, float)
    if yaw.shape != (d, u, n):
        raise ValueError(f"yaw_dvn has shape {yaw.shape}, expected ({d}, {u}, {n})")
    kw_b, sg_b = _per_bin("kw", kw, d, u, n), _per_bin("sigma0", sigma0, d, u, n)
    di, ui, wd, ws, w = bin_nodes(rose, nodes, mask_dv)
    out = np.zeros((d, u))
    if di.size == 0:
        return out
    rep = w.size
    yaw_s = np.repeat(yaw[di, ui], rep, 0)
    p = model.turbine_powers(farm, wd.ravel(), ws.ravel(), yaw_s,
                             np.repeat(kw_b[di, ui], rep, 0), np.repeat(sg_b[di, ui], rep, 0))
    out[di, ui] = (p.sum(1).reshape(di.size, rep) * w).sum(1)
    return out


def setpoints_from_table(table: pd.DataFrame, rose: WindRose, names) -> tuple[dict, dict]:
    """Per strategy, (D, V, N) set-points (deg) on the rose's bins from a tidy table (rows
    ``strategy, wind_speed_ms, wind_direction_deg, turbine, yaw_deg``); bins the table lacks or
    holds as NaN (empty/failed) are zero yaw, and their share of the rose's frequency is
    returned per strategy.

    Parameters
    ----------
    table : pandas.DataFrame
        A tidy lookup table.
    rose : WindRose
    names : sequence of str
        The farm's turbine names, in its order.

    Returns
    -------
    setpoints : dict
        Strategy -> array (D, V, N) of set-points (deg).
    missing : dict
        Strategy -> share of the rose's frequency without a set-point.
    """
    d, u = rose.freq_dv.shape
    out, missing = {}, {}
    find = rose.bin_of()
    col = {name: j for j, name in enumerate(names)}
    for strategy, g in table.groupby("strategy", sort=False):
        yaw = np.full((d, u, len(names)), np.nan)
        for r in g.itertuples(index=False):
            ik = find(r.wind_direction_deg, r.wind_speed_ms)
            if ik is not None and r.turbine in col:
                yaw[ik[0], ik[1], col[r.turbine]] = r.yaw_deg
        absent = np.isnan(yaw).any(2)
        missing[strategy] = float(rose.freq_dv[absent].sum())
        out[strategy] = np.nan_to_num(yaw, nan=0.0)
    return out, missing


def aep_table(model, farm, rose: WindRose, setpoints: dict, kw=0.05, sigma0=0.25,
              n_boot: int = 200, seed: int = 0, missing: dict | None = None,
              nodes: tuple[int, int] = (5, 3)) -> pd.DataFrame:
    """AEP (MWh/yr) of each strategy's (D, V, N) set-points and of zero yaw, the gain and its
    paired bootstrap interval (5-95 %); beside them the free-stream AEP (no wake,
    ``free_stream_power``) and the zero-yaw wake loss against it (%), at the same
    quadrature ``nodes``. One row per strategy.

    Parameters
    ----------
    model : LiftingLineModel
    farm : WindFarm
        With turbine curves: the AEP is in MWh/yr.
    rose : WindRose
        The wind rose the AEP is over (its frequencies, and its days for the bootstrap).
    setpoints : dict
        Strategy -> array (D, V, N) of set-points (deg) (``setpoints_from_table``).
    kw, sigma0 : float, array (N,) or (D, V, N)
        Wake parameters.
    n_boot : int
        Day-block bootstrap resamples of the rose (0: no interval).
    seed : int
        Seed of the bootstrap.
    missing : dict, optional
        Strategy -> rose frequency without a set-point (reported beside the AEP).
    nodes : (int, int)
        Quadrature points per bin.

    Returns
    -------
    pandas.DataFrame
        ``strategy, aep_mwh, aep_baseline_mwh, aep_gain_mwh, aep_gain_pct,
        aep_gain_low_mwh, aep_gain_high_mwh, aep_free_stream_mwh, wake_loss_pct, ...``
    """
    d, u = rose.freq_dv.shape
    n = farm.n_turbines
    base_dv = bin_mean_power(model, farm, rose, np.zeros((d, u, n)), kw, sigma0, nodes)
    boots = rose.bootstrap(n_boot, seed) if n_boot else None
    to_mwh = HOURS_PER_YEAR / 1000.0
    aep0 = float((rose.freq_dv * base_dv).sum()) * to_mwh
    free = float((rose.freq_dv * free_stream_power(model, farm, rose, nodes)).sum()) * to_mwh
    rows = []
    for strategy, yaw in setpoints.items():
        p_dv = bin_mean_power(model, farm, rose, yaw, kw, sigma0, nodes)
        a = float((rose.freq_dv * p_dv).sum()) * to_mwh
        lo = hi = np.nan
        if boots is not None:
            g = ((boots * (p_dv - base_dv)).sum((1, 2))) * to_mwh
            lo, hi = np.percentile(g, [5, 95])
        rows.append(dict(strategy=strategy, aep_mwh=a, aep_baseline_mwh=aep0,
                         aep_gain_mwh=a - aep0,
                         # a rose with no energy (every bin below cut-in) has no relative gain
                         aep_gain_pct=100 * (a / aep0 - 1) if aep0 > 0 else np.nan,
                         aep_gain_low_mwh=lo, aep_gain_high_mwh=hi,
                         aep_free_stream_mwh=free,
                         wake_loss_pct=100 * (1 - aep0 / free) if free > 0 else np.nan,
                         freq_without_setpoint=(missing or {}).get(strategy, 0.0),
                         freq_outside_rose_bins=rose.outside,
                         quadrature=f"{nodes[0]}x{nodes[1]} Gauss nodes per bin"))
    return pd.DataFrame(rows)
