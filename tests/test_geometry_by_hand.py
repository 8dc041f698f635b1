"""The yaw-independent pair terms against their formulas written out with numpy and scipy:
the deflection integral of the paper's rule with a diameter floor, a pair closer than one
diameter, the floor reaching the integral, a mixed-diameter farm as its pairs in each
upstream rotor's diameters, and the packing helpers."""

import numpy as np
import pytest
from scipy.special import erf

from casadi_wake.wake.geometry import (SQRT2PI, deflection_integral, mixed_diameter_pairs,
                                       n_pairs, pair_index, pair_terms, pair_values,
                                       upstream_values)


def _dw(s, kw):
    return 1.0 + kw * np.log1p(np.exp(2.0 * (s - 1.0)))


def _ramp(s):
    return 0.5 * (1.0 + erf(np.sqrt(2.0) * s))


def test_the_papers_rule_with_a_diameter_floor_by_hand():
    x, kw, floor = np.array([3.0, 12.0]), np.array([-0.03, 0.05]), 0.95
    got = deflection_integral(x, kw, "paper", dw_floor=floor)
    for xi, ki, g in zip(x, kw, got):
        s = np.linspace(0.0, xi, 500)
        f = _ramp(s) / np.maximum(_dw(s, ki), floor) ** 2
        assert g == pytest.approx(xi / 499.0 * f.sum(), rel=1e-12)
    # without the floor the narrowing wake integrates to more
    assert deflection_integral(x, kw, "paper")[0] > got[0]
    with pytest.raises(ValueError) as err:
        deflection_integral(x, kw, "simpson")
    assert str(err.value) == "quadrature must be 'accurate', 'gauss' or 'paper', got 'simpson'"


def test_a_pair_half_a_diameter_apart_is_in_the_wake_and_its_terms_by_hand():
    dx, dy = np.array([0.5, 0.0, -1.0, 6.0]), np.array([0.1, 0.0, 0.0, 3.0])
    amp, inv_width, integral = pair_values(dx, dy, 0.05, 0.25)
    d = _dw(0.5, 0.05)
    sig_dw = 0.25 * d
    assert amp[0] == pytest.approx(_ramp(0.5) * (SQRT2PI / 16.0) / sig_dw, rel=1e-12)
    assert inv_width[0] == pytest.approx(1.0 / np.sqrt(2.0) / sig_dw, rel=1e-12)
    assert integral[0] == pytest.approx(deflection_integral(np.array([0.5]), 0.05)[0])
    # side by side, reversed, and outside the footprint (|dy| 3 > (1 + d_w(6)) / 2): no wake
    for k in (1, 2, 3):
        assert (amp[k], inv_width[k], integral[k]) == (0.0, 1.0, 0.0)


def test_the_diameter_floor_reaches_the_pairs_integral():
    dx, dy = np.array([8.0]), np.array([0.0])
    _, _, with_floor = pair_values(dx, dy, -0.04, 0.25, dw_floor=0.9)
    want = deflection_integral(dx, -0.04, dw_floor=0.9)
    assert with_floor[0] == pytest.approx(want[0], rel=1e-12)
    assert with_floor[0] != pytest.approx(pair_values(dx, dy, -0.04, 0.25)[2][0], rel=1e-6)


def test_mixed_diameters_are_the_pairs_in_the_upstream_rotors_diameters():
    dx, dy = np.array([[6.0, 9.0]]), np.array([[0.5, -1.0]])
    d_up, d_down = np.array([[2.0, 0.5]]), np.array([[1.0, 1.5]])
    amp, inv_width, integral, y = mixed_diameter_pairs(dx, dy, d_up, d_down, 0.05, 0.25)
    rho = d_down / d_up
    a0, w0, i0 = pair_values(dx / d_up, dy / d_up, 0.05, 0.25, rho=rho)
    np.testing.assert_allclose(amp, a0 / rho)
    np.testing.assert_allclose(inv_width, w0 * rho)
    np.testing.assert_allclose(integral, i0 / rho)
    np.testing.assert_allclose(y, dy / d_up / rho)
    # equal diameters give pair_values exactly
    e = mixed_diameter_pairs(dx, dy, 1.0, 1.0, 0.05, 0.25)
    for got, want in zip(e, (*pair_values(dx, dy, 0.05, 0.25), dy)):
        np.testing.assert_array_equal(got, want)


