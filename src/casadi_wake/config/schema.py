"""One typed configuration for every command (``table``, ``case-study``, ``demo``,
``closed-loop``), parsed whole into frozen, validated objects before any work starts.

Why pydantic v2 rather than plain dataclasses: the file is nested (sections, inline tables,
lists of strategy tables) and every error must name its key path and value; pydantic's strict
mode gives that (``bins.speeds_ms.0``), forbids unknown keys at every depth, refuses
``"0.05"`` for a number and ``1.5`` for an integer, and freezes the result, in a fraction of
the code a hand-written checker would need.

TOML cannot write ``null``: an optional value is left out, and ``yaw_error = "none"`` switches
the yaw-error scenarios off. Every key, type, default and unit: the configuration reference
of the documentation (``casadi_wake.config.reference``); complete files: ``examples/configs/``.
"""

from __future__ import annotations

import hashlib
import json
from datetime import datetime
from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import (AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field,
                      FiniteFloat, PlainSerializer, PrivateAttr, ValidationError,
                      field_validator, model_validator)

from ..runs.messages import not_found
from .errors import ConfigError, format_errors, value_text

#: The paper's Table 1 strategies (name -> direction half-width deg, parameter scenarios,
#: direction nodes). ``tables.strategies`` builds its presets from this.
PRESETS: dict[str, tuple[float, bool, int]] = {
    "a0_det": (0.0, False, 1), "a0_param": (0.0, True, 1),
    "a2.5_det": (2.5, False, 9), "a2.5_param": (2.5, True, 9),
    "a5_det": (5.0, False, 9), "a5_param": (5.0, True, 9),
    "a10_param": (10.0, True, 9)}
CONTROLLERS = ("aligned", "deterministic", "stochastic_conditions", "stochastic_parameters",
               "floris_table", "oracle")
PLANTS = ("floris", "floris-cc", "model")


#: The highest speed-bin centre accepted (m/s): IEC 61400-1 class I's 50-year extreme 10-min
#: mean at hub height. Turbines stop far below it (cut-out 20-25 m/s).
MAX_WIND_SPEED_MS = 50.0


# --------------------------------------------------------------------------- field types
def _positive(x):
    if x <= 0:
        raise ValueError(f"must be > 0, got {value_text(x)}")
    return x


def _non_negative(x):
    if x < 0:
        raise ValueError(f"must be >= 0, got {value_text(x)}")
    return x


def _non_empty_unique(x):
    if len(x) == 0:
        raise ValueError("must list at least one value")
    if len(set(x)) != len(x):
        raise ValueError(f"lists a value twice: {value_text(list(x))}")
    return tuple(x)


def _timestamp(x: str) -> str:
    try:
        datetime.fromisoformat(x)
    except ValueError:
        raise ValueError(f"not an ISO date or time: {value_text(x)}") from None
    return x


def _timezone(x: str) -> str:
    from ..data.scada import check_timezone

    return check_timezone(x)


def _time_format(x: str | None) -> str | None:
    from ..data.scada import check_time_format

    return check_time_format(x)


def _period(x):
    if len(x) != 2:
        raise ValueError(f"must be [start, end], got {value_text(list(x))}")
    a, b = (datetime.fromisoformat(v).replace(tzinfo=None) for v in x)
    if not a < b:
        raise ValueError(f"start must precede end, got {value_text(list(x))}")
    return tuple(x)


_AS_LIST = PlainSerializer(list, return_type=list)
_ONE_OR_LIST = BeforeValidator(lambda x: [x] if isinstance(x, (str, int, float)) else x)
Positive = Annotated[FiniteFloat, AfterValidator(_positive)]
NonNegative = Annotated[FiniteFloat, AfterValidator(_non_negative)]
PositiveInt = Annotated[int, AfterValidator(_positive)]
Period = Annotated[list[Annotated[str, AfterValidator(_timestamp)]], AfterValidator(_period),
                   _AS_LIST]
Degrees = Annotated[list[FiniteFloat], AfterValidator(tuple), _AS_LIST]


class Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


# --------------------------------------------------------------------------- sections
#: the largest farm a configuration may describe (turbines): the model's pair terms grow as
#: the square of the count; the largest farms built today have a few hundred turbines
MAX_TURBINES = 2000
#: the finest direction-bin step (deg): 36,000 bins per speed
MIN_DIRECTION_STEP_DEG = 0.01


class GridSpec(Section):
    rows: PositiveInt
    cols: PositiveInt
    spacing_d: Positive
    diameter_m: Positive = 126.0

    @model_validator(mode="after")
    def _size(self):
        if self.rows * self.cols > MAX_TURBINES:
            raise ValueError(f"rows x cols = {self.rows * self.cols:,} turbines; a farm holds "
                             f"at most {MAX_TURBINES:,} here")
        return self


class InlineLayout(Section):
    x_m: Degrees
    y_m: Degrees
    diameter_m: Positive
    names: Annotated[list[str], AfterValidator(tuple), _AS_LIST] = ()

    @model_validator(mode="after")
    def _size(self):
        n = max(len(self.x_m), len(self.y_m))
        if n > MAX_TURBINES:
            raise ValueError(f"{n:,} turbines; a farm holds at most {MAX_TURBINES:,} here")
        return self


def _turbine_source(x: str) -> str:
    if x in ("none", "empirical") or x.startswith("floris:"):
        return x
    if Path(x).suffix.lower() not in (".yaml", ".yml", ".csv"):
        raise ValueError(f"must be 'none', 'empirical', 'floris:<library name>' or a FLORIS "
                         f"turbine .yaml / .csv file, got {value_text(x)}")
    if not Path(x).is_file():
        raise ValueError(not_found("turbine file", x))
    return x


class FarmConfig(Section):
    layout: Union[str, InlineLayout] = "la_haute_borne"   # name, turbine csv, or inline table
    grid: GridSpec | None = None
    # power/thrust curves: "none" (constant Ct, normalised powers: the paper's mode),
    # "empirical" (method of bins on the configured SCADA; thrust assumed, see
    # casadi_wake.data.power_curve), "floris:nrel_5MW" (FLORIS's library), a FLORIS turbine
    # YAML or a csv (wind_speed_ms, power_kw, thrust_coefficient, rotor_diameter_m, hub_height_m)
    turbine: Annotated[str, AfterValidator(_turbine_source)] = "none"
    # a FLORIS v4 input YAML: the farm's layout, turbines (and, for table_floris.csv, its
    # turbulence intensity) come from it; excludes layout, grid and turbine
    floris: str | None = None

    @field_validator("floris")
    @classmethod
    def _floris_exists(cls, path):
        if path is not None and not Path(path).is_file():
            raise ValueError(not_found("FLORIS input file", path))
        if path is not None:
            _bounded_yaml(path)
        return path

    @model_validator(mode="after")
    def _one_source(self):
        if self.floris is not None:
            other = [k for k, is_set in (("layout", self.layout != "la_haute_borne"),
                                         ("grid", self.grid is not None),
                                         ("turbine", self.turbine != "none")) if is_set]
            if other:
                raise ValueError(f"farm.floris gives the layout and turbines; leave out "
                                 f"farm.{', farm.'.join(other)}")
        return self

    @property
    def has_curves(self) -> bool:
        """Whether the farm carries power/thrust curves (a turbine source or a FLORIS farm)."""
        return self.turbine != "none" or self.floris is not None

    @field_validator("layout")
    @classmethod
    def _layout_exists(cls, layout):
        if isinstance(layout, str) and layout != "la_haute_borne" and \
                not Path(layout).is_file():
            raise ValueError(not_found("layout file", layout))
        return layout


