"""FLORIS bridge (the ``floris`` extra): farms and turbines in, tables out, AEP checked in FLORIS.

- ``farm_from_floris`` -- a ``WindFarm`` (layout and turbine curves) from
  a ``FlorisModel``, a FLORIS input YAML or ``"defaults"``;
- ``floris_model_for`` -- a ``FlorisModel`` with a farm's layout and turbines;
- ``table_to_floris`` / ``table_from_floris`` -- a lookup table in the DataFrame format of
  FLORIS's yaw optimisers (``wind_direction, wind_speed, turbulence_intensity,
  yaw_angles_opt``; one row per bin, the angles an (N,) array) and back;
- ``evaluate_in_floris`` -- the AEP and AEP gain of set-points in FLORIS over a wind rose,
  an independent check of every table.

Sign conventions agree: FLORIS's yaw angle and this package's ``yaw_deg`` are both the
misalignment positive counter-clockwise seen from above, directions meteorological (270 = from
the west), x east and y north in metres. FLORIS evaluates the yaw loss on the rotor speed
(``cosine-loss`` model: ``P(U cos^(p/3) gamma)``), this package on the power (``P(U)
cos^p gamma``); they agree below rated and differ above it, where FLORIS loses nothing to
small yaw angles.
"""

from __future__ import annotations

import json
import logging
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pandas as pd

from ..energy.aep import HOURS_PER_YEAR
from ..energy.windrose import WindRose
from ..wake.farm import WindFarm
from ..wake.turbine import Turbine

FLORIS_COLUMNS = ("wind_direction", "wind_speed", "turbulence_intensity", "yaw_angles_opt")


@contextmanager
def quiet():
    """FLORIS's warnings and log messages silenced (its reference-height note on every
    turbine change, its uniform-frequency note on every AEP call)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        logging.disable(logging.WARNING)
        try:
            yield
        finally:
            logging.disable(logging.NOTSET)


def _floris():
    try:
        import floris
    except ImportError:
        raise ImportError("the FLORIS bridge needs FLORIS 4.x: pip install "
                          "'casadi-wake[floris]'") from None
    return floris


def floris_model(config="defaults"):
    """A ``FlorisModel`` from ``config``: a FlorisModel (returned as is), a FLORIS input YAML
    path (bounded before FLORIS reads it), a configuration dict or ``"defaults"``."""
    fl = _floris()
    if isinstance(config, fl.FlorisModel):
        return config
    where = "FLORIS input"
    if isinstance(config, (str, Path)) and str(config) != "defaults":
        path = Path(config)
        where = f"FLORIS input {path}"
        if not path.is_file():
            raise FileNotFoundError(f"{where} not found (looked at {path.absolute()})")
        import yaml

        from .._util.safe_yaml import load_yaml

        try:
            data = load_yaml(path, "FLORIS input")    # bounded before FLORIS reads it
        except (yaml.YAMLError, UnicodeDecodeError, OSError) as exc:
            raise ValueError(f"{where} is not valid YAML: {' '.join(str(exc).split())[:200]}"
                             ) from None
        missing = [k for k in ("farm", "flow_field", "wake") if not isinstance(data, dict)
                   or k not in data]
        if missing:
            raise ValueError(f"{where} is not a FLORIS input file: no "
                             f"{', '.join(missing)} section")
    try:
        with quiet():
            return fl.FlorisModel(config)
    except (AttributeError, KeyError, TypeError, ValueError, FileNotFoundError) as exc:
        raise ValueError(f"{where}: {_floris_error(exc)}") from None


def _floris_error(exc: Exception) -> str:
    """FLORIS's complaint about an input, in one line a user can act on."""
    import re

    text = " ".join(str(exc).split())
    m = re.search(r"initialization for (\w+) was given extraneous inputs: \[(.*?)\]", text)
    if m:
        keys = m.group(2).replace("'", "")
        section = {"FlowField": "flow_field", "Farm": "farm", "WakeModelManager": "wake",
                   "Turbine": "turbine definition"}.get(m.group(1), m.group(1).lower())
        return f"unknown key(s) {keys} in its {section} section"
    m = re.search(r"class definition for (\w+) is missing the following inputs: \[(.*?)\]",
                  text)
    if m:
        where = {"Core": "at the top level", "FlowField": "in flow_field", "Farm": "in farm",
                 "WakeModelManager": "in wake"}.get(m.group(1), f"in {m.group(1).lower()}")
        return f"missing key(s) {m.group(2).replace(chr(39), '')} {where}"
    m = re.search(r"missing (\d+) required keyword-only argument[s]?: (.*)", text)
    if m:
        return f"missing key(s) {m.group(2).replace(chr(39), '')}"
    if isinstance(exc, KeyError):
        return (f"FLORIS does not know {text.strip(chr(39))} (a model name in wake."
                f"model_strings or a turbine_type?)")
    return f"FLORIS refused it: {text[:200]}"


