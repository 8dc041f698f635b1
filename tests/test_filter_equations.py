"""The filter over time (``estimation.tracking``) against its equations written out in plain
numpy with the same seeded draws (issue 36): prior draws, the random-walk forecast, the
stochastic ensemble Kalman analysis, and the Gauss-Hermite parameter scenarios' moments."""

import numpy as np
import pytest

from casadi_wake.estimation.tracking import ParameterFilter, TrackingSettings

S = TrackingSettings(n_members=12, prior=(0.06, 0.25, 1.0), prior_sd=(0.5, 0.2, 0.3),
                     drift_sd=(0.05, 0.03, 0.04), model_error_sd=0.02,
                     estimate=("kw", "sigma0", "deflection_gain"))
BOUNDS_LO = np.log([0.005, 0.08, 1e-6])
BOUNDS_HI = np.log([0.4, 0.8, 2.0])


def by_hand_prior(seed, settings=S):
    rng = np.random.default_rng(seed)
    active = np.array([n in settings.estimate for n in ("kw", "sigma0", "deflection_gain")],
                      float)
    x = np.log(settings.prior) + rng.standard_normal((settings.n_members, 3)) * \
        (np.array(settings.prior_sd) * active)
    return np.clip(x, BOUNDS_LO, BOUNDS_HI), rng, active


def predict_linear(members):
    """A forward model whose sensitivity differs per parameter: (M, 3) -> (M, 2)."""
    return np.stack([3.0 * members[:, 0] + 0.2 * members[:, 1],
                     0.5 * members[:, 2] - 1.0 * members[:, 0]], 1)


@pytest.mark.parametrize("seed", [0, 7])
def test_prior_forecast_and_analysis_follow_the_equations(seed):
    f = ParameterFilter(S, seed=seed)
    x, rng, active = by_hand_prior(seed)
    np.testing.assert_allclose(f.log_md, x, rtol=0, atol=1e-14)
    # time update: log theta + N(0, drift_sd^2), each active parameter
    f.forecast()
    x = np.clip(x + rng.standard_normal(x.shape) * (np.array(S.drift_sd) * active),
                BOUNDS_LO, BOUNDS_HI)
    np.testing.assert_allclose(f.log_md, x, rtol=0, atol=1e-14)
    # analysis: X_a = X + (y + eps - h(X)) K^T, K = C_xh (C_hh + R)^-1, eps ~ N(0, R)
    y = np.array([0.31, 0.42])
    var = np.array([0.01 ** 2, 0.02 ** 2])
    f.analyse(y, var, predict_linear)
    h = predict_linear(np.exp(x))
    r = var + S.model_error_sd ** 2
    joint = np.cov(np.hstack([x, h]).T)                 # (5, 5), ddof 1 like the filter's
    c_xh, c_hh = joint[:3, 3:], joint[3:, 3:]
    gain = c_xh @ np.linalg.inv(c_hh + np.diag(r))
    eps = rng.standard_normal((S.n_members, 2)) * np.sqrt(r)
    x = np.clip(x + (y[None, :] + eps - h) @ gain.T, BOUNDS_LO, BOUNDS_HI)
    np.testing.assert_allclose(f.log_md, x, rtol=0, atol=1e-12)


def test_a_held_parameter_never_moves():
    held = TrackingSettings(n_members=12, estimate=("kw",))
    f = ParameterFilter(held, seed=3)
    assert np.allclose(f.log_md[:, 1:], np.log([0.25, 1.0]))
    f.forecast()
    f.analyse(np.array([0.3, 0.4]), np.array([1e-4, 1e-4]), predict_linear)
    assert np.allclose(f.log_md[:, 1:], np.log([0.25, 1.0]))


@pytest.mark.parametrize("estimate", [("kw", "deflection_gain"), ("kw", "sigma0")])
def test_parameter_scenarios_have_the_ensembles_mean_and_spread(estimate):
    """The Gauss-Hermite scenarios stand for a normal in log space with the ensemble's mean
    and covariance: their weighted first and second moments are the ensemble's (ddof 1)."""
    f = ParameterFilter(TrackingSettings(n_members=40, estimate=estimate), seed=11)
    sets, gain = f.scenarios(5)
    w = np.asarray(sets.weights, float)
    pts = np.log(np.stack([np.asarray(sets.kw, float).reshape(w.size, -1)[:, 0],
                           np.asarray(sets.sigma0, float).reshape(w.size, -1)[:, 0]], 1))
    x = f.log_md[:, :2]
    mean = (w[:, None] * pts).sum(0)
    np.testing.assert_allclose(mean, x.mean(0), atol=1e-12)
    d = pts - mean
    cov = (w[:, None, None] * d[:, :, None] * d[:, None, :]).sum(0)
    want = np.cov(x.T)
    if estimate == ("kw", "deflection_gain"):
        want = np.diag([x[:, 0].var(ddof=1), 0.0])
    np.testing.assert_allclose(cov, want, atol=1e-10)
    assert gain == pytest.approx(np.exp(f.log_md[:, 2].mean()))


