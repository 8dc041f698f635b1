"""The posterior's likelihood, priors, start and bookkeeping against their definitions: the
log-probability emcee is given is compared with scipy's normal log-density summed over the
used ratios (the model's predictions from the pooling layer, not from the sampler), the prior
box and its kw floor checked at its edges, the walkers' start and the returned draws counted
by hand, and the scenario draw redrawn with the same seeded generator."""

import numpy as np
import pytest
from scipy import stats

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.estimation.pooling import KW_BOUNDS, SIGMA0_BOUNDS, reference_ratios
from casadi_wake.estimation.posterior import LOG_SD_BOUNDS, Posterior, sample_posterior

MODEL, FARM = LiftingLineModel(), WindFarm.grid(1, 3, spacing_d=6.0)
WD = np.array([270.0, 272.0, 90.0])
REF = np.array([0, 0, 2])
YAW = np.zeros((3, 3))
SD = np.array([2.0, 3.0, 1.0])


def _data():
    pred = reference_ratios(MODEL, FARM, WD, np.full(3, 8.0), YAW, REF, np.full((3, 3), 0.05),
                            np.full((3, 3), 0.25), SD)
    rng = np.random.default_rng(5)
    obs = pred + rng.normal(0.0, 0.01, pred.shape)
    obs[np.arange(3), REF] = 1.0
    obs[1, 2] = np.nan
    se2 = np.full((3, 3), 1e-4)
    se2[2, 0] = 4e-4
    return obs, se2


@pytest.fixture()
def captured(monkeypatch):
    import emcee

    seen = {}

    class Recording(emcee.EnsembleSampler):
        def __init__(self, nwalkers, ndim, log_prob_fn, **kw):
            seen.update(nwalkers=nwalkers, ndim=ndim, log_prob=log_prob_fn, options=kw)
            super().__init__(nwalkers, ndim, log_prob_fn, **kw)

        def run_mcmc(self, initial_state, nsteps, **kw):
            seen.update(start=np.array(initial_state), nsteps=nsteps)
            return super().run_mcmc(initial_state, nsteps, **kw)

    monkeypatch.setattr(emcee, "EnsembleSampler", Recording)
    return seen


def _loglik_by_hand(obs, se2, kw, sigma0, sigma_d):
    pred = reference_ratios(MODEL, FARM, WD, np.full(3, 8.0), YAW, REF, np.full((3, 3), kw),
                            np.full((3, 3), sigma0), SD)
    use = np.isfinite(obs)
    use[np.arange(3), REF] = False
    sd = np.sqrt(se2 + sigma_d ** 2)
    # the sampler drops the constant -0.5 log(2 pi) per ratio
    return float(stats.norm.logpdf(obs[use], pred[use], sd[use]).sum()
                 + 0.5 * use.sum() * np.log(2 * np.pi))


def test_the_log_probability_is_the_gaussian_likelihood_of_the_used_ratios(captured):
    obs, se2 = _data()
    post = sample_posterior(MODEL, FARM, WD, 8.0, YAW, REF, obs, se2, SD, n_walkers=8,
                            n_steps=6, burn=2, thin=1, seed=3)
    f = captured["log_prob"]
    assert captured["options"] == dict(vectorize=True) and captured["ndim"] == 3
    thetas = np.array([[0.05, 0.25, np.log(0.02)], [0.08, 0.4, np.log(0.005)],
                       [0.03, 0.2, np.log(0.1)]])
    got = f(thetas)
    want = [_loglik_by_hand(obs, se2, k, s, np.exp(ld)) for k, s, ld in thetas]
    np.testing.assert_allclose(got, want, rtol=1e-10)
    # one row at a time gives the same as the batch
    np.testing.assert_allclose([f(t[None, :])[0] for t in thetas], got, rtol=1e-12)
    assert post.config["n_observations"] == 9 - 3 - 1


