"""A lookup table as a controller: interpolation circular in direction, linear in speed
(numpy only)."""

from __future__ import annotations

import numpy as np
import pandas as pd


class LookupTable:
    """Yaw set-points of one strategy on a speed x direction grid.

    Empty bins (NaN set-points) are treated as zero yaw by ``setpoints`` and counted in
    ``n_empty`` (a controller must answer; the table itself keeps them marked).

    Parameters
    ----------
    table : pandas.DataFrame
        Tidy rows with ``strategy, wind_speed_ms, wind_direction_deg, turbine, yaw_deg``.
    strategy : str
        The strategy to read.
    turbines : sequence of str
        Turbine names, in the order of the set-points returned.
    """

    def __init__(self, table: pd.DataFrame, strategy: str, turbines):
        sub = table[table.strategy == strategy]
        if sub.empty:
            raise ValueError(f"strategy {strategy!r} is not in the table "
                             f"({sorted(table.strategy.unique())})")
        self.strategy = strategy
        self.turbines = list(turbines)
        self.speeds = np.sort(sub.wind_speed_ms.unique())
        self.directions = np.sort(sub.wind_direction_deg.unique())
        grid = sub.pivot_table(index=["wind_speed_ms", "wind_direction_deg"], columns="turbine",
                               values="yaw_deg", dropna=False)
        full = pd.MultiIndex.from_product([self.speeds, self.directions])
        grid = grid.reindex(full)[self.turbines]
        self.n_empty = int(grid.isna().any(axis=1).sum())
        self.yaw_sdn = grid.to_numpy().reshape(self.speeds.size, self.directions.size,
                                               len(self.turbines))

    def setpoints(self, wind_direction_deg, wind_speed_ms, mode: str = "interpolate"
                  ) -> np.ndarray:
        """Set-points (deg), shape (S, N), for directions (deg) and speeds (m/s) of shape (S,).

        ``mode``: ``"interpolate"`` (circular-linear in direction, linear in speed) or
        ``"nearest"`` (the bin a binned table would be read at, as in the paper)."""
        if mode not in ("interpolate", "nearest"):
            raise ValueError(f"mode must be 'interpolate' or 'nearest', got {mode!r}")
        wd = np.atleast_1d(np.asarray(wind_direction_deg, float)) % 360.0
        ws = np.broadcast_to(np.asarray(wind_speed_ms, float), wd.shape)
        y = np.nan_to_num(self.yaw_sdn, nan=0.0)
        if mode == "nearest":
            dd = np.abs((wd[:, None] - self.directions[None, :] + 180.0) % 360.0 - 180.0)
            di = np.argmin(dd, axis=1)
            si = np.argmin(np.abs(ws[:, None] - self.speeds[None, :]), axis=1)
            return y[si, di]
        d = self.directions
        ext = np.concatenate([d, [d[0] + 360.0]])
        yy = np.concatenate([y, y[:, :1]], axis=1)
        per_speed = np.stack([np.stack([np.interp(wd, ext, yy[i, :, j], period=360.0)
                                        for j in range(y.shape[2])], axis=1)
                              for i in range(y.shape[0])])       # (n_speeds, S, N)
        if self.speeds.size == 1:
            return per_speed[0]
        pos = np.clip(np.interp(ws, self.speeds, np.arange(self.speeds.size)), 0,
                      self.speeds.size - 1)
        lo = np.floor(pos).astype(int)
        hi = np.minimum(lo + 1, self.speeds.size - 1)
        f = (pos - lo)[:, None]
        idx = np.arange(wd.size)
        return (1 - f) * per_speed[lo, idx] + f * per_speed[hi, idx]
