"""Scenario-set builders: quadrature exactness, weights, shapes, seeds, bad input."""

import numpy as np
import pytest
from scipy import stats

from casadi_wake import ScenarioSet


def test_uniform_direction_equal_rule_is_linspace():
    sc = ScenarioSet.uniform_direction(half_width_deg=5.0, n=9)
    np.testing.assert_allclose(sc.direction_offset_deg, np.linspace(-5, 5, 9))
    np.testing.assert_allclose(sc.weights, np.full(9, 1 / 9))


@pytest.mark.parametrize("n", [1, 2, 5, 8])
def test_gauss_legendre_direction_integrates_polynomials(n):
    h = 7.0
    sc = ScenarioSet.uniform_direction(h, n, rule="gauss-legendre")
    for deg in range(2 * n):
        exact = 0.0 if deg % 2 else h**deg / (deg + 1)  # mean of x^deg over U(-h, h)
        got = np.dot(sc.weights, sc.direction_offset_deg**deg)
        assert got == pytest.approx(exact, rel=1e-12, abs=1e-13 * h**deg)


def test_gauss_hermite_yaw_error_moments():
    sc = ScenarioSet.gaussian_yaw_error(mean_deg=0.4, sd_deg=5.6, n=5)
    e = sc.yaw_error_deg[:, 0]
    assert np.dot(sc.weights, e) == pytest.approx(0.4, rel=1e-12)
    assert np.dot(sc.weights, (e - 0.4) ** 2) == pytest.approx(5.6**2, rel=1e-12)
    assert np.dot(sc.weights, (e - 0.4) ** 4) == pytest.approx(3 * 5.6**4, rel=1e-12)


def test_independent_yaw_error_is_seeded_qmc():
    a = ScenarioSet.gaussian_yaw_error(0.0, 5.0, 256, independent=True, n_turbines=4, seed=3)
    b = ScenarioSet.gaussian_yaw_error(0.0, 5.0, 256, independent=True, n_turbines=4, seed=3)
    c = ScenarioSet.gaussian_yaw_error(0.0, 5.0, 256, independent=True, n_turbines=4, seed=4)
    assert a.yaw_error_deg.shape == (256, 4)
    np.testing.assert_array_equal(a.yaw_error_deg, b.yaw_error_deg)
    assert not np.array_equal(a.yaw_error_deg, c.yaw_error_deg)
    assert np.abs(a.yaw_error_deg.mean(0)).max() < 0.3
    np.testing.assert_allclose(a.yaw_error_deg.std(0), 5.0, rtol=0.05)
    # quasi-random: far more uniform than iid draws in probability space
    assert np.abs(np.corrcoef(a.yaw_error_deg.T) - np.eye(4)).max() < 0.1


def test_weibull_speed_nodes_and_weights():
    sc = ScenarioSet.weibull_speed(shape=3.8, scale_ms=7.0, low_ms=6.0, high_ms=8.0, n=6)
    assert np.all((sc.wind_speed_ms > 6) & (sc.wind_speed_ms < 8))
    assert sc.weights.sum() == pytest.approx(1.0)
    # the weighted mean equals the truncated distribution's mean
    dist = stats.weibull_min(3.8, scale=7.0)
    from scipy.integrate import quad

    mean = quad(lambda u: u * dist.pdf(u), 6, 8)[0] / (dist.cdf(8) - dist.cdf(6))
    assert np.dot(sc.weights, sc.wind_speed_ms) == pytest.approx(mean, rel=1e-9)


def test_tensor_product_weights_and_fields():
    a = ScenarioSet.uniform_direction(5.0, 3)
    b = ScenarioSet.parameters(kw=[0.03, 0.05], sigma0=[0.2, 0.3], weights=[0.25, 0.75])
    c = ScenarioSet.gaussian_yaw_error(0.0, 3.0, 3)
    abc = a * b * c
    assert abc.n == 18 and abc.weights.sum() == pytest.approx(1.0)
    assert set(abc.set_fields()) == {"direction_offset_deg", "kw", "sigma0", "yaw_error_deg"}
    # marginal of kw keeps its masses
    assert abc.weights[abc.kw[:, 0] == 0.05].sum() == pytest.approx(0.75)


