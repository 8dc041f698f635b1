"""A Bayesian posterior of the wake parameters by MCMC, with a model-inadequacy term (numpy +
emcee).

The data are binned power ratios ``y_bj`` (bin b, turbine j) with their sampling variances
``se2_bj`` (``std^2 / n``). The model is the lifting-line model at each bin's conditions
(``reference_ratios``, averaged over the bin's direction
spread) with farm-wide ``kw``, ``sigma0``, and an explicit **model-inadequacy** standard
deviation ``sigma_d``, so that

    y_bj ~ N(h_bj(kw, sigma0), se2_bj + sigma_d^2)

Without ``sigma_d`` the posterior of ``(kw, sigma0)`` is as narrow as the thousands of samples
make it and covers nothing a different period shows (Aerts, Devesse & Meyers, Wind Energ. Sci.
11, 1205, 2026). Priors: uniform ``kw`` on ``KW_BOUNDS``, ``sigma0`` on ``SIGMA0_BOUNDS``,
``log sigma_d`` on ``[log 1e-3, log 0.3]``.

Sampler: emcee's affine-invariant ensemble sampler (Foreman-Mackey et al. 2013): no proposal
scale to tune for a 3-parameter posterior whose ``kw``-``sigma0`` ridge is strongly correlated,
walkers evaluated together in one batched model call (``vectorize=True``), seeded.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..wake.scenarios import ScenarioSet
from .pooling import KW_BOUNDS, SIGMA0_BOUNDS, reference_ratios

LOG_SD_BOUNDS = (np.log(1e-3), np.log(0.3))


@dataclass
class Posterior:
    """Draws of the calibration's posterior.

    Parameters
    ----------
    samples_s3 : array (S, 3)
        Draws of farm-wide ``kw`` (dimensionless), ``sigma0`` (rotor diameters) and the
        model-inadequacy standard deviation ``sigma_d`` (power ratio).
    acceptance : float
        Mean acceptance fraction of the walkers.
    time_s : float
        Sampling wall time (s).
    config : dict
        The sampler's settings (walkers, steps, burn-in, thinning, seed).
    """

    samples_s3: np.ndarray
    acceptance: float
    time_s: float
    config: dict = field(default_factory=dict)

    @property
    def kw(self) -> np.ndarray:
        return self.samples_s3[:, 0]

    @property
    def sigma0(self) -> np.ndarray:
        return self.samples_s3[:, 1]

    @property
    def sigma_d(self) -> np.ndarray:
        return self.samples_s3[:, 2]

    def interval(self, level: float = 0.9) -> np.ndarray:
        """(3, 2) central ``level`` intervals of ``kw, sigma0, sigma_d``."""
        a = 0.5 - level / 2
        return np.quantile(self.samples_s3, [a, 1 - a], axis=0).T

    def scenario_set(self, n: int = 9, seed: int = 0) -> ScenarioSet:
        """``n`` posterior draws of ``(kw, sigma0)`` as equally weighted parameter scenarios
        for the tables."""
        rng = np.random.default_rng(seed)
        pick = rng.choice(self.samples_s3.shape[0], size=n, replace=False)
        return ScenarioSet.parameters(self.kw[pick], self.sigma0[pick])


def sample_posterior(model, farm, direction_deg_b, speed_ms_b, yaw_deg_bn, ref_b, obs_bn,
                     se2_bn, direction_sd_deg_b=None, n_walkers: int = 16,
                     n_steps: int = 400, burn: int = 200, thin: int = 5,
                     seed: int = 0) -> Posterior:
    """Sample the posterior of farm-wide ``(kw, sigma0)`` and a model-inadequacy standard
    deviation ``sigma_d`` with emcee's affine-invariant ensemble sampler.

    The likelihood of each observed ratio is Gaussian with variance ``se2 + sigma_d**2``;
    the priors are uniform inside the pooled fit's bounds (``log sigma_d`` uniform). Walkers
    start in a small ball around the maximum of the posterior.

    Parameters
    ----------
    model : LiftingLineModel
    farm : WindFarm
    direction_deg_b : array (B,)
        Bin directions (deg).
    speed_ms_b : float or array (B,)
        Bin speeds (m/s).
    yaw_deg_bn : array (B, N)
        Vane means of the bins (deg).
    ref_b : array (B,) of int
        Index of each bin's reference turbine.
    obs_bn : array (B, N)
        Observed mean ratios ``P_j / P_ref`` (NaN ignored; the reference's own ratio too).
    se2_bn : array (B, N)
        Their sampling variances.
    direction_sd_deg_b : array (B,), optional
        Direction spread within each bin (deg): predictions are averaged over it.
    n_walkers, n_steps, burn, thin : int
        Walkers, steps per walker, steps discarded, thinning of the chains.
    seed : int
        Seed of the walkers' start and of the sampler.

    Returns
    -------
    Posterior
    """
    try:
        import emcee
    except ImportError as exc:  # pragma: no cover - a core dependency
        raise ImportError("the posterior needs emcee: pip install emcee") from exc
    t0 = time.perf_counter()
    obs = np.asarray(obs_bn, float)
    se2 = np.asarray(se2_bn, float)
    ref = np.asarray(ref_b, int)
    b, n = obs.shape
    use = np.isfinite(obs) & np.isfinite(se2)
    use[np.arange(b), ref] = False
    if not use.any():
        raise ValueError("the posterior has no observed ratio to condition on")
    wd = np.asarray(direction_deg_b, float)
    ws = np.broadcast_to(np.asarray(speed_ms_b, float), (b,))
    yaw = np.asarray(yaw_deg_bn, float)
    sd = None if direction_sd_deg_b is None else np.asarray(direction_sd_deg_b, float)
    lo = np.array([KW_BOUNDS[0], SIGMA0_BOUNDS[0], LOG_SD_BOUNDS[0]])
    hi = np.array([KW_BOUNDS[1], SIGMA0_BOUNDS[1], LOG_SD_BOUNDS[1]])
    lo[0] = max(lo[0], 0.005)

    def log_prob(theta_w3):
        theta = np.atleast_2d(theta_w3)
        w = theta.shape[0]
        out = np.full(w, -np.inf)
        inside = np.all((theta > lo) & (theta < hi), axis=1)
        if not inside.any():
            return out
        t = theta[inside]
        k = t.shape[0]
        kw = np.repeat(t[:, 0], b)[:, None] * np.ones(n)
        sg = np.repeat(t[:, 1], b)[:, None] * np.ones(n)
        pred = reference_ratios(model, farm, np.tile(wd, k), np.tile(ws, k), np.tile(yaw, (k, 1)),
                                np.tile(ref, k), kw, sg,
                                None if sd is None else np.tile(sd, k)).reshape(k, b, n)
        var = se2[None] + np.exp(2 * t[:, 2])[:, None, None]
        r2 = np.where(use[None], (pred - obs[None]) ** 2 / var + np.log(var), 0.0)
        out[inside] = -0.5 * r2.sum((1, 2))
        return out

    # walkers start in a small ball around the maximum of the posterior (from a coarse
    # grid, then Nelder-Mead): started over the prior, some of them stay stranded on the
    # kw-sigma0 ridge's far end for thousands of steps
    from scipy.optimize import minimize

    grid = np.array([[k, sg, np.log(0.03)] for k in np.linspace(0.02, 0.3, 8)
                     for sg in np.linspace(0.15, 0.6, 6)])
    best = grid[int(np.argmax(log_prob(grid)))]
    best = minimize(lambda th: -log_prob(th[None, :])[0], best, method="Nelder-Mead",
                    options=dict(xatol=1e-4, fatol=1e-3, maxiter=400)).x
    rng = np.random.default_rng(seed)
    start = best[None, :] + rng.normal(0.0, 1.0, (n_walkers, 3)) * np.array([2e-3, 5e-3, 0.02])
    start = np.clip(start, lo + 1e-6, hi - 1e-6)
    sampler = emcee.EnsembleSampler(n_walkers, 3, log_prob, vectorize=True)
    sampler.random_state = np.random.RandomState(seed).get_state()
    sampler.run_mcmc(start, n_steps, progress=False)
    chain = sampler.get_chain(discard=burn, thin=thin, flat=True)
    chain = np.column_stack([chain[:, 0], chain[:, 1], np.exp(chain[:, 2])])
    return Posterior(chain, float(np.mean(sampler.acceptance_fraction)),
                     time.perf_counter() - t0,
                     dict(n_walkers=n_walkers, n_steps=n_steps, burn=burn, thin=thin,
                          seed=seed, n_observations=int(use.sum())))
