"""The skill scores and the pooled fit against computations that do not call them (issue 36):
the PIT of the observed value, the closed-form CRPS against its integral, weighted coverage
counted by hand, the discrepancy estimates against their formulas and a sample of known
spread, and the pooled fit's weights (residuals by sqrt(n): the bins' n-weighted mean)."""

import numpy as np
import pytest
from scipy import integrate, stats

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.estimation.pooling import fit_pooled, reference_ratios
from casadi_wake.skill.predictive import discrepancy_var, gaussian_scores, pit


def test_pit_is_the_observed_values_place_in_the_predictive_distribution():
    # predicted 1.0, observed 1.2, s 0.1: the observation sits 2 s above -> Phi(2)
    assert pit([1.0 - 1.2], [0.1])[0] == pytest.approx(stats.norm.cdf(2.0))
    assert pit([0.3], [0.1])[0] == pytest.approx(stats.norm.cdf(-3.0))


@pytest.mark.parametrize("e, s", [(0.0, 0.1), (0.05, 0.02), (-0.3, 0.2)])
def test_crps_is_its_integral(e, s):
    """CRPS(F, y) = int (F(x) - 1{x >= y})^2 dx for F = N(predicted, s^2), y = observed."""
    pred, obs = 1.0, 1.0 - e
    f = stats.norm(pred, s).cdf
    lo, hi = min(pred, obs) - 12 * s, max(pred, obs) + 12 * s
    num = integrate.quad(lambda x: f(x) ** 2, lo, obs, limit=200)[0] + \
        integrate.quad(lambda x: (1 - f(x)) ** 2, obs, hi, limit=200)[0]
    assert gaussian_scores([e], [s], [1.0])["crps"] == pytest.approx(num, rel=1e-6)


def test_coverage_is_the_weighted_share_inside_the_central_interval():
    s = np.array([1.0, 1.0, 1.0, 1.0])
    z90 = stats.norm.ppf(0.95)
    e = np.array([0.0, 0.7, 1.5, z90])                  # the last one exactly on the edge
    w = np.array([1.0, 2.0, 3.0, 4.0])
    out = gaussian_scores(e, s, w)
    z50, z80 = stats.norm.ppf(0.75), stats.norm.ppf(0.9)
    for q, z in ((50, z50), (80, z80), (90, z90)):
        want = np.sum(w * (np.abs(e) <= z)) / w.sum()
        assert out[f"coverage_{q}"] == pytest.approx(want), q
    assert out["coverage_90"] == pytest.approx(1.0)     # the edge counts as inside
    nan = gaussian_scores([np.nan, 0.1], [1.0, 0.0], [1.0, 1.0])
    assert np.isnan(nan["crps"])                         # nothing usable: NaN, not zero


def test_the_moment_discrepancy_is_its_formula_with_the_methods_own_variance():
    e = np.array([0.3, -0.2, 0.1, 0.4])
    se2 = np.array([0.01, 0.02, 0.01, 0.03])
    v = np.array([0.005, 0.005, 0.01, 0.0])
    w = np.array([10.0, 20.0, 5.0, 1.0])
    want = max(0.0, np.sum(w * (e ** 2 - se2 - v)) / w.sum())
    assert discrepancy_var(e, se2, v, w, fit="moment") == pytest.approx(want)
    assert discrepancy_var(0.01 * e, se2, v, w, fit="moment") == 0.0


def test_the_crps_discrepancy_finds_a_known_spread():
    """Errors drawn with variance se^2 + v + sd^2 (sd = 0.05): the minimum-CRPS fit finds
    sd^2 within 10 %, whatever part of the spread the method's own variance v explains."""
    rng = np.random.default_rng(0)
    k = 4000
    se2 = np.full(k, 0.02 ** 2)
    v = np.full(k, 0.03 ** 2)
    e = rng.normal(0.0, np.sqrt(se2 + v + 0.05 ** 2))
    got = discrepancy_var(e, se2, v, np.ones(k))
    assert got == pytest.approx(0.05 ** 2, rel=0.1)
    assert discrepancy_var(rng.normal(0, 0.02, k), se2, v, np.ones(k)) == 0.0