@pytest.mark.parametrize("theta", [
    [0.004, 0.25, np.log(0.02)],                      # below the kw floor of 0.005
    [KW_BOUNDS[1], 0.25, np.log(0.02)],               # on the upper kw bound (open box)
    [0.05, SIGMA0_BOUNDS[0], np.log(0.02)],
    [0.05, SIGMA0_BOUNDS[1] + 0.01, np.log(0.02)],
    [0.05, 0.25, LOG_SD_BOUNDS[0]],
    [0.05, 0.25, LOG_SD_BOUNDS[1] + 0.1],
])
def test_outside_the_prior_box_the_probability_is_zero(captured, theta):
    obs, se2 = _data()
    sample_posterior(MODEL, FARM, WD, 8.0, YAW, REF, obs, se2, SD, n_walkers=8, n_steps=4,
                     burn=0, thin=1)
    f = captured["log_prob"]
    inside = [0.05, 0.25, np.log(0.02)]
    out = f(np.array([theta, inside]))
    assert out[0] == -np.inf and np.isfinite(out[1])
    assert f(np.array([theta]))[0] == -np.inf
    # just inside the kw floor is inside
    assert np.isfinite(f(np.array([[0.0051, 0.25, np.log(0.02)]]))[0])
    assert LOG_SD_BOUNDS == (np.log(1e-3), np.log(0.3))