def floris_input_dict(config="defaults") -> dict:
    """A FLORIS model's input (``config`` as in ``floris_model``) as a dict of plain YAML
    types (``yaml.safe_dump`` writes it and
    ``FlorisModel`` reads it back; FLORIS's own ``as_dict`` holds numpy values and ``Path``
    objects its loader cannot read)."""
    def plain(x):
        if isinstance(x, dict):
            return {k: plain(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [plain(v) for v in x]
        if isinstance(x, np.ndarray):
            return x.tolist()
        if isinstance(x, np.generic):
            return x.item()
        return str(x) if isinstance(x, Path) else x

    return plain(floris_model(config).core.as_dict())


def turbines_from_floris(config="defaults") -> list[Turbine]:
    """One ``Turbine`` per turbine of a FLORIS model (``config`` as in ``floris_model``;
    its turbine definitions)."""
    fm = floris_model(config)
    defs = fm.core.farm.turbine_definitions
    return [Turbine.from_floris_dict(d, where=f"FLORIS turbine {d.get('turbine_type', i)}")
            for i, d in enumerate(defs)]


def farm_from_floris(config="defaults", names=None) -> WindFarm:
    """A farm with the FLORIS model's layout (``layout_x`` east, ``layout_y`` north, m) and
    turbines (their rotor diameters may differ; the first is the farm's reference length);
    ``config`` as in ``floris_model``, ``names`` the turbines' names (default T0, T1, ...)."""
    fm = floris_model(config)
    x, y = np.asarray(fm.layout_x, float), np.asarray(fm.layout_y, float)
    turbines = turbines_from_floris(fm)
    if len(turbines) == 1 and x.size > 1:
        turbines = turbines * x.size
    farm = WindFarm(x, y, turbines[0].rotor_diameter_m, tuple(names or ()), turbines)
    ff = fm.core.flow_field
    ref = float(ff.reference_wind_height)
    if float(ff.wind_shear) != 0.0 and ref > 0 and abs(ref - farm.reference_height_m) > 0.5:
        where = f"FLORIS input {Path(config).name}" if isinstance(config, (str, Path)) \
            else "the FLORIS model"
        raise ValueError(f"{where}: flow_field.reference_wind_height is {ref:g} m but the "
                         f"turbines' hub height is {farm.reference_height_m:g} m; the model "
                         f"gives the free stream at the hub height: set reference_wind_height "
                         f"to {farm.reference_height_m:g} (or -1, FLORIS's hub height)")
    return farm


def floris_model_for(farm: WindFarm, config="defaults", turbulence_intensity: float = 0.06):
    """A ``FlorisModel`` (its wake model from ``config``) with ``farm``'s layout and, if the
    farm has curves, its turbines (each with its own operation model, loss exponents and
    reference density: ``Turbine.to_floris_dict``) at ``turbulence_intensity`` (fraction).
    A ``FlorisModel`` passed in is copied, never changed."""
    fm = floris_model(config)
    if fm is config:
        fm = fm.copy()
    if not 0 < turbulence_intensity < 1:
        raise ValueError(f"turbulence_intensity must lie in (0, 1), got "
                         f"{turbulence_intensity!r}")
    kwargs = dict(layout_x=farm.x_m, layout_y=farm.y_m)
    if farm.has_turbines:
        # one dict object per type: FLORIS adds a key to the first definition it caches and
        # would then find an equal-named second copy "different"
        defs = [t.to_floris_dict() for t in farm.turbine_types]
        kwargs["turbine_type"] = [defs[i] for i in farm.type_index]
    with quiet():
        fm.set(**kwargs)
        if farm.has_turbines:
            # the free-stream speed is given at the farm's reference height, as in the model
            fm.core.flow_field.reference_wind_height = farm.reference_height_m
    fm.set(wind_directions=[270.0], wind_speeds=[8.0],
           turbulence_intensities=[float(turbulence_intensity)])
    return fm


def table_to_floris(table: pd.DataFrame, strategy: str | None = None, names=None,
                    turbulence_intensity: float = 0.06) -> pd.DataFrame:
    """One strategy of a tidy table as FLORIS's yaw-optimiser DataFrame (the ``df_opt`` that
    FLORIS's tools and NREL's hycon ``LookupBasedWakeSteeringController`` read).

    One row per (direction, speed) of the full grid of the table's directions and speeds,
    ordered by direction, then speed (hycon's ``check_df_opt_ordering``), with
    ``wind_direction`` (deg), ``wind_speed`` (m/s), ``turbulence_intensity``,
    ``yaw_angles_opt`` ((N,) deg, in the turbine order ``names``: pass the farm's,
    ``farm.names``; default the turbine names in natural order, ``T2`` before ``T10``) and
    ``setpoints_solved`` (False where the table had no set-point, an empty or failed bin, or
    no row: exported as zero yaw, aligned operation, never NaN). The names travel in
    ``df.attrs["turbine_names"]`` (and a ``turbine_names`` column in ``table_floris.csv``).
    """
    from ..runs.messages import names as listed, strategy_order

    sub = _one_strategy(table, strategy)
    names = list(names) if names is not None else strategy_order(sub.turbine.astype(str))
    missing = [n for n in names if n not in set(sub.turbine)]
    if missing:
        raise ValueError(f"table has no turbine(s) {listed(missing)}")
    grid = sub.pivot_table(index=["wind_direction_deg", "wind_speed_ms"], columns="turbine",
                           values="yaw_deg", aggfunc="first", dropna=False)
    full = pd.MultiIndex.from_product([np.sort(sub.wind_direction_deg.unique()),
                                       np.sort(sub.wind_speed_ms.unique())],
                                      names=["wind_direction_deg", "wind_speed_ms"])
    yaw = grid.reindex(full)[names].to_numpy(float)
    solved = np.isfinite(yaw).all(1)
    if "success" in sub:
        ok = sub.assign(ok=sub.success.astype(bool)).groupby(
            ["wind_direction_deg", "wind_speed_ms"]).ok.all().reindex(full, fill_value=False)
        solved &= ok.to_numpy(bool)
    yaw = np.where(solved[:, None], np.nan_to_num(yaw, nan=0.0), 0.0) + 0.0   # no -0.0
    df = pd.DataFrame({"wind_direction": full.get_level_values(0).to_numpy(float),
                       "wind_speed": full.get_level_values(1).to_numpy(float),
                       "turbulence_intensity": float(turbulence_intensity),
                       "yaw_angles_opt": list(yaw), "setpoints_solved": solved})
    df.attrs["turbine_names"] = list(names)
    return df


def check_df_opt(df: pd.DataFrame) -> None:
    """Refuse a ``df_opt`` that FLORIS or hycon would misread: NaN angles, a missing
    (direction, speed, TI) combination, or rows not ordered by direction, then speed, then
    TI (the conditions of hycon 0.8's ``check_df_opt_ordering``); ``df``: the ``df_opt``."""
    cols = ["wind_direction", "wind_speed", "turbulence_intensity"]
    x = df[cols].to_numpy(float)
    uniq = [np.unique(x[:, i]) for i in range(3)]
    if x.shape[0] != np.prod([u.size for u in uniq]):
        raise ValueError("df_opt must list every combination of wind direction, speed and "
                         "turbulence intensity")
    shaped = [x[:, i].reshape(tuple(u.size for u in uniq)) for i in range(3)]
    if not (np.all(shaped[0] == uniq[0][:, None, None]) and
            np.all(shaped[1] == uniq[1][None, :, None]) and
            np.all(shaped[2] == uniq[2][None, None, :])):
        raise ValueError("df_opt must be ordered by wind direction, then speed, then "
                         "turbulence intensity")
    yaw = np.vstack(df.yaw_angles_opt.to_numpy())
    if not np.all(np.isfinite(yaw)):
        raise ValueError("df_opt has NaN or infinite yaw angles")


def df_opt_for_csv(df: pd.DataFrame) -> pd.DataFrame:
    """A checked ``df_opt`` ready for a csv: ``yaw_angles_opt`` as a JSON list per row and
    ``turbine_names`` (from ``df.attrs``) the order of its entries."""
    check_df_opt(df)
    out = df.copy()
    out["yaw_angles_opt"] = [json.dumps([float(v) for v in a]) for a in df.yaw_angles_opt]
    out["turbine_names"] = json.dumps(df.attrs.get("turbine_names", []))
    return out


def write_floris_table(df: pd.DataFrame, path) -> Path:
    """``df_opt`` ``df`` as a csv at ``path`` that FLORIS/hycon users load
    (``df_opt_for_csv``)."""
    path = Path(path)
    df_opt_for_csv(df).to_csv(path, index=False)
    return path


def table_from_floris(df: pd.DataFrame, names, strategy: str = "floris") -> pd.DataFrame:
    """A FLORIS yaw-optimiser DataFrame ``df`` as a tidy table (``strategy, wind_speed_ms,
    wind_direction_deg, turbine, yaw_deg``; plus ``turbulence_intensity``) with the turbines
    named ``names`` in FLORIS's order."""
    missing = [c for c in FLORIS_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"not a FLORIS yaw-optimiser DataFrame: missing {missing}")
    names = list(names)
    rows = []
    for r in df.itertuples(index=False):
        yaw = np.asarray(r.yaw_angles_opt, float).ravel()
        if yaw.size != len(names):
            raise ValueError(f"yaw_angles_opt has {yaw.size} angles but {len(names)} names "
                             f"were given")
        for name, y in zip(names, yaw):
            rows.append(dict(strategy=strategy, wind_speed_ms=float(r.wind_speed),
                             wind_direction_deg=float(r.wind_direction), turbine=name,
                             yaw_deg=float(y), turbulence_intensity=float(r.turbulence_intensity)))
    return pd.DataFrame(rows)


def _one_strategy(table: pd.DataFrame, strategy):
    if strategy is None:
        strategies = table.strategy.unique() if "strategy" in table else [None]
        if len(strategies) > 1:
            raise ValueError(f"table holds strategies {list(strategies)}: name one")
        return table
    sub = table[table.strategy == strategy]
    if sub.empty:
        raise ValueError(f"strategy {strategy!r} not in the table "
                         f"({sorted(table.strategy.unique())})")
    return sub


def floris_conditions(rose: WindRose, nodes: tuple[int, int] = (5, 3),
                      turbulence_intensity: float | None = None):
    """A FLORIS ``TimeSeries`` of a rose's bins at the quadrature nodes of the package's bin
    average (``casadi_wake.energy.bin_nodes``; ``nodes=(1, 1)`` the bin centres), and the
    frequency ``F`` (n_findex,) of each condition, for ``get_farm_AEP(freq=F,
    hours_per_year=8766)``.

    ``F`` sums to the rose's populated frequency, ``1 - outside``: FLORIS's own ``WindRose``
    would renormalise it. The TI of each condition is the rose's ``ti_dv`` of its bin, else
    ``turbulence_intensity``, else 0.06; a ``turbulence_intensity`` given while the rose
    carries its own is an error (say which one holds).

    Returns ``(time_series, freq, (di, ui))``: ``di, ui`` (B,) the populated bins, each
    repeated over the Q nodes in the condition order."""
    from ..energy.aep import bin_nodes

    fl = _floris()
    if rose.ti_dv is not None and turbulence_intensity is not None:
        raise ValueError("the wind rose carries its own turbulence intensity per bin; "
                         "turbulence_intensity must not be given as well")
    di, ui, wd, ws, w = bin_nodes(rose, nodes)
    q = w.size
    freq = (rose.freq_dv[di, ui][:, None] * w[None, :]).ravel()
    if rose.ti_dv is not None:
        ti = np.repeat(rose.ti_dv[di, ui], q)
    else:
        ti = np.full(freq.size, 0.06 if turbulence_intensity is None
                     else float(turbulence_intensity))
    if not np.all((ti > 0) & (ti < 1)):
        raise ValueError(f"turbulence_intensity must lie in (0, 1), got {ti[0]:g}")
    ts = fl.TimeSeries(wind_directions=np.mod(wd.ravel(), 360.0), wind_speeds=ws.ravel(),
                       turbulence_intensities=ti)
    return ts, freq, (np.repeat(di, q), np.repeat(ui, q))


def free_stream_floris(fmodel):
    """A copy of ``fmodel`` without wakes (FLORIS's ``none`` velocity, deflection and
    turbulence models): its powers are the farm's free-stream part, rotor-averaged over
    FLORIS's grid with its shear."""
    d = floris_input_dict(fmodel)
    d["wake"]["model_strings"].update(velocity_model="none", deflection_model="none",
                                      turbulence_model="none")
    for flag in ("enable_secondary_steering", "enable_yaw_added_recovery",
                 "enable_transverse_velocities", "enable_active_wake_mixing"):
        if flag in d["wake"]:
            d["wake"][flag] = False
    types = d["farm"].get("turbine_type", [])
    first: dict = {}
    # one dict object per type name: FLORIS adds a key to the first definition it caches and
    # would then find an equal-named second copy "different"
    d["farm"]["turbine_type"] = [first.setdefault(t.get("turbine_type"), t)
                                 if isinstance(t, dict) else t for t in types]
    fl = _floris()
    with quiet():
        return fl.FlorisModel(d)


def evaluate_in_floris(setpoints, fmodel, wind_rose, names=None,
                       turbulence_intensity: float | None = None,
                       nodes: tuple[int, int] = (5, 3)) -> pd.DataFrame:
    """AEP (MWh/yr, 8766 h) in FLORIS of set-points over a wind rose, against zero yaw.

    ``setpoints``: a tidy table (every strategy in it is evaluated), a FLORIS yaw-optimiser
    DataFrame, or a dict ``strategy -> (D, V, N)`` array on the rose's bins; ``fmodel``: a
    ``FlorisModel`` holding the farm (``floris_model_for``); ``wind_rose``: a
    ``WindRose`` or a FLORIS ``WindRose``. Each bin is averaged over the same Gauss
    nodes as ``casadi_wake.energy.aep_table`` (``nodes``; ``(1, 1)`` runs FLORIS at the
    bin centres), with the bin's set-points held, so the two models' numbers are like for
    like. The rose's frequencies are used as they are (``floris_conditions``); its TI per
    bin if it has one, else ``turbulence_intensity`` (default 0.06). Bins without a set-point
    run at zero yaw; their frequency is reported. Beside the AEP: the free-stream AEP (FLORIS
    without wakes, ``free_stream_floris``) and the zero-yaw wake loss (%). One row per
    strategy. ``names``: the turbines' names in FLORIS's order (default the table's).
    """
    rose = wind_rose if isinstance(wind_rose, WindRose) else WindRose.from_floris(wind_rose)
    fmodel = fmodel.copy()          # the caller's model keeps its own conditions and yaw
    n = int(np.asarray(fmodel.layout_x).size)
    names = list(names) if names is not None else [f"T{i}" for i in range(n)]
    if isinstance(setpoints, dict):
        yaw_by = {k: np.asarray(v, float) for k, v in setpoints.items()}
        missing = {k: 0.0 for k in yaw_by}
    else:
        from ..energy.aep import setpoints_from_table

        tidy = setpoints
        if "yaw_angles_opt" in setpoints.columns:
            tidy = table_from_floris(setpoints, names)
        yaw_by, missing = setpoints_from_table(tidy, rose, names)
    d, u = rose.freq_dv.shape
    ts, freq, (di, ui) = floris_conditions(rose, nodes, turbulence_intensity)

    def aep(model, yaw):
        with quiet():
            model.set(wind_data=ts, yaw_angles=yaw)
            model.run()
            return float(model.get_farm_AEP(freq=freq, hours_per_year=HOURS_PER_YEAR)) / 1e6

    base = aep(fmodel, np.zeros((freq.size, n)))
    free = aep(free_stream_floris(fmodel), np.zeros((freq.size, n)))
    rows = []
    for strategy, yaw in yaw_by.items():
        if yaw.shape != (d, u, n):
            raise ValueError(f"set-points of {strategy!r} have shape {yaw.shape}, expected "
                             f"({d}, {u}, {n})")
        a = aep(fmodel, yaw[di, ui])
        rows.append(dict(strategy=strategy, aep_mwh=a, aep_baseline_mwh=base,
                         aep_gain_mwh=a - base, aep_gain_pct=100 * (a / base - 1),
                         aep_free_stream_mwh=free, wake_loss_pct=100 * (1 - base / free),
                         freq_without_setpoint=missing.get(strategy, 0.0),
                         freq_outside_rose_bins=rose.outside,
                         quadrature=f"{nodes[0]}x{nodes[1]} Gauss nodes per bin"))
    return pd.DataFrame(rows)