def test_the_pooled_fit_weighs_each_bin_by_its_sample_count():
    """Two bins of the same conditions that disagree: least squares with residuals weighted
    by sqrt(n) puts the prediction at the n-weighted mean of the two observations."""
    model = LiftingLineModel()
    farm = WindFarm.grid(1, 2, spacing_d=6.0)
    wd = np.array([270.0, 270.0])
    yaw = np.zeros((2, 2))
    ref = np.array([0, 0])
    obs = np.array([[1.0, 0.55], [1.0, 0.75]])
    n = np.array([100.0, 400.0])
    kw, sigma0 = fit_pooled(model, farm, wd, 8.0, yaw, ref, obs, n, shared=True)
    pred = reference_ratios(model, farm, wd[:1], 8.0, yaw[:1], ref[:1], kw[None, :],
                            sigma0[None, :])[0, 1]
    assert pred == pytest.approx((100 * 0.55 + 400 * 0.75) / 500, abs=2e-3)


def test_unusable_cells_are_left_out_of_every_score():
    """A cell with a NaN error, a NaN or zero spread is left out; the scores are those of the
    other cells alone, weighted (weights 2 and 3: a weighted mean, not a sum)."""
    e = np.array([0.1, np.nan, 0.2, -0.05, 0.3])
    s = np.array([0.1, 0.1, np.nan, 0.1, 0.0])
    w = np.array([2.0, 1.0, 1.0, 3.0, 5.0])
    got = gaussian_scores(e, s, w)
    want = gaussian_scores(e[[0, 3]], s[[0, 3]], w[[0, 3]])
    assert got == pytest.approx(want)
    assert set(got) == {"coverage_50", "coverage_80", "coverage_90", "crps"}
    one = [gaussian_scores([x], [0.1], [1.0])["crps"] for x in (0.1, -0.05)]
    assert want["crps"] == pytest.approx((2 * one[0] + 3 * one[1]) / 5)


def test_the_discrepancy_leaves_out_unusable_cells_and_is_zero_for_perfect_errors():
    e = np.array([0.3, np.nan, 0.1, 0.2])
    se2 = np.array([0.01, 0.01, np.nan, 0.01])
    v = np.array([0.0, 0.0, 0.0, np.nan])
    w = np.ones(4)
    for fit in ("moment", "crps"):
        assert discrepancy_var(e, se2, v, w, fit=fit) == pytest.approx(
            discrepancy_var(e[:1], se2[:1], v[:1], w[:1], fit=fit))
        assert discrepancy_var(np.zeros(3), np.full(3, 1e-4), np.zeros(3), np.ones(3),
                               fit=fit) == 0.0
    assert np.isnan(discrepancy_var([np.nan], [0.01], [0.0], [1.0]))


# ------------------------------------------------------------------------ the pooled fit
MODEL = LiftingLineModel()
ROW = WindFarm.grid(1, 3, spacing_d=6.0)


def test_reference_ratios_over_a_direction_spread_are_the_gaussian_average():
    """A bin's ratio over a spread of directions is the expectation over a normal of them:
    checked against a dense trapezoid average of the per-direction ratios (the model's own
    powers divided turbine by turbine, not the function under test)."""
    wd, sd = 271.0, 3.0
    yaw = np.array([[5.0, 0.0, 0.0]])
    got = reference_ratios(MODEL, ROW, [wd], 8.0, yaw, [0], 0.05, 0.25, [sd])[0]
    x = np.linspace(-6 * sd, 6 * sd, 2001)
    p = MODEL.turbine_powers(ROW, wd + x, 8.0, np.repeat(yaw, x.size, 0), 0.05, 0.25)
    dens = stats.norm.pdf(x, 0, sd)
    want = integrate.trapezoid((p / p[:, [0]]) * dens[:, None], x, axis=0) / \
        integrate.trapezoid(dens, x)
    np.testing.assert_allclose(got, want, atol=2e-3)
    assert got[0] == pytest.approx(1.0)
    plain = reference_ratios(MODEL, ROW, [wd], 8.0, yaw, [0], 0.05, 0.25)[0]
    p1 = MODEL.turbine_powers(ROW, [wd], 8.0, yaw, 0.05, 0.25)[0]
    np.testing.assert_allclose(plain, p1 / p1[0], rtol=1e-12)


def test_reference_ratios_per_bin_reference_and_clipped_vanes():
    wd = np.array([270.0, 90.0])
    yaw = np.array([[80.0, 0.0, 0.0], [0.0, 0.0, -75.0]])
    ref = np.array([0, 2])                     # the upstream turbine of each bin
    got = reference_ratios(MODEL, ROW, wd, 8.0, yaw, ref, 0.05, 0.25)
    clipped = np.clip(yaw, -60.0, 60.0)
    p = MODEL.turbine_powers(ROW, wd, 8.0, clipped, 0.05, 0.25)
    np.testing.assert_allclose(got, p / p[np.arange(2), ref][:, None], rtol=1e-12)


