"""Input checks shared by the public entry points (numpy only).

Every check raises ``ValueError`` naming the argument and the offending value, so that bad input
never turns into a silent NaN deep inside the graph.
"""

from __future__ import annotations

import numpy as np


def _show(value) -> str:
    arr = np.asarray(value)
    if arr.ndim == 0 or arr.size <= 6:
        return repr(arr.tolist())
    return f"array of shape {arr.shape}"


def finite_array(name: str, value, *, ndim: tuple[int, ...] | None = None) -> np.ndarray:
    """``value`` as a float array, checked finite (and of an allowed number of dimensions)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc
    if ndim is not None and arr.ndim not in ndim:
        raise ValueError(f"{name} must have {' or '.join(map(str, ndim))} dimension(s), "
                         f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].ravel()[0]
        raise ValueError(f"{name} must be finite, got {bad:g} in {_show(arr)}")
    return arr


def positive(name: str, arr: np.ndarray) -> np.ndarray:
    if np.any(arr <= 0):
        raise ValueError(f"{name} must be positive, got {arr[arr <= 0].ravel()[0]:g} "
                         f"in {_show(arr)}")
    return arr


def choice(name: str, value: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
    return value


def per_turbine(name: str, value, n_scen: int, n_turb: int) -> np.ndarray:
    """Broadcast a scalar, ``(N,)`` or ``(S, N)`` input to ``(S, N)``."""
    arr = finite_array(name, value, ndim=(0, 1, 2))
    if arr.ndim == 0:
        return np.full((n_scen, n_turb), float(arr))
    if arr.ndim == 1:
        if arr.shape[0] != n_turb:
            raise ValueError(f"{name} has {arr.shape[0]} entries but the farm has {n_turb} "
                             f"turbines: {_show(arr)}")
        return np.broadcast_to(arr, (n_scen, n_turb)).copy()
    if arr.shape != (n_scen, n_turb):
        raise ValueError(f"{name} has shape {arr.shape}, expected ({n_scen}, {n_turb}) "
                         f"(scenarios x turbines)")
    return arr.copy()


def per_scenario(name: str, value, n_scen: int) -> np.ndarray:
    """Broadcast a scalar or ``(S,)`` input to ``(S,)``."""
    arr = finite_array(name, value, ndim=(0, 1))
    if arr.ndim == 0:
        return np.full(n_scen, float(arr))
    if arr.shape[0] != n_scen:
        raise ValueError(f"{name} has {arr.shape[0]} entries, expected {n_scen} "
                         f"(one per scenario)")
    return arr.copy()


def scenario_count(n_turb: int, **inputs) -> int:
    """The scenario count ``S`` implied by the inputs (1 when all are single conditions).

    Scenario axes: direction and speed ``(S,)``; yaw and parameters ``(S, N)``.
    """
    counts = {}
    for name, value in inputs.items():
        arr = np.asarray(value)
        if name in ("wind_direction_deg", "wind_speed_ms"):
            if arr.ndim == 1:
                counts[name] = arr.shape[0]
            elif arr.ndim > 1:
                raise ValueError(f"{name} must be a scalar or shape (S,), got shape {arr.shape}")
        elif arr.ndim == 2:
            counts[name] = arr.shape[0]
        elif arr.ndim > 2:
            raise ValueError(f"{name} must be a scalar, (N,) or (S, N), got shape {arr.shape}")
    sizes = set(counts.values())
    if len(sizes) > 1:
        raise ValueError(f"inconsistent scenario counts: {counts}")
    return sizes.pop() if sizes else 1


def csv_table(path, need, what: str):
    """The csv at ``path`` as a DataFrame with the columns ``need``; a missing file or column
    is a one-line error naming ``what`` and the file."""
    from pathlib import Path

    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} not found: {str(path)!r}")
    df = pd.read_csv(path)
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise ValueError(f"{what} {path.name}: missing column(s) {missing}; has "
                         f"{list(df.columns)}")
    return df
