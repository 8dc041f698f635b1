"""Issue 21: predictive scores of validate by hand (coverage, CRPS, discrepancy)."""

import numpy as np
import pytest
from scipy import integrate, stats

from casadi_wake.skill.predictive import discrepancy_var, gaussian_scores, pit


def test_crps_closed_form_against_the_integral_definition():
    # CRPS(F, y) = int (F(x) - 1{x >= y})^2 dx for a Gaussian F(mu, s)
    mu, s, y = 0.7, 0.05, 0.76
    f = stats.norm(mu, s).cdf
    num = (integrate.quad(lambda x: f(x) ** 2, mu - 12 * s, y)[0]
           + integrate.quad(lambda x: (1 - f(x)) ** 2, y, mu + 12 * s)[0])
    assert gaussian_scores([mu - y], [s], [1.0])["crps"] == pytest.approx(num, rel=1e-6)
    # at zero error: s (2 phi(0) - 1/sqrt(pi))
    assert gaussian_scores([0.0], [s], [1.0])["crps"] == pytest.approx(
        s * (np.sqrt(2 / np.pi) - 1 / np.sqrt(np.pi)))


def test_calibrated_gaussian_errors_cover_at_the_nominal_rates():
    rng = np.random.default_rng(0)
    sd = rng.uniform(0.01, 0.05, 20000)
    e = rng.standard_normal(sd.size) * sd
    sc = gaussian_scores(e, sd, np.ones(sd.size))
    assert sc["coverage_50"] == pytest.approx(0.5, abs=0.01)
    assert sc["coverage_80"] == pytest.approx(0.8, abs=0.01)
    assert sc["coverage_90"] == pytest.approx(0.9, abs=0.01)
    # half the spread claimed: over-confident, the 90 % interval covers about 59 %
    assert gaussian_scores(e, sd / 2, np.ones(sd.size))["coverage_90"] == pytest.approx(
        2 * stats.norm.cdf(stats.norm.ppf(0.95) / 2) - 1, abs=0.01)
    u = pit(e, sd)
    assert np.histogram(u, bins=10, range=(0, 1))[0].min() > 0.9 * u.size / 10


def test_discrepancy_is_small_for_model_data_and_found_when_present():
    rng = np.random.default_rng(1)
    n = 400
    se = np.full(n, 0.03)                      # 3 % noise on the target, model exact
    e = rng.standard_normal(n) * se
    assert np.sqrt(discrepancy_var(e, se ** 2, np.zeros(n), np.ones(n))) < 0.01
    e2 = e + rng.standard_normal(n) * 0.05     # an extra model error of 0.05
    assert np.sqrt(discrepancy_var(e2, se ** 2, np.zeros(n), np.ones(n))) == pytest.approx(
        0.05, abs=0.008)
    assert np.sqrt(discrepancy_var(e2, se ** 2, np.zeros(n), np.ones(n), fit="moment")) == \
        pytest.approx(0.05, abs=0.008)
    assert np.isnan(discrepancy_var([], [], [], []))


def test_a_few_heavy_tailed_errors_widen_the_moment_fit_but_not_the_crps_fit():
    """95 % of cells with a 0.05 discrepancy and 5 % gross errors of 0.5: the moment estimate
    swells past 0.1 and covers the bulk's 80 % intervals far above nominal; the minimum-CRPS
    fit stays near the bulk's spread and its intervals cover the bulk near nominal."""
    rng = np.random.default_rng(2)
    n = 2000
    se2 = np.full(n, 0.03 ** 2)
    e = rng.standard_normal(n) * np.sqrt(se2 + 0.05 ** 2)
    gross = rng.random(n) < 0.05
    e[gross] = rng.choice([-0.5, 0.5], gross.sum())
    w, v = np.ones(n), np.zeros(n)
    mom = np.sqrt(discrepancy_var(e, se2, v, w, fit="moment"))
    crps = np.sqrt(discrepancy_var(e, se2, v, w))
    assert mom > 0.1 and 0.04 < crps < 0.07
    bulk = ~gross
    cov = [gaussian_scores(e[bulk], np.sqrt(se2[bulk] + s ** 2), w[bulk])["coverage_80"]
           for s in (mom, crps)]
    assert cov[0] > 0.97 and abs(cov[1] - 0.8) < 0.08
    with pytest.raises(ValueError, match="fit must be one of crps, moment"):
        discrepancy_var(e, se2, v, w, fit="median")
