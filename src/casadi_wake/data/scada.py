"""SCADA ingestion and quality control (pandas; no casadi).

``read_scada`` turns a long or wide table into the package's standard long table,
``quality_filter`` removes unusable rows and reports every removed row with its reason.

Standard columns: ``time`` (UTC, tz-aware), ``turbine``, ``power_kw``, ``wind_speed_ms``,
``wind_direction_deg`` (absolute, as logged), ``nacelle_deg``, ``vane_deg`` (wind relative to
the nacelle, = the yaw misalignment gamma), ``pitch_deg``; optionally ``speed_std_ms``,
``status``, ``curtailment`` and ``ambient_temp_c`` (deg C, for air-density normalisation).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd

STANDARD = ("time", "turbine", "power_kw", "wind_speed_ms", "wind_direction_deg", "nacelle_deg",
            "vane_deg", "pitch_deg")
OPTIONAL = ("speed_std_ms", "status", "curtailment", "ambient_temp_c")
VALUES = ("power_kw", "wind_speed_ms", "wind_direction_deg", "nacelle_deg", "vane_deg",
          "pitch_deg")

#: Column names of the shipped La Haute Borne files (standard name -> file column).
LA_HAUTE_BORNE_COLUMNS = {"time": "time_utc", "turbine": "turbine", "power_kw": "power_kw",
                          "wind_speed_ms": "wind_speed_ms",
                          "wind_direction_deg": "wind_direction_deg",
                          "nacelle_deg": "nacelle_position_deg",
                          "vane_deg": "yaw_misalignment_deg", "pitch_deg": "pitch_deg"}
#: Optional columns of the shipped files, read when present under the default mapping.
LA_HAUTE_BORNE_OPTIONAL = {"ambient_temp_c": "ambient_temp_c"}


def shipped_path(name: str = "scada_10min_2014.csv.gz") -> Path:
    """Path of the file ``name`` of the shipped La Haute Borne copy (see its README for the
    licence)."""
    path = Path(str(resources.files("casadi_wake.data") / "la_haute_borne" / name))
    if not path.exists():
        raise FileNotFoundError(f"shipped data file {name!r} not found at {path}")
    return path


def read_layout(source=None):
    """Turbine table (``turbine``, ``x_m`` east, ``y_m`` north, ``rotor_diameter_m`` ...) and
    the matching ``WindFarm``; ``source``: a csv path or a DataFrame (default: the shipped La
    Haute Borne table)."""
    from ..wake.farm import WindFarm

    from ..runs.messages import names

    path = shipped_path("turbines.csv") if source is None else source
    label = f"layout file {path}" if not isinstance(path, pd.DataFrame) else "layout table"
    if isinstance(path, pd.DataFrame):
        table = path
    else:
        if not Path(path).is_file():
            raise FileNotFoundError(f"{label} not found (looked at {Path(path).absolute()})")
        try:
            table = pd.read_csv(path)
        except (ValueError, UnicodeDecodeError, OSError) as exc:
            raise ValueError(f"{label} cannot be read as a csv table: "
                             f"{' '.join(str(exc).split())[:200]}") from None
    missing = [c for c in ("turbine", "x_m", "y_m") if c not in table.columns]
    if missing:
        raise ValueError(f"{label} is missing column(s) {names(missing)} (it has "
                         f"{names(table.columns)})")
    if table["turbine"].duplicated().any():
        raise ValueError(f"{label} lists turbine(s) twice: "
                         f"{names(table.loc[table.turbine.duplicated(), 'turbine'])}")
    d = table["rotor_diameter_m"].iloc[0] if "rotor_diameter_m" in table else None
    if d is None:
        raise ValueError(f"{label} needs a rotor_diameter_m column")
    farm = WindFarm(table["x_m"].to_numpy(float), table["y_m"].to_numpy(float), float(d),
                    tuple(table["turbine"].astype(str)))
    return table, farm


def read_scada(source, columns: dict | None = None, turbines=None, wide: bool = False,
               timezone: str | None = None) -> pd.DataFrame:
    """Read SCADA into the standard long table.

    Parameters
    ----------
    source : path or DataFrame
    columns : dict, standard name -> source column. Long tables: defaults to the La Haute Borne
        names. Wide tables (``wide=True``): values are patterns with ``{turbine}``, e.g.
        ``{"power_kw": "P_{turbine}"}``, and ``time`` a plain column name.
    turbines : sequence of str, the layout's turbine names; rows of other turbines and layout
        turbines absent from the data are errors.
    timezone : the zone of naive time stamps (converted to UTC); default
        ``naive_timezone`` (UTC unless ``--timezone`` set it). Stamps with offsets are
        converted exactly; a mix of stamps with and without offsets is refused.
    """
    raw = source.copy() if isinstance(source, pd.DataFrame) else pd.read_csv(source)
    cols = dict(LA_HAUTE_BORNE_COLUMNS if columns is None else columns)
    if columns is None:   # the default mapping's optional columns are used only if present
        cols.update({k: c for k, c in LA_HAUTE_BORNE_OPTIONAL.items() if c in raw.columns})
    for name in cols:
        if name not in STANDARD + OPTIONAL:
            raise ValueError(f"unknown standard column {name}; allowed "
                             f"{', '.join(STANDARD + OPTIONAL)}")
    if wide:
        raw = _wide_to_long(raw, cols, turbines)
        cols = {k: k for k in cols} | {"turbine": "turbine"}
    missing = [f"{std} (column {src})" for std, src in cols.items() if src not in raw.columns]
    missing += [f"{std} (no mapping)" for std in STANDARD if std not in cols]
    if missing:
        raise ValueError(f"SCADA table is missing column(s): {', '.join(missing)}; it has "
                         f"{', '.join(map(str, raw.columns))}")
    df = pd.DataFrame({std: raw[src].to_numpy() for std, src in cols.items()})
    df["time"] = _parse_times(df["time"], timezone)
    df["turbine"] = df["turbine"].astype(str)
    for c in VALUES + ("speed_std_ms", "ambient_temp_c"):
        if c in df:
            df[c] = pd.to_numeric(df[c], errors="coerce")
    dup = df.duplicated(["turbine", "time"], keep=False)
    if dup.any():
        first = df.loc[dup].iloc[0]
        raise ValueError(f"duplicate time stamps: {int(dup.sum())} rows share a (turbine, time), "
                         f"first {first.turbine} at {first.time}")
    if turbines is not None:
        names = set(map(str, turbines))
        extra = sorted(set(df["turbine"]) - names)
        absent = sorted(names - set(df["turbine"]))
        if extra:
            raise ValueError(f"turbines in the data but not in the layout: {extra}")
        if absent:
            raise ValueError(f"turbines in the layout but not in the data: {absent}")
    return df.sort_values(["time", "turbine"], ignore_index=True)


_NAIVE_TIMEZONE = "UTC"
_TIME_FORMAT: str | None = None
#: ISO 8601 as SCADA exports write it: a date, optionally a time, an offset only after a time
_ISO = (r"^\d{4}-\d{2}-\d{2}(?:[T ]\d{2}:\d{2}(?::\d{2}(?:\.\d+)?)?"
        r"(?P<offset>Z|[+-]\d{2}(?::?\d{2})?)?)?$")


def set_time_format(fmt: str | None) -> str | None:
    """The format ``fmt`` of SCADA time stamps that are not ISO 8601 (``--time-format``,
    ``data.time_format``, strftime codes such as ``%d/%m/%Y %H:%M``); None (the default):
    only ISO 8601 (``2014-01-31 10:00``) is read, since day/month order cannot be told from
    the text of other formats."""
    global _TIME_FORMAT
    _TIME_FORMAT = check_time_format(fmt)
    return _TIME_FORMAT


def check_time_format(fmt: str | None) -> str | None:
    """``fmt`` if it is a strftime format with a year, month and day, else ValueError."""
    if fmt in (None, ""):
        return None
    fmt = str(fmt)
    missing = [c for c in ("%Y", "%m", "%d") if c not in fmt and not (
        c == "%Y" and "%y" in fmt) and not (c == "%m" and ("%b" in fmt or "%B" in fmt))]
    if missing:
        raise ValueError(f"{fmt} is not a time-stamp format with a year, month and day "
                         f"(strftime codes such as %d/%m/%Y %H:%M; missing {' '.join(missing)})")
    return fmt


def time_format() -> str | None:
    return _TIME_FORMAT


def set_naive_timezone(zone: str | None) -> str:
    """The zone in which SCADA time stamps *without* an offset are read (``--timezone``,
    ``data.timezone``; default UTC): an IANA name such as ``Europe/Paris`` (daylight saving
    included) or ``UTC``. Stamps with an offset (``+01:00``, ``Z``) are always exact."""
    global _NAIVE_TIMEZONE
    _NAIVE_TIMEZONE = check_timezone("UTC" if zone in (None, "") else str(zone))
    return _NAIVE_TIMEZONE


def check_timezone(zone: str) -> str:
    """``zone`` if pandas knows it as a time zone, else ValueError in the user's words."""
    try:
        pd.Timestamp("2014-01-01").tz_localize(zone)
    except Exception:     # noqa: BLE001 - pytz/zoneinfo raise several kinds
        raise ValueError(f"{zone} is not a time zone (an IANA name such as Europe/Paris, or "
                         f"UTC)") from None
    return zone


