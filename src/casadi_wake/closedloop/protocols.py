"""The closed loop's two interfaces (do-mpc's separation of simulator and controller): a
**plant** turns the inflow and the applied misalignments into powers, a **controller** turns
the last window's statistics into nacelle targets. ``simulate``
runs any pair of objects that satisfy them: the package's controllers, the peers, the bounds,
or a user's own."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ..wake.farm import WindFarm
from .window import WindowStats


@runtime_checkable
class Plant(Protocol):
    """What the loop drives: ``farm`` (its layout) and ``powers``."""

    farm: WindFarm

    def powers(self, time_s: np.ndarray, direction_deg_tn: np.ndarray,
               speed_ms_tn: np.ndarray, gamma_deg_tn: np.ndarray) -> np.ndarray:
        """Turbine powers (T, N) over the 1-s times ``time_s`` (T,) (s) for wind directions
        ``direction_deg_tn`` (T, N) (compass deg), speeds ``speed_ms_tn`` (T, N) (m/s) and
        applied misalignments ``gamma_deg_tn`` (T, N) (deg)."""


@runtime_checkable
class LoopController(Protocol):
    """What the loop asks of a controller every update period.

    Attributes: ``name`` (its label in the results), ``reference`` (index of the turbine held
    aligned), ``rate_deg_s`` (its yaw drive's rate limit, deg/s), ``power_exponent`` (the
    ``cos^p`` yaw loss of its aligned-equivalent powers), ``needs_future`` (True only for a
    clairvoyant bound, which is handed the coming window) and ``history`` (one dict per
    update)."""

    name: str
    reference: int
    rate_deg_s: float
    power_exponent: float
    needs_future: bool
    history: list

    def update(self, window: WindowStats, nacelle_deg: np.ndarray, period_s: float,
               step: int, future: dict | None = None) -> np.ndarray:
        """Nacelle targets (N,) (compass deg) for the next period, from the last window's
        statistics, the applied nacelle positions ``nacelle_deg`` (N,) (deg), the period (s)
        and the update's index; ``future`` (bounds only): the coming window's ``time_s``,
        ``direction_deg_tn``, ``speed_ms_tn``."""

    def setpoints(self) -> np.ndarray:
        """The misalignment set-points (N,) (deg) of the last update."""
