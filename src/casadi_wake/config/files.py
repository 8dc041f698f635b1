"""Reading configuration files: TOML/YAML text into a plain dict (errors name the file),
relative file paths taken relative to the config file, and readable differences between two
configurations (used by ``casadi_wake.config.schema``)."""

from __future__ import annotations

from pathlib import Path

from .errors import value_text
from ..runs.messages import not_found


def _error(msg: str) -> ValueError:
    from .errors import ConfigError

    return ConfigError(msg)


def _value(v) -> str:
    return value_text(v)


def _toml_hint(text: str) -> str:
    import tomllib

    try:
        tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return ""
    return " (the text is TOML: name the file .toml)"


def read_config_file(path) -> dict:
    """The plain dict of a TOML or YAML config file (errors name the file)."""
    path = Path(path)
    try:
        found = path.is_file()
    except OSError as exc:            # e.g. a name longer than the file system allows
        raise _error(f"config file {path}: {(exc.strerror or str(exc)).lower()}") from None
    if not found:
        raise _error(not_found("config file", path))
    from .._util.safe_yaml import YamlInputError, check_yaml, read_text

    try:
        text = read_text(path, "config")        # bounded; a byte-order mark dropped
        if path.suffix in (".yaml", ".yml"):
            check_yaml(text, f"config {path}")   # aliases bounded, duplicate keys refused
    except YamlInputError as exc:
        raise _error(str(exc)) from None
    if path.suffix == ".toml":
        import tomllib

        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise _error(f"config {path}: not valid TOML: {exc}") from None
    elif path.suffix in (".yaml", ".yml"):
        import yaml

        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            first = " ".join(str(exc).split())
            raise _error(f"config {path}: not valid YAML{_toml_hint(text)}: {first}") \
                from None
        if data is not None and not isinstance(data, dict):
            raise _error(f"config {path}: the top level must be a table of sections, got "
                              f"{type(data).__name__} {_value(data)}{_toml_hint(text)}")
    else:
        raise _error(f"config must be .toml, .yaml or .yml, got {path.name}")
    if data is None or data == {}:
        raise _error(f"config {path}: the file is empty; give at least one section "
                          f"(examples in examples/configs/)")
    return data


#: ``(section, key)`` of values that name files, and the values that are not files
PATH_KEYS = {("farm", "layout"): ("la_haute_borne",),
             ("farm", "floris"): (),
             ("farm", "turbine"): ("none", "empirical"),
             ("data", "scada"): (),
             ("energy", "wind_rose"): ("none", "scada"),
             ("closed_loop", "floris"): ("defaults",)}


def resolve_paths(data: dict, base: Path) -> dict:
    """``data`` with relative file paths taken relative to ``base`` (the config file's folder,
    as a user writing ``layout = "turbines.csv"`` beside it means), not the current folder."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in data.items()}
    for (section, key), special in PATH_KEYS.items():
        sec = out.get(section)
        if not isinstance(sec, dict):
            continue
        val = sec.get(key)
        if (isinstance(val, str) and val and val not in special and not val.startswith("floris:")
                and not Path(val).expanduser().is_absolute()):
            sec[key] = str(base / Path(val).expanduser())
    return out


def flat(d: dict, prefix: str = "") -> dict:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}``."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flat(v, key + "."))
        else:
            out[key] = v
    return out


def describe_changes(old: dict, new: dict) -> list[str]:
    """Human-readable differences between two (nested) dicts: ``key: old -> new``."""
    a, b = flat(old), flat(new)
    return [f"{k}: {_value(a.get(k, '(absent)'))} -> {_value(b.get(k, '(absent)'))}"
            for k in sorted(set(a) | set(b)) if a.get(k, "(absent)") != b.get(k, "(absent)")]


def floris_rotor_averaging(path: str) -> dict:
    """``shear_exponent`` (``flow_field.wind_shear``) and ``rotor_points``
    (``solver.turbine_grid_points``) of a FLORIS input YAML, those it states as numbers (read
    with pyyaml: a broken file is reported where FLORIS reads it)."""
    import yaml

    from .._util.safe_yaml import load_yaml

    try:
        d = load_yaml(path, "FLORIS input")
    except (OSError, ValueError, yaml.YAMLError):
        return {}                   # reported where the FLORIS input is read
    if not isinstance(d, dict):
        return {}
    out = {}
    shear = (d.get("flow_field") or {}).get("wind_shear") if isinstance(
        d.get("flow_field"), dict) else None
    points = (d.get("solver") or {}).get("turbine_grid_points") if isinstance(
        d.get("solver"), dict) else None
    if isinstance(shear, (int, float)) and not isinstance(shear, bool) and -1 < shear < 1:
        out["shear_exponent"] = float(shear)
    if isinstance(points, int) and not isinstance(points, bool) and 1 <= points <= 20:
        out["rotor_points"] = int(points)
    return out


def floris_yaw_exponent(path: str) -> float | None:
    """The yaw-loss exponent (``power_thrust_table.cosine_loss_exponent_yaw``) of the first
    turbine of a FLORIS input YAML's ``farm.turbine_type`` (a definition in the file, or a
    name in FLORIS's turbine library), or None when the file does not state one (read with
    pyyaml; a broken file is reported where FLORIS reads it)."""
    import yaml

    from .._util.safe_yaml import load_yaml

    try:
        d = load_yaml(path, "FLORIS input")
    except (OSError, ValueError, yaml.YAMLError):
        return None
    farm = d.get("farm") if isinstance(d, dict) else None
    types = farm.get("turbine_type") if isinstance(farm, dict) else None
    first = types[0] if isinstance(types, list) and types else None
    if isinstance(first, str):
        from ..wake.turbine import floris_library_yaml

        try:
            first = load_yaml(floris_library_yaml(first), "FLORIS turbine")
        except (OSError, ValueError, yaml.YAMLError, FileNotFoundError, ImportError):
            return None
    table = first.get("power_thrust_table") if isinstance(first, dict) else None
    p = table.get("cosine_loss_exponent_yaw") if isinstance(table, dict) else None
    if isinstance(p, (int, float)) and not isinstance(p, bool) and 0 < p < 10:
        return float(p)
    return None