def test_the_pooled_fit_per_turbine_and_with_missing_bins():
    """Per-turbine parameters (shared=False) are the default; a NaN observation is left out
    (its residual is zero, not a pull toward 0 or 1)."""
    wd = np.array([270.0, 270.0, 270.0])
    yaw = np.zeros((3, 3))
    ref = np.zeros(3, int)
    truth = reference_ratios(MODEL, ROW, wd[:1], 8.0, yaw[:1], ref[:1], 0.07, 0.3)[0]
    obs = np.tile(truth, (3, 1))
    obs[1, 2] = np.nan
    kw, sigma0 = fit_pooled(MODEL, ROW, wd, 8.0, yaw, ref, obs, np.array([50.0, 80.0, 60.0]))
    assert kw.shape == (3,) and sigma0.shape == (3,)
    pred = reference_ratios(MODEL, ROW, wd[:1], 8.0, yaw[:1], ref[:1], kw[None, :],
                            sigma0[None, :])[0]
    np.testing.assert_allclose(pred[1:], truth[1:], atol=2e-3)


def test_fits_at_the_bounds_are_named_and_shrink_weights_are_n_over_n_plus_k():
    from casadi_wake.estimation.pooling import (KW_BOUNDS, SIGMA0_BOUNDS, at_bounds,
                                                shrink_weights)

    assert at_bounds([KW_BOUNDS[1], 0.1], [0.3, SIGMA0_BOUNDS[0]]) == [
        "kw = 0.400 (upper bound)", "sigma0 = 0.050 (lower bound)"]
    assert at_bounds([0.1], [0.3]) == []
    assert at_bounds([KW_BOUNDS[1] - 0.0004], [0.3]) == ["kw = 0.400 (upper bound)"]
    assert at_bounds([KW_BOUNDS[1] - 0.001], [0.3]) == []
    np.testing.assert_allclose(shrink_weights([10.0, 30.0, 0.0], 30.0), [0.25, 0.5, 0.0])
    np.testing.assert_allclose(shrink_weights([10.0, 30.0], 0.0), [1.0, 1.0])
    with pytest.raises(ValueError, match="shrinkage_samples must be >= 0"):
        shrink_weights([10.0], -1.0)


def test_the_shrunk_table_moves_each_bin_toward_the_pooled_fit_by_n_over_n_plus_k():
    import pandas as pd

    from casadi_wake.estimation.pooling import shrink_power_table

    names = list(ROW.names)
    cond = pd.DataFrame(dict(wind_speed_ms=[8.0, 8.0], wind_direction_deg=[270.0, 275.0],
                             reference=[names[0], names[0]], direction_mean_deg=[270.0, 275.0],
                             speed_mean_ms=[8.0, 8.1], direction_std_deg=[2.0, 2.0],
                             n=[10.0, 90.0]))
    obs = {270.0: [1.0, 0.55, 0.5], 275.0: [1.0, 0.8, 0.7]}
    power = pd.DataFrame([dict(wind_speed_ms=8.0, wind_direction_deg=d, turbine=t,
                               power_ratio_mean=obs[d][j], yaw_mean_deg=0.0)
                          for d in obs for j, t in enumerate(names)])
    out, pooled = shrink_power_table(MODEL, ROW, power, cond, k=30.0)
    prior = reference_ratios(MODEL, ROW, cond.direction_mean_deg.to_numpy(),
                             cond.speed_mean_ms.to_numpy(), np.zeros((2, 3)), [0, 0],
                             np.array(pooled["kw"]), np.array(pooled["sigma0"]),
                             cond.direction_std_deg.to_numpy())
    for b, (d, n) in enumerate(zip((270.0, 275.0), (10.0, 90.0))):
        got = out[out.wind_direction_deg == d].set_index("turbine").loc[names]
        want = prior[b] + n / (n + 30.0) * (np.array(obs[d]) - prior[b])
        np.testing.assert_allclose(got.power_ratio_mean, want, rtol=1e-10)
        np.testing.assert_allclose(got.power_ratio_observed, obs[d])
    assert pooled["shrinkage_samples"] == 30.0
