"""Closed-loop wake-steering controllers (paper section 4), updated every ``T`` minutes.

Every controller sees only the statistics of the last window (per-turbine mean directions,
speeds, applied misalignments, 1-min mean powers) and returns the nacelle targets
``phi_i = alpha_T,i - gamma_i`` (compass deg). The reference turbine R stays aligned under
every controller.

The package's controllers:

- ``aligned``: ``gamma = 0`` (nacelle to the window-mean direction of each turbine).
- ``deterministic``: mean conditions, the filter's median parameters.
- ``stochastic_conditions``: the next window's direction and speed distributions (quantile
  nodes of the last window's deviations, widened by the persistence error of its mean, see
  :meth:`Controller.conditions`) with the median parameters. The nacelle is held between
  updates, so each direction node ``delta`` also shifts every misalignment by ``delta``.
- ``stochastic_parameters``: those distributions crossed with the filter's parameter
  scenarios (the paper's full framework; the headline controller).

Parameters (``parameters=``): ``"filter"`` (default) -- a :class:`~casadi_wake.estimation.
tracking.ParameterFilter` over ``kw, sigma0`` and the steering response, carried from window to
window; each window's analysis eats every waked turbine's power over the mean aligned-equivalent
power of the turbines the model sees unwaked, predicted over the same direction nodes the
optimiser plans with. ``"refit"``: the former per-window EnKF fit from the prior on ``P_i /
P_R`` (kept for comparison; it is fed the reference turbine's speed noise). ``"fixed"``:
``kw``/``sigma0`` given.

Peers (:mod:`casadi_wake.closedloop.peers`): ``floris_table`` (a FLORIS user's table with
hysteresis) and ``oracle`` (clairvoyant, in the plant itself).

The steering set-points are solved with IPOPT under the yaw-rate limit over the transition from
the currently applied nacelle positions: a two-step horizon (the first minute, in which the
drive moves at most ``omega * 60 s``, then the rest of the period), time-weighted, with the
window-mean direction held.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..angles import circular_mean_deg as circ_mean
from ..angles import wrap180
from ..estimation.tracking import ParameterFilter, TrackingSettings
from ..farm import WindFarm
from ..model import LiftingLineModel
from .planning import Planning

PACKAGE_CONTROLLERS = ("aligned", "deterministic", "stochastic_conditions",
                       "stochastic_parameters")
"""The package's controllers: zero misalignment, mean conditions, the next window's
condition scenarios, and those crossed with the filter's parameter scenarios."""
PEERS = ("floris_table", "oracle")
"""The peers run in the same loop: a FLORIS user's table and the clairvoyant oracle."""
CONTROLLERS = PACKAGE_CONTROLLERS + PEERS
"""Every controller kind :class:`Controller` accepts."""
PARAMETER_MODES = ("filter", "refit", "fixed")


@dataclass
class WindowStats:
    """What a controller knows about the last window (per turbine unless noted)."""

    direction_deg: np.ndarray          # (N,) circular means
    speed_ms: float                    # farm-mean speed
    direction_dev_deg: np.ndarray      # (T,) farm direction deviations from its mean (1 s)
    speed_samples_ms: np.ndarray       # (T,) farm-mean speed (1 s)
    gamma_mean_deg: np.ndarray         # (N,) applied misalignment
    power_ratio_mean: np.ndarray       # (N,) P_i / P_ref of the window
    power_ratio_std: np.ndarray        # (N,) spread of 1-min averages of P_i / P_ref
    power_mn: np.ndarray | None = None           # (M, N) 1-min mean powers
    aligned_power_mn: np.ndarray | None = None   # (M, N) 1-min means of P / cos^p(gamma)

    @property
    def mean_direction_deg(self) -> float:
        return float(circ_mean(self.direction_deg))


def _minutes(x_tn: np.ndarray) -> np.ndarray:
    t = x_tn.shape[0]
    if t < 60:
        return x_tn.mean(0, keepdims=True)
    m = t // 60
    return x_tn[: m * 60].reshape(m, 60, x_tn.shape[1]).mean(1)


def window_stats(direction_deg_tn, speed_ms_tn, gamma_deg_tn, power_tn, ref: int,
                 power_exponent: float = 0.0) -> WindowStats:
    """The window's statistics from its 1-s series (T, N); ``power_exponent`` is the
    ``cos^p`` yaw loss used for the aligned-equivalent powers."""
    mean_dir = circ_mean(direction_deg_tn, 0)
    farm_dir = circ_mean(direction_deg_tn, 1)
    farm_mean = circ_mean(farm_dir, 0)
    p1 = _minutes(power_tn)
    ratio = p1 / np.maximum(p1[:, [ref]], 1e-9)
    cos_p = np.maximum(np.cos(np.radians(np.clip(gamma_deg_tn, -89.0, 89.0))), 1e-3) ** \
        float(power_exponent)
    return WindowStats(mean_dir, float(speed_ms_tn.mean()), wrap180(farm_dir - farm_mean),
                       speed_ms_tn.mean(1), wrap180(gamma_deg_tn.mean(0)),
                       power_tn.mean(0) / max(power_tn[:, ref].mean(), 1e-9),
                       ratio.std(0, ddof=1) if ratio.shape[0] > 1 else np.zeros(ratio.shape[1]),
                       p1, _minutes(power_tn / cos_p))


