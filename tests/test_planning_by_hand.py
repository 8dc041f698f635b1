"""The package's controllers' steps against direct computations: fixed, filtered and refitted
parameters as their modes say, the filter's observation and its variance with a single
minute, the plan's set-points and report against IPOPT and the model called directly."""

import numpy as np
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.closedloop import planning as pl
from casadi_wake.closedloop.planning import Deterministic, StochasticParameters
from casadi_wake.closedloop.window import WindowStats
from casadi_wake.control.setpoints import solve_setpoints
from casadi_wake.wake.scenarios import ScenarioSet

FARM = WindFarm.grid(1, 3, spacing_d=7.0)
MODEL = LiftingLineModel()


def _window(n_t=600, power=None):
    st = WindowStats(direction_deg=np.full(3, 270.0), speed_ms=8.0,
                     direction_dev_deg=np.sin(np.arange(n_t) / 30.0) * 2.0,
                     speed_samples_ms=np.full(n_t, 8.0), gamma_mean_deg=np.zeros(3),
                     power_ratio_mean=np.array([1.0, 1.7, 0.5]),
                     power_ratio_std=np.array([0.1, 0.2, 0.3]))
    if power is not None:
        st.power_mn, st.aligned_power_mn = power, power
    return st


def test_fixed_parameters_are_the_given_ones():
    c = Deterministic(FARM, MODEL, 0, parameters="fixed", kw=0.07, sigma0=0.3)
    kw, sig, scen, gain, diag = c._parameters(_window(), 0)
    np.testing.assert_array_equal(kw, np.full(3, 0.07))
    np.testing.assert_array_equal(sig, np.full(3, 0.3))
    assert scen is None and gain == MODEL.deflection_gain and diag == {}
    with pytest.raises(ValueError) as err:
        Deterministic(FARM, MODEL, 0, parameters="FIXED")
    assert str(err.value) == "parameters must be one of filter, refit, fixed, got 'FIXED'"


def test_the_filters_parameter_scenarios_are_its_own():
    m = 5
    power = np.tile([1.0, 0.6, 0.5], (m, 1)) * (1 + 0.01 * np.arange(m))[:, None]
    c = StochasticParameters(FARM, MODEL, 0, n_param_scenarios=3)
    kw, sig, scen, gain, diag = c._parameters(_window(power=power), 0)
    s2, g2 = c._filter.scenarios(3)
    assert scen.n == s2.n == 3
    np.testing.assert_allclose(scen.kw, s2.kw)
    assert gain == g2
    k, s, _ = c._filter.mean()
    np.testing.assert_allclose(kw, np.full(3, k))
    np.testing.assert_allclose(sig, np.full(3, s))
    assert diag["n_observations"] == 2


def test_a_refit_eats_the_windows_ratios_clipped_and_the_references_spread_zeroed(monkeypatch):
    seen = {}

    class Est:
        kw_mean, sigma0_mean = np.full(3, 0.05), np.full(3, 0.2)

        def scenario_set(self):
            return "scenarios"

    def fake(model, farm, direction, speed, gamma, ratio, std, n_scenarios, seed, settings):
        seen.update(direction=direction, speed=speed, gamma=gamma, ratio=ratio, std=std,
                    n=n_scenarios, seed=seed, settings=settings)
        return Est()

    monkeypatch.setattr(pl, "estimate_parameters", fake)
    c = Deterministic(FARM, MODEL, 1, parameters="refit", kw=0.07, sigma0=0.3, seed=4)
    kw, sig, scen, gain, _ = c._parameters(_window(), 2)
    np.testing.assert_array_equal(seen["ratio"], [1.0, 1.5, 0.5])        # clipped at 1.5
    np.testing.assert_array_equal(seen["std"], [0.1, 0.0, 0.3])          # the reference's 0
    assert seen["n"] == 1 and seen["seed"] == 6 and seen["speed"] == 8.0
    assert (seen["settings"].prior_kw, seen["settings"].prior_sigma0) == (0.07, 0.3)
    assert scen is None and gain == MODEL.deflection_gain
    np.testing.assert_array_equal(kw, 0.05)
    p = StochasticParameters(FARM, MODEL, 1, parameters="refit", n_param_scenarios=4)
    _, _, scen, _, _ = p._parameters(_window(), 0)
    assert seen["n"] == 4 and scen == "scenarios"


def test_a_failed_refit_falls_back_to_the_prior(monkeypatch):
    def fails(*a, **k):
        raise pl.EstimationError("no")

    monkeypatch.setattr(pl, "estimate_parameters", fails)
    c = Deterministic(FARM, MODEL, 1, parameters="refit", kw=0.07, sigma0=0.3)
    kw, sig, scen, gain, diag = c._parameters(_window(), 0)
    np.testing.assert_array_equal(kw, 0.07)
    np.testing.assert_array_equal(sig, 0.3)
    assert scen is None and diag == {}


@pytest.fixture()
def seen(monkeypatch):
    """What the filter's analysis is given: the observations, their variance and the
    prediction of one member (kw 0.06, sigma0 0.25, gain 1)."""
    record = {}
    real = pl.ParameterFilter.analyse

    def spy(self, y, var, predict):
        record.update(y=y, var=var, pred=predict(np.array([[0.06, 0.25, 1.0]])))
        return real(self, y, var, predict)

    monkeypatch.setattr(pl.ParameterFilter, "analyse", spy)
    return record


