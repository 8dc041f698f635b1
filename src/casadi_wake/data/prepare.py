"""The one SCADA preparation path (period selection, QC, northing) used by ``calibrate``, the
case studies and the demo. Binning follows in ``casadi_wake.data.binning.bin_scada``.

Rated power comes from the layout table (``rated_power_kw``), never from a constant.
"""

from __future__ import annotations

import gzip
import zlib
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from .northing import apply_northing, calibrate_northing
from .scada import (LA_HAUTE_BORNE_COLUMNS, QualityReport, check_power_units, naive_timezone,
                    quality_filter, read_scada, shipped_path, time_format)


@dataclass
class PreparedScada:
    """Clean, northing-corrected SCADA of one period."""

    clean: pd.DataFrame            # standard long table, + ``wind_direction_cal_deg``
    report: QualityReport          # every removed row by reason (QC, northing spells)
    offsets: pd.DataFrame          # northing offsets per turbine and month (may be empty)
    spells: pd.DataFrame           # excluded northing spells
    direction_column: str          # ``wind_direction_cal_deg`` or ``wind_direction_deg``
    rated_power_kw: float


def rated_power_kw(layout_table: pd.DataFrame, override: float | None = None) -> float:
    """Rated power (kW) from the layout's ``rated_power_kw`` column (its largest value)."""
    if override is not None:
        rated = float(override)
    elif "rated_power_kw" in layout_table:
        rated = float(pd.to_numeric(layout_table["rated_power_kw"], errors="coerce").max())
    else:
        raise ValueError("rated_power_kw is needed: the layout table has no rated_power_kw "
                         "column")
    if not rated > 0:
        raise ValueError(f"rated_power_kw must be positive, got {rated!r}")
    return rated


def load_scada_table(source) -> pd.DataFrame:
    """A SCADA csv (optionally gzip) as a DataFrame; unreadable files are one-line errors
    naming the file."""
    if isinstance(source, pd.DataFrame):
        return source
    path = Path(shipped_path() if source is None else source)
    if not path.is_file():
        raise FileNotFoundError(f"SCADA file not found: {path}")
    try:
        df = pd.read_csv(path)
    except pd.errors.EmptyDataError:
        raise ValueError(f"SCADA file {path} is empty") from None
    except (EOFError, gzip.BadGzipFile, zlib.error) as exc:
        raise ValueError(f"SCADA file {path} is truncated or not valid gzip ({exc})") \
            from None
    except (UnicodeDecodeError, pd.errors.ParserError) as exc:
        msg = " ".join(str(exc).split())[:120]
        raise ValueError(f"SCADA file {path} is not a readable csv ({msg})") from None
    if df.empty:
        raise ValueError(f"SCADA file {path} has a header but no rows")
    return df


def select_period(raw: pd.DataFrame, time_range, what: str = "time_range") -> pd.DataFrame:
    """Rows with ``start <= time < end`` (UTC)."""
    if time_range is None:
        return raw
    a, b = (pd.Timestamp(x) for x in time_range)
    a, b = (t.tz_localize("UTC") if t.tzinfo is None else t.tz_convert("UTC") for t in (a, b))
    out = raw[(raw.time >= a) & (raw.time < b)].reset_index(drop=True)
    if out.empty:
        raise ValueError(f"{what} {list(map(str, time_range))} selects no SCADA rows (data "
                         f"from {raw.time.min()} to {raw.time.max()})")
    return out


_CACHE: dict = {}
_CACHE_SIZE = 6


def _cache_key(source, farm, layout_table, time_range, northing, columns, rated_power, period):
    """A key for a file source (path, size, mtime) and the settings; None (no caching) for
    DataFrame sources."""
    if isinstance(source, pd.DataFrame):
        return None
    path = Path(shipped_path() if source is None else source)
    try:
        st = path.stat()
    except OSError:
        return None
    return (str(path.resolve()), st.st_size, st.st_mtime_ns, tuple(farm.names),
            farm.x_m.tobytes(), farm.y_m.tobytes(),
            pd.util.hash_pandas_object(layout_table, index=False).sum(),
            None if time_range is None else tuple(map(str, time_range)), bool(northing),
            None if columns is None else tuple(sorted(columns.items())), rated_power, period,
            naive_timezone(), time_format())


def prepare_scada(source, farm, layout_table: pd.DataFrame, time_range=None,
                  northing: bool = True, columns: dict | None = None,
                  rated_power: float | None = None, period: str = "MS",
                  what: str = "time_range") -> PreparedScada:
    """Read (``source``: path, DataFrame or None for the shipped file), select
    ``time_range`` ``(start, end)`` UTC, quality-filter and northing-correct (per
    ``period``, a pandas frequency). ``farm`` and ``layout_table``: the layout
    (``read_layout``); ``columns``: standard name -> source column;
    ``rated_power``: overrides the layout's (kW); ``what``: how an error names the period.

    Results of file sources are kept per process (keyed by the file's path, size and
    modification time and every setting; the last few), so the stages of one run that need
    the same period (calibration, wind rose, power curve) prepare it once; each caller gets
    its own copy of the tables."""
    key = _cache_key(source, farm, layout_table, time_range, northing, columns, rated_power,
                     period)
    if key is not None and key in _CACHE:
        return _copy(_CACHE[key])
    prep = _prepare(source, farm, layout_table, time_range, northing, columns, rated_power,
                    period, what)
    if key is not None:
        _CACHE[key] = prep
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        return _copy(prep)
    return prep


def _copy(p: PreparedScada) -> PreparedScada:
    report = QualityReport(p.report.table.copy(), p.report.n_input, p.report.n_kept)
    return PreparedScada(p.clean.copy(), report, p.offsets.copy(), p.spells.copy(),
                         p.direction_column, p.rated_power_kw)


def _prepare(source, farm, layout_table, time_range, northing, columns, rated_power, period,
             what) -> PreparedScada:
    rated = rated_power_kw(layout_table, rated_power)
    raw = read_scada(load_scada_table(source), columns=columns, turbines=farm.names)
    check_power_units(raw, rated, (columns or LA_HAUTE_BORNE_COLUMNS).get("power_kw",
                                                                         "power_kw"))
    raw = select_period(raw, time_range, what)
    clean, report = quality_filter(raw, rated)
    if clean.empty:
        counts = ", ".join(f"{k}: {v}" for k, v in report.counts().items())
        raise ValueError(f"no SCADA rows left after quality control ({report.n_input} rows in; "
                         f"removed {counts})")
    if northing:
        offsets, spells = calibrate_northing(clean, farm, period=period)
        clean, removed = apply_northing(clean, offsets, spells)
        report.add(removed)
        column = "wind_direction_cal_deg"
    else:
        offsets = pd.DataFrame(columns=["turbine", "period_start", "period_end", "offset_deg"])
        spells = pd.DataFrame(columns=["turbine", "start", "end", "days"])
        column = "wind_direction_deg"
    return PreparedScada(clean, report, offsets, spells, column, rated)
