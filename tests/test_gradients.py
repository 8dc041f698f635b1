"""Exact (AD) gradients against central finite differences."""

import numpy as np
import pytest

from conftest import random_farm

H_DEG = 1e-3


def central_fd(model, farm, wd, yaw, kw, sigma0, weights=None):
    grad = np.zeros_like(yaw)
    for idx in np.ndindex(yaw.shape):
        up, dn = yaw.copy(), yaw.copy()
        up[idx] += H_DEG
        dn[idx] -= H_DEG
        pu = model.turbine_powers(farm, wd, 8.0, up, kw, sigma0)
        pd = model.turbine_powers(farm, wd, 8.0, dn, kw, sigma0)
        w = 1.0 if weights is None else weights[:, None]
        grad[idx] = np.sum(w * (pu - pd)) / (2 * H_DEG)
    return grad


def assert_close(ad, fd):
    scale = np.max(np.abs(fd))
    assert scale > 0
    np.testing.assert_allclose(ad, fd, rtol=1e-5, atol=1e-5 * scale)


@pytest.mark.parametrize("seed", range(6))
def test_gradient_single_condition(model, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 8))
    farm = random_farm(rng, n, spread_d=15.0)
    wd = float(rng.uniform(0, 360))
    yaw = rng.uniform(-30, 30, n)
    kw = rng.uniform(0.03, 0.12, n)
    sigma0 = rng.uniform(0.2, 0.3, n)
    val, grad = model.farm_power_gradient(farm, wd, 8.0, yaw, kw, sigma0)
    assert np.isclose(val, model.turbine_powers(farm, wd, 8.0, yaw, kw, sigma0).sum())
    assert_close(grad, central_fd(model, farm, wd, yaw, kw, sigma0))


@pytest.mark.parametrize("options", [
    dict(superposition="linear"), dict(secondary_steering=False), dict(footprint=False),
    dict(yaw_mode="ct-prime"), dict(quadrature="paper"), dict(deflection_gain=2.5),
])
def test_gradient_options(options):
    from casadi_wake import LiftingLineModel

    m = LiftingLineModel(**options)
    rng = np.random.default_rng(42)
    farm = random_farm(rng, 5, spread_d=12.0)
    yaw = rng.uniform(-25, 25, 5)
    _, grad = m.farm_power_gradient(farm, 250.0, 8.0, yaw, 0.06, 0.25)
    assert_close(grad, central_fd(m, farm, 250.0, yaw, 0.06, 0.25))


def test_gradient_batched_weighted(model):
    rng = np.random.default_rng(7)
    farm = random_farm(rng, 4, spread_d=10.0)
    s = 5
    wd = 270 + rng.uniform(-10, 10, s)
    yaw = rng.uniform(-20, 20, (s, 4))
    w = rng.dirichlet(np.ones(s))
    val, grad = model.farm_power_gradient(farm, wd, 8.0, yaw, 0.05, 0.22, weights=w)
    assert grad.shape == (s, 4)
    p = model.turbine_powers(farm, wd, 8.0, yaw, 0.05, 0.22)
    assert np.isclose(val, np.sum(w[:, None] * p))
    assert_close(grad, central_fd(model, farm, wd, yaw, 0.05, 0.22, weights=w))
