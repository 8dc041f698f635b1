"""Intervals and sensitivities against their definitions (issue 36): the posterior's central
interval, the steering skill's central predictive interval and pooled ratio and slope, and
the planning sd's sensitivity (a difference quotient: divided by its step)."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from casadi_wake.estimation.posterior import Posterior
from casadi_wake.estimation.steering import steering_skill


def test_the_posteriors_interval_is_central():
    s = np.column_stack([np.arange(1001.0), 2 * np.arange(1001.0), np.arange(1001.0) / 10])
    post = Posterior(s, acceptance=0.3, time_s=1.0)
    iv = post.interval(0.9)
    np.testing.assert_allclose(iv, np.quantile(s, [0.05, 0.95], axis=0).T)
    np.testing.assert_allclose(iv[0], [50.0, 950.0])
    np.testing.assert_allclose(post.interval(0.5)[1], [500.0, 1500.0])
    assert (post.kw == s[:, 0]).all() and (post.sigma0 == s[:, 1]).all() \
        and (post.sigma_d == s[:, 2]).all()
    sc = post.scenario_set(5, seed=1)
    assert sc.n == 5 and len(set(np.ravel(sc.kw).tolist())) == 5    # drawn without replacement


def test_the_steering_skill_by_hand():
    g = pd.DataFrame(dict(predicted_pct=[2.0, 1.0, -0.5, 3.0], realised_pct=[1.5, 1.67, 0.5, 2.0],
                          predicted_sd_pct=[0.3, 0.2, 0.4, 0.1]))
    out = steering_skill(g, discrepancy_sd_pct=0.4, level=0.9)
    sd = np.sqrt(g.predicted_sd_pct ** 2 + 0.4 ** 2)
    half = stats.norm.ppf(0.95) * sd                       # central 90 %: 5 % on each side
    inside = np.abs(g.predicted_pct - g.realised_pct) <= half
    assert out["coverage"] == pytest.approx(inside.mean())
    # the second block lies 1.5 sd off: inside a central 90 % interval (1.645 sd), outside a
    # one-sided one (1.28 sd); the third and fourth lie outside either
    assert out["coverage"] == pytest.approx(0.5)
    assert out["ratio"] == pytest.approx(5.5 / 5.67)
    assert out["slope"] == pytest.approx(np.dot(g.predicted_pct, g.realised_pct)
                                         / np.dot(g.realised_pct, g.realised_pct))
    assert out["n_blocks"] == 4
    assert out["predicted_mean_pct"] == pytest.approx(1.375)
    assert out["realised_mean_pct"] == pytest.approx(5.67 / 4)
    assert np.isnan(steering_skill(g.iloc[:0], 0.4)["ratio"])


def test_the_posterior_conditions_on_every_ratio_but_the_references_own():
    """Three bins of a three-turbine row, a different reference in one, a NaN ratio in
    another: the likelihood counts B x N - B - 1 ratios (each bin's reference ratio is 1 by
    construction and tells nothing; its log-variance term would pull the discrepancy sd
    down)."""
    from casadi_wake import LiftingLineModel, WindFarm
    from casadi_wake.estimation.posterior import sample_posterior

    model, farm = LiftingLineModel(), WindFarm.grid(1, 3, spacing_d=6.0)
    wd = np.array([270.0, 272.0, 90.0])
    ref = np.array([0, 0, 2])
    p = model.turbine_powers(farm, wd, 8.0, np.zeros((3, 3)), 0.05, 0.25)
    obs = p / p[np.arange(3), ref][:, None]
    obs[1, 2] = np.nan
    post = sample_posterior(model, farm, wd, 8.0, np.zeros((3, 3)), ref, obs,
                            np.full((3, 3), 1e-4), n_walkers=8, n_steps=12, burn=4, thin=1)
    assert post.config["n_observations"] == 3 * 3 - 3 - 1