def test_the_filters_observation_with_one_minute(seen):
    power = np.array([[0.5, 0.3, 0.25]])
    c = Deterministic(FARM, MODEL, 0)
    diag = c.observe(_window(power=power))
    np.testing.assert_allclose(seen["y"], [0.6, 0.5])
    np.testing.assert_allclose(seen["var"], [0.05 ** 2, 0.05 ** 2])
    # the prediction: the waked turbines over the free one, over the direction nodes
    d = pl.quantile_nodes(_window().direction_dev_deg, 9)
    p = MODEL.turbine_powers(FARM, 270.0 + d, 8.0, np.zeros((9, 3)) + d[:, None], 0.06, 0.25)
    ref = (p[:, [0]] / np.cos(np.radians(d))[:, None] ** MODEL.power_exponent).mean()
    np.testing.assert_allclose(seen["pred"][0], p[:, 1:].mean(0) / ref, rtol=1e-10)
    assert list(diag["free"]) == [0] and diag["n_observations"] == 2


def test_the_plan_is_ipopts_and_its_report_the_models():
    c = Deterministic(FARM, MODEL, 2, parameters="fixed", kw=0.07, sigma0=0.3)
    st = _window()
    st.direction_deg = np.full(3, 273.0)
    assert st.mean_direction_deg == pytest.approx(273.0)
    gamma, heading, info = c.plan(st, np.full(3, 273.0), 600.0, 0, None)
    res = solve_setpoints(MODEL, FARM, [273.0, 273.0], 8.0, np.full(3, 0.07), np.full(3, 0.3),
                          scenarios=[ScenarioSet.deterministic()] * 2,
                          yaw_bounds_deg=c._bounds(), dt_s=[60.0, 540.0],
                          rate_limit_deg_s=c.rate_deg_s, nacelle_deg=np.full(3, 273.0),
                          yaw_prev_deg=None)
    np.testing.assert_allclose(gamma[:2], res.yaw_deg[-1][:2], atol=1e-6)
    assert gamma[2] == 0.0 and np.abs(gamma[:2]).max() > 1.0
    np.testing.assert_array_equal(heading, st.direction_deg)
    p = MODEL.turbine_powers(FARM, 273.0, 8.0, gamma, 0.07, 0.3)
    p0 = MODEL.turbine_powers(FARM, 273.0, 8.0, np.zeros(3), 0.07, 0.3)
    assert info["predicted_gain"] == pytest.approx(p[:2].sum() / p0[:2].sum() - 1, rel=1e-9)
    assert info["status"] == res.status and info["n_scenarios"] == 1
    assert info["expected_power"] == pytest.approx(res.expected_power, rel=1e-6)
    assert (info["kw"], info["sigma0"], info["deflection_gain"]) == (0.07, 0.3, 1.0)
    assert info["n_observations"] == 0 and "kw_sd_log" not in info


def test_the_predicted_gain_over_held_nacelle_scenarios_by_hand():
    c = Deterministic(FARM, MODEL, 2)
    sets = ScenarioSet.held_nacelle(np.array([-3.0, 0.0, 3.0]))
    gamma = np.array([15.0, 8.0, 0.0])
    got = c.predicted_gain(sets, 272.0, 8.0, np.full(3, 0.06), np.full(3, 0.25), 1.0, gamma)
    on = off = 0.0
    for d in (-3.0, 0.0, 3.0):           # the direction and every misalignment move by d
        on += MODEL.turbine_powers(FARM, 272.0 + d, 8.0, gamma + d, 0.06, 0.25)[:2].sum()
        off += MODEL.turbine_powers(FARM, 272.0 + d, 8.0, np.zeros(3) + d, 0.06, 0.25)[:2].sum()
    assert got == pytest.approx(on / off - 1.0, rel=1e-9)


def test_the_filter_reads_its_free_turbines_with_its_own_kw_and_divides_by_them(seen):
    """B sits 7 D behind A and 2.5 D to the side: outside A's wake at the filter's kw (0.06),
    inside a wake as wide as kw = 0.25 would make it; in kW (turbine curves) the free
    turbines' aligned-equivalent power is far from one, so the prediction's division shows."""
    from casadi_wake.wake.turbine import Turbine, floris_library_yaml

    nrel = Turbine.from_floris_yaml(floris_library_yaml("nrel_5MW"))
    d = nrel.rotor_diameter_m
    farm = WindFarm([0.0, 7 * d, 14 * d], [0.0, 2.5 * d, 0.0], d, turbines=nrel)
    model = LiftingLineModel(power_exponent=1.88)
    c = Deterministic(farm, model, 0)
    power = np.array([[1500.0, 1500.0, 900.0]])
    diag = c.observe(_window(power=power))
    assert list(diag["free"]) == [0, 1] and list(diag["observed_turbines"]) == [2]
    dn = pl.quantile_nodes(_window().direction_dev_deg, 9)
    p = model.turbine_powers(farm, 270.0 + dn, 8.0, np.zeros((9, 3)) + dn[:, None], 0.06, 0.25)
    ref = (p[:, :2] / np.cos(np.radians(dn))[:, None] ** 1.88).mean(1).mean()
    np.testing.assert_allclose(seen["pred"][0], [p[:, 2].mean() / ref], rtol=1e-10)