def test_pair_terms_with_turbine_diameters_by_hand():
    x_m, y_m = np.array([0.0, 600.0, 1500.0]), np.array([0.0, 30.0, -80.0])
    wd = np.radians([270.0, 280.0])
    kw, sg = np.full((2, 3), 0.05), np.full((2, 3), 0.25)
    # one diameter for every turbine: the common path exactly
    same = pair_terms(x_m, y_m, 100.0, wd, kw, sg, diameter_n=np.full(3, 100.0))
    plain = pair_terms(x_m, y_m, 100.0, wd, kw, sg)
    for name in ("order_sn", "amp_sp", "inv_width_sp", "integral_sp", "y_sp"):
        np.testing.assert_allclose(getattr(same, name), getattr(plain, name), err_msg=name)
    # three diameters: every pair in its own turbines' diameters
    diam = np.array([80.0, 120.0, 100.0])
    got = pair_terms(x_m, y_m, 100.0, wd, kw, sg, diameter_n=diam, footprint=False,
                     quadrature="gauss", dw_floor=0.5)
    i_p, j_p = pair_index(3)
    for s, a in enumerate(wd):
        e, n = x_m / 100.0, y_m / 100.0
        xp = -e * np.sin(a) - n * np.cos(a)
        yp = e * np.cos(a) - n * np.sin(a)
        order = np.argsort(xp, kind="stable")
        np.testing.assert_array_equal(got.order_sn[s], order)
        ds = diam[order] / 100.0
        dx = xp[order][j_p] - xp[order][i_p]
        dy = yp[order][j_p] - yp[order][i_p]
        want = mixed_diameter_pairs(dx, dy, ds[i_p], ds[j_p], 0.05, 0.25, footprint=False,
                                    quadrature="gauss", dw_floor=0.5)
        for got_v, want_v in zip((got.amp_sp[s], got.inv_width_sp[s], got.integral_sp[s],
                                  got.y_sp[s]), want):
            np.testing.assert_allclose(got_v, want_v, rtol=1e-12)
    # a narrowing wake (kw < 0) with a diameter floor: the floor reaches the mixed pairs
    neg = pair_terms(x_m, y_m, 100.0, wd[:1], np.full((1, 3), -0.04), sg[:1], diameter_n=diam,
                     dw_floor=0.9)
    bare = pair_terms(x_m, y_m, 100.0, wd[:1], np.full((1, 3), -0.04), sg[:1], diameter_n=diam)
    order = neg.order_sn[0]
    e, n = x_m / 100.0, y_m / 100.0
    a = wd[0]
    xp, yp = (-e * np.sin(a) - n * np.cos(a))[order], (e * np.cos(a) - n * np.sin(a))[order]
    ds = diam[order] / 100.0
    want = mixed_diameter_pairs(xp[j_p] - xp[i_p], yp[j_p] - yp[i_p], ds[i_p], ds[j_p], -0.04,
                                0.25, dw_floor=0.9)
    np.testing.assert_allclose(neg.integral_sp[0], want[2], rtol=1e-12)
    assert not np.allclose(neg.integral_sp[0], bare.integral_sp[0])
    # the footprint matters for a pair far off the axis: with it that pair carries no wake
    wide = pair_terms(np.array([0.0, 600.0]), np.array([0.0, 400.0]), 100.0, wd[:1],
                      np.full((1, 2), 0.05), np.full((1, 2), 0.25), diameter_n=[80.0, 120.0])
    assert wide.amp_sp[0, 0] == 0.0
    loose = pair_terms(np.array([0.0, 600.0]), np.array([0.0, 400.0]), 100.0, wd[:1],
                       np.full((1, 2), 0.05), np.full((1, 2), 0.25), diameter_n=[80.0, 120.0],
                       footprint=False)
    assert loose.amp_sp[0, 0] > 0.0


def test_the_packing_helpers_by_hand():
    for n in range(0, 6):
        i_p, j_p = pair_index(n)
        assert n_pairs(n) == n * (n - 1) // 2 == i_p.size == j_p.size
        assert type(n_pairs(n)) is int
        for j in range(n):
            for i in range(j):
                p = j * (j - 1) // 2 + i
                assert (i_p[p], j_p[p]) == (i, j)
    a = np.full((2, 3), 0.05)
    v = upstream_values(a, np.array([[0, 1, 2], [2, 1, 0]]), pair_index(3)[0])
    assert type(v) is float and v == 0.05
    b = np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    order = np.array([[0, 1, 2], [2, 1, 0]])
    np.testing.assert_array_equal(upstream_values(b, order, pair_index(3)[0]),
                                  [[0.1, 0.1, 0.2], [0.6, 0.6, 0.5]])
