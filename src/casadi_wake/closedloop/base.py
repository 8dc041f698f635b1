"""What every controller of the loop shares: the farm, the reference turbine held aligned,
the yaw drive's rate limit and bounds, the per-update history. A controller subclasses
``BaseController`` and implements ``BaseController.plan``; the registry that names
them is ``controllers``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..wake.farm import WindFarm
from ..wake.model import LiftingLineModel
from .window import WindowStats

#: The yaw drive's rate limit of every controller (deg/s).
RATE_DEG_S = 0.5


@dataclass
class BaseController:
    """The part of a loop controller every strategy shares (satisfies
    ``LoopController`` with ``plan``).

    Parameters
    ----------
    farm : WindFarm
    model : LiftingLineModel
        The controller's model (its ``power_exponent`` is the yaw loss of the
        aligned-equivalent powers the loop computes for it).
    reference : int
        Index of the reference turbine R (kept aligned by every controller).
    rate_deg_s : float
        Yaw-drive rate limit (deg/s).
    bounds_deg : (min, max)
        Set-point bounds (deg).
    seed : int
        Seed of the controller's own draws.
    history : list
        Per update: the controller's diagnostics (filled while it runs).
    """

    name: ClassVar[str] = "base"
    needs_future: ClassVar[bool] = False

    farm: WindFarm
    model: LiftingLineModel
    reference: int
    rate_deg_s: float = RATE_DEG_S
    bounds_deg: tuple = (-30.0, 30.0)
    seed: int = 0
    history: list = field(default_factory=list)
    _last_gamma: np.ndarray | None = field(default=None, init=False, repr=False)
    _window_means: list = field(default_factory=list, init=False, repr=False)

    def __post_init__(self):
        if self.rate_deg_s <= 0:
            raise ValueError(f"rate_deg_s must be positive, got {self.rate_deg_s!r}")

    @property
    def kind(self) -> str:
        """The registry name (kept for readers of older code: ``name``)."""
        return self.name

    @property
    def power_exponent(self) -> float:
        return float(self.model.power_exponent)

    def _bounds(self):
        b = np.tile(np.asarray(self.bounds_deg, float), (self.farm.n_turbines, 1))
        b[self.reference] = 0.0
        return b

    def plan(self, st: WindowStats, nacelle_deg: np.ndarray, period_s: float, step: int,
             future: dict | None) -> tuple[np.ndarray, np.ndarray, dict]:
        """``(gamma (N,) deg, heading (N,) compass deg, diagnostics)`` for the next period:
        the misalignment set-points and the directions the nacelles are set against."""
        raise NotImplementedError

    def update(self, st: WindowStats, nacelle_deg: np.ndarray, period_s: float,
               step: int, future: dict | None = None) -> np.ndarray:
        """Nacelle targets (compass deg, (N,)) for the next period. ``future`` (bounds only):
        the coming window's ``time_s`` (T,), ``direction_deg_tn``, ``speed_ms_tn`` (T, N)."""
        self._window_means.append(st.mean_direction_deg)
        gamma, heading, info = self.plan(st, nacelle_deg, period_s, step, future)
        self._last_gamma = gamma
        self.history.append(dict(step=step, gamma=gamma.copy(), **info))
        return (heading - gamma) % 360.0

    def setpoints(self) -> np.ndarray:
        """The misalignment set-points (N,) (deg) of the last update (zeros before one)."""
        if self._last_gamma is None:
            return np.zeros(self.farm.n_turbines)
        return self._last_gamma.copy()
