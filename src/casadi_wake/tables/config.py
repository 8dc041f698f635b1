"""Strict configuration of lookup-table and case-study runs (TOML or YAML).

Unknown keys are errors, and impossible bins are rejected, before any work starts. Example::

    [farm]
    layout = "la_haute_borne"          # or a turbine csv, or grid = {rows, cols, spacing_d}
    [model]
    power_exponent = 2.0
    [data]
    source = "calibration"             # or "prescribed" (kw, sigma0 below)
    time_range = ["2014-01-01", "2014-09-01"]
    [bins]
    speeds_ms = [7.0]
    direction_step_deg = 5.0
    [table]
    strategies = ["a0_det", "a0_param", "a5_param"]
"""

from __future__ import annotations

import copy
from pathlib import Path

from .strategies import STRATEGIES, Strategy

DEFAULTS = {
    "farm": {"layout": "la_haute_borne", "grid": None},
    "model": {"ct": 0.75, "power_exponent": 2.0, "superposition": "modified-linear",
              "secondary_steering": True, "footprint": True, "negative_kw": "allow",
              "jit": False},
    "data": {"source": "calibration", "scada": None, "time_range": None, "northing": True,
             "n_scenarios": 9, "kw": 0.05, "sigma0": 0.25},
    "bins": {"speeds_ms": [5.0, 7.0, 9.0], "speed_half_width_ms": 1.0,
             "direction_step_deg": 5.0, "direction_half_width_deg": 2.5,
             "directions_deg": None},
    "table": {"strategies": list(STRATEGIES), "yaw_bounds_deg": [-30.0, 30.0],
              "yaw_error": "from_bins", "yaw_error_nodes": 3,
              "rate_aware_step_limit_deg": None, "rate_aware_strategies": None},
    "case_study": {"name": "case", "train": ["2014-01-01", "2014-09-01"],
                   "test": ["2014-09-01", "2015-01-01"], "sector_deg": None,
                   "max_test_samples": None},
    "seed": 0,
}
_SECTIONS = {k for k, v in DEFAULTS.items() if isinstance(v, dict)}


def load_config(source) -> dict:
    """Read a TOML/YAML file (or take a dict) and merge it over the defaults, strictly."""
    if isinstance(source, dict):
        user = source
    else:
        path = Path(source)
        if not path.exists():
            raise FileNotFoundError(f"config file not found: {path}")
        text = path.read_text()
        if path.suffix == ".toml":
            import tomllib

            user = tomllib.loads(text)
        elif path.suffix in (".yaml", ".yml"):
            import yaml

            user = yaml.safe_load(text) or {}
        else:
            raise ValueError(f"config must be .toml, .yaml or .yml, got {path.name!r}")
    return validate(merge(user))


def merge(user: dict) -> dict:
    cfg = copy.deepcopy(DEFAULTS)
    for key, val in user.items():
        if key not in DEFAULTS:
            raise ValueError(f"unknown config key {key!r}; allowed {sorted(DEFAULTS)}")
        if key in _SECTIONS:
            if not isinstance(val, dict):
                raise ValueError(f"config section [{key}] must be a table, got {val!r}")
            for sub, sv in val.items():
                if sub not in DEFAULTS[key]:
                    raise ValueError(f"unknown config key {key}.{sub!s}; allowed "
                                     f"{sorted(DEFAULTS[key])}")
                cfg[key][sub] = sv
        else:
            cfg[key] = val
    return cfg


def strategy_list(cfg) -> list[Strategy]:
    out = []
    for item in cfg["table"]["strategies"]:
        if isinstance(item, str):
            if item not in STRATEGIES:
                raise ValueError(f"table.strategies: unknown preset {item!r}; presets "
                                 f"{list(STRATEGIES)}")
            out.append(STRATEGIES[item])
        elif isinstance(item, dict):
            allowed = {"name", "half_width_deg", "parameters", "n_direction"}
            extra = set(item) - allowed
            if extra:
                raise ValueError(f"table.strategies: unknown key(s) {sorted(extra)}")
            out.append(Strategy(str(item["name"]), float(item.get("half_width_deg", 0.0)),
                                bool(item.get("parameters", False)),
                                int(item.get("n_direction", 9))))
        else:
            raise ValueError(f"table.strategies entries are preset names or tables, got {item!r}")
    if len({s.name for s in out}) != len(out):
        raise ValueError("table.strategies: duplicate strategy names")
    return out


def validate(cfg: dict) -> dict:
    b = cfg["bins"]
    speeds = [float(x) for x in b["speeds_ms"]]
    if not speeds:
        raise ValueError("bins.speeds_ms must list at least one speed")
    if b["speed_half_width_ms"] <= 0 or min(speeds) - b["speed_half_width_ms"] < 0:
        raise ValueError(f"impossible speed bins: centres {speeds} +- "
                         f"{b['speed_half_width_ms']} m/s must be positive")
    if not 0 < b["direction_step_deg"] <= 180 or b["direction_half_width_deg"] <= 0:
        raise ValueError(f"impossible direction bins: step {b['direction_step_deg']!r}, "
                         f"half-width {b['direction_half_width_deg']!r}")
    if cfg["data"]["source"] not in ("calibration", "prescribed"):
        raise ValueError(f"data.source must be 'calibration' or 'prescribed', got "
                         f"{cfg['data']['source']!r}")
    lo, hi = cfg["table"]["yaw_bounds_deg"]
    if not -89 < lo <= hi < 89:
        raise ValueError(f"table.yaw_bounds_deg must satisfy -89 < min <= max < 89, got "
                         f"{[lo, hi]}")
    ye = cfg["table"]["yaw_error"]
    if not (ye is None or ye == "from_bins" or (isinstance(ye, dict) and set(ye) <= {
            "mean_deg", "sd_deg"})):
        raise ValueError(f"table.yaw_error must be null, 'from_bins' or {{mean_deg, sd_deg}}, "
                         f"got {ye!r}")
    strategies = strategy_list(cfg)
    if cfg["data"]["source"] == "prescribed" and any(s.parameters for s in strategies):
        raise ValueError("strategies with parameter scenarios need data.source = 'calibration'")
    if ye == "from_bins" and cfg["data"]["source"] == "prescribed":
        cfg["table"]["yaw_error"] = None
    return cfg
