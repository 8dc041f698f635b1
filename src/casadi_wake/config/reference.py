"""The configuration reference: every key of ``casadi_wake.config.schema.RunConfig`` with its
type, default, unit and meaning, as the documentation site prints it.

The keys, types and defaults are read from the pydantic models themselves; only the
descriptions live here (``DESCRIPTIONS``, keyed by the dotted key path; a table-valued
entry of a list, such as a custom strategy, is ``table.strategies[].name``). A test checks
that every key the parser accepts has a description and a row.
"""

from __future__ import annotations

import types
import typing
from typing import Literal, Union

import annotated_types as at
from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from .schema import RunConfig

DESCRIPTIONS = {
    "seed": "Seed of every random draw of the run (EnKF ensembles, bootstrap, QMC nodes).",
    "farm": "The wind farm: a layout, optionally with turbine curves.",
    "farm.layout": "`\"la_haute_borne\"` (the shipped farm), a turbine csv (`name, x_m, y_m, "
                   "diameter_m`; relative to the config file) or an inline table (keys below).",
    "farm.layout.x_m": "Eastings of the turbines (m).",
    "farm.layout.y_m": "Northings of the turbines (m).",
    "farm.layout.diameter_m": "Rotor diameter (m), one for all turbines.",
    "farm.layout.names": "Turbine names in layout order (default `T0, T1, ...`).",
    "farm.grid": "A regular grid instead of a layout (keys below); rows run south to north, "
                 "columns west to east.",
    "farm.grid.rows": "Number of rows.",
    "farm.grid.cols": "Number of columns.",
    "farm.grid.spacing_d": "Spacing between neighbouring turbines (rotor diameters).",
    "farm.grid.diameter_m": "Rotor diameter (m).",
    "farm.turbine": "Power/thrust curves: `\"none\"` (constant Ct, powers normalised by a "
                    "free-stream turbine: the paper's mode), `\"empirical\"` (method of bins "
                    "on the configured SCADA, thrust assumed), `\"floris:<name>\"` (FLORIS's "
                    "turbine library), a FLORIS turbine YAML or a csv (`wind_speed_ms, "
                    "power_kw, thrust_coefficient, rotor_diameter_m, hub_height_m`).",
    "farm.floris": "A FLORIS v4 input YAML: the layout, the turbines, the rotor averaging and "
                   "the turbulence intensity come from it; excludes `layout`, `grid` and "
                   "`turbine`.",
    "model": "Options of the lifting-line model (`LiftingLineModel`).",
    "model.ct": "Thrust coefficient (constant-Ct mode).",
    "model.power_exponent": "Yaw-loss exponent p of `P(γ) = P(0) cos^p γ`.",
    "model.superposition": "Deficit superposition: scaled by the wake-generating turbine's "
                           "own speed (`modified-linear`) or by the free stream (`linear`).",
    "model.secondary_steering": "The upstream wakes' lateral velocity adds to each wake's "
                                "deflection.",
    "model.footprint": "A wake counts only where the rotor overlaps the undeflected wake.",
    "model.yaw_mode": "`ct`: Ct constant in yaw; `ct-prime`: the local thrust coefficient "
                      "Ct' constant.",
    "model.quadrature": "Deflection integral: composite Gauss-Legendre (`accurate`) or the "
                        "authors' 500-point sum (`paper`).",
    "model.negative_kw": "What `kw < 0` does: `error`, `clip` to 0, or `allow` a contracting "
                         "wake (width floored at 0.05 D).",
    "model.jit": "Compile the graph's functions to C (needs a C compiler).",
    "model.shear_exponent": "Power-law shear exponent of the inflow (with turbine curves only).",
    "model.rotor_points": "Points per side of FLORIS's rotor grid over which the free stream "
                          "is cubic-averaged.",
    "model.deflection_gain": "Steering response: a factor on every yawed wake's deflection "
                             "(1 = the model of the paper).",
    "model.yaw_loss": "Where the yaw loss acts with turbine curves: `power`, `P(U) cos^p` "
                      "(the paper's), or `rotor-speed`, `P(U cos^(p/3))` (FLORIS's cosine-loss "
                      "operation model: above rated a yawed turbine keeps its power while "
                      "`U cos^(p/3)` stays above rated); the same in the cubic stretch of the "
                      "curve. With `farm.floris` the default is `rotor-speed`.",
    "model.fit": "`floris`: `kw`, `sigma0` and `deflection_gain` fitted to `farm.floris` by "
                 "least squares on FLORIS's turbine powers, aligned and yawed, at the table's "
                 "turbulence intensity (`fit.md` beside the table; the default with "
                 "`farm.floris` unless `data.kw` or `data.sigma0` is given); `none`: the "
                 "values given. With `farm.floris`, an unset `power_exponent` is the YAML "
                 "turbine's `cosine_loss_exponent_yaw`; `model.md` says where each value "
                 "came from.",
    "data": "Where the wake parameters come from: a calibration on SCADA or prescribed values.",
    "data.source": "`calibration` (SCADA -> QC -> northing -> bins -> EnKF scenarios) or "
                   "`prescribed` (`kw`, `sigma0` below).",
    "data.scada": "SCADA csv (default: the shipped La Haute Borne 2014 file).",
    "data.timezone": "Zone of SCADA time stamps without an offset (an IANA name such as "
                     "`Europe/Paris`); stamps with offsets are converted to UTC exactly.",
    "data.time_format": "Format of SCADA time stamps that are not ISO 8601, in strftime "
                        "codes (e.g. `%d/%m/%Y %H:%M`); default: ISO 8601 only, since the "
                        "order of day and month cannot be told from other text.",
    "data.time_range": "`[start, end)` of the calibration data (UTC dates or times).",
    "data.northing": "Correct each turbine's nacelle direction for its northing offset.",
    "data.n_scenarios": "Parameter scenarios per bin (EnKF or posterior draws).",
    "data.shrinkage_samples": "k of the shrinkage of bin targets toward the per-turbine "
                              "pooled fit, weight n / (n + k) (samples); `\"none\"`: raw means.",
    "data.parameter_scenarios": "The `*_param` strategies' scenarios: the per-bin EnKF's "
                                "(`enkf`) or draws of the MCMC posterior (`posterior`).",
    "data.deflection_gain_sd": "Uncertainty (sd) of the steering response "
                               "`model.deflection_gain`: with it > 0 the `*_param` strategies "
                               "also plan over 3 Gauss-Hermite nodes of it (0 = one response).",
    "data.static_misalignment": "Shift the vane means of turbines with a significant static "
                                "misalignment by it (`significant`) or not (`none`).",
    "data.kw": "Wake expansion rate (prescribed source only; dimensionless).",
    "data.sigma0": "Initial wake width (prescribed source only; rotor diameters).",
    "bins": "The lookup table's bins.",
    "bins.speeds_ms": "Speed-bin centres (m/s), or `\"turbine\"`: cut-in to cut-out of "
                      "`farm.turbine` in steps of twice the half width.",
    "bins.speed_half_width_ms": "Half width of a speed bin (m/s).",
    "bins.direction_step_deg": "Spacing of the direction-bin centres over the compass (deg).",
    "bins.direction_half_width_deg": "Half width of a direction bin (deg).",
    "bins.directions_deg": "Explicit direction-bin centres (deg, meteorological, 0-360) "
                           "instead of the full compass.",
    "table": "The lookup table: strategies, bounds, yaw error, warm starts.",
    "table.strategies": "Strategies to solve: presets (`a0_det`, `a0_param`, `a2.5_det`, "
                        "`a2.5_param`, `a5_det`, `a5_param`, `a10_param`) or custom tables "
                        "(keys below).",
    "table.strategies[].name": "Name of a custom strategy (its rows in `table.csv`).",
    "table.strategies[].half_width_deg": "Half width of its direction uncertainty (deg).",
    "table.strategies[].parameters": "Plan over the parameter scenarios (else their mean).",
    "table.strategies[].n_direction": "Equal-weight direction nodes over ± the half width.",
    "table.yaw_bounds_deg": "Lower and upper yaw-misalignment bounds (deg); must include 0.",
    "table.yaw_error": "Yaw-error scenarios: `from_bins` (zero mean, the bin's vane spread "
                       "shrunk to the pooled one), `none`, or a Gaussian (keys below).",
    "table.yaw_error.mean_deg": "Mean yaw error (deg).",
    "table.yaw_error.sd_deg": "Standard deviation of the yaw error (deg).",
    "table.yaw_error_nodes": "Gauss-Hermite nodes of the yaw-error scenarios.",
    "table.warm_start": "Each bin is also started from the set-points of its direction "
                        "neighbour, and the better of that and the default start is kept.",
    "table.rate_aware_step_limit_deg": "Largest set-point change between neighbouring "
                                       "direction bins of the rate-aware rows (deg).",
    "table.rate_aware_strategies": "Strategies that get rate-aware rows (`<name>_rate`).",
    "case_study": "The open-loop case study of `casadi-wake case-study`.",
    "case_study.name": "Folder name of the case under `--out`.",
    "case_study.train": "`[start, end)` of the training period (UTC).",
    "case_study.test": "`[start, end)` of the test period (UTC).",
    "case_study.sector_deg": "`[low, high]` direction sector of the test samples (deg).",
    "case_study.max_test_samples": "At most this many test samples (evenly thinned).",
    "closed_loop": "The closed-loop study of `casadi-wake closed-loop` (its flags override "
                   "these).",
    "closed_loop.hours": "Simulated hours per run (h).",
    "closed_loop.seeds": "Number of inflow seeds (paired over controllers).",
    "closed_loop.first_seed": "The first inflow seed.",
    "closed_loop.periods_min": "Controller update periods T (min).",
    "closed_loop.advection_delay": "The plant's wakes carry upstream yaw changes downstream "
                                   "at the window-mean speed (default: instantaneous).",
    "closed_loop.controller_power_exponent": "The `cos^Pp` yaw loss the controllers' model "
                                             "assumes (default: the plant turbine's own).",
    "closed_loop.plant": "Plants: FLORIS GCH (`floris`), FLORIS cumulative curl "
                         "(`floris-cc`), this package's model (`model`).",
    "closed_loop.turbulence_intensity": "Turbulence intensity of the inflow and the plant "
                                        "(fraction); several give a sweep.",
    "closed_loop.floris": "The FLORIS plant's input: `defaults` (FLORIS's GCH model, NREL "
                          "5 MW) or a FLORIS YAML.",
    "closed_loop.controllers": "Controllers to run in the same inflows.",
    "energy": "The AEP report of a table (needs turbine curves).",
    "energy.wind_rose": "`none`, `scada` (the configured SCADA) or a long csv "
                        "(`wind_direction_deg, wind_speed_ms, frequency`).",
    "energy.time_range": "`[start, end)` of the SCADA wind rose (default `data.time_range`).",
    "energy.bootstrap": "Day-block bootstrap resamples of the AEP interval.",
}


