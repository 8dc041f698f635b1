"""The package's controllers (``deterministic``, ``stochastic_conditions``,
``stochastic_parameters``): the parameter filter's step on the last window, the next window's
condition scenarios, the rate-limited IPOPT solve and the model's predicted gain
(``ModelController`` and its three strategies).

None of this runs for ``aligned``, ``floris_table`` or ``oracle``, whose runs a peer cache
keys by the source of the modules they do run (``peer_cache``):
a change here leaves those cached runs valid.

Parameters (``parameters=``): ``"filter"`` (default) -- a ``ParameterFilter`` over ``kw``, ``sigma0`` and the steering response, carried from
window to window; each window's analysis eats every waked turbine's power over the mean
aligned-equivalent power of the turbines the model sees unwaked, predicted over the same
direction nodes the optimiser plans with. ``"refit"``: the former per-window EnKF fit from the
prior on ``P_i / P_R`` (kept for comparison; it is fed the reference turbine's speed noise).
``"fixed"``: ``kw``/``sigma0`` given.

The steering set-points are solved with IPOPT under the yaw-rate limit over the transition
from the currently applied nacelle positions: a two-step horizon (the first minute, in which
the drive moves at most ``omega * 60 s``, then the rest of the period), time-weighted, with the
window-mean direction held.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from .._util.angles import wrap180
from ..control.setpoints import solve_setpoints
from ..estimation.enkf import EnKFSettings, EstimationError, estimate_parameters
from ..estimation.tracking import ParameterFilter, TrackingSettings
from ..wake.scenarios import ScenarioSet
from .base import BaseController
from .window import WindowStats

PARAMETER_MODES = ("filter", "refit", "fixed")

FREE_UE = 0.995          # a turbine whose rotor speed the model keeps above this is unwaked


def quantile_nodes(samples, n: int) -> np.ndarray:
    """(n,) mid-quantiles ``(k + 1/2) / n`` of ``samples``."""
    return np.quantile(np.asarray(samples, float), (np.arange(n) + 0.5) / n)


@dataclass
class ModelController(BaseController):
    """A controller that plans with the package's model: the filter's parameters, the next
    window's scenarios, the rate-limited IPOPT solve. Its strategies differ in two switches:
    ``stochastic_conditions`` (plan over the next window's direction and speed nodes, else
    mean conditions) and ``parameter_scenarios`` (cross them with the filter's parameter
    scenarios).

    Parameters
    ----------
    parameters : str
        Where the wake parameters come from: ``"filter"`` (the ensemble Kalman filter over
        time, ``ParameterFilter``), ``"refit"`` (a fresh fit
        from the prior every window) or ``"fixed"`` (``kw``, ``sigma0`` below).
    kw, sigma0 : float
        Fixed wake parameters (dimensionless; rotor diameters).
    n_direction_nodes, n_speed_nodes : int
        Direction and speed nodes of the next window's condition scenarios.
    n_param_scenarios : int
        Gauss-Hermite nodes of the filter's ``kw`` (``stochastic_parameters``).
    persistence : bool
        Widen the next window's direction nodes by the persistence error of the window-mean
        direction (the root-mean-square change between successive window means seen so far,
        with a prior of ``persistence_prior_sd`` deg worth ``persistence_prior_n`` windows).
    persistence_prior_sd : float
        That prior (deg).
    persistence_prior_n : int
        Its weight (windows).
    tracking : TrackingSettings, optional
        The filter's prior, drift and noise.
    risk_alpha : float in (0, 1), optional
        Plan for the CVaR of the farm gain over the worst ``risk_alpha`` of the scenarios
        (None: the expected power).
    farm, model, reference, rate_deg_s, bounds_deg, seed, history
        As in ``BaseController``.
    """

    name: ClassVar[str] = "model"
    stochastic_conditions: ClassVar[bool] = False
    parameter_scenarios: ClassVar[bool] = False

    parameters: str = "filter"
    kw: float = 0.06
    sigma0: float = 0.25
    n_direction_nodes: int = 9
    n_speed_nodes: int = 3
    n_param_scenarios: int = 5          # Gauss-Hermite nodes of the filter's kw
    persistence: bool = True
    persistence_prior_sd: float = 2.5
    persistence_prior_n: int = 3
    tracking: TrackingSettings | None = None
    risk_alpha: float | None = None     # CVaR level of the farm gain (None: the expected power)
    _filter: ParameterFilter | None = field(default=None, init=False, repr=False)

    def __post_init__(self):
        super().__post_init__()
        if self.parameters not in PARAMETER_MODES:
            raise ValueError(f"parameters must be one of {', '.join(PARAMETER_MODES)}, got "
                             f"{self.parameters!r}")
        if self.tracking is None:
            self.tracking = TrackingSettings(prior=(self.kw, self.sigma0, 1.0))

    def plan(self, st, nacelle_deg, period_s, step, future):
        gamma, info = self._solve(st, nacelle_deg, period_s, step)
        return gamma, st.direction_deg, info

    # ------------------------------------------------------------------ estimation
    def _filter_nodes(self, st: WindowStats):
        """Direction nodes of the last window and the realised misalignments at them."""
        d = quantile_nodes(st.direction_dev_deg, self.n_direction_nodes)
        wd = st.mean_direction_deg + d
        yaw = np.clip(st.gamma_mean_deg[None, :] + d[:, None], -89.0, 89.0)
        return wd, yaw

    def observe(self, st: WindowStats) -> dict:
        """One filter step (time update, then the analysis of this window); returns its
        diagnostics (free-stream turbines, observations, innovations)."""
        if self._filter is None:
            self._filter = ParameterFilter(self.tracking, seed=self.seed)
        else:
            self._filter.forecast()
        if st.power_mn is None:
            return dict(n_observations=0)
        wd_k, yaw_kn = self._filter_nodes(st)
        kw, sig, gain = self._filter.mean()
        ue = self.model.evaluate(self.farm, wd_k, st.speed_ms, yaw_kn, kw, sig)["ue"]
        free = ue.min(0) >= FREE_UE
        obs = np.flatnonzero(~free)
        if not free.any() or obs.size == 0:
            return dict(n_observations=0, free=np.flatnonzero(free))
        ref_m = st.aligned_power_mn[:, free].mean(1)
        y = st.power_mn[:, obs].sum(0) / max(ref_m.sum(), 1e-9)
        r_m = st.power_mn[:, obs] / np.maximum(ref_m[:, None], 1e-9)
        m = r_m.shape[0]
        # 1-min averages of a 60-90 s correlated inflow: twice the independent-sample variance
        var = (2.0 * r_m.var(0, ddof=1) / m) if m > 1 else np.full(obs.size, 0.05 ** 2)
        cos_p = np.cos(np.radians(yaw_kn[:, free])) ** self.model.power_exponent
        k = wd_k.size

        def predict(members_m3):
            mm = members_m3.shape[0]
            p = self.model.turbine_powers(
                self.farm, np.tile(wd_k, mm), st.speed_ms, np.tile(yaw_kn, (mm, 1)),
                np.repeat(np.repeat(members_m3[:, :1], k, 0), self.farm.n_turbines, 1),
                np.repeat(np.repeat(members_m3[:, 1:2], k, 0), self.farm.n_turbines, 1),
                deflection_gain=np.repeat(members_m3[:, 2], k)).reshape(mm, k, -1)
            ref = (p[:, :, free] / cos_p[None]).mean(2).mean(1)
            return p[:, :, obs].mean(1) / np.maximum(ref[:, None], 1e-12)

        diag = self._filter.analyse(y, var, predict)
        return dict(diag, free=np.flatnonzero(free), observed_turbines=obs, observed=y)

    def _parameters(self, st: WindowStats, step: int):
        """``(kw, sigma0, parameter scenarios or None, deflection gain, diagnostics)``."""
        n = self.farm.n_turbines
        if self.parameters == "fixed":
            return (np.full(n, self.kw), np.full(n, self.sigma0), None,
                    self.model.deflection_gain, {})
        if self.parameters == "filter":
            diag = self.observe(st)
            kw, sig, gain = self._filter.mean()
            scen = None
            if self.parameter_scenarios:
                scen, gain = self._filter.scenarios(self.n_param_scenarios)
            return np.full(n, kw), np.full(n, sig), scen, gain, diag
        k = self.n_param_scenarios if self.parameter_scenarios else 1
        std = np.where(np.arange(n) == self.reference, 0.0, st.power_ratio_std)
        try:
            est = estimate_parameters(self.model, self.farm, st.mean_direction_deg,
                                      st.speed_ms, st.gamma_mean_deg,
                                      np.minimum(st.power_ratio_mean, 1.5), std, n_scenarios=k,
                                      seed=self.seed + step,
                                      settings=EnKFSettings(prior_kw=self.kw,
                                                            prior_sigma0=self.sigma0))
        except EstimationError:
            return (np.full(n, self.kw), np.full(n, self.sigma0), None,
                    self.model.deflection_gain, {})
        scen = est.scenario_set() if k > 1 else None
        return est.kw_mean, est.sigma0_mean, scen, self.model.deflection_gain, {}

    # ------------------------------------------------------------------ conditions
    def persistence_sd_deg(self) -> float:
        """Root-mean-square change of the window-mean direction between successive windows
        (deg), shrunk towards the prior."""
        d = wrap180(np.diff(np.asarray(self._window_means, float)))
        n0, s0 = self.persistence_prior_n, self.persistence_prior_sd
        return float(np.sqrt((n0 * s0 ** 2 + np.sum(d ** 2)) / (n0 + d.size)))

    def conditions(self, st: WindowStats) -> ScenarioSet | None:
        """The next window's direction and speed scenarios (None for mean conditions)."""
        if not self.stochastic_conditions:
            return None
        dev = np.asarray(st.direction_dev_deg, float)
        if self.persistence:
            # the next mean is the last one plus a persistence error ~ N(0, s^2): the
            # deviations convolved with 3 Gauss-Hermite shifts (masses 1/6, 2/3, 1/6)
            s = self.persistence_sd_deg()
            dev = np.concatenate([dev - np.sqrt(3.0) * s] + [dev] * 4
                                 + [dev + np.sqrt(3.0) * s])
        dirs = quantile_nodes(dev, self.n_direction_nodes)
        speeds = quantile_nodes(st.speed_samples_ms, self.n_speed_nodes)
        # the yaw drive holds the nacelle between updates, so a direction deviation delta is
        # also a misalignment change: gamma -> gamma + delta for every turbine
        return ScenarioSet.held_nacelle(dirs) * ScenarioSet.from_samples(wind_speed_ms=speeds)

    # ------------------------------------------------------------------ update
    def predicted_gain(self, sets: ScenarioSet, alpha: float, speed: float, kw, sig, gain,
                       gamma) -> float:
        """The model's expected relative gain of ``gamma`` over aligned for the non-reference
        turbines, over the scenarios it planned with (fraction)."""
        n = self.farm.n_turbines
        r = sets.resolve(n, alpha, speed, kw, sig)
        others = np.arange(n) != self.reference
        out = []
        for g in (gamma, np.zeros(n)):
            yaw = np.clip(g[None, :] + r["yaw_error_deg"], -89.0, 89.0)
            p = self.model.turbine_powers(self.farm, r["wind_direction_deg"], r["wind_speed_ms"],
                                          yaw, r["kw"], r["sigma0"], deflection_gain=gain)
            out.append(float(np.dot(r["weights"] * r["speed_weight"], p[:, others].sum(1))))
        return out[0] / out[1] - 1.0 if out[1] > 0 else float("nan")

    def _solve(self, st, nacelle_deg, period_s, step):
        n = self.farm.n_turbines
        kw, sig, pscen, gain, diag = self._parameters(st, step)
        cond = self.conditions(st)
        scen = cond if pscen is None else (cond * pscen if cond is not None else pscen)
        sets = scen or ScenarioSet.deterministic()
        alpha = st.mean_direction_deg
        t1 = min(60.0, 0.5 * period_s)
        model = self.model.with_options(deflection_gain=float(gain))
        res = solve_setpoints(model, self.farm, [alpha, alpha], st.speed_ms, kw, sig,
                              scenarios=[sets, sets], yaw_bounds_deg=self._bounds(),
                              dt_s=[t1, period_s - t1], rate_limit_deg_s=self.rate_deg_s,
                              nacelle_deg=nacelle_deg, yaw_prev_deg=self._last_gamma,
                              risk_alpha=self.risk_alpha)
        gamma = np.where(np.arange(n) == self.reference, 0.0, res.yaw_deg[-1])
        info = dict(status=res.status, kw=float(np.mean(kw)), sigma0=float(np.mean(sig)),
                    deflection_gain=float(gain), expected_power=res.expected_power,
                    n_scenarios=sets.n,
                    predicted_gain=self.predicted_gain(sets, alpha, st.speed_ms, kw, sig, gain,
                                                       gamma),
                    n_observations=int(diag.get("n_observations", 0)))
        if self._filter is not None:
            info["kw_sd_log"], info["sigma0_sd_log"], info["gain_sd_log"] = \
                map(float, self._filter.sd_log())
        return gamma, info


@dataclass
class Deterministic(ModelController):
    """Mean conditions, the filter's median parameters."""

    name: ClassVar[str] = "deterministic"


@dataclass
class StochasticConditions(ModelController):
    """The next window's direction and speed distributions (quantile nodes of the last
    window's deviations, widened by the persistence error of its mean, see
    ``ModelController.conditions``) with the median parameters. The nacelle is held
    between updates, so each direction node ``delta`` also shifts every misalignment by
    ``delta``."""

    name: ClassVar[str] = "stochastic_conditions"
    stochastic_conditions: ClassVar[bool] = True


@dataclass
class StochasticParameters(ModelController):
    """Those distributions crossed with the filter's parameter scenarios (the paper's full
    framework; the headline controller)."""

    name: ClassVar[str] = "stochastic_parameters"
    stochastic_conditions: ClassVar[bool] = True
    parameter_scenarios: ClassVar[bool] = True
