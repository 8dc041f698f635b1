"""Spec section 4: reference numbers from running the authors' code."""

import numpy as np
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.wake.geometry import deflection_integral, wake_diameter

PAIR = WindFarm(x_m=[0.0, 882.0], y_m=[0.0, 0.0], diameter_m=126.0)  # 7 D along 270 deg
ROW = WindFarm(x_m=[0.0, 882.0, 1764.0], y_m=[0.0, 0.0, 0.0], diameter_m=126.0)


def rel(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b)) / np.abs(np.asarray(b)))


def test_hand_check_zero_yaw():
    assert rel(wake_diameter(7.0, 0.1), 2.2000006) < 1e-7
    assert rel(deflection_integral(np.array([7.0]), 0.1), 3.4128752) < 1e-7


@pytest.mark.parametrize("yaw, p1, p2, ue2", [
    (0.0, 1.00000000, 0.54863005, 0.81864045),
    (20.0, 0.85598182, 0.62503999, 0.85500621),
])
def test_two_turbines_paper_rule(paper_model, yaw, p1, p2, ue2):
    out = paper_model.evaluate(PAIR, 270.0, 8.0, [yaw, 0.0], kw=0.1, sigma0=0.25)
    assert rel(out["power"][0], [p1, p2]) < 1e-7
    assert rel(out["ue"][0, 1], ue2) < 1e-7


def test_two_turbines_accurate_quadrature(model):
    p = model.turbine_powers(PAIR, 270.0, 8.0, [20.0, 0.0], kw=0.1, sigma0=0.25)
    assert rel(p, [0.85598182, 0.62499778]) < 1e-7
    p0 = model.turbine_powers(PAIR, 270.0, 8.0, [0.0, 0.0], kw=0.1, sigma0=0.25)
    assert rel(p0, [1.0, 0.54863005]) < 1e-7


@pytest.mark.parametrize("model_fixture, yc_ref", [("paper_model", -0.19353632),
                                                    ("model", -0.19326135)])
def test_wake_centre_at_7d(request, model_fixture, yc_ref):
    m = request.getfixturevalue(model_fixture)
    out = m.evaluate(PAIR, 270.0, 8.0, [20.0, 0.0], kw=0.1, sigma0=0.25)
    integral = deflection_integral(np.array([7.0]), 0.1, m.quadrature)[0]
    assert rel(-out["tilt"][0, 0] * integral, yc_ref) < 1e-7


@pytest.mark.parametrize("superposition, secondary, ref", [
    ("linear", False, [0.85598182, 0.60157039, 0.45600101, 1.91355322]),
    ("linear", True, [0.85598182, 0.60157039, 0.46312800, 1.92068021]),
    ("modified-linear", False, [0.85598182, 0.60157039, 0.50145764, 1.95900985]),
    ("modified-linear", True, [0.85598182, 0.60157039, 0.50933662, 1.96688883]),
])
def test_three_in_line(superposition, secondary, ref):
    m = LiftingLineModel(superposition=superposition, secondary_steering=secondary,
                         quadrature="paper")
    p = m.turbine_powers(ROW, 270.0, 8.0, [20.0, 10.0, 0.0], kw=0.1, sigma0=0.25)
    assert rel(np.append(p, p.sum()), ref) < 1e-7


def test_accurate_quadrature_against_adaptive():
    from scipy.integrate import quad

    from casadi_wake.wake.geometry import ramp

    for x in (0.4, 3.0, 7.0, 25.0, 120.0):
        for kw in (0.0, 0.03, 0.1, 0.3):
            f = lambda s: ramp(s) / wake_diameter(s, kw) ** 2  # noqa: E731
            ref = quad(f, 0, x, epsabs=0, epsrel=1e-13, limit=500, points=[1.0, 4.0]
                       if x > 4 else None)[0]
            assert rel(deflection_integral(np.array([x]), kw), ref) < 1e-10


def test_per_kw_deflection_tables_match_the_gauss_rule():
    """The O(1)-per-pair deflection integral (cached panel polynomials per k_w and a closed-form
    far field) agrees with the per-pair composite Gauss-Legendre rule to 1e-9 relative (issue
    12's bound; measured about 2.5e-13), across the 12 D near/far seam, and negative k_w fall
    back to the per-pair rule."""
    from casadi_wake.wake.deflection import X_FAR, integral_by_kw
    from casadi_wake.wake.geometry import deflection_integral

    rng = np.random.default_rng(4)
    x = np.concatenate([rng.uniform(1e-3, 300.0, 4000), rng.uniform(1e-3, 14.0, 4000),
                        [X_FAR - 1e-9, X_FAR, X_FAR + 1e-9, 4.0, 1.0]])
    for kw in (0.0, 0.02, 0.08, 0.25, 0.4):
        k = np.full(x.shape, kw)
        ref = deflection_integral(x, k, "gauss")
        np.testing.assert_allclose(integral_by_kw(x, k), ref, rtol=1e-9, atol=0)
        # a subset: the same tables, the same numbers
        np.testing.assert_allclose(integral_by_kw(x[::200], k[::200]), ref[::200], rtol=1e-9)
    k = rng.choice([-0.02, 0.03, 0.1], x.size)
    fast = deflection_integral(x, k)                  # dispatches: tables for k >= 0
    ref = deflection_integral(x, k, "gauss", dw_floor=0.05)
    np.testing.assert_allclose(fast, deflection_integral(x, k, "gauss"), rtol=1e-9)
    assert np.all(np.isfinite(ref))
