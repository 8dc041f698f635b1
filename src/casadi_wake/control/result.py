"""The result type shared by every set-point solver."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd


@dataclass
class SetpointResult:
    """Yaw set-points and how they were found.

    ``yaw_deg``: (N,) for a single decision, (K, N) for a horizon (deg, positive
    counter-clockwise seen from above). ``nacelle_deg`` (K, N): compass nacelle positions
    ``phi = alpha - gamma``. ``expected_power``: expected farm power in units of one free-stream
    turbine's zero-yaw power at the nominal wind speed (the horizon's time-weighted mean for
    K > 1); ``step_expected_power`` (K,); ``baseline_power`` / ``step_baseline_power`` the same
    with zero yaw (IPOPT results; :attr:`gain` compares them); ``scenario_power`` (S,) or (K, S): each scenario's
    farm power (same units, unweighted). ``status`` is the solver's own word; on failure
    ``yaw_deg`` holds the documented fallback (the previous set-points, else zero yaw) and
    ``success`` is False.
    """

    yaw_deg: np.ndarray
    expected_power: float
    scenario_power: np.ndarray
    success: bool
    status: str
    method: str
    iterations: int = 0
    n_evals_f: int = 0
    n_evals_grad: int = 0
    wall_time_s: float = 0.0
    bound_violation_deg: float = 0.0
    rate_violation_deg: float = 0.0
    nacelle_deg: np.ndarray | None = None
    step_expected_power: np.ndarray | None = None
    baseline_power: float | None = None
    step_baseline_power: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    @property
    def gain(self) -> float | None:
        """Relative expected-power gain over zero yaw (if the baseline was evaluated)."""
        if self.baseline_power is None or self.baseline_power == 0:
            return None
        return self.expected_power / self.baseline_power - 1.0

    def to_frame(self, names=None) -> pd.DataFrame:
        """Tidy table: one row per step and turbine."""
        yaw = np.atleast_2d(self.yaw_deg)
        k, n = yaw.shape
        names = list(names) if names is not None else [f"T{i}" for i in range(n)]
        nac = self.nacelle_deg if self.nacelle_deg is not None else np.full((k, n), np.nan)
        return pd.DataFrame({
            "step": np.repeat(np.arange(k), n), "turbine": names * k,
            "yaw_deg": yaw.ravel(), "nacelle_deg": np.asarray(nac).ravel(),
            "method": self.method, "status": self.status, "success": self.success,
            "expected_power": self.expected_power})
