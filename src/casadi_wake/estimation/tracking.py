"""Online estimation of the wake parameters as a filter over time (numpy only).

The closed loop's estimator: the parameters ``theta = (kw, sigma0, deflection_gain)`` shared by
the farm's wakes are a *state* carried from one control window to the next, not a fresh fit
from the prior. Per window:

1. **time update** -- every member takes a random-walk step in ``log theta`` (slow drift of
   the atmosphere and of the model's error: standard deviations ``drift_sd`` per window);
2. **analysis** -- a stochastic ensemble Kalman update with the window's observations
   ``y`` (K,), their noise variances ``r`` (K,) and the members' predictions ``h(theta_m)``
   (M, K):

       X_a = X + (y + eps_m - h(X)) K^T,  K = C_xh (C_hh + diag(r))^-1,  eps_m ~ N(0, diag(r))

   in ``log theta`` (so every member stays positive).

The observations the closed loop feeds it cancel the inflow's common speed noise: each
waked turbine's window-mean power over the window-mean power of the turbines the model sees
unwaked (several free-stream turbines, not one reference), with the variance of that
window-mean ratio (from 1-min averages) plus a model-error floor. The forward model ``h`` is
evaluated over the *same* direction distribution the optimiser plans with (no double
smearing), see ``casadi_wake.closedloop.controllers``.

A parameter the window's observations cannot see (e.g. the steering response in a window
without yaw) keeps its forecast: its prediction does not vary over the ensemble, so its gain
is zero.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..wake.scenarios import ScenarioSet

STATE = ("kw", "sigma0", "deflection_gain")


@dataclass(frozen=True)
class TrackingSettings:
    """Prior, drift and noise of ``ParameterFilter``.

    Parameters
    ----------
    n_members : int
        Ensemble members (>= 4).
    prior : (3,)
        Median ``kw`` (dimensionless), ``sigma0`` (rotor diameters) and
        ``deflection_gain``.
    prior_sd : (3,)
        Their standard deviations in log space.
    drift_sd : (3,)
        The random-walk step per window in log space.
    model_error_sd : float
        Power-ratio error of the model added to every observation's noise.
    estimate : tuple of str
        The parameters tracked; the others are held at the prior.
    bounds : ((lo, hi), (lo, hi), (lo, hi))
        Bounds of ``kw``, ``sigma0`` and ``deflection_gain``; members are clipped to them.

    Notes
    -----
    The default tracks ``kw`` and the steering response and holds ``sigma0`` at its prior:
    from the aligned powers of one layout, ``kw`` and ``sigma0`` trade off along a ridge (a
    wider initial wake and a slower growth give the same powers), and a filter over both
    wanders along it (on a perfect-model test, a drifting true ``kw`` 0.04 -> 0.09 was fitted
    as ``kw`` ~0.04 with ``sigma0`` 0.23 -> 0.31); with ``sigma0`` held the state is
    identified, and the steering response absorbs what the wake's width would have changed
    in the steering gain."""

    n_members: int = 48
    prior: tuple = (0.06, 0.25, 1.0)
    prior_sd: tuple = (0.5, 0.2, 0.3)
    drift_sd: tuple = (0.05, 0.03, 0.03)
    model_error_sd: float = 0.02
    estimate: tuple = ("kw", "deflection_gain")
    bounds: tuple = ((0.005, 0.4), (0.08, 0.8), (0.0, 2.0))

    def __post_init__(self):
        if not isinstance(self.n_members, (int, np.integer)) or self.n_members < 4:
            raise ValueError(f"n_members must be an integer >= 4, got {self.n_members!r}")
        for name in ("prior", "prior_sd", "drift_sd"):
            val = np.asarray(getattr(self, name), float)
            if val.shape != (3,) or not np.all(np.isfinite(val)) or np.any(val < 0):
                raise ValueError(f"{name} must be 3 finite values >= 0 (kw, sigma0, "
                                 f"deflection_gain), got {getattr(self, name)!r}")
        if np.any(np.asarray(self.prior, float) <= 0):
            raise ValueError(f"prior must be positive, got {self.prior!r}")
        bad = [e for e in self.estimate if e not in STATE]
        if bad or not self.estimate:
            raise ValueError(f"estimate must name some of {', '.join(STATE)}, got "
                             f"{self.estimate!r}")
        if not self.model_error_sd >= 0:
            raise ValueError(f"model_error_sd must be >= 0, got {self.model_error_sd!r}")

    @property
    def active(self) -> np.ndarray:
        """(3,) 1 for an estimated parameter, 0 for one held at the prior."""
        return np.array([float(name in self.estimate) for name in STATE])


@dataclass
class ParameterFilter:
    """An ensemble of ``(kw, sigma0, deflection_gain)`` carried over time: a random-walk
    forecast between windows and an ensemble Kalman analysis of each window's power ratios.

    Parameters
    ----------
    settings : TrackingSettings
    seed : int
        Seed of every draw: the same seed and inputs give the same trajectory.
    log_md : array (M, 3), optional
        The members in log space (default: drawn from the prior).
    n_updates : int
        Analyses done so far.
    """

    settings: TrackingSettings = field(default_factory=TrackingSettings)
    seed: int = 0
    log_md: np.ndarray | None = None
    n_updates: int = 0

    def __post_init__(self):
        self._rng = np.random.default_rng(self.seed)
        if self.log_md is None:
            s = self.settings
            sd = np.asarray(s.prior_sd, float) * s.active
            self.log_md = (np.log(np.asarray(s.prior, float))[None, :]
                           + self._rng.standard_normal((s.n_members, 3)) * sd[None, :])
            self._clip()

    # ---------------------------------------------------------------- state
    @property
    def members(self) -> np.ndarray:
        """(M, 3) members ``kw, sigma0, deflection_gain``."""
        return np.exp(self.log_md)

    def mean(self) -> np.ndarray:
        """(3,) ensemble medians (the mean in log space) of ``kw, sigma0, deflection_gain``."""
        return np.exp(self.log_md.mean(0))

    def sd_log(self) -> np.ndarray:
        """(3,) ensemble standard deviations in log space."""
        return self.log_md.std(0, ddof=1)

    def _clip(self):
        lo = np.log(np.maximum([b[0] for b in self.settings.bounds], 1e-6))
        hi = np.log([b[1] for b in self.settings.bounds])
        self.log_md = np.clip(self.log_md, lo, hi)

    # ---------------------------------------------------------------- steps
    def forecast(self) -> None:
        """Time update: a random-walk step of every member (log space)."""
        sd = np.asarray(self.settings.drift_sd, float) * self.settings.active
        self.log_md = self.log_md + self._rng.standard_normal(self.log_md.shape) * sd
        self._clip()

    def analyse(self, observed_k, variance_k, predict) -> dict:
        """Analysis with observations ``observed_k`` (K,), their noise variances
        ``variance_k`` (K,) (the model-error floor is added here) and ``predict(members_m3)``
        returning the members' predictions (M, K). Returns the innovation diagnostics."""
        y = np.asarray(observed_k, float)
        r = np.asarray(variance_k, float) + self.settings.model_error_sd ** 2
        if y.ndim != 1 or r.shape != y.shape:
            raise ValueError(f"observed_k and variance_k must be (K,) arrays of one length, got "
                             f"{y.shape} and {r.shape}")
        keep = np.isfinite(y) & np.isfinite(r) & (r > 0)
        h = np.asarray(predict(self.members), float)
        if h.shape != (self.log_md.shape[0], y.size):
            raise ValueError(f"predict must return (members, observations) = "
                             f"{(self.log_md.shape[0], y.size)}, got {h.shape}")
        keep &= np.all(np.isfinite(h), 0)
        before = h.mean(0)
        if keep.any():
            y, r, hk = y[keep], r[keep], h[:, keep]
            m = self.log_md.shape[0]
            xa = self.log_md - self.log_md.mean(0)
            ha = hk - hk.mean(0)
            c_xh = xa.T @ ha / (m - 1)
            c_hh = ha.T @ ha / (m - 1) + np.diag(r)
            gain = np.linalg.solve(c_hh, c_xh.T).T * self.settings.active[:, None]  # (3, K)
            eps = self._rng.standard_normal((m, y.size)) * np.sqrt(r)
            self.log_md = self.log_md + (y[None, :] + eps - hk) @ gain.T
            self._clip()
        self.n_updates += 1
        return dict(innovation=np.where(keep, np.asarray(observed_k, float) - before, np.nan),
                    predicted=before, n_observations=int(keep.sum()))

    # ---------------------------------------------------------------- scenarios
    def scenarios(self, n_nodes: int = 5) -> tuple[ScenarioSet, float]:
        """Parameter scenarios for the optimiser and the steering response they plan with.

        The ensemble's ``log kw`` and ``log sigma0`` on a Gauss-Hermite rule of ``n_nodes``
        along each estimated one's principal axis (``n_nodes`` scenarios for one estimated
        parameter, ``n_nodes**2`` for both), with their masses; the deflection gain is the
        ensemble median (one value: the model option of the solve)."""
        act = self.settings.active[:2] > 0
        x = self.log_md[:, :2]
        mu = x.mean(0)
        z, w = np.polynomial.hermite_e.hermegauss(int(n_nodes))
        w = w / w.sum()
        if act.sum() == 0:
            pts, ww = mu[None, :], np.ones(1)
        elif act.sum() == 1:
            i = int(np.flatnonzero(act)[0])
            pts = np.repeat(mu[None, :], z.size, 0)
            pts[:, i] = mu[i] + z * x[:, i].std(ddof=1)
            ww = w
        else:
            lam, vec = np.linalg.eigh(np.cov(x.T) + 1e-12 * np.eye(2))
            zz = np.array(np.meshgrid(z, z, indexing="ij")).reshape(2, -1).T      # (P, 2)
            ww = np.outer(w, w).ravel()
            pts = mu[None, :] + (zz * np.sqrt(np.maximum(lam, 0.0))[None, :]) @ vec.T
        pts = np.exp(pts)
        return (ScenarioSet.parameters(pts[:, 0], pts[:, 1], weights=ww),
                float(self.mean()[2]))