def naive_timezone() -> str:
    return _NAIVE_TIMEZONE


def _parse_times(values: pd.Series, timezone: str | None,
                 fmt: str | None = None) -> pd.Series:
    """UTC time stamps from ISO 8601 text or datetimes: stamps with offsets (e.g. daylight
    saving's ``+01:00``/``+02:00``, or ``Z``) converted exactly, naive ones read in
    ``timezone`` (default ``naive_timezone``); a mix of the two is refused. Text that is
    not ISO 8601 (``31/01/2014 10:00``) is refused unless its format ``fmt`` (default
    ``time_format``) is given: day/month order cannot be told from such text."""
    zone = timezone or _NAIVE_TIMEZONE
    fmt = fmt if fmt is not None else _TIME_FORMAT
    values = pd.Series(values).reset_index(drop=True)
    if pd.api.types.is_datetime64_any_dtype(values):
        t = values
    elif fmt is not None:
        text = values.astype(str).str.strip()
        t = pd.to_datetime(text.where(values.notna()), errors="coerce", format=fmt,
                           utc="%z" in fmt)
        bad = t.isna() & values.notna()
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"time stamp {text.iloc[i]} (row {i}) does not match the time "
                             f"format {fmt} ({int(bad.sum())} rows)")
    else:
        text = values.astype(str).str.strip()
        parts = text.str.extract(_ISO)
        iso = text.str.match(_ISO) | values.isna()
        if not iso.all():
            i = int(np.flatnonzero(~iso)[0])
            raise ValueError(f"unparseable time stamp {text.iloc[i]} (row {i}): not ISO "
                             f"8601 (YYYY-MM-DD HH:MM:SS), and the order of day and month "
                             f"cannot be told from other text; give its format with --time-format (or "
                             f"data.time_format), e.g. %d/%m/%Y %H:%M")
        aware = parts["offset"].notna() & values.notna()
        if aware.any() and not aware[values.notna()].all():
            i = int(np.flatnonzero(~aware & values.notna())[0])
            j = int(np.flatnonzero(aware)[0])
            raise ValueError(f"time stamps mix offsets and none: {text.iloc[j]} (row {j}) has "
                             f"one, {text.iloc[i]} (row {i}) has not; give every stamp an "
                             f"offset, or none and --timezone")
        t = pd.to_datetime(text.where(values.notna()), errors="coerce", format="ISO8601",
                           utc=bool(aware.any()))
    bad = t.isna()
    if bad.any():
        idx = int(np.flatnonzero(bad)[0])
        raise ValueError(f"unparseable time stamp {values.iloc[idx]} at row {idx} "
                         f"({int(bad.sum())} rows)")
    if getattr(t.dt, "tz", None) is None:
        local = t.dt.tz_localize(zone, ambiguous="NaT", nonexistent="NaT")
        if local.isna().any():
            i = int(np.flatnonzero(local.isna())[0])
            raise ValueError(f"time stamp {t.iloc[i]} (row {i}) does not exist or is "
                             f"ambiguous in {zone} ({int(local.isna().sum())} such rows: a "
                             f"daylight-saving change); give the stamps in UTC or with their "
                             f"offsets")
        t = local
    return t.dt.tz_convert("UTC")