class EnergyConfig(Section):
    # wind rose for the AEP of a table (needs farm.turbine): "none", "scada" (the configured
    # SCADA over energy.time_range, default data.time_range), or a long csv (direction, ...)
    wind_rose: str = "none"
    time_range: Period | None = None
    bootstrap: Annotated[int, Field(ge=0, le=10000)] = 200

    @model_validator(mode="after")
    def _rose_exists(self):
        w = self.wind_rose
        if w not in ("none", "scada") and not Path(w).is_file():
            raise ValueError(f"wind_rose must be 'none', 'scada' or a csv file; "
                             + not_found("file", w))
        return self


class ModelConfig(Section):
    ct: Annotated[FiniteFloat, Field(gt=0.0, lt=1.0)] = 0.75
    power_exponent: NonNegative = 2.0
    superposition: Literal["modified-linear", "linear"] = "modified-linear"
    secondary_steering: bool = True
    footprint: bool = True
    yaw_mode: Literal["ct", "ct-prime"] = "ct"
    quadrature: Literal["accurate", "paper"] = "accurate"
    negative_kw: Literal["error", "clip", "allow"] = "allow"
    jit: bool = False
    # FLORIS's rotor averaging of a sheared inflow (FLORIS: 0.12 and 3); 0 and 1: uniform
    shear_exponent: Annotated[FiniteFloat, Field(gt=-1.0, lt=1.0)] = 0.0
    rotor_points: Annotated[int, Field(ge=1, le=20)] = 1
    deflection_gain: Annotated[FiniteFloat, Field(ge=0.0, le=5.0)] = 1.0  # steering response
    # where the yaw loss acts with turbine curves: "power" (P(U) cos^p, the paper's) or
    # "rotor-speed" (P(U cos^(p/3)), FLORIS's cosine-loss model; the default with farm.floris)
    yaw_loss: Literal["power", "rotor-speed"] = "power"
    # "floris": kw, sigma0 and deflection_gain fitted to farm.floris by least squares on
    # FLORIS's turbine powers (casadi_wake.bridges.fit; the default with farm.floris unless
    # data.kw or data.sigma0 is given); "none": the values given
    fit: Literal["floris", "none"] | None = None

    def options(self) -> dict:
        """Keyword arguments of ``LiftingLineModel``."""
        return self.model_dump(exclude={"fit"})


class DataConfig(Section):
    source: Literal["calibration", "prescribed"] = "calibration"
    scada: str | None = None                 # SCADA csv (default: the shipped 2014 file)
    # the zone of SCADA time stamps without an offset (an IANA name such as "Europe/Paris");
    # stamps with offsets ("+02:00", "Z") are converted to UTC exactly
    timezone: Annotated[str, AfterValidator(_timezone)] = "UTC"
    # the format of time stamps that are not ISO 8601 (strftime codes, e.g. "%d/%m/%Y %H:%M");
    # default: ISO 8601 only (day/month order cannot be told from other text)
    time_format: Annotated[str | None, AfterValidator(_time_format)] = None
    time_range: Period | None = None         # [start, end) UTC of the calibration data
    northing: bool = True
    n_scenarios: Annotated[int, Field(ge=1, le=99)] = 9
    # bin targets shrunk toward a per-turbine pooled fit, weight n / (n + k); "none": raw means
    shrinkage_samples: Union[NonNegative, Literal["none"]] = 30.0
    # the *_param strategies' scenarios: the per-bin EnKF's, or draws of the MCMC posterior
    parameter_scenarios: Literal["enkf", "posterior"] = "enkf"
    # the steering response's uncertainty (sd of model.deflection_gain, e.g. a yawed
    # campaign's fit): the *_param strategies also plan over 3 Gauss-Hermite nodes of it
    deflection_gain_sd: Annotated[FiniteFloat, Field(ge=0.0, le=5.0)] = 0.0
    # the vane means of turbines with a significant static misalignment shifted by it
    static_misalignment: Literal["significant", "none"] = "significant"
    kw: Annotated[FiniteFloat, Field(gt=0.0, lt=1.0)] = 0.05       # prescribed only
    sigma0: Annotated[FiniteFloat, Field(gt=0.0, lt=2.0)] = 0.25   # prescribed only

    @model_validator(mode="after")
    def _scada_exists(self):
        if self.scada is not None and not Path(self.scada).is_file():
            raise ValueError(not_found("scada file", self.scada))
        return self


