"""Conditional averaging of SCADA into wind-condition bins (pandas/scipy; no casadi).

As in the paper: wind speed +-1 m/s, direction +-2.5 deg, and TI +-2.5 % when a speed-std
column exists (otherwise no TI axis): ``BinSpec.ti_centre_pct`` selects one TI bin of the
reference turbine (run one calibration per TI bin for a TI axis, as the paper's cases do). Per bin: the normalised power ``P_j / P_ref`` of every
turbine (mean, std, count) with a free-stream reference turbine chosen per direction (the most
upstream one), and the bin's condition distributions: a Weibull fitted to the reference speed
and truncated to the bin, the direction mean and spread, and a Gaussian fit of the yaw
misalignment (vane). Timestamps where a turbine is missing are removed and counted.

Free-stream level differences (La Haute Borne: R80721 produces 15-20 % less in free stream,
and the differences change with direction over the terrain) would bias every ratio; with
``level_correction`` each bin's ratio ``P_j / P_ref`` is divided by the local free-stream level
of ``j`` relative to the reference: the median ratio over samples of the same speed bin within
``level_window_deg`` of the bin's direction where both turbines are at least
``unwaked_margin_deg`` away from every bearing that would wake them (``levels`` in the result).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import optimize

from .._util.angles import circular_mean_deg, wrap180
from .northing import aligned_pairs


@dataclass
class BinSpec:
    """Bin definition. Speeds and directions are bin centres; half-widths in the same units.

    Parameters
    ----------
    speed_centres_ms : tuple
        Speed-bin centres (m/s).
    speed_half_width_ms : float
        Their half-width (m/s).
    direction_step_deg, direction_half_width_deg : float
        Direction-bin spacing and half-width (deg).
    ti_centre_pct, ti_half_width_pct : float
        A turbulence-intensity bin (%; None: every TI).
    min_samples : int
        Fewest samples a bin is kept with.
    """

    speed_centres_ms: tuple = (5.0, 7.0, 9.0)
    speed_half_width_ms: float = 1.0
    direction_step_deg: float = 5.0
    direction_half_width_deg: float = 2.5
    ti_centre_pct: float | None = None
    ti_half_width_pct: float = 2.5
    min_samples: int = 2

    def __post_init__(self):
        if self.speed_half_width_ms <= 0 or self.direction_half_width_deg <= 0:
            raise ValueError(f"bin half-widths must be positive, got speed "
                             f"{self.speed_half_width_ms!r}, direction "
                             f"{self.direction_half_width_deg!r}")
        if not 0 < self.direction_step_deg <= 180:
            raise ValueError(f"direction_step_deg must be in (0, 180], got "
                             f"{self.direction_step_deg!r}")
        if len(self.speed_centres_ms) == 0 or min(self.speed_centres_ms) - \
                self.speed_half_width_ms < 0:
            raise ValueError(f"speed bins must lie above 0 m/s, got centres "
                             f"{self.speed_centres_ms} +- {self.speed_half_width_ms}")
        if self.ti_centre_pct is not None and (self.ti_half_width_pct <= 0
                                               or self.ti_centre_pct < 0):
            raise ValueError(f"impossible TI bin {self.ti_centre_pct!r} +- "
                             f"{self.ti_half_width_pct!r} %")
        if self.min_samples < 2:
            raise ValueError(f"min_samples must be >= 2, got {self.min_samples!r}")

    def direction_centres(self) -> np.ndarray:
        return np.arange(0.0, 360.0, self.direction_step_deg)


@dataclass
class Bins:
    """Binned statistics. ``power``: one row per bin and turbine; ``conditions``: one row per
    bin; ``skipped``: bins that could not be used, with the reason; ``samples``: the per-sample
    wide table the bins were formed from; ``removed``: rows removed as incomplete timestamps."""

    power: pd.DataFrame
    conditions: pd.DataFrame
    skipped: pd.DataFrame
    samples: pd.DataFrame
    removed: pd.DataFrame
    levels: pd.DataFrame = field(default_factory=pd.DataFrame)


def upstream_order(farm, direction_deg: float) -> list[str]:
    """Turbine names sorted upstream-first for a wind direction."""
    a = np.deg2rad(direction_deg)
    xp = -farm.x_m * np.sin(a) - farm.y_m * np.cos(a)
    return [farm.names[i] for i in np.argsort(xp, kind="stable")]


def wide_samples(table: pd.DataFrame, farm, direction_column="wind_direction_cal_deg"):
    """Per-timestamp wide table with every turbine valid; returns ``(samples, removed)``."""
    if direction_column not in table:
        raise ValueError(f"column {direction_column!r} missing: run the northing calibration "
                         f"first (or pass direction_column='wind_direction_deg')")
    cols = ["power_kw", "wind_speed_ms", direction_column, "vane_deg"]
    if "speed_std_ms" in table:
        cols.append("speed_std_ms")
    wide = table.pivot(index="time", columns="turbine", values=cols)
    complete = wide.notna().all(axis=1)
    present = table.assign(ok=table.time.map(complete)).query("not ok")
    removed = (present.groupby("turbine").size().rename("n_removed").reset_index()
               .assign(reason="incomplete timestamp"))[["reason", "turbine", "n_removed"]]
    wide = wide[complete]
    out = pd.DataFrame(index=wide.index)
    for t in farm.names:
        out[f"P_{t}"] = wide[("power_kw", t)]
        out[f"U_{t}"] = wide[("wind_speed_ms", t)]
        out[f"yaw_{t}"] = wide[("vane_deg", t)]
        out[f"wd_{t}"] = wide[(direction_column, t)]
        if "speed_std_ms" in table:
            out[f"TI_{t}"] = 100 * wide[("speed_std_ms", t)] / wide[("wind_speed_ms", t)]
    out["wind_direction_deg"] = circular_mean_deg(out[[f"wd_{t}" for t in farm.names]].to_numpy(),
                                                  axis=1)
    return out, removed


def _unwaked(farm, direction_deg: np.ndarray, margin_deg: float) -> pd.DataFrame:
    pairs = aligned_pairs(farm, max_spacing_d=20.0)
    out = {}
    for t in farm.names:
        bearings = pairs.loc[pairs.down == t, "bearing_deg"].to_numpy()
        if bearings.size == 0:
            out[t] = np.ones_like(direction_deg, bool)
        else:
            out[t] = np.all(np.abs(wrap180(direction_deg[:, None] - bearings[None, :]))
                            > margin_deg, axis=1)
    return pd.DataFrame(out)


def fit_truncated_weibull(u: np.ndarray, lo: float, hi: float):
    """MLE of a Weibull (shape, scale) from samples truncated to ``[lo, hi]``."""
    u = np.asarray(u, float)
    if u.size < 5 or np.ptp(u) == 0:
        return np.nan, np.nan
    logu = np.log(u)

    def nll(theta):
        k, c = np.exp(np.clip(theta, -10.0, 10.0))
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            mass = np.exp(-(lo / c) ** k) - np.exp(-(hi / c) ** k)
            logpdf = np.log(k / c) + (k - 1) * (logu - np.log(c)) - (u / c) ** k
        if not mass > 1e-300 or not np.all(np.isfinite(logpdf)):
            return 1e300
        return -(logpdf.sum() - u.size * np.log(mass))

    res = optimize.minimize(nll, np.log([3.0, max(u.mean(), 0.5)]), method="Nelder-Mead",
                            options={"xatol": 1e-6, "fatol": 1e-8, "maxiter": 2000})
    k, c = np.exp(res.x)
    return float(k), float(c)


def bin_scada(table: pd.DataFrame, farm, spec: BinSpec | None = None,
              direction_column="wind_direction_cal_deg", level_correction=True,
              unwaked_margin_deg=20.0, level_window_deg=40.0, fit_weibull=True) -> Bins:
    """Bin calibrated SCADA (see the module docstring).

    Parameters
    ----------
    table : DataFrame
        Quality-controlled, northing-corrected SCADA in the standard long form.
    farm : WindFarm
        The layout whose turbines the table holds.
    spec : BinSpec, optional
        Speed, direction and turbulence bins (default ``BinSpec``).
    direction_column : str
        The direction column binned (deg; the calibrated one by default).
    level_correction : bool
        Correct each turbine's power level from its unwaked sectors.
    unwaked_margin_deg, level_window_deg : float
        The margin to any wake sector and the window of those sectors (deg).
    fit_weibull : bool
        Fit a truncated Weibull to each speed bin's samples.
    """
    spec = spec or BinSpec()
    samples, removed = wide_samples(table, farm, direction_column)
    names = list(farm.names)
    wd = samples["wind_direction_deg"].to_numpy()
    centres = spec.direction_centres()
    dir_idx = np.full(wd.size, -1)
    dist = np.abs(wrap180(wd[:, None] - centres[None, :]))
    nearest = np.argmin(dist, axis=1)
    inside = dist[np.arange(wd.size), nearest] <= spec.direction_half_width_deg
    dir_idx[inside] = nearest[inside]
    # reference turbine and its speed per sample
    refs = {c: upstream_order(farm, c)[0] for c in centres}
    samples["dir_bin"] = dir_idx
    samples["reference"] = [refs[centres[i]] if i >= 0 else None for i in dir_idx]
    u_all = samples[[f"U_{t}" for t in names]].to_numpy()
    ref_idx = np.array([names.index(refs[c]) for c in centres])
    u_ref = np.where(dir_idx >= 0, u_all[np.arange(wd.size), ref_idx[np.maximum(dir_idx, 0)]],
                     np.nan)
    samples["U_ref"] = u_ref
    sp = np.asarray(spec.speed_centres_ms, float)
    sdist = np.abs(u_ref[:, None] - sp[None, :])
    snear = np.argmin(np.where(np.isnan(sdist), np.inf, sdist), axis=1)
    sin = np.take_along_axis(sdist, snear[:, None], 1)[:, 0] <= spec.speed_half_width_ms
    samples["speed_bin"] = np.where(sin, snear, -1)
    if spec.ti_centre_pct is not None:
        if f"TI_{names[0]}" not in samples:
            raise ValueError("a TI bin needs a speed_std_ms column (none in this SCADA)")
        ti_all = samples[[f"TI_{t}" for t in names]].to_numpy()
        ti_ref = np.where(dir_idx >= 0, ti_all[np.arange(wd.size),
                                                ref_idx[np.maximum(dir_idx, 0)]], np.nan)
        samples["TI_ref"] = ti_ref
        outside = ~(np.abs(ti_ref - spec.ti_centre_pct) <= spec.ti_half_width_pct)
        samples.loc[outside, "speed_bin"] = -1
    free = _unwaked(farm, wd, unwaked_margin_deg).to_numpy()
    p_all = samples[[f"P_{t}" for t in names]].to_numpy()
    speed_bin = samples["speed_bin"].to_numpy()
    rows, cond_rows, skipped, level_rows = [], [], [], []
    for (si, di), grp in samples[(samples.dir_bin >= 0) & (samples.speed_bin >= 0)].groupby(
            ["speed_bin", "dir_bin"]):
        ref = refs[centres[di]]
        key = dict(wind_speed_ms=sp[si], wind_direction_deg=centres[di])
        if len(grp) < spec.min_samples:
            skipped.append(dict(**key, n=len(grp), reason="fewer than min_samples samples"))
            continue
        level = (_local_levels(p_all, free, wd, speed_bin, si, centres[di], names.index(ref),
                               level_window_deg) if level_correction else np.ones(len(names)))
        level_rows.append(dict(**key, reference=ref, **dict(zip(names, level))))
        ratio = {t: grp[f"P_{t}"] / grp[f"P_{ref}"] / level[j] for j, t in enumerate(names)}
        for t in names:
            rows.append(dict(**key, turbine=t, reference=ref, n=len(grp),
                             power_ratio_mean=float(ratio[t].mean()),
                             power_ratio_std=0.0 if t == ref else float(ratio[t].std(ddof=1)),
                             yaw_mean_deg=float(grp[f"yaw_{t}"].mean())))
        vane = grp[[f"yaw_{t}" for t in names]].to_numpy().ravel()
        lo, hi = sp[si] - spec.speed_half_width_ms, sp[si] + spec.speed_half_width_ms
        k, c = fit_truncated_weibull(grp["U_ref"].to_numpy(), lo, hi) if fit_weibull else (
            np.nan, np.nan)
        cond_rows.append(dict(**key, reference=ref, n=len(grp),
                              direction_mean_deg=float(circular_mean_deg(grp.wind_direction_deg)),
                              direction_std_deg=float(np.std(wrap180(grp.wind_direction_deg
                                                                     - centres[di]))),
                              speed_mean_ms=float(grp.U_ref.mean()), weibull_shape=k,
                              weibull_scale_ms=c, yaw_error_mean_deg=float(np.mean(vane)),
                              yaw_error_sd_deg=float(np.std(vane, ddof=1))))
    power = pd.DataFrame(rows)
    cond = pd.DataFrame(cond_rows)
    skip = pd.DataFrame(skipped, columns=["wind_speed_ms", "wind_direction_deg", "n", "reason"])
    return Bins(power, cond, skip, samples, removed, pd.DataFrame(level_rows))


def _local_levels(p_all, free, wd, speed_bin, si, centre, ref, window_deg, min_samples=20):
    """Free-stream level of each turbine relative to the reference near one bin: the median of
    ``P_j / P_ref`` over samples of the same speed bin within ``window_deg`` of the bin's
    direction where neither is waked (1 where fewer than ``min_samples`` such samples)."""
    near = (speed_bin == si) & (np.abs(wrap180(wd - centre)) <= window_deg) & free[:, ref]
    out = np.ones(p_all.shape[1])
    for j in range(p_all.shape[1]):
        m = near & free[:, j]
        if j != ref and m.sum() >= min_samples:
            out[j] = float(np.median(p_all[m, j] / p_all[m, ref]))
    return out