def check_power_units(df: pd.DataFrame, rated_power_kw: float, column: str = "power_kw"
                      ) -> None:
    """Refuse SCADA whose power is far above the layout's rated power ``rated_power_kw`` (kW)
    at some turbine (more than 1.5 times: a column in W, not kW, is 1000 times), one line
    naming the column ``column`` (the source's name), the turbine and the value."""
    p = pd.to_numeric(df["power_kw"], errors="coerce")
    top = p.where(np.isfinite(p)).groupby(df["turbine"]).max()
    over = top[top > 1.5 * rated_power_kw]
    if len(over):
        t, v = over.index[0], float(over.iloc[0])
        raise ValueError(f"SCADA column {column} reaches {v:,.0f} at turbine {t}, "
                         f"{v / rated_power_kw:,.0f} times the layout's rated power "
                         f"({rated_power_kw:,.0f} kW): give power in kW (a column in W is "
                         f"1000 times too large)" + (f"; {len(over)} turbines" if len(over) > 1
                                                     else ""))


def _wide_to_long(raw: pd.DataFrame, cols: dict, turbines) -> pd.DataFrame:
    if turbines is None:
        raise ValueError("a wide SCADA table needs turbines=... to expand its column patterns")
    if "time" not in cols or cols["time"] not in raw.columns:
        raise ValueError(f"wide SCADA table needs its time column, mapping {cols.get('time')!r}")
    parts = []
    for t in map(str, turbines):
        part = {"time": raw[cols["time"]].to_numpy(), "turbine": t}
        for std, pattern in cols.items():
            if std in ("time", "turbine"):
                continue
            src = pattern.format(turbine=t)
            if src not in raw.columns:
                raise ValueError(f"wide SCADA table is missing column {src!r} ({std} of {t})")
            part[std] = raw[src].to_numpy()
        parts.append(pd.DataFrame(part))
    return pd.concat(parts, ignore_index=True)