def _direction_step(v: float) -> float:
    if not MIN_DIRECTION_STEP_DEG <= v <= 180.0:
        raise ValueError(f"the direction step must lie in [{MIN_DIRECTION_STEP_DEG:g}, 180] deg "
                         f"({360 / MIN_DIRECTION_STEP_DEG:,.0f} bins per speed at most)")
    return v


class BinsConfig(Section):
    # speed-bin centres (m/s), or "turbine": cut-in to cut-out of farm.turbine in steps of
    # 2 x speed_half_width_ms
    speeds_ms: Union[Annotated[list[Positive], AfterValidator(_non_empty_unique), _AS_LIST],
                     Literal["turbine"]] = (5.0, 7.0, 9.0)
    speed_half_width_ms: Positive = 1.0
    direction_step_deg: Annotated[FiniteFloat, AfterValidator(_direction_step)] = 5.0
    direction_half_width_deg: Positive = 2.5
    directions_deg: Annotated[list[Annotated[FiniteFloat, Field(ge=0.0, lt=360.0)]],
                              AfterValidator(_non_empty_unique), _AS_LIST] | None = None

    @model_validator(mode="after")
    def _speed_bins_positive(self):
        if self.speeds_ms != "turbine" and min(self.speeds_ms) - self.speed_half_width_ms < 0:
            raise ValueError(f"speed bins must lie above 0 m/s, got centres "
                             f"{value_text(list(self.speeds_ms))} +- "
                             f"{value_text(self.speed_half_width_ms)}")
        if self.speeds_ms != "turbine" and max(self.speeds_ms) > MAX_WIND_SPEED_MS:
            raise ValueError(f"speed bins above {MAX_WIND_SPEED_MS:g} m/s (IEC class I's 50-year "
                             f"10-min extreme) are not wind a turbine operates in, got "
                             f"{value_text(max(self.speeds_ms))}")
        return self


class CustomStrategy(Section):
    name: Annotated[str, Field(min_length=1)]
    half_width_deg: NonNegative = 0.0
    parameters: bool = False
    n_direction: Annotated[int, Field(ge=1, le=99)] = 9


class YawError(Section):
    mean_deg: FiniteFloat = 0.0
    sd_deg: NonNegative = 0.0


def _preset(name: str) -> str:
    if name not in PRESETS:
        raise ValueError(f"unknown strategy preset {value_text(name)}; presets {', '.join(PRESETS)}")
    return name


class TableConfig(Section):
    strategies: Annotated[list[Union[Annotated[str, AfterValidator(_preset)], CustomStrategy]],
                          Field(min_length=1), AfterValidator(tuple), _AS_LIST] = tuple(PRESETS)
    yaw_bounds_deg: Degrees = (-30.0, 30.0)
    yaw_error: Union[Literal["from_bins", "none"], YawError] = "from_bins"
    yaw_error_nodes: Annotated[int, Field(ge=1, le=15)] = 3
    # each bin's solve starts from the set-points of the previous direction bin of its
    # strategy and speed (a chain per strategy and speed); false: every bin from the default
    warm_start: bool = True
    rate_aware_step_limit_deg: Positive | None = None
    rate_aware_strategies: Annotated[list[str], AfterValidator(tuple), _AS_LIST] | None = None

    @model_validator(mode="after")
    def _check(self):
        b = self.yaw_bounds_deg
        if len(b) != 2 or not -89.0 < b[0] <= b[1] < 89.0:
            raise ValueError(f"yaw_bounds_deg must be [min, max] with -89 < min <= max < 89, "
                             f"got {value_text(list(b))}")
        if not b[0] <= 0.0 <= b[1]:
            raise ValueError(f"yaw_bounds_deg must contain 0 deg (aligned operation, the "
                             f"baseline every gain is measured against), got "
                             f"{value_text(list(b))}")
        if self.rate_aware_strategies is not None and self.rate_aware_step_limit_deg is None:
            raise ValueError("rate_aware_strategies needs rate_aware_step_limit_deg (the "
                             "largest set-point change between neighbouring direction bins, "
                             "deg); without it no rate-aware table is made")
        names = self.strategy_names
        if len(set(names)) != len(names):
            raise ValueError(f"strategies: duplicate names in {value_text(names)}")
        for s in self.rate_aware_strategies or ():
            if s not in names:
                raise ValueError(f"rate_aware_strategies: {s} is not among the strategies "
                                 f"{value_text(names)}")
        return self

    @property
    def strategy_names(self) -> list[str]:
        return [s if isinstance(s, str) else s.name for s in self.strategies]

    def strategy_specs(self) -> list[tuple[str, float, bool, int]]:
        """``(name, half_width_deg, parameters, n_direction)`` per strategy."""
        return [(s, *PRESETS[s]) if isinstance(s, str) else
                (s.name, s.half_width_deg, s.parameters, s.n_direction) for s in self.strategies]