def test_observations_that_cannot_inform_are_left_out_and_the_diagnostics_say_so():
    """An observation that is not finite, has no noise (r = 0), or whose prediction is not
    finite for some member, is left out: the analysis equals one fed only the others (the
    same draws); the innovation is y - mean(h) where used, NaN where not."""
    exact = TrackingSettings(n_members=12, model_error_sd=0.0,
                             estimate=("kw", "sigma0", "deflection_gain"))

    def predict(members):
        h = np.stack([3.0 * members[:, 0], members[:, 1], members[:, 2], members[:, 0]], 1)
        h[0, 3] = np.nan                                 # not finite for one member
        return h

    y = np.array([0.2, np.nan, 1.1, 0.3])
    var = np.array([1e-4, 1e-4, 1e-4, 1e-4])
    var0 = var.copy()
    var0[2] = 0.0                                        # no noise, no model error: r = 0
    f = ParameterFilter(exact, seed=5)
    before = np.nanmean(predict(f.members), 0)
    d = f.analyse(y, var0, predict)
    g = ParameterFilter(exact, seed=5)
    g.analyse(y[[0]], var[[0]], lambda m: predict(m)[:, [0]])
    np.testing.assert_allclose(f.log_md, g.log_md, atol=1e-14)
    assert d["n_observations"] == 1 and f.n_updates == 1
    np.testing.assert_allclose(d["innovation"][0], y[0] - before[0])
    assert np.isnan(d["innovation"][1:]).all()
    np.testing.assert_allclose(d["predicted"][:3], before[:3])
    f.analyse(y[[0]], var[[0]], lambda m: predict(m)[:, [0]])
    assert f.n_updates == 2


def test_members_stay_inside_the_bounds():
    low = ParameterFilter(TrackingSettings(prior=(0.001, 0.9, 3.0), prior_sd=(0, 0, 0)))
    np.testing.assert_allclose(low.members[0], [0.005, 0.8, 2.0])


@pytest.mark.parametrize("estimate, n", [(("kw",), 5), (("deflection_gain",), 1),
                                         (("kw", "deflection_gain"), 5),
                                         (("kw", "sigma0"), 25)])
def test_the_number_of_parameter_scenarios(estimate, n):
    f = ParameterFilter(TrackingSettings(estimate=estimate), seed=2)
    sets, _ = f.scenarios()                       # the default: 5 Gauss-Hermite nodes
    assert sets.n == n and np.sum(sets.weights) == pytest.approx(1.0)
    if n == 1:
        assert float(np.ravel(sets.kw)[0]) == pytest.approx(np.exp(f.log_md[:, 0].mean()))


@pytest.mark.parametrize("kw, words", [
    (dict(n_members=3), "n_members"), (dict(n_members=4.0), "n_members"),
    (dict(prior_sd=(0.5, -0.1, 0.3)), "prior_sd"), (dict(drift_sd=(0.1, 0.1)), "drift_sd"),
    (dict(prior_sd=(0.5, np.nan, 0.3)), "prior_sd"), (dict(prior=(0.0, 0.25, 1.0)), "prior"),
    (dict(estimate=()), "estimate must name some of kw, sigma0, deflection_gain"),
    (dict(estimate=("kw", "ti")), "estimate"), (dict(model_error_sd=-0.01), "model_error_sd")])
def test_settings_are_checked(kw, words):
    with pytest.raises(ValueError, match=words):
        TrackingSettings(**kw)


def test_the_edges_of_the_settings_are_accepted():
    TrackingSettings(n_members=4, prior_sd=(0.0, 0.0, 0.0), model_error_sd=0.0)


def test_the_analysis_refuses_mismatched_inputs():
    f = ParameterFilter(S, seed=0)
    with pytest.raises(ValueError, match="one length"):
        f.analyse(np.array([0.1, 0.2]), np.array([0.1]), predict_linear)
    with pytest.raises(ValueError, match=r"predict must return \(members, observations\) = "
                                          r"\(12, 2\)"):
        f.analyse(np.array([0.1, 0.2]), np.array([0.1, 0.1]), lambda m: predict_linear(m)[:3])


def test_the_spread_the_controller_reports_is_the_ensembles_log_sd():
    f = ParameterFilter(S, seed=4)
    np.testing.assert_allclose(f.sd_log(), np.std(f.log_md, axis=0, ddof=1), rtol=1e-14)
    np.testing.assert_allclose(f.mean(), np.exp(np.mean(f.log_md, axis=0)), rtol=1e-14)
