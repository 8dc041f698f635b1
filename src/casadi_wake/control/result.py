"""The result type shared by every set-point solver."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd


@dataclass
class SetpointResult:
    """Yaw set-points and how they were found.

    Parameters
    ----------
    yaw_deg : array (N,) or (K, N)
        Set-points (deg, positive counter-clockwise seen from above): (N,) for a single
        decision, (K, N) for a horizon. On failure the documented fallback (the previous
        set-points, else zero yaw).
    expected_power : float
        Expected farm power in units of one free-stream turbine's zero-yaw power at the
        nominal speed (kW for a farm with turbine curves); the horizon's time-weighted mean
        for K > 1.
    scenario_power : array (S,) or (K, S)
        Each scenario's farm power (same units, unweighted).
    success : bool
        Whether the solver reached its tolerance (IPOPT's ``Solve_Succeeded`` or
        ``Solved_To_Acceptable_Level``).
    status : str
        The solver's own word (IPOPT's return status).
    method : str
        ``"ipopt"`` or ``"gradient-ascent"``.
    iterations : int
        Solver iterations.
    n_evals_f, n_evals_grad : int
        Objective and gradient evaluations.
    wall_time_s : float
        Wall time of the solve (s).
    bound_violation_deg : float
        Largest violation of the yaw bounds (deg; soft bounds under a rate limit, or an
        unclipped gradient ascent).
    rate_violation_deg : float
        Largest violation of the yaw-rate limit per step (deg).
    nacelle_deg : array (K, N), optional
        Compass nacelle positions ``phi = alpha - gamma`` (deg).
    step_expected_power : array (K,), optional
        Expected power per step.
    baseline_power, step_baseline_power : float, array (K,), optional
        The same at zero yaw (IPOPT results; ``gain`` compares them).
    info : dict
        Solver details (``tie_break``, the CVaR level, the IPOPT statistics).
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