def _folder_name(x: str) -> str:
    if not x or any(c in x for c in "/\\:") or x in (".", ".."):
        raise ValueError(f"must be a plain folder name, got {value_text(x)}")
    return x


class CaseStudyConfig(Section):
    name: Annotated[str, AfterValidator(_folder_name)] = "case"
    train: Period = ("2014-01-01", "2014-09-01")
    test: Period = ("2014-09-01", "2015-01-01")
    sector_deg: Degrees | None = None
    max_test_samples: Annotated[int, Field(ge=10)] | None = None

    @model_validator(mode="after")
    def _check(self):
        if self.sector_deg is not None and len(self.sector_deg) != 2:
            raise ValueError(f"sector_deg must be [lo, hi] deg, got {value_text(list(self.sector_deg))}")
        return self


def _bounded_yaml(path) -> None:
    """A FLORIS input refused before FLORIS reads it: too large, aliases that expand past the
    cap, a repeated key (``casadi_wake._util.safe_yaml``)."""
    from .._util.safe_yaml import check_yaml_file

    check_yaml_file(path, "FLORIS input")


def _floris_input(x: str) -> str:
    if x != "defaults" and not Path(x).is_file():
        raise ValueError(not_found("FLORIS input file", x))
    if x != "defaults":
        _bounded_yaml(x)
    return x


def _period_min(v: float) -> float:
    """An update period (minutes) of at least 2 s: the loop's 1-s inflow needs two samples."""
    if not v * 60.0 >= 2.0:
        raise ValueError("an update period must be at least 2 s (0.0333 min)")
    return v


class ClosedLoopConfig(Section):
    hours: Annotated[FiniteFloat, Field(gt=0.0, le=1000.0)] = 9.0
    seeds: Annotated[int, Field(ge=1, le=1000)] = 1
    first_seed: Annotated[int, Field(ge=0)] = 0
    periods_min: Annotated[list[Annotated[FiniteFloat, AfterValidator(_period_min)]],
                           AfterValidator(_non_empty_unique), _AS_LIST] = (12.5, 18.75, 25.0)
    # plants: FLORIS GCH ("floris"), FLORIS cumulative curl ("floris-cc"), the own model
    plant: Annotated[list[Literal[PLANTS]], _ONE_OR_LIST,  # type: ignore[valid-type]
                     AfterValidator(_non_empty_unique), _AS_LIST] = ("floris",)
    # the inflow's and the plant's turbulence intensity (fraction); several give a sweep
    turbulence_intensity: Annotated[list[Annotated[FiniteFloat, Field(gt=0.0, lt=0.5)]],
                                    _ONE_OR_LIST, AfterValidator(_non_empty_unique),
                                    _AS_LIST] = (0.15,)
    # the FLORIS plant's input: "defaults" (FLORIS's GCH model, NREL 5 MW) or a FLORIS YAML
    floris: Annotated[str, AfterValidator(_floris_input)] = "defaults"
    controllers: Annotated[list[Literal[CONTROLLERS]],  # type: ignore[valid-type]
                           AfterValidator(_non_empty_unique), _AS_LIST] = CONTROLLERS
    # the plant's wakes carry upstream yaw changes at the mean speed
    advection_delay: bool = False
    # the cos^Pp yaw loss the controllers' model assumes (default: the plant turbine's own)
    controller_power_exponent: Positive | None = None

    @property
    def seed_list(self) -> tuple[int, ...]:
        return tuple(range(self.first_seed, self.first_seed + self.seeds))