def _constraints(metadata) -> list[str]:
    out = []
    for m in metadata:
        for cls, sym, attr in ((at.Gt, ">", "gt"), (at.Ge, "≥", "ge"), (at.Lt, "<", "lt"),
                               (at.Le, "≤", "le")):
            if isinstance(m, cls):
                out.append(f"{sym} {getattr(m, attr)}")
        if getattr(m, "func", None) is not None:
            name = getattr(m.func, "__name__", "")
            if name == "_positive":
                out.append("> 0")
            elif name == "_non_negative":
                out.append("≥ 0")
        if hasattr(m, "metadata"):          # a nested FieldInfo
            out += _constraints(m.metadata)
    return out


def type_text(ann) -> str:
    """A readable type: ``number > 0``, ``list of number``, ``one of "a", "b"``, ..."""
    origin = typing.get_origin(ann)
    args = typing.get_args(ann)
    if origin is typing.Annotated:
        base = type_text(args[0])
        cons = _constraints(args[1:])
        return f"{base} {', '.join(cons)}" if cons else base
    if origin is Literal:
        if len(args) == 1:
            return f'`"{args[0]}"`'
        return "one of " + ", ".join(f'`"{a}"`' for a in args)
    if origin is Union or origin is types.UnionType:
        parts = [type_text(a) for a in args if a is not type(None)]
        return " or ".join(parts)
    if origin in (list, tuple):
        return f"list of {type_text(args[0])}" if args else "list"
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return "table"
    return {float: "number", int: "integer", str: "string", bool: "boolean"}.get(ann, str(ann))