def test_from_samples_equal_weights():
    sc = ScenarioSet.from_samples(direction_offset_deg=[-1.0, 0.0, 2.0],
                                  kw=np.full((3, 2), 0.04))
    np.testing.assert_allclose(sc.weights, 1 / 3)
    assert sc.kw.shape == (3, 2)


@pytest.mark.parametrize("make, words", [
    (lambda: ScenarioSet(np.array([0.5, 0.6])), ["sum to one"]),
    (lambda: ScenarioSet(np.array([1.5, -0.5])), ["non-negative", "-0.5"]),
    (lambda: ScenarioSet(np.array([0.5, 0.5]), direction_offset_deg=[1.0, 2.0, 3.0]),
     ["direction_offset_deg", "(3,)"]),
    (lambda: ScenarioSet.parameters(kw=[0.1, 0.2], sigma0=[0.2]), ["kw", "sigma0"]),
    (lambda: ScenarioSet.uniform_direction(-1.0, 3), ["half_width_deg", "-1"]),
    (lambda: ScenarioSet.uniform_direction(1.0, 0), ["n", "0"]),
    (lambda: ScenarioSet.uniform_direction(1.0, 3, rule="simpson"), ["rule", "simpson"]),
    (lambda: ScenarioSet.weibull_speed(2.0, 7.0, 8.0, 6.0, 3), ["low_ms", "high_ms"]),
    (lambda: ScenarioSet.gaussian_yaw_error(0, 1, 4, independent=True), ["n_turbines"]),
    (lambda: ScenarioSet.uniform_direction(5.0, 3) * ScenarioSet.uniform_direction(2.0, 2),
     ["direction_offset_deg"]),
    (lambda: ScenarioSet.from_samples(speed=[1.0]), ["unknown", "speed"]),
])
def test_bad_scenarios(make, words):
    with pytest.raises(ValueError) as err:
        make()
    for w in words:
        assert w in str(err.value)


def test_held_nacelle_deviations_shift_direction_and_every_misalignment_alike():
    d = np.array([-4.0, 0.5, 3.0])
    r = ScenarioSet.held_nacelle(d).resolve(4, 270.0, 8.0, 0.05, 0.25)
    np.testing.assert_array_equal(r["wind_direction_deg"], 270.0 + d)
    np.testing.assert_array_equal(r["yaw_error_deg"], np.repeat(d[:, None], 4, 1))
    np.testing.assert_allclose(r["weights"], 1 / 3)
    w = ScenarioSet.held_nacelle(d, weights=np.array([0.2, 0.5, 0.3])).weights
    np.testing.assert_allclose(w, [0.2, 0.5, 0.3])
    with pytest.raises(ValueError, match="direction_offset_deg"):
        ScenarioSet.held_nacelle([1.0, np.nan])


def test_steering_response_nodes_moments_and_limits():
    s = ScenarioSet.steering_response(2.0, 0.5)
    assert s.weights @ s.deflection_gain == pytest.approx(2.0)
    assert s.weights @ (s.deflection_gain - 2.0) ** 2 == pytest.approx(0.25)
    one = ScenarioSet.steering_response(1.5, 0.0)
    assert one.n == 1 and one.deflection_gain[0] == 1.5
    # a node below zero deflection is held at zero with its mass
    low = ScenarioSet.steering_response(0.2, 1.0)
    assert low.deflection_gain.min() == 0.0 and low.weights.sum() == pytest.approx(1.0)
    for mean, sd in ((-0.1, 0.2), (1.0, -0.2)):
        with pytest.raises(ValueError, match="mean >= 0 and sd >= 0"):
            ScenarioSet.steering_response(mean, sd)
