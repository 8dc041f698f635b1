"""Binned SCADA of one period as aligned arrays (bins x turbines), the unit every predictor
reads and writes."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from .._util.angles import wrap180
from ..data.binning import BinSpec, Bins, bin_scada
from ..data.northing import aligned_pairs


@dataclass(frozen=True)
class BinTable:
    """One period's bins, as arrays.

    Parameters
    ----------
    keys : pandas.MultiIndex
        ``(wind_speed_ms, wind_direction_deg)`` bin centres of the B bins.
    obs : array (B, N)
        Mean ``P_j / P_ref`` (level-corrected).
    std : array (B, N)
        Its sample standard deviation.
    yaw_deg : array (B, N)
        Vane means (deg).
    n : array (B,)
        Samples per bin.
    direction_deg, speed_ms : array (B,)
        Mean direction (deg) and speed (m/s) of each bin's samples.
    ref : array (B,) of int
        Reference-turbine index of each bin.
    names : tuple of str
        Turbine names (the N columns).
    direction_sd_deg : array (B,), optional
        Spread of the samples' directions about the bin centre (deg).
    bins : Bins, optional
        The binning it came from.
    """

    keys: pd.MultiIndex
    obs: np.ndarray
    std: np.ndarray
    yaw_deg: np.ndarray
    n: np.ndarray
    direction_deg: np.ndarray
    speed_ms: np.ndarray
    ref: np.ndarray
    names: tuple
    direction_sd_deg: np.ndarray | None = None
    bins: Bins | None = None

    @classmethod
    def from_bins(cls, bins: Bins, names) -> "BinTable":
        names = tuple(names)
        idx = ["wind_speed_ms", "wind_direction_deg"]
        if bins.conditions.empty:
            raise ValueError("no bin has enough samples in this period")
        cond = bins.conditions.set_index(idx).sort_index()
        pw = bins.power.pivot_table(index=idx, columns="turbine",
                                    values=["power_ratio_mean", "power_ratio_std",
                                            "yaw_mean_deg"]).reindex(cond.index)
        return cls(cond.index, pw["power_ratio_mean"][list(names)].to_numpy(float),
                   pw["power_ratio_std"][list(names)].to_numpy(float),
                   pw["yaw_mean_deg"][list(names)].to_numpy(float),
                   cond.n.to_numpy(float), cond.direction_mean_deg.to_numpy(float),
                   cond.speed_mean_ms.to_numpy(float),
                   np.array([names.index(r) for r in cond.reference]), names,
                   cond.direction_std_deg.to_numpy(float), bins)

    @property
    def size(self) -> int:
        return len(self.keys)

    def align(self, other: "BinTable", values: np.ndarray) -> np.ndarray:
        """``values`` (B_other, N) of ``other``'s bins placed on this table's bins (NaN where
        ``other`` has no such bin)."""
        pos = other.keys.get_indexer(self.keys)
        out = np.full((self.size, values.shape[1]), np.nan)
        out[pos >= 0] = values[pos[pos >= 0]]
        return out

    def with_yaw_offset(self, offset_deg_n: np.ndarray) -> "BinTable":
        """The same bins with ``offset_deg_n`` (N,) deg added to every vane mean: a turbine with
        static misalignment ``s`` runs at the misalignment ``vane + s``."""
        return replace(self, yaw_deg=self.yaw_deg + np.asarray(offset_deg_n, float)[None, :])

    def subset(self, mask_b: np.ndarray) -> "BinTable":
        """The bins where ``mask_b`` (B,) is true (without the source ``bins``)."""
        m = np.asarray(mask_b, bool)
        return replace(self, keys=self.keys[m], obs=self.obs[m], std=self.std[m],
                       yaw_deg=self.yaw_deg[m], n=self.n[m], direction_deg=self.direction_deg[m],
                       speed_ms=self.speed_ms[m], ref=self.ref[m],
                       direction_sd_deg=None if self.direction_sd_deg is None
                       else self.direction_sd_deg[m], bins=None)


def period_bins(clean: pd.DataFrame, farm, spec: BinSpec, direction_column: str,
                time_range=None) -> BinTable:
    """Bin the rows of a prepared (QC'd, northing-corrected) SCADA table of one period.

    Parameters
    ----------
    clean : pandas.DataFrame
        The prepared long SCADA table (``prepare_scada``).
    farm : WindFarm
    spec : BinSpec
        Speed and direction bins.
    direction_column : str
        The direction column to bin on (``wind_direction_cal_deg`` after northing).
    time_range : (str, str), optional
        ``[start, end)`` UTC of the rows to bin (all rows when None).

    Returns
    -------
    BinTable
    """
    rows = clean
    if time_range is not None:
        t = pd.to_datetime(clean.time, utc=True)
        rows = clean[(t >= pd.Timestamp(time_range[0], tz="UTC"))
                     & (t < pd.Timestamp(time_range[1], tz="UTC"))]
    if rows.empty:
        raise ValueError(f"no SCADA rows in the period {time_range}")
    return BinTable.from_bins(bin_scada(rows, farm, spec, direction_column=direction_column),
                              farm.names)


def evaluation_cells(table: BinTable, farm, speeds_ms=(7.0,), window_deg: float = 15.0,
                     max_spacing_d: float = 10.5) -> tuple[np.ndarray, pd.DataFrame]:
    """Cells scored: the downstream turbine of each aligned pair (spacing <= ``max_spacing_d``
    D) in bins within ``window_deg`` of the pair's bearing at the speed-bin centres
    ``speeds_ms``. Returns the union mask (B, N) and the pairs with one mask each."""
    names = list(table.names)
    pairs = aligned_pairs(farm, max_spacing_d=max_spacing_d).reset_index(drop=True)
    ws = table.keys.get_level_values(0).to_numpy()
    wd = table.keys.get_level_values(1).to_numpy()
    speed_ok = np.isin(ws, np.asarray(speeds_ms, float))
    union = np.zeros((table.size, len(names)), bool)
    masks = []
    for pr in pairs.itertuples():
        m = np.zeros_like(union)
        m[:, names.index(pr.down)] = speed_ok & (np.abs(wrap180(wd - pr.bearing_deg))
                                                 <= window_deg)
        masks.append(m)
        union |= m
    pairs["mask"] = masks
    return union, pairs
