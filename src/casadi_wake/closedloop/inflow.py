"""Turbulent, time-varying inflow for closed-loop studies (numpy only).

Per turbine, 1-s series of wind direction and speed:

    alpha_i(t) = alpha_0 + drift(t) + a_i(t)         u_i(t) = U (1 + TI * b_i(t))

``drift`` is a slow Ornstein-Uhlenbeck wander of the mean direction (time scale
``drift_time_s``, default 2 h, sd ``drift_sd_deg``); ``a_i`` and ``b_i`` are unit-variance OU
processes with integral time scales ``direction_time_s`` (90 s) and ``speed_time_s`` (60 s),
scaled by ``direction_sd_deg`` and ``TI`` (15 %, the convective case). Spatial coherence: the
innovations of different turbines are correlated as ``exp(-d_ij / coherence_length_m)``, so
nearby turbines see similar fluctuations and distant ones nearly independent ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._util.angles import circular_mean_deg


@dataclass(frozen=True)
class InflowSpec:
    duration_s: int = 9 * 3600
    mean_direction_deg: float = 270.0
    mean_speed_ms: float = 8.0
    turbulence_intensity: float = 0.15
    direction_sd_deg: float = 6.0
    direction_time_s: float = 90.0
    speed_time_s: float = 60.0
    drift_sd_deg: float = 6.0
    drift_time_s: float = 7200.0
    coherence_length_m: float = 800.0

    def __post_init__(self):
        if self.duration_s < 2:
            raise ValueError(f"duration_s must be >= 2, got {self.duration_s!r}")
        for name in ("mean_speed_ms", "direction_time_s", "speed_time_s", "drift_time_s",
                     "coherence_length_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        for name in ("turbulence_intensity", "direction_sd_deg", "drift_sd_deg"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")


@dataclass
class Inflow:
    """``direction_deg_tn``, ``speed_ms_tn`` (T, N) per second and turbine; ``time_s`` (T,)."""

    time_s: np.ndarray
    direction_deg_tn: np.ndarray
    speed_ms_tn: np.ndarray
    spec: InflowSpec
    seed: int

    @property
    def farm_direction_deg(self) -> np.ndarray:
        return circular_mean_deg(self.direction_deg_tn, axis=1)

    @property
    def farm_speed_ms(self) -> np.ndarray:
        return self.speed_ms_tn.mean(1)


def _ou(rng, n_steps, tau, chol):
    """Unit-variance OU processes (n_steps, n) with correlated innovations."""
    phi = np.exp(-1.0 / tau)
    k = chol.shape[0]
    innov = rng.standard_normal((n_steps, k)) @ chol.T * np.sqrt(1 - phi**2)
    x = np.empty((n_steps, k))
    x[0] = rng.standard_normal(k) @ chol.T
    # first-order recursion, vectorised over turbines
    for t in range(1, n_steps):
        x[t] = phi * x[t - 1] + innov[t]
    return x


def generate_inflow(farm, spec: InflowSpec | None = None, seed: int = 0) -> Inflow:
    """Seeded 1-s inflow for ``farm`` (see the module docstring).

    Parameters
    ----------
    farm : WindFarm
    spec : InflowSpec, optional
        Duration, mean direction and speed, turbulence intensity, time scales, drift and
        coherence length (default ``InflowSpec``).
    seed : int
        Seed of every draw.

    Returns
    -------
    Inflow
        ``time_s`` (T,), ``direction_deg_tn`` and ``speed_ms_tn`` (T, N).
    """
    spec = spec or InflowSpec()
    rng = np.random.default_rng(seed)
    n, t = farm.n_turbines, int(spec.duration_s)
    d = np.hypot(farm.x_m[:, None] - farm.x_m[None, :], farm.y_m[:, None] - farm.y_m[None, :])
    chol = np.linalg.cholesky(np.exp(-d / spec.coherence_length_m) + 1e-12 * np.eye(n))
    a = _ou(rng, t, spec.direction_time_s, chol)
    b = _ou(rng, t, spec.speed_time_s, chol)
    drift = _ou(rng, t, spec.drift_time_s, np.ones((1, 1)))[:, 0]
    wd = (spec.mean_direction_deg + spec.drift_sd_deg * drift[:, None]
          + spec.direction_sd_deg * a) % 360.0
    ws = np.maximum(spec.mean_speed_ms * (1.0 + spec.turbulence_intensity * b), 0.5)
    return Inflow(np.arange(t, dtype=float), wd, ws, spec, seed)


def steady_inflow(farm, duration_s: int, direction_deg: float, speed_ms: float) -> Inflow:
    """A constant inflow (for convergence tests).

    Parameters
    ----------
    farm : WindFarm
    duration_s : int
        Length (s).
    direction_deg : float
        Direction (deg).
    speed_ms : float
        Speed (m/s).
    """
    n = farm.n_turbines
    spec = InflowSpec(duration_s=duration_s, mean_direction_deg=direction_deg,
                      mean_speed_ms=speed_ms, turbulence_intensity=0.0, direction_sd_deg=0.0,
                      drift_sd_deg=0.0)
    return Inflow(np.arange(duration_s, dtype=float), np.full((duration_s, n), direction_deg),
                  np.full((duration_s, n), speed_ms), spec, -1)
