"""Closed-loop wake-steering controllers (paper section 4), updated every ``T`` minutes.

Every controller sees only the statistics of the last window: per-turbine mean directions,
speeds, applied misalignments and powers (1-min averages within the window give the power
spread). Each returns the nacelle targets ``phi_i = alpha_T,i - gamma_i`` (compass deg).

- ``aligned``: ``gamma = 0`` (nacelle to the window-mean direction of each turbine).
- ``deterministic``: mean conditions, parameters from the EnKF on the window's mean power.
- ``stochastic_conditions``: direction and speed distributions of the window (quantile nodes)
  with the deterministic parameters. The actuation is the simulated drive's: the nacelle is
  held between updates, so each direction node ``delta`` also shifts every misalignment by
  ``delta``.
- ``stochastic_parameters``: those distributions crossed with the EnKF parameter scenarios of the
  window's power statistics (the paper's full framework).

The steering set-points are solved with IPOPT under the yaw-rate limit over the transition from
the currently applied nacelle positions: a two-step horizon (the first minute, in which the
drive moves at most ``omega * 60 s``, then the rest of the period), time-weighted, with the
window-mean direction held. The reference turbine stays aligned.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..angles import circular_mean_deg as circ_mean
from ..angles import wrap180
from ..control.setpoints import solve_setpoints
from ..estimation.enkf import EnKFSettings, EstimationError, estimate_parameters
from ..farm import WindFarm
from ..model import LiftingLineModel
from ..scenarios import ScenarioSet

CONTROLLERS = ("aligned", "deterministic", "stochastic_conditions", "stochastic_parameters")


@dataclass
class WindowStats:
    """What a controller knows about the last window (per turbine unless noted)."""

    direction_deg: np.ndarray          # (N,) circular means
    speed_ms: float                    # farm-mean speed
    direction_dev_deg: np.ndarray      # (T,) farm direction deviations from its mean (1 s)
    speed_samples_ms: np.ndarray       # (T,) farm-mean speed (1 s)
    gamma_mean_deg: np.ndarray         # (N,) applied misalignment
    power_ratio_mean: np.ndarray       # (N,) P_i / P_ref of the window
    power_ratio_std: np.ndarray        # (N,) spread of 1-min averages


def window_stats(direction_deg_tn, speed_ms_tn, gamma_deg_tn, power_tn, ref: int) -> WindowStats:
    mean_dir = circ_mean(direction_deg_tn, 0)
    farm_dir = circ_mean(direction_deg_tn, 1)
    farm_mean = circ_mean(farm_dir, 0)
    t = power_tn.shape[0]
    m = max(t // 60, 1)
    p1 = power_tn[: m * 60].reshape(m, -1, power_tn.shape[1]).mean(1) if t >= 60 else power_tn
    ratio = p1 / np.maximum(p1[:, [ref]], 1e-9)
    return WindowStats(mean_dir, float(speed_ms_tn.mean()), wrap180(farm_dir - farm_mean),
                       speed_ms_tn.mean(1), wrap180(gamma_deg_tn.mean(0)),
                       power_tn.mean(0) / max(power_tn[:, ref].mean(), 1e-9),
                       ratio.std(0, ddof=1) if ratio.shape[0] > 1 else np.zeros(ratio.shape[1]))


@dataclass
class Controller:
    """One controller strategy with its own model and solver caches.

    ``parameters``: ``"estimate"`` (EnKF on each window) or ``"fixed"`` (``kw``/``sigma0``
    given, e.g. the true values of a perfect-model plant)."""

    kind: str
    farm: WindFarm
    model: LiftingLineModel
    reference: int
    rate_deg_s: float = 0.5
    bounds_deg: tuple = (-30.0, 30.0)
    parameters: str = "estimate"
    kw: float = 0.06
    sigma0: float = 0.25
    n_direction_nodes: int = 9
    n_speed_nodes: int = 3
    n_param_scenarios: int = 9
    seed: int = 0
    history: list = field(default_factory=list)
    _last_gamma: np.ndarray | None = None

    def __post_init__(self):
        if self.kind not in CONTROLLERS:
            raise ValueError(f"unknown controller {self.kind!r}; choose from {CONTROLLERS}")
        if self.parameters not in ("estimate", "fixed"):
            raise ValueError(f"parameters must be 'estimate' or 'fixed', got {self.parameters!r}")
        if self.rate_deg_s <= 0:
            raise ValueError(f"rate_deg_s must be positive, got {self.rate_deg_s!r}")

    def _bounds(self):
        b = np.tile(np.asarray(self.bounds_deg, float), (self.farm.n_turbines, 1))
        b[self.reference] = 0.0
        return b

    def _parameters(self, st: WindowStats, step: int):
        n = self.farm.n_turbines
        if self.parameters == "fixed":
            return np.full(n, self.kw), np.full(n, self.sigma0), None
        k = self.n_param_scenarios if self.kind == "stochastic_parameters" else 1
        std = np.where(np.arange(n) == self.reference, 0.0, st.power_ratio_std)
        try:
            est = estimate_parameters(self.model, self.farm, float(circ_mean(st.direction_deg)),
                                      st.speed_ms, st.gamma_mean_deg,
                                      np.minimum(st.power_ratio_mean, 1.5), std, n_scenarios=k,
                                      seed=self.seed + step,
                                      settings=EnKFSettings(prior_kw=self.kw,
                                                            prior_sigma0=self.sigma0))
        except EstimationError:
            return np.full(n, self.kw), np.full(n, self.sigma0), None
        scen = est.scenario_set() if k > 1 else None
        return est.kw_mean, est.sigma0_mean, scen

    def _conditions(self, st: WindowStats) -> ScenarioSet | None:
        if self.kind not in ("stochastic_conditions", "stochastic_parameters"):
            return None
        q = (np.arange(self.n_direction_nodes) + 0.5) / self.n_direction_nodes
        dirs = np.quantile(st.direction_dev_deg, q)
        sq = (np.arange(self.n_speed_nodes) + 0.5) / self.n_speed_nodes
        speeds = np.quantile(st.speed_samples_ms, sq)
        # the yaw drive holds the nacelle between updates, so a direction deviation delta is
        # also a misalignment change: gamma -> gamma + delta for every turbine (the actuation
        # the simulated drive applies; see closedloop.simulate)
        return (ScenarioSet.from_samples(direction_offset_deg=dirs, yaw_error_deg=dirs[:, None])
                * ScenarioSet.from_samples(wind_speed_ms=speeds))

    def update(self, st: WindowStats, nacelle_deg: np.ndarray, period_s: float,
               step: int) -> np.ndarray:
        """Nacelle targets (compass deg, (N,)) for the next period."""
        n = self.farm.n_turbines
        if self.kind == "aligned":
            gamma = np.zeros(n)
            info = dict(status="aligned", kw=np.nan)
        else:
            kw, sig, pscen = self._parameters(st, step)
            cond = self._conditions(st)
            scen = cond if pscen is None else (cond * pscen if cond is not None else pscen)
            sets = scen or ScenarioSet.deterministic()
            alpha = float(circ_mean(st.direction_deg))
            t1 = min(60.0, 0.5 * period_s)
            res = solve_setpoints(self.model, self.farm, [alpha, alpha], st.speed_ms, kw, sig,
                                  scenarios=[sets, sets], yaw_bounds_deg=self._bounds(),
                                  dt_s=[t1, period_s - t1], rate_limit_deg_s=self.rate_deg_s,
                                  nacelle_deg=nacelle_deg, yaw_prev_deg=self._last_gamma)
            gamma = np.where(np.arange(n) == self.reference, 0.0, res.yaw_deg[-1])
            info = dict(status=res.status, kw=float(np.mean(kw)), sigma0=float(np.mean(sig)),
                        expected_power=res.expected_power, n_scenarios=sets.n)
        self._last_gamma = gamma
        self.history.append(dict(step=step, gamma=gamma.copy(), **info))
        return (st.direction_deg - gamma) % 360.0
