"""Like-for-like with FLORIS (issue 22): rotor-averaged shear, FLORIS's linear reading of a
turbine table, the free stream within 0.05 %, and farms of two rotor diameters checked against
hand computations of the spec's equations (scipy quadrature, not the package's helpers)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import integrate, special

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.energy import WindRose, aep_table
from casadi_wake.wake.geometry import pair_terms
from casadi_wake.wake.turbine import Turbine, floris_library_yaml, rotor_speed_factor

floris = pytest.importorskip("floris")


@pytest.fixture(scope="module")
def nrel():
    return Turbine.from_floris_yaml(floris_library_yaml("nrel_5MW"))


def test_rotor_speed_factor_is_the_cubic_mean_over_floris_rotor_points():
    # by hand: NREL 5 MW, D 126, hub 90 m, points at 90 -+ 31.5 m, alpha 0.12
    z = np.array([58.5, 90.0, 121.5])
    hand = np.cbrt(np.mean((z / 90.0) ** 0.36))
    assert rotor_speed_factor(126.0, 90.0, 0.12, 3, 90.0) == pytest.approx(hand, rel=1e-12)
    assert hand == pytest.approx(0.99671, abs=1e-5)
    assert rotor_speed_factor(126.0, 90.0, 0.12, 1, 90.0) == 1.0       # the hub alone
    assert rotor_speed_factor(126.0, 90.0, 0.0, 5, 90.0) == 1.0        # no shear
    assert rotor_speed_factor(126.0, 120.0, 0.2, 1, 90.0) == pytest.approx((120 / 90) ** 0.2)


def test_linear_reading_is_floris_interpolation_away_from_the_corners(nrel):
    u = np.asarray(nrel.wind_speed_ms)
    mid = 0.5 * (u[1:] + u[:-1])                           # interval midpoints: no corner
    ok = np.diff(u) > 0.2
    assert np.allclose(nrel.power(mid[ok]), np.interp(mid[ok], u, nrel.power_kw), rtol=1e-12)
    assert np.allclose(nrel.power(u), nrel.power_kw, rtol=1e-12)   # exact at the table
    pchip = dataclasses.replace(nrel, interpolation="pchip")
    assert pchip.key != nrel.key                           # the graph cache tells them apart


@pytest.mark.parametrize("name", ["nrel_5MW", "iea_15MW"])
def test_free_stream_aep_equals_floris_within_0_05_percent(name):
    """A Weibull(8, 2) rose over 3-25 m/s: this model's free stream (FLORIS's rotor averaging
    of its shear, its linear table) against FLORIS without wakes, at the same Gauss nodes."""
    from casadi_wake.bridges.floris import evaluate_in_floris, floris_model_for

    t = Turbine.from_floris_yaml(floris_library_yaml(name))
    farm = WindFarm.grid(1, 3, 7.0, turbine=t)
    speeds = np.arange(3.0, 26.0)
    w = (2 / 8) * (speeds / 8) * np.exp(-(speeds / 8) ** 2)
    rose = WindRose(np.array([0.0]), speeds, (w / w.sum())[None, :], 180.0, 0.5)
    model = LiftingLineModel(power_exponent=1.88, shear_exponent=0.12, rotor_points=3)
    ours = aep_table(model, farm, rose, {"zero": np.zeros((1, speeds.size, 3))}, n_boot=0)
    fl = evaluate_in_floris({"zero": np.zeros((1, speeds.size, 3))}, floris_model_for(farm),
                            rose)
    a, b = ours.aep_free_stream_mwh.iloc[0], fl.aep_free_stream_mwh.iloc[0]
    assert abs(a / b - 1) < 5e-4, (a, b)
    # and the rotor averaging is what closes the gap: the hub speed alone is ~1 % high
    hub = aep_table(LiftingLineModel(power_exponent=1.88), farm, rose,
                    {"zero": np.zeros((1, speeds.size, 3))}, n_boot=0)
    assert hub.aep_free_stream_mwh.iloc[0] / b - 1 > 4e-3


def _hand_ue(ct, x, y, rho, kw=0.05, s0=0.25, gamma=0.0):
    """The spec's line-averaged deficit of one free-stream wake at a rotor rho times as wide,
    lengths in the upstream rotor's diameters, by quadrature over the downstream rotor."""
    cos2 = np.cos(gamma) ** 2
    a = 0.5 * (1 - np.sqrt(1 - ct * cos2))
    dw = lambda s: 1 + kw * np.log1p(np.exp(2 * (s - 1)))        # noqa: E731
    r = lambda s: 0.5 * (1 + special.erf(np.sqrt(2) * s))       # noqa: E731
    tilt = 0.25 * ct * cos2 * np.sin(gamma)
    yc = -tilt * integrate.quad(lambda s: r(s) / dw(s) ** 2, 0, x, epsabs=1e-13)[0]
    g = lambda yy: (2 * a * r(x) / dw(x) ** 2 / (8 * s0 ** 2)       # noqa: E731
                    * np.exp(-(yy - yc) ** 2 / (2 * s0 ** 2 * dw(x) ** 2)))
    return 1 - integrate.quad(g, y - rho / 2, y + rho / 2, epsabs=1e-13)[0] / rho


