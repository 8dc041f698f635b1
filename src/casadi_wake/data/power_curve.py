"""Empirical power curves from SCADA by the method of bins (IEC 61400-12-1 style; numpy/pandas).

``method_of_bins`` bins 10-min (speed, power) pairs of quality-controlled SCADA in 0.5 m/s
bins centred on multiples of 0.5 m/s, after normalising speed to the reference air density
``rho_0 = 1.225 kg/m^3`` (``U_n = U (rho / rho_0)^(1/3)``, ``rho`` from the ambient temperature
and the site elevation's standard pressure, when a temperature column exists). A bin counts
when it holds at least ``min_samples`` records (IEC: 3); each has its mean speed, mean power and
the standard error of its power.

``empirical_turbine`` turns the curve into a ``Turbine``. SCADA
has no thrust, so the thrust curve is an assumption, stated in the turbine's ``notes``: ``Ct =
ct_design`` (default 0.75, the constant our La Haute Borne calibration is fitted with) from cut-in
to rated speed, and constant rotor thrust above it, ``Ct = ct_design (U_r / U)^2`` (a pitch-
regulated rotor holds its thrust roughly at the rated value). From the rated speed (the first bin
within 2 % of the binned plateau) the power holds at the plateau up to ``cut_out_ms`` (the manufacturer's value; La Haute Borne's MM82:
25 m/s) and is zero beyond.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

RHO_0 = 1.225
R_AIR = 287.05


def air_density(temperature_c, elevation_m: float = 0.0) -> np.ndarray:
    """Air density (kg/m^3) from the temperature (deg C) and the standard-atmosphere pressure
    at ``elevation_m`` (m)."""
    p = 101325.0 * (1.0 - 2.25577e-5 * float(elevation_m)) ** 5.25588
    return p / (R_AIR * (np.asarray(temperature_c, float) + 273.15))


def method_of_bins(clean: pd.DataFrame, bin_width_ms: float = 0.5, min_samples: int = 3,
                   elevation_m: float = 0.0, turbines=None) -> pd.DataFrame:
    """The binned power curve of ``clean`` (standard long SCADA, quality-controlled).

    Returns one row per populated bin: ``bin_ms`` (centre), ``wind_speed_ms`` (mean of the
    density-normalised speeds), ``power_kw`` (mean), ``power_se_kw`` (standard error), ``n``.
    ``turbines``: restrict to these turbines (default all, pooled); ``bin_width_ms``: the
    bins' width (m/s); bins with fewer than ``min_samples`` are dropped; ``elevation_m``: the
    site's elevation for the air density.
    """
    if bin_width_ms <= 0:
        raise ValueError(f"bin_width_ms must be positive, got {bin_width_ms!r}")
    if min_samples < 1:
        raise ValueError(f"min_samples must be >= 1, got {min_samples!r}")
    df = clean if turbines is None else clean[clean.turbine.isin(list(turbines))]
    if df.empty:
        raise ValueError(f"no SCADA rows for turbines {turbines!r}")
    u = df["wind_speed_ms"].to_numpy(float)
    if "ambient_temp_c" in df and df["ambient_temp_c"].notna().any():
        t = df["ambient_temp_c"].to_numpy(float)
        rho = np.where(np.isfinite(t), air_density(t, elevation_m), RHO_0)
        u = u * (rho / RHO_0) ** (1.0 / 3.0)
    b = np.round(u / bin_width_ms) * bin_width_ms
    g = pd.DataFrame({"bin_ms": b, "u": u, "p": df["power_kw"].to_numpy(float)}).groupby("bin_ms")
    out = pd.DataFrame({"wind_speed_ms": g.u.mean(), "power_kw": g.p.mean(),
                        "power_se_kw": g.p.std(ddof=1) / np.sqrt(g.p.count()),
                        "n": g.p.count()}).reset_index()
    out = out[out.n >= min_samples].reset_index(drop=True)
    if len(out) < 4:
        raise ValueError(f"only {len(out)} speed bins hold >= {min_samples} samples: too few for "
                         f"a power curve")
    return out


def empirical_turbine(curve: pd.DataFrame, name: str, rotor_diameter_m: float,
                      hub_height_m: float, rated_power_kw: float, cut_out_ms: float = 25.0,
                      ct_design: float = 0.75):
    """A ``Turbine`` named ``name`` from a ``method_of_bins`` ``curve`` (see the module
    docstring for the thrust assumption and the extension to cut-out): ``rotor_diameter_m``,
    ``hub_height_m`` (m), ``rated_power_kw`` (kW), ``cut_out_ms`` (m/s) and the design
    thrust coefficient ``ct_design``."""
    from ..wake.turbine import Turbine

    if not 0 < ct_design < 1:
        raise ValueError(f"ct_design must lie in (0, 1), got {ct_design!r}")
    c = curve.sort_values("wind_speed_ms")
    u = c.wind_speed_ms.to_numpy(float)
    p = np.clip(c.power_kw.to_numpy(float), 0.0, rated_power_kw)
    # cut-in: the first bin above 0.5 % of rated (lower bins, kept by a power > 0 filter, are
    # idling records); rated speed: the first bin within 2 % of the curve's own plateau
    first = int(np.argmax(p >= 0.005 * rated_power_kw))
    plateau = float(p.max())
    top = int(np.argmax(p >= 0.98 * plateau))
    u_r = float(u[top])
    if cut_out_ms <= u[top]:
        raise ValueError(f"cut_out_ms {cut_out_ms!r} must exceed the rated speed {u_r:.3g} m/s")
    p_run = np.concatenate([p[first:top], [plateau]])
    # above rated: knots every 1 m/s, so the interpolated thrust follows the assumption
    above = np.arange(np.floor(u_r) + 1.0, cut_out_ms, 1.0)
    u = np.concatenate([[0.0, u[first - 1] if first > 0 else 0.5 * u[first]], u[first:top + 1],
                        above, [cut_out_ms, cut_out_ms + 0.01, 50.0]])
    p = np.concatenate([[0.0, 0.0], p_run, np.full(above.size, plateau), [plateau, 0.0, 0.0]])
    ct = np.where(u <= u_r, ct_design, ct_design * (u_r / np.maximum(u, u_r)) ** 2)
    ct[p == 0] = 0.0
    notes = (f"power: method of bins (0.5 m/s, density-normalised) on SCADA, "
             f"{int(curve.n.sum())} records; zero below {u[2]:.3g} m/s; held at its plateau "
             f"{plateau:.0f} kW (nameplate {rated_power_kw:g}) from {u_r:.3g} m/s to cut-out "
             f"{cut_out_ms:g} m/s",
             f"thrust ASSUMED (SCADA has none): Ct = {ct_design} up to rated speed, constant "
             f"thrust Ct = {ct_design} (U_r/U)^2 above")
    return Turbine(name, rotor_diameter_m, hub_height_m, tuple(u), tuple(p), tuple(ct), notes)


def scada_turbine(time_range=("2014-01-01", "2014-09-01"), source=None, layout=None):
    """The empirical turbine of a farm's SCADA (default: the shipped La Haute Borne file and
    layout, January-August 2014): QC (no northing needed), method of bins pooled over all
    turbines, rated power, diameter and hub height from the layout table (its first row);
    returns ``(turbine, binned curve)``."""
    from .prepare import prepare_scada
    from .scada import read_layout

    table, farm = read_layout(layout)
    for col in ("rotor_diameter_m", "hub_height_m", "rated_power_kw"):
        if col not in table:
            raise ValueError(f"an empirical turbine needs the layout column {col!r}; the "
                             f"layout has {list(table.columns)}")
    prep = prepare_scada(source, farm, table, time_range, northing=False)
    row = table.iloc[0]
    curve = method_of_bins(prep.clean, elevation_m=float(row.get("elevation_m", 0.0)))
    span = "all data" if time_range is None else f"{time_range[0]} to {time_range[1]}"
    turbine = empirical_turbine(curve, f"{row.get('model', 'turbine')} (empirical, {span})",
                                float(row.rotor_diameter_m), float(row.hub_height_m),
                                float(row.rated_power_kw))
    return turbine, curve