def test_the_walkers_start_at_the_maximum_and_the_draws_are_counted(captured):
    obs, se2 = _data()
    post = sample_posterior(MODEL, FARM, WD, 8.0, YAW, REF, obs, se2, SD, n_walkers=10,
                            n_steps=30, burn=10, thin=4, seed=2)
    start = captured["start"]
    f = captured["log_prob"]
    assert start.shape == (10, 3) and captured["nwalkers"] == 10 and captured["nsteps"] == 30
    lo = np.array([0.005, SIGMA0_BOUNDS[0], LOG_SD_BOUNDS[0]])
    hi = np.array([KW_BOUNDS[1], SIGMA0_BOUNDS[1], LOG_SD_BOUNDS[1]])
    assert np.all(start > lo) and np.all(start < hi)
    # the ball is small (2e-3 in kw, 5e-3 in sigma0) around the posterior's maximum: no
    # point of a coarse grid over the prior is more probable than the ball's best walker
    assert np.std(start[:, 0]) < 5e-3 and np.std(start[:, 1]) < 1.2e-2
    # exactly: one point plus the seeded normal draws times (2e-3, 5e-3, 0.02), clipped
    noise = np.random.default_rng(2).normal(0.0, 1.0, (10, 3)) * np.array([2e-3, 5e-3, 0.02])
    centre = start - noise
    free = (start > lo + 2e-6) & (start < hi - 2e-6)
    for c in range(3):
        np.testing.assert_allclose(centre[free[:, c], c], centre[free[:, c], c][0], atol=1e-12)
    grid = np.array([[k, s, np.log(d)] for k in np.linspace(0.01, 0.3, 12)
                     for s in np.linspace(0.1, 0.9, 12) for d in (0.003, 0.01, 0.03, 0.1)])
    assert f(start).max() >= f(grid).max()
    # draws: walkers x (steps - burn) / thin, sigma_d back on its own scale
    assert post.samples_s3.shape == (10 * (30 - 10) // 4, 3)
    assert np.all(post.sigma_d >= 1e-3) and np.all(post.sigma_d <= 0.3)
    assert 0.0 <= post.acceptance <= 1.0 and post.time_s > 0
    assert post.config == dict(n_walkers=10, n_steps=30, burn=10, thin=4, seed=2,
                               n_observations=5)


def test_the_sampler_is_seeded():
    import time

    obs, se2 = _data()
    run = dict(n_walkers=8, n_steps=10, burn=2, thin=1)
    t0 = time.perf_counter()
    a = sample_posterior(MODEL, FARM, WD, 8.0, YAW, REF, obs, se2, SD, seed=4, **run)
    assert 0 < a.time_s <= time.perf_counter() - t0
    np.random.random(5)              # numpy's global generator moves: the sampler's must not
    b = sample_posterior(MODEL, FARM, WD, 8.0, YAW, REF, obs, se2, SD, seed=4, **run)
    c = sample_posterior(MODEL, FARM, WD, 8.0, YAW, REF, obs, se2, SD, seed=5, **run)
    np.testing.assert_array_equal(a.samples_s3, b.samples_s3)
    assert not np.array_equal(a.samples_s3, c.samples_s3)


def test_the_defaults_of_the_sampler(captured):
    obs, se2 = _data()
    post = sample_posterior(MODEL, FARM, WD, 8.0, YAW, REF, obs, se2)
    assert post.config == dict(n_walkers=16, n_steps=400, burn=200, thin=5, seed=0,
                               n_observations=5)
    assert post.samples_s3.shape == (16 * 200 // 5, 3)
    # the columns in their places: the data were made at kw 0.05, sigma0 0.25
    assert abs(np.median(post.kw) - 0.05) < 0.02
    assert abs(np.median(post.sigma0) - 0.25) < 0.1
    assert np.all((post.sigma0 > SIGMA0_BOUNDS[0]) & (post.sigma0 < SIGMA0_BOUNDS[1]))
    # with no direction spread the predictions are at the bins' mean directions
    f = captured["log_prob"]
    theta = np.array([[0.06, 0.3, np.log(0.02)]])
    pred = reference_ratios(MODEL, FARM, WD, np.full(3, 8.0), YAW, REF, np.full((3, 3), 0.06),
                            np.full((3, 3), 0.3))
    use = np.isfinite(obs)
    use[np.arange(3), REF] = False
    var = se2 + 0.02 ** 2
    want = -0.5 * np.sum(((pred - obs) ** 2 / var + np.log(var))[use])
    np.testing.assert_allclose(f(theta)[0], want, rtol=1e-10)


def test_nothing_to_condition_on_is_refused():
    obs = np.full((3, 3), np.nan)
    obs[np.arange(3), REF] = 1.0
    with pytest.raises(ValueError) as err:
        sample_posterior(MODEL, FARM, WD, 8.0, YAW, REF, obs, np.full((3, 3), 1e-4))
    assert str(err.value) == "the posterior has no observed ratio to condition on"
    # a ratio without a finite variance is not observed either
    obs2, se2 = _data()
    se2[:] = np.nan
    with pytest.raises(ValueError):
        sample_posterior(MODEL, FARM, WD, 8.0, YAW, REF, obs2, se2)


def test_the_scenario_draw_redrawn_by_hand():
    s = np.column_stack([np.linspace(0.03, 0.09, 50), np.linspace(0.2, 0.4, 50),
                         np.full(50, 0.01)])
    post = Posterior(s, 0.3, 1.0)
    sc = post.scenario_set(7, seed=3)
    pick = np.random.default_rng(3).choice(50, size=7, replace=False)
    np.testing.assert_allclose(np.ravel(sc.kw), s[pick, 0])
    np.testing.assert_allclose(np.ravel(sc.sigma0), s[pick, 1])
    np.testing.assert_allclose(sc.weights, np.full(7, 1 / 7))
    # the defaults: nine draws of seed 0
    d = post.scenario_set()
    pick = np.random.default_rng(0).choice(50, size=9, replace=False)
    np.testing.assert_allclose(np.ravel(d.kw), s[pick, 0])
    # the default interval is the central 90 %
    np.testing.assert_allclose(post.interval(), np.quantile(s, [0.05, 0.95], axis=0).T)
    assert post.config == {}


def test_without_emcee_the_error_says_what_to_install(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "emcee", None)
    obs, se2 = _data()
    with pytest.raises(ImportError) as err:
        sample_posterior(MODEL, FARM, WD, 8.0, YAW, REF, obs, se2)
    assert str(err.value) == "the posterior needs emcee: pip install emcee"


def test_the_sampler_prints_no_progress_bar(capfd):
    obs, se2 = _data()
    sample_posterior(MODEL, FARM, WD, 8.0, YAW, REF, obs, se2, SD, n_walkers=8, n_steps=5,
                     burn=0, thin=1)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_a_maximum_on_the_edge_of_the_box_starts_the_walkers_inside_it(captured):
    """Ratios far noisier than the prior's largest inadequacy (sd 0.5 against 0.3): the
    posterior's maximum is on the sigma_d bound, and the walkers start just inside it."""
    obs, se2 = _data()
    noisy = obs + np.random.default_rng(9).normal(0.0, 0.5, obs.shape)
    noisy[np.arange(3), REF] = 1.0
    sample_posterior(MODEL, FARM, WD, 8.0, YAW, REF, noisy, se2, SD, n_walkers=8, n_steps=3,
                     burn=0, thin=1)
    start = captured["start"]
    assert np.all(start[:, 2] < LOG_SD_BOUNDS[1]) and np.any(start[:, 2] > LOG_SD_BOUNDS[1] - 1e-3)
    assert np.all(np.isfinite(captured["log_prob"](start)))