@pytest.mark.parametrize("rho, gamma_deg", [(2.0, 0.0), (2.0, 20.0), (0.5, -15.0)])
def test_two_rotor_diameters_against_a_hand_computation(nrel, rho, gamma_deg):
    other = dataclasses.replace(nrel, name="other", rotor_diameter_m=rho * nrel.rotor_diameter_m,
                                notes=())
    d1 = nrel.rotor_diameter_m
    farm = WindFarm(np.array([0.0, 6 * d1]), np.array([0.0, 0.3 * d1]), d1,
                    turbines=[nrel, other])
    assert farm.mixed_diameters
    m = LiftingLineModel(power_exponent=1.88, yaw_mode="ct")
    out = m.evaluate(farm, 270.0, 8.0, [gamma_deg, 0.0], 0.05, 0.25)
    ct = min(float(nrel.thrust_coefficient[np.searchsorted(nrel.wind_speed_ms, 8.0)]), 0.96)
    # wind from the west: x east, y (left looking downstream) north
    hand = _hand_ue(ct, 6.0, 0.3, rho, gamma=np.deg2rad(gamma_deg))
    assert out["ue"][0, 1] == pytest.approx(hand, rel=1e-9)
    # the big rotor upstream: its wake in its own diameters (6 / rho of them away)
    rev = WindFarm(np.array([0.0, 6 * d1]), np.array([0.0, 0.3 * d1]), d1,
                   turbines=[other, nrel])
    ct2 = min(float(other.thrust_coefficient[np.searchsorted(other.wind_speed_ms, 8.0)]), 0.96)
    got = m.evaluate(rev, 270.0, 8.0, [0.0, 0.0], 0.05, 0.25)["ue"][0, 1]
    assert got == pytest.approx(_hand_ue(ct2, 6.0 / rho, 0.3 / rho, 1 / rho), rel=1e-9)


def test_equal_diameters_through_the_mixed_path_give_the_single_diameter_result():
    rng = np.random.default_rng(3)
    x, y = rng.uniform(0, 3000, 8), rng.uniform(0, 3000, 8)
    wd = np.deg2rad(np.array([250.0, 270.0, 301.7]))
    kw, sg = np.full((3, 8), 0.06), np.full((3, 8), 0.3)
    one = pair_terms(x, y, 126.0, wd, kw, sg)
    both = pair_terms(x, y, 126.0, wd, kw, sg, diameter_n=np.full(8, 126.0))
    for a, b in zip(one.__dict__.values(), both.__dict__.values()):
        assert np.array_equal(a, b)


def test_mixed_diameter_farm_optimises_and_round_trips_to_floris(nrel):
    from casadi_wake import solve_setpoints
    from casadi_wake.bridges.floris import farm_from_floris, floris_model_for

    iea = Turbine.from_floris_yaml(floris_library_yaml("iea_15MW"))
    d = nrel.rotor_diameter_m
    farm = WindFarm(np.array([0.0, 7 * d, 14 * d]), np.zeros(3), d,
                    turbines=[nrel, iea, nrel])
    m = LiftingLineModel(power_exponent=1.88)
    res = solve_setpoints(m, farm, 270.0, 8.0, 0.05, 0.25)
    assert res.success and res.expected_power > m.turbine_powers(
        farm, 270.0, 8.0, np.zeros(3), 0.05, 0.25).sum()
    fm = floris_model_for(farm)          # mixed hub heights: the mean as reference height
    assert fm.core.flow_field.reference_wind_height == pytest.approx(farm.reference_height_m)
    back = farm_from_floris(fm)
    assert [t.rotor_diameter_m for t in back.turbines] == [d, iea.rotor_diameter_m, d]
