"""Wind roses: frequencies of (direction, speed) bins (numpy/pandas only).

A ``WindRose`` holds bin centres ``wind_direction_deg`` (D,) and ``wind_speed_ms`` (V,)
and frequencies ``freq_dv`` (D, V) of the whole record: they sum to at most one, the rest
(``outside``) being records outside every speed bin (below the lowest or above the highest
centre +- half-width), which an energy estimate counts at zero power. Built from samples (SCADA:
the northing-corrected farm-mean direction and the speed of the most upstream turbine), from a
FLORIS ``WindRose`` / ``TimeSeries``, or from a long csv; ``WindRose.regrid`` sums a rose
onto another grid (e.g. FLORIS's 1 deg x 1 m/s onto a table's 5 deg x 1 m/s bins).

Sampling intervals: ``WindRose.bootstrap`` resamples whole days of the record (10-min
records within a day are strongly correlated) when the rose was built from time-stamped samples;
a rose given as frequencies with a record count is resampled multinomially; otherwise there is
no sampling interval and it returns None.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .._util import validate as v
from .._util.angles import wrap180


@dataclass(frozen=True)
class WindRose:
    """A wind rose: the frequency of each direction and speed bin.

    Parameters
    ----------
    wind_direction_deg : array (D,)
        Direction-bin centres (deg).
    wind_speed_ms : array (V,)
        Speed-bin centres (m/s).
    freq_dv : array (D, V)
        Frequencies (sum <= 1; what lies outside counts at zero power).
    direction_half_width_deg : float
        Half width of a direction bin (deg).
    speed_half_width_ms : float
        Half width of a speed bin (m/s).
    source : str
        Where the rose came from (for reports).
    n_records : int, optional
        Record count, when built from samples (for resampling).
    record_dv : array (R,) of int, optional
        Flat bin index of each record (-1 outside).
    record_day : array (R,), optional
        Each record's day (the day-block bootstrap resamples whole days).
    ti_dv : array (D, V), optional
        Turbulence intensity of each bin (fraction, e.g. 0.06) when the source gives one (a
        FLORIS ``WindRose``'s ``ti_table``).
    """

    wind_direction_deg: np.ndarray
    wind_speed_ms: np.ndarray
    freq_dv: np.ndarray
    direction_half_width_deg: float
    speed_half_width_ms: float
    source: str = ""
    n_records: int | None = None
    record_dv: np.ndarray | None = field(default=None, repr=False)
    record_day: np.ndarray | None = field(default=None, repr=False)
    ti_dv: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self):
        d = v.finite_array("wind_direction_deg", self.wind_direction_deg, ndim=(1,))
        u = v.finite_array("wind_speed_ms", self.wind_speed_ms, ndim=(1,))
        if np.any(u < 0):
            raise ValueError(f"wind_speed_ms must be >= 0, got {u[u < 0][0]:g}")
        f = v.finite_array("freq_dv", self.freq_dv, ndim=(2,))
        if f.shape != (d.size, u.size):
            raise ValueError(f"freq_dv has shape {f.shape}, expected ({d.size}, {u.size}) "
                             f"(directions x speeds)")
        if np.any(f < 0):
            raise ValueError(f"freq_dv must be >= 0, got {f[f < 0][0]:g}")
        if f.sum() > 1 + 1e-9:
            raise ValueError(f"freq_dv sums to {f.sum():.12g} > 1")
        if np.any(np.diff(u) <= 0):
            raise ValueError(f"wind_speed_ms must increase strictly, got {u.tolist()}")
        for name, val in (("wind_direction_deg", np.mod(d, 360.0)), ("wind_speed_ms", u),
                          ("freq_dv", f)):
            object.__setattr__(self, name, val)
        if self.ti_dv is not None:
            ti = np.broadcast_to(np.asarray(self.ti_dv, float), f.shape).copy()
            if not np.all(np.isfinite(ti)) or np.any((ti <= 0) | (ti >= 1)):
                raise ValueError("ti_dv (turbulence intensity per bin) must lie in (0, 1)")
            object.__setattr__(self, "ti_dv", ti)

    @property
    def outside(self) -> float:
        """Fraction of the record outside every bin (counted at zero power)."""
        return float(max(0.0, 1.0 - self.freq_dv.sum()))

    # ------------------------------------------------------------------ builders
    @classmethod
    def from_samples(cls, wind_direction_deg, wind_speed_ms, directions_deg, speeds_ms,
                     direction_half_width_deg: float | None = None,
                     speed_half_width_ms: float | None = None, times=None,
                     source: str = "samples") -> "WindRose":
        """Frequencies of records (direction deg, speed m/s; each (R,)) in bins centred on
        ``directions_deg`` (D,) and ``speeds_ms`` (V,); half-widths default to half the
        spacing. ``times`` (R,) time stamps enable the day-block bootstrap."""
        wd = v.finite_array("wind_direction_deg", wind_direction_deg, ndim=(1,))
        ws = v.finite_array("wind_speed_ms", wind_speed_ms, ndim=(1,))
        if wd.shape != ws.shape:
            raise ValueError(f"wind_direction_deg ({wd.size}) and wind_speed_ms ({ws.size}) "
                             f"need one value per record")
        if wd.size == 0:
            raise ValueError("a wind rose needs at least one record, got none")
        dc = np.asarray(directions_deg, float)
        uc = np.asarray(speeds_ms, float)
        hd = float(direction_half_width_deg if direction_half_width_deg is not None else
                   0.5 * (360.0 / dc.size))
        hu = float(speed_half_width_ms if speed_half_width_ms is not None else
                   0.5 * (np.min(np.diff(uc)) if uc.size > 1 else 1.0))
        idx = bin_index(wd, ws, dc, uc, hd, hu)
        counts = np.bincount(idx[idx >= 0], minlength=dc.size * uc.size)
        day = None
        if times is not None:
            t = pd.to_datetime(pd.Series(times))
            day = t.dt.floor("D").to_numpy()
        return cls(dc, uc, counts.reshape(dc.size, uc.size) / wd.size, hd, hu, source, wd.size,
                   idx, day)

    @classmethod
    def from_scada(cls, prepared, farm, directions_deg, speeds_ms,
                   direction_half_width_deg: float | None = None,
                   speed_half_width_ms: float | None = None) -> "WindRose":
        """From prepared SCADA (``casadi_wake.data.prepare.prepare_scada``): per
        time stamp with every turbine valid, the (northing-corrected) farm-mean direction and
        the nacelle-anemometer speed of the turbine most upstream for that direction (the
        free-stream reference of the calibration)."""
        wd, ws, times = scada_records(prepared, farm)
        span = f"{times.min():%Y-%m-%d} to {times.max():%Y-%m-%d}"
        return cls.from_samples(wd, ws, directions_deg, speeds_ms, direction_half_width_deg,
                                speed_half_width_ms, times,
                                source=f"SCADA {span}: farm-mean direction ({prepared.direction_column}),"
                                       f" most-upstream nacelle speed; {wd.size} records")

    @classmethod
    def from_floris(cls, wind, direction_half_width_deg: float | None = None,
                    speed_half_width_ms: float | None = None) -> "WindRose":
        """From a FLORIS ``WindRose`` (its frequency table) or ``TimeSeries`` (its samples,
        binned at 1 deg x 1 m/s)."""
        wd, ws = np.asarray(wind.wind_directions, float), np.asarray(wind.wind_speeds, float)
        if hasattr(wind, "freq_table"):
            f = np.asarray(wind.freq_table, float)
            if f.ndim != 2:
                raise ValueError(f"FLORIS wind rose has a {f.ndim}-d frequency table; only "
                                 f"WindRose (direction x speed) is supported")
            hd = direction_half_width_deg or 0.5 * (np.min(np.diff(wd)) if wd.size > 1 else 360)
            hu = speed_half_width_ms or 0.5 * (np.min(np.diff(ws)) if ws.size > 1 else 1.0)
            ti = getattr(wind, "ti_table", None)
            if ti is not None:
                ti = np.broadcast_to(np.asarray(ti, float), f.shape).copy()
                bad = ~np.isfinite(ti) | (ti <= 0)
                if np.any(bad & (f > 0)):
                    raise ValueError("FLORIS wind rose has no valid turbulence intensity in a "
                                     "bin with frequency")
                if bad.any():    # empty bins (FLORIS leaves them NaN): the rose's mean TI
                    ti[bad] = np.average(ti[~bad], weights=f[~bad]) if f[~bad].sum() > 0 \
                        else float(np.nanmean(np.where(bad, np.nan, ti)))
            # FLORIS has normalised the table already (its WindRose always does)
            return cls(wd, ws, f / f.sum(), hd, hu, "FLORIS WindRose", ti_dv=ti)
        return cls.from_samples(wd, ws, np.arange(0.0, 360.0, 1.0),
                                np.arange(1.0, np.ceil(ws.max()) + 1.0), 0.5, 0.5,
                                source="FLORIS TimeSeries")

    def to_floris(self, turbulence_intensity: float | None = None, renormalise: bool = False):
        """A FLORIS ``WindRose`` with these bins, frequencies and TI (this rose's ``ti_dv``,
        else ``turbulence_intensity``, else 0.06; needs FLORIS).

        FLORIS's ``WindRose`` always divides its table by its sum, so a rose with frequency
        outside its bins (``outside`` > 0) would have that share spread over the bins and its
        AEP overstated. That is refused unless ``renormalise=True``; to keep the share, use
        ``casadi_wake.bridges.floris.floris_conditions`` and pass its frequencies explicitly
        (``get_farm_AEP(freq=F)``), as ``evaluate_in_floris`` does.
        """
        from floris import WindRose as FlorisWindRose

        if self.outside > 1e-12 and not renormalise:
            raise ValueError(
                f"wind rose {self.source or ''}: {100 * self.outside:.3g} % of its frequency "
                f"lies outside its bins, and a FLORIS WindRose would spread it over them "
                f"(pass renormalise=True to accept that, or use casadi_wake.bridges.floris."
                f"floris_conditions and get_farm_AEP(freq=...) to keep it)")
        ti = (self.ti_dv.copy() if self.ti_dv is not None else
              float(0.06 if turbulence_intensity is None else turbulence_intensity))
        return FlorisWindRose(wind_directions=self.wind_direction_deg.copy(),
                              wind_speeds=self.wind_speed_ms.copy(),
                              ti_table=ti, freq_table=self.freq_dv.copy())

    @classmethod
    def from_csv(cls, path, n_records: int | None = None) -> "WindRose":
        """From a long csv with columns ``wind_direction_deg, wind_speed_ms, frequency`` and,
        optionally, ``turbulence_intensity`` (fraction, per bin) and the constant columns
        ``direction_half_width_deg`` / ``speed_half_width_ms`` (default: half the spacing of
        the centres), which ``to_csv`` writes.

        Frequencies that sum to at most one are kept as given: the rest of the record lies
        outside these bins (``outside``, counted at zero power, reported). Frequencies that sum
        to more than one (counts, per cent) are divided by their sum, and the rose's ``source``
        says so."""
        path = Path(path)
        need = ["wind_direction_deg", "wind_speed_ms", "frequency"]
        df = v.csv_table(path, need, "wind rose csv")
        if df[need].isna().any().any():
            raise ValueError(f"wind rose csv {path.name}: empty cells in {need}")
        if df.duplicated(need[:2]).any():
            raise ValueError(f"wind rose csv {path.name}: a (direction, speed) bin appears twice")
        grid = df.pivot(index="wind_direction_deg", columns="wind_speed_ms",
                        values="frequency").fillna(0.0).sort_index().sort_index(axis=1)
        f = grid.to_numpy(float)
        bad = df[~np.isfinite(df.frequency.to_numpy(float)) | (df.frequency.to_numpy(float) < 0)]
        if len(bad):
            r = bad.iloc[0]
            raise ValueError(f"wind rose csv {path.name}: frequency must be a number >= 0, got "
                             f"{float(r.frequency):g} at {float(r.wind_direction_deg):g} deg, "
                             f"{float(r.wind_speed_ms):g} m/s (row {int(bad.index[0]) + 2})")
        total = float(f.sum())
        if total <= 0:
            raise ValueError(f"wind rose csv {path.name}: frequencies sum to zero")
        source = f"csv {path.name}"
        if total > 1 + 1e-9:
            f = f / total
            source += f" (frequencies divided by their sum, {total:g})"
        ti = None
        if "turbulence_intensity" in df.columns:
            t = df.pivot(index="wind_direction_deg", columns="wind_speed_ms",
                         values="turbulence_intensity").sort_index().sort_index(axis=1)
            tv = t.to_numpy(float)
            bad = ~np.isfinite(tv) | (tv <= 0) | (tv >= 1)
            if bad.any():
                i, k = np.argwhere(bad)[0]
                raise ValueError(f"wind rose csv {path.name}: turbulence_intensity must be a "
                                 f"fraction in (0, 1) for every bin, got {tv[i, k]:g} at "
                                 f"{t.index[i]:g} deg, {t.columns[k]:g} m/s")
            ti = tv
        wd, ws = grid.index.to_numpy(float), grid.columns.to_numpy(float)
        half = []
        for col, default in (("direction_half_width_deg",
                              0.5 * (np.min(np.diff(wd)) if wd.size > 1 else 360)),
                             ("speed_half_width_ms",
                              0.5 * (np.min(np.diff(ws)) if ws.size > 1 else 1.0))):
            if col not in df.columns:
                half.append(default)
                continue
            vals = pd.to_numeric(df[col], errors="coerce").unique()
            if vals.size != 1 or not np.isfinite(vals[0]) or vals[0] <= 0:
                raise ValueError(f"wind rose csv {path.name}: {col} must be one positive "
                                 f"number on every row")
            half.append(float(vals[0]))
        return cls(wd, ws, f, half[0], half[1], source, n_records, ti_dv=ti)

    def bin_of(self):
        """``f(direction_deg, speed_ms) -> (i, k)``: the indices of the bin with exactly these
        centres, or None."""
        di = {round(float(x), 6): i for i, x in enumerate(self.wind_direction_deg)}
        ui = {round(float(x), 6): k for k, x in enumerate(self.wind_speed_ms)}

        def find(wd, ws):
            i, k = di.get(round(float(wd), 6)), ui.get(round(float(ws), 6))
            return None if i is None or k is None else (i, k)

        return find

    def to_frame(self) -> pd.DataFrame:
        """One row per bin: ``wind_direction_deg, wind_speed_ms, frequency`` (as given: they
        sum to ``1 - outside``) and ``turbulence_intensity`` when the rose has it."""
        dd, uu = np.meshgrid(self.wind_direction_deg, self.wind_speed_ms, indexing="ij")
        df = pd.DataFrame({"wind_direction_deg": dd.ravel(), "wind_speed_ms": uu.ravel(),
                           "frequency": self.freq_dv.ravel()})
        if self.ti_dv is not None:
            df["turbulence_intensity"] = self.ti_dv.ravel()
        return df.assign(direction_half_width_deg=float(self.direction_half_width_deg),
                         speed_half_width_ms=float(self.speed_half_width_ms))

    def to_csv(self, path) -> Path:
        self.to_frame().to_csv(path, index=False)
        return Path(path)

    # ------------------------------------------------------------------ transforms
    def regrid(self, directions_deg, speeds_ms, direction_half_width_deg: float | None = None,
               speed_half_width_ms: float | None = None) -> "WindRose":
        """The same frequencies summed onto other bins (each source bin goes whole to the
        target bin containing its centre; source bins outside every target bin join
        ``outside``). A rose with records is re-binned record by record instead. A bin's TI
        becomes the frequency-weighted mean of its sources'.

        A source bin wider than the target bins (its mass would belong to several of them) is
        refused, and so is a rose of a single speed or direction regridded onto more bins
        (its width is unknown): either would move the record's frequency silently. Where
        source centres move, the new rose's ``source`` says by how much."""
        dc, uc = np.asarray(directions_deg, float), np.asarray(speeds_ms, float)
        hd = direction_half_width_deg or 0.5 * (360.0 / dc.size)
        hu = speed_half_width_ms or 0.5 * (np.min(np.diff(uc)) if uc.size > 1 else 1.0)
        what = self.source or "wind rose"
        for n_src, n_dst, unit, name in ((self.wind_speed_ms.size, uc.size, "m/s", "speed"),
                                         (self.wind_direction_deg.size, dc.size, "deg",
                                          "direction")):
            if n_src == 1 and n_dst > 1:
                one = (self.wind_speed_ms if name == "speed" else self.wind_direction_deg)[0]
                raise ValueError(f"{what} has a single wind {name} ({one:g} {unit}): it "
                                 f"cannot be spread over {n_dst} {name} bins (give its "
                                 f"distribution over them)")
        if self.record_dv is None:
            for h_src, h_dst, n_src, unit, name in (
                    (self.speed_half_width_ms, hu, self.wind_speed_ms.size, "m/s", "speed"),
                    (self.direction_half_width_deg, hd, self.wind_direction_deg.size, "deg",
                     "direction")):
                if n_src > 1 and h_src > h_dst + 1e-9:   # one bin: its width is unknown
                    raise ValueError(
                        f"{what} has {name} bins {2 * h_src:g} {unit} wide, wider than the "
                        f"{2 * h_dst:g} {unit} bins it is put onto: give a rose at least as "
                        f"fine as the table's bins")
        dd, uu = np.meshgrid(self.wind_direction_deg, self.wind_speed_ms, indexing="ij")
        idx = bin_index(dd.ravel(), uu.ravel(), dc, uc, hd, hu)
        fs = self.freq_dv.ravel()
        f = np.bincount(idx[idx >= 0], weights=fs[idx >= 0],
                        minlength=dc.size * uc.size).reshape(dc.size, uc.size)
        ti = None
        if self.ti_dv is not None:
            ok = idx >= 0
            num = np.bincount(idx[ok], weights=(fs * self.ti_dv.ravel())[ok],
                              minlength=dc.size * uc.size)
            # empty target bins take the rose's mean TI (any value serves: no frequency)
            mean_ti = float(np.average(self.ti_dv, weights=self.freq_dv)) if fs.sum() > 0 \
                else float(self.ti_dv.mean())
            filled = f.ravel() > 0
            ti = np.full(f.size, mean_ti)
            ti[filled] = num[filled] / f.ravel()[filled]
            ti = ti.reshape(f.shape)
        moved = ""
        ok = (idx >= 0) & (fs > 0)
        if ok.any():
            du = np.abs(uu.ravel()[ok] - uc[idx[ok] % uc.size])
            ddir = np.abs(wrap180(dd.ravel()[ok] - dc[idx[ok] // uc.size]))
            parts = [f"{x.max():.3g} {u}" for x, u in ((du, "m/s"), (ddir, "deg"))
                     if x.max() > 1e-9]
            if parts:
                moved = "; bin centres moved by up to " + " and ".join(parts)
        rec = None
        if self.record_dv is not None:
            # re-bin each record through its source bin centre
            ok = self.record_dv >= 0
            rec = np.full(self.record_dv.shape, -1)
            rec[ok] = idx[self.record_dv[ok]]
        lost = float(fs[idx < 0].sum())
        if lost > 0:
            moved += f"; {100 * lost:.3g} % of the frequency outside the new bins"
        return WindRose(dc, uc, f, hd, hu, self.source + f" (regridded{moved})",
                        self.n_records, rec, self.record_day, ti)

    def bootstrap(self, n: int, seed: int = 0):
        """(n, D, V) resampled frequency tables: whole days of the record resampled with
        replacement (records from samples with times), multinomial counts (a record count),
        else None (no sampling interval)."""
        rng = np.random.default_rng(seed)
        d, u = self.freq_dv.shape
        if self.record_dv is not None and self.record_day is not None:
            days, inv = np.unique(self.record_day, return_inverse=True)
            per_day = np.zeros((days.size, d * u))
            ok = self.record_dv >= 0
            np.add.at(per_day, (inv[ok], self.record_dv[ok]), 1.0)
            n_day = np.bincount(inv, minlength=days.size).astype(float)
            out = np.empty((n, d, u))
            for b in range(n):
                pick = rng.integers(0, days.size, days.size)
                out[b] = (per_day[pick].sum(0) / n_day[pick].sum()).reshape(d, u)
            return out
        if self.n_records:
            p = np.append(self.freq_dv.ravel(), self.outside)
            draws = rng.multinomial(self.n_records, p / p.sum(), size=n)[:, :-1]
            return (draws / self.n_records).reshape(n, d, u)
        return None


def scada_records(prepared, farm):
    """Per time stamp with every turbine valid: ``(direction_deg (R,), speed_ms (R,), times
    (R,))`` = the farm-mean (northing-corrected) direction and the nacelle speed of the turbine
    most upstream for it (its 5-deg sector)."""
    from ..data.binning import upstream_order, wide_samples

    s, _ = wide_samples(prepared.clean, farm, prepared.direction_column)
    wd = np.mod(s["wind_direction_deg"].to_numpy(float), 360.0)
    step = 5.0
    grid = np.arange(0.0, 360.0, step)
    first = {c: upstream_order(farm, c)[0] for c in grid}
    near = grid[np.round(wd / step).astype(int) % grid.size]
    ws = np.array([s[f"U_{first[c]}"].iloc[i] for i, c in enumerate(near)], float)
    return wd, ws, s.index


def bin_index(wd, ws, directions_deg, speeds_ms, direction_half_width_deg: float,
              speed_half_width_ms: float) -> np.ndarray:
    """(R,) flat index ``d * V + s`` of the bin holding each (direction, speed), -1 outside."""
    dc, uc = np.asarray(directions_deg, float), np.asarray(speeds_ms, float)
    dist = np.abs(wrap180(np.asarray(wd, float)[:, None] - dc[None, :]))
    di = np.argmin(dist, 1)
    d_ok = dist[np.arange(di.size), di] <= direction_half_width_deg + 1e-9
    sdist = np.abs(np.asarray(ws, float)[:, None] - uc[None, :])
    si = np.argmin(sdist, 1)
    s_ok = sdist[np.arange(si.size), si] <= speed_half_width_ms + 1e-9
    return np.where(d_ok & s_ok, di * uc.size + si, -1)