@dataclass
class QualityReport:
    """Every removed row with its reason: ``table`` has ``reason, turbine, n_removed``."""

    table: pd.DataFrame
    n_input: int
    n_kept: int

    def add(self, other: pd.DataFrame):
        self.table = pd.concat([self.table, other], ignore_index=True)

    def counts(self) -> pd.Series:
        return self.table.groupby("reason", sort=False)["n_removed"].sum()


def quality_filter(df: pd.DataFrame, rated_power_kw: float, pitch_max_deg: float = 5.0,
                   rated_fraction: float = 0.9, stuck_records: int = 6,
                   normal_status=None) -> tuple[pd.DataFrame, QualityReport]:
    """Remove rows unusable for wake analysis; each removed row is counted under its first
    reason, in this order: ``nan``, ``inf``, ``negative wind speed``, ``vane beyond +-180 deg``,
    ``power<=0``, ``pitched/stopped`` (pitch above
    ``pitch_max_deg`` while below ``rated_fraction`` of rated power, or feathered above 90 deg),
    ``stuck <column>`` (the same value ``stuck_records`` or more times in a row, per turbine),
    ``status`` (if a status column exists and ``normal_status`` is given), ``curtailment`` (a
    truthy curtailment column). ``df``: standard long SCADA; ``rated_power_kw``: the
    turbines' rated power (kW)."""
    if rated_power_kw <= 0:
        raise ValueError(f"rated_power_kw must be positive, got {rated_power_kw!r}")
    if stuck_records < 2:
        raise ValueError(f"stuck_records must be >= 2, got {stuck_records!r}")
    df = df.sort_values(["turbine", "time"], ignore_index=True)
    reason = pd.Series(pd.NA, index=df.index, dtype="object")

    def flag(mask, name):
        new = mask & reason.isna()
        reason[new] = name

    vals = df[list(VALUES)]
    flag(vals.isna().any(axis=1), "nan")
    flag(~np.isfinite(vals.to_numpy(float)).all(axis=1), "inf")
    flag(df["wind_speed_ms"] < 0, "negative wind speed")
    flag(df["vane_deg"].abs() > 180, "vane beyond +-180 deg")
    flag(df["power_kw"] <= 0, "power<=0")
    flag(((df["pitch_deg"] > pitch_max_deg) & (df["power_kw"] < rated_fraction * rated_power_kw))
         | (df["pitch_deg"] > 90), "pitched/stopped")
    for col in ("wind_direction_deg", "vane_deg", "wind_speed_ms"):
        flag(_stuck(df, col, stuck_records), f"stuck {col}")
    if "status" in df and normal_status is not None:
        flag(~df["status"].isin(np.atleast_1d(normal_status)), "status")
    if "curtailment" in df:
        flag(df["curtailment"].fillna(False).astype(bool), "curtailment")
    removed = reason.notna()
    table = (pd.DataFrame({"reason": reason[removed], "turbine": df.loc[removed, "turbine"]})
             .groupby(["reason", "turbine"], sort=False).size().rename("n_removed").reset_index())
    report = QualityReport(table, len(df), int((~removed).sum()))
    clean = df.loc[~removed].sort_values(["time", "turbine"], ignore_index=True)
    return clean, report


def _stuck(df: pd.DataFrame, col: str, n: int) -> pd.Series:
    """Rows inside runs of >= n identical consecutive values of ``col`` per turbine."""
    val = df[col]
    new_run = (val != val.shift()) | (df["turbine"] != df["turbine"].shift())
    run_id = new_run.cumsum()
    size = run_id.map(run_id.value_counts())
    return (size >= n) & val.notna()
