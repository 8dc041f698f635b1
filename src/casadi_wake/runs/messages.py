"""Values in the user's words for error messages: numbers as plain numbers, paths as paths,
lists as comma-separated items (no Python reprs such as ``np.float64(...)`` or
``PosixPath(...)``)."""

from __future__ import annotations

import os
from pathlib import Path
from numbers import Number

import numpy as np


def words(value) -> str:
    """``value`` as a user would write it: ``-0.2``, ``a.csv``, ``x_m, y_m``, ``[10, 10]``."""
    if isinstance(value, (str, os.PathLike)):
        return str(value)
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (Number, np.number)):
        return f"{float(value):g}" if isinstance(value, (float, np.floating)) else str(value)
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(words(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {words(v)}" for k, v in value.items()) + "}"
    if value is None:
        return "none"
    return str(value)


def names(items) -> str:
    """A list of names as ``a, b, c``."""
    return ", ".join(str(i) for i in items)


def not_found(what: str, path) -> str:
    """``what not found: path`` and, for a relative path, where it was looked for."""
    p = Path(path)
    return f"{what} not found: {path}" + ("" if p.is_absolute() else
                                          f" (looked at {p.absolute()})")


def natural_key(name: str) -> tuple:
    """Sort key that reads numbers as numbers: ``a2.5_det`` before ``a10_param``."""
    import re

    parts = re.split(r"(\d+(?:\.\d+)?)", str(name))
    return tuple((0, float(p), "") if i % 2 else (1, 0.0, p) for i, p in enumerate(parts))


def strategy_order(names) -> list:
    """Strategy names in natural order (``a0_det, a0_param, a2.5_det, ..., a10_param``)."""
    return sorted(dict.fromkeys(names), key=natural_key)