_MODELS = {"GridSpec", "InlineLayout", "CustomStrategy", "YawError"}
_BRANCHES = _MODELS | {"str", "int", "float", "bool", "none"}
_SECTION_BY_NAME: dict[str, type] = {}


class RunConfig(Section):
    """The whole configuration; every section has defaults: ``farm``, ``model``, ``data``,
    ``bins``, ``table``, ``case_study``, ``closed_loop``, ``energy`` and the ``seed`` of every
    draw (the configuration reference of the documentation lists every key)."""

    farm: FarmConfig = FarmConfig()
    model: ModelConfig = ModelConfig()
    data: DataConfig = DataConfig()
    bins: BinsConfig = BinsConfig()
    table: TableConfig = TableConfig()
    case_study: CaseStudyConfig = CaseStudyConfig()
    closed_loop: ClosedLoopConfig = ClosedLoopConfig()
    energy: EnergyConfig = EnergyConfig()
    seed: Annotated[int, Field(ge=0)] = 0
    #: where the values the configuration did not state came from (key -> source), e.g.
    #: ``{"model.power_exponent": "farm.floris farm.yaml (cosine_loss_exponent_yaw)"}``
    _sources: dict = PrivateAttr(default_factory=dict)

    @model_validator(mode="after")
    def _cross(self):
        if self.farm.floris is not None:
            # the free stream as FLORIS computes it: the YAML's shear and rotor grid, unless
            # the model section sets them
            unset = {"shear_exponent", "rotor_points"} - set(self.model.model_fields_set)
            from .files import floris_rotor_averaging, floris_yaw_exponent

            found = floris_rotor_averaging(self.farm.floris)
            # FLORIS's cosine-loss operation model puts the yaw loss on the rotor speed
            found["yaw_loss"] = "rotor-speed"
            unset = unset | ({"yaw_loss"} - set(self.model.model_fields_set))
            if "power_exponent" not in self.model.model_fields_set:
                # the yaw loss of the YAML's turbine, unless the model section sets it
                p = floris_yaw_exponent(self.farm.floris)
                if p is not None:
                    found["power_exponent"] = p
                    unset = unset | {"power_exponent"}
            given = {"kw", "sigma0"} & set(self.data.model_fields_set)
            if self.model.fit is None:
                found["fit"] = "none" if given else "floris"
                unset = unset | {"fit"}
            elif self.model.fit == "floris" and given:
                raise ValueError(f"model.fit = 'floris' fits kw and sigma0 to farm.floris; "
                                 f"leave out data.{' and data.'.join(sorted(given))} (or "
                                 f"set model.fit = 'none' to use them)")
            update = {k: v for k, v in found.items() if k in unset}
            name = Path(self.farm.floris).name
            what = {"shear_exponent": "flow_field.wind_shear",
                    "rotor_points": "solver.turbine_grid_points",
                    "power_exponent": "its turbine's cosine_loss_exponent_yaw",
                    "yaw_loss": "FLORIS's cosine-loss operation model: the loss acts on the "
                                "rotor-effective speed"}
            self._sources.update({f"model.{k}": f"farm.floris {name} ({what[k]})"
                                  for k in update if k in what})
            if update:
                object.__setattr__(self, "model", self.model.model_copy(update=update))
        if self.model.fit == "floris" and self.farm.floris is None:
            raise ValueError("model.fit = 'floris' needs farm.floris (the FLORIS farm to fit "
                             "the model to)")
        if self.farm.floris is not None and self.data.source == "calibration":
            raise ValueError("farm.floris needs data.source = 'prescribed' (with kw, sigma0): "
                             "a calibration needs SCADA of the farm's turbines, named in a "
                             "farm.layout csv")
        if not self.farm.has_curves:
            if self.bins.speeds_ms == "turbine":
                raise ValueError("bins.speeds_ms = 'turbine' needs farm.turbine")
            if self.energy.wind_rose != "none":
                raise ValueError("energy.wind_rose needs farm.turbine (AEP in MWh needs "
                                 "power curves)")
        if self.data.source == "prescribed":
            par = [n for n, _, p, _ in self.table.strategy_specs() if p]
            if par:
                raise ValueError(f"table.strategies {value_text(par)} need parameter scenarios, which "
                                 f"need data.source = 'calibration'")
        return self

    # ----------------------------------------------------------------- derived values
    @property
    def yaw_error(self):
        """The yaw-error setting in force: ``"from_bins"``, a ``YawError`` or None
        (``from_bins`` has no bins to read under prescribed parameters, so it means none)."""
        ye = self.table.yaw_error
        if ye == "none" or (ye == "from_bins" and self.data.source == "prescribed"):
            return None
        return ye

    def replace(self, labels: dict | None = None, **sections) -> "RunConfig":
        """A copy with whole sections or section keys replaced, validated again:
        ``cfg.replace(data={"time_range": [...]})``. ``labels``: how an error names a
        replaced key, ``{"closed_loop.periods_min": "--periods"}`` (the command-line flag
        that gave it), instead of ``config: closed_loop.periods_min``."""
        raw = self.model_dump(exclude_unset=True)   # what was stated (or derived), no more
        for key, val in sections.items():
            if isinstance(val, dict) and isinstance(raw.get(key), dict):
                raw[key] = {**raw[key], **val}
            else:
                raw[key] = val
        return parse(raw, labels=labels)

    def section_dump(self, names=None) -> dict:
        """Plain JSON-able dict of the named sections (all by default)."""
        return self.model_dump(mode="json", include=set(names) if names else None)

    def fingerprint(self, names=None) -> str:
        """sha256 of the named sections' canonical JSON."""
        return hashlib.sha256(json.dumps(self.section_dump(names), sort_keys=True)
                              .encode()).hexdigest()