def _default_text(field) -> str:
    d = field.default
    if d is PydanticUndefined:
        return "required"
    if d is None:
        return "unset"
    if isinstance(d, BaseModel):
        return "(table)"
    if isinstance(d, bool):
        return f"`{str(d).lower()}`"
    if isinstance(d, tuple):
        d = list(d)
    return f"`{d!r}`".replace("'", '"')


def _models(ann):
    for a in (ann,) + typing.get_args(ann):
        for b in (a,) + typing.get_args(a):
            if isinstance(b, type) and issubclass(b, BaseModel):
                yield b


def reference_rows(model=RunConfig, prefix: str = "") -> list[dict]:
    """One row per key the parser accepts, depth first: ``key, type, default, description``.
    The constraints of ``field.metadata`` are appended to the type."""
    rows = []
    for name, field in model.model_fields.items():
        key = prefix + name
        typ = type_text(field.annotation)
        cons = _constraints(field.metadata)
        if cons:
            typ += " " + ", ".join(c for c in cons if c not in typ)
        rows.append(dict(key=key, type=typ, default=_default_text(field),
                         description=DESCRIPTIONS.get(key, "")))
        origin = typing.get_origin(field.annotation)
        inner = field.annotation
        sep = "."
        if origin is list:
            inner, sep = typing.get_args(field.annotation)[0], "[]."
        for sub in dict.fromkeys(_models(inner)):
            rows += reference_rows(sub, key + sep)
    return rows


def configuration_markdown() -> str:
    """The configuration reference page of the documentation site."""
    rows = reference_rows()
    out = ["# Configuration reference", "",
           "One typed configuration (`casadi_wake.config.schema.RunConfig`, frozen pydantic models) "
           "serves `table`, `case-study`, `demo` and `closed-loop`, in TOML or YAML. The whole "
           "file is parsed and checked before any work: unknown keys at any depth, wrong types "
           "(`\"0.05\"` for a number, `1.5` for an integer), NaN/inf, impossible bins or "
           "periods are one-line errors naming the key path and the value, with exit code 2, "
           "before any folder is made. Relative paths are relative to the config file. TOML "
           "cannot write `null`: leave an optional key out. Complete files: "
           "`examples/configs/`.", "",
           "This page is generated from the models (`casadi_wake.config.reference`) when the "
           "site is built.", "",
           "| key | type | default | meaning |", "|---|---|---|---|"]
    for r in rows:
        typ = r["type"].replace("|", "\\|")
        out.append(f"| `{r['key']}` | {typ} | {r['default']} | {r['description']} |")
    return "\n".join(out) + "\n"
