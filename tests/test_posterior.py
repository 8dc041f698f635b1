"""Issue 21: the MCMC posterior covers the parameters the data came from at its nominal rate."""

import numpy as np
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.estimation.pooling import reference_ratios
from casadi_wake.estimation.posterior import sample_posterior

FARM = WindFarm.les_layout(126.0)
MODEL = LiftingLineModel(negative_kw="allow")
TRUE = np.array([0.07, 0.28, 0.03])          # kw, sigma0, model inadequacy sd


def _data(seed, b=30):
    rng = np.random.default_rng(seed)
    wd = rng.uniform(255.0, 285.0, b)
    yaw = np.zeros((b, FARM.n_turbines))
    ref = np.zeros(b, int)
    h = reference_ratios(MODEL, FARM, wd, np.full(b, 8.0), yaw, ref,
                         np.full(FARM.n_turbines, TRUE[0]), np.full(FARM.n_turbines, TRUE[1]))
    se = 0.02
    obs = h + rng.normal(0.0, se, h.shape) + rng.normal(0.0, TRUE[2], h.shape)
    return wd, yaw, ref, obs, np.full(h.shape, se ** 2)


@pytest.mark.slow
def test_posterior_90_percent_intervals_cover_the_truth_at_the_nominal_rate():
    hits = np.zeros(3, int)
    for rep in range(20):
        wd, yaw, ref, obs, se2 = _data(100 + rep)
        post = sample_posterior(MODEL, FARM, wd, np.full(wd.size, 8.0), yaw, ref, obs, se2,
                                n_walkers=12, n_steps=250, burn=100, thin=3, seed=rep)
        iv = post.interval(0.9)
        hits += (iv[:, 0] <= TRUE) & (TRUE <= iv[:, 1])
    # 20 replicates at 90 %: 15-20 is the binomial range the issue asks for (P ~ 0.99)
    assert np.all((hits >= 15) & (hits <= 20)), hits


def test_without_inadequacy_in_the_data_the_fitted_sd_is_small():
    rng = np.random.default_rng(7)
    b = 30
    wd = rng.uniform(255.0, 285.0, b)
    yaw, ref = np.zeros((b, FARM.n_turbines)), np.zeros(b, int)
    h = reference_ratios(MODEL, FARM, wd, np.full(b, 8.0), yaw, ref, 0.07, 0.28)
    obs = h * (1 + rng.normal(0.0, 0.03, h.shape))       # the model itself, 3 % noise
    se2 = (0.03 * h) ** 2
    post = sample_posterior(MODEL, FARM, wd, np.full(b, 8.0), yaw, ref, obs, se2,
                            n_walkers=12, n_steps=200, burn=100, seed=3)
    assert np.median(post.sigma_d) < 0.01
    assert post.interval(0.9)[0, 0] <= 0.07 <= post.interval(0.9)[0, 1]
    sc = post.scenario_set(9)
    assert sc.n == 9 and np.all(np.diff(sc.weights) == 0)