# --------------------------------------------------------------------------- loading
def _value(v: Any) -> str:
    return value_text(v)


def _format(exc: ValidationError, where: str, labels: dict | None = None) -> str:
    return format_errors(exc, where, RunConfig, _SECTION_BY_NAME, _MODELS, _BRANCHES, labels)


def parse(data: dict, where: str = "config", labels: dict | None = None) -> RunConfig:
    """Validate a plain dict ``data`` (as read from TOML/YAML) into a ``RunConfig``; an
    error begins with ``where`` (the file) and names keys by ``labels`` as in
    ``RunConfig.replace``."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: the top level must be a table of sections, got "
                          f"{type(data).__name__} {_value(data)}")
    try:
        return RunConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(_format(exc, where, labels)) from None


from .files import PATH_KEYS, describe_changes, flat, read_config_file, resolve_paths


def load_config(source) -> RunConfig:
    """The one typed configuration, checked whole before any work (a ``ConfigError``,
    one line naming the file, key path and value, otherwise).

    Parameters
    ----------
    source : str, Path, dict or RunConfig
        A TOML/YAML file path (relative paths in it are relative to its folder), a plain dict
        (relative to the current folder) or a RunConfig (returned as it is).
    """
    if isinstance(source, RunConfig):
        return source
    if isinstance(source, dict):
        return parse(source)
    data = read_config_file(source)
    return parse(resolve_paths(data, Path(source).absolute().parent),
                 where=f"config {Path(source)}")


_SECTION_BY_NAME.update({c.__name__: c for c in (GridSpec, InlineLayout, CustomStrategy,
                                                  YawError)})