@dataclass
class Controller(Planning):
    """One controller strategy with its own model, estimator state and solver caches.

    Parameters
    ----------
    kind : str
        One of :data:`CONTROLLERS`: ``aligned``, ``deterministic``,
        ``stochastic_conditions``, ``stochastic_parameters`` (the package's), or the peers
        ``floris_table`` and ``oracle``.
    farm : WindFarm
    model : LiftingLineModel
        The controller's model (take the plant turbine's yaw-loss exponent).
    reference : int
        Index of the reference turbine R (kept aligned by every controller).
    rate_deg_s : float
        Yaw-drive rate limit (deg/s).
    bounds_deg : (min, max)
        Set-point bounds (deg).
    parameters : str
        Where the wake parameters come from: ``"filter"`` (the ensemble Kalman filter over
        time, :class:`~casadi_wake.estimation.ParameterFilter`), ``"refit"`` (a fresh fit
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
    plant : FlorisPlant or ModelPlant, optional
        ``oracle`` only: the plant it optimises in.
    table : FlorisTable, optional
        ``floris_table`` only: the FLORIS table it reads.
    oracle_stride_s : int
        ``oracle`` only: every this many seconds of the coming window are evaluated.
    risk_alpha : float in (0, 1), optional
        Plan for the CVaR of the farm gain over the worst ``risk_alpha`` of the scenarios
        (None: the expected power).
    seed : int
        Seed of the filter's draws.
    history : list
        Per update: the controller's diagnostics (filled while it runs).
    """

    kind: str
    farm: WindFarm
    model: LiftingLineModel
    reference: int
    rate_deg_s: float = 0.5
    bounds_deg: tuple = (-30.0, 30.0)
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
    plant: object = None
    table: object = None
    oracle_stride_s: int = 30
    risk_alpha: float | None = None     # CVaR level of the farm gain (None: the expected power)
    seed: int = 0
    history: list = field(default_factory=list)
    _last_gamma: np.ndarray | None = None
    _filter: ParameterFilter | None = None
    _window_means: list = field(default_factory=list)

    def __post_init__(self):
        if self.kind not in CONTROLLERS:
            raise ValueError(f"unknown controller {self.kind!r}; choose from "
                             f"{', '.join(CONTROLLERS)}")
        if self.parameters not in PARAMETER_MODES:
            raise ValueError(f"parameters must be one of {', '.join(PARAMETER_MODES)}, got "
                             f"{self.parameters!r}")
        if self.rate_deg_s <= 0:
            raise ValueError(f"rate_deg_s must be positive, got {self.rate_deg_s!r}")
        if self.kind == "oracle" and self.plant is None:
            raise ValueError("the oracle controller needs the plant it optimises in (plant=)")
        if self.kind == "floris_table" and self.table is None:
            raise ValueError("the floris_table controller needs its table (table=)")
        if self.tracking is None:
            self.tracking = TrackingSettings(prior=(self.kw, self.sigma0, 1.0))

    def _bounds(self):
        b = np.tile(np.asarray(self.bounds_deg, float), (self.farm.n_turbines, 1))
        b[self.reference] = 0.0
        return b

    def update(self, st: WindowStats, nacelle_deg: np.ndarray, period_s: float,
               step: int, future: dict | None = None) -> np.ndarray:
        """Nacelle targets (compass deg, (N,)) for the next period. ``future`` (oracle only):
        the coming window's ``time_s`` (T,), ``direction_deg_tn``, ``speed_ms_tn`` (T, N)."""
        n = self.farm.n_turbines
        self._window_means.append(st.mean_direction_deg)
        heading = st.direction_deg
        if self.kind == "aligned":
            gamma = np.zeros(n)
            info = dict(status="aligned", kw=np.nan)
        elif self.kind == "floris_table":
            gamma = self.table.lookup(st.mean_direction_deg, st.speed_ms, self._last_gamma)
            gamma = np.clip(gamma, *self.bounds_deg)
            gamma[self.reference] = 0.0
            info = dict(status="table", kw=np.nan)
        elif self.kind == "oracle":
            if future is None:
                raise ValueError("the oracle needs the coming window (future=)")
            from .peers import oracle_offsets

            gamma = oracle_offsets(self.plant, self.farm, self.reference, future["time_s"],
                                   future["direction_deg_tn"], future["speed_ms_tn"],
                                   self.bounds_deg, self.oracle_stride_s)
            heading = circ_mean(future["direction_deg_tn"], 0)
            info = dict(status="oracle", kw=np.nan)
        else:
            gamma, info = self._solve(st, nacelle_deg, period_s, step)
        self._last_gamma = gamma
        self.history.append(dict(step=step, gamma=gamma.copy(), **info))
        return (heading - gamma) % 360.0
