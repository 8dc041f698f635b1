"""Physical and symmetry properties on seeded random cases."""

import numpy as np
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from conftest import random_farm

SEEDS = range(8)
OPTION_SETS = [dict(), dict(superposition="linear"), dict(footprint=False),
               dict(secondary_steering=False), dict(yaw_mode="ct-prime")]


def case(seed, n_max=7):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, n_max + 1))
    farm = random_farm(rng, n, spread_d=14.0)
    return (rng, farm, float(rng.uniform(0, 360)), rng.uniform(-35, 35, n),
            rng.uniform(0.02, 0.15, n), rng.uniform(0.18, 0.32, n))


def frame(farm, wd):
    a = np.deg2rad(wd)
    e, n = farm.x_m, farm.y_m
    return -e * np.sin(a) - n * np.cos(a), e * np.cos(a) - n * np.sin(a)


def from_frame(xp, yp, wd):
    a = np.deg2rad(wd)
    # inverse of the rotation in frame()
    return -xp * np.sin(a) + yp * np.cos(a), -xp * np.cos(a) - yp * np.sin(a)


@pytest.mark.parametrize("opts", OPTION_SETS)
@pytest.mark.parametrize("seed", SEEDS)
def test_mirror_across_wind_axis(opts, seed):
    m = LiftingLineModel(**opts)
    _, farm, wd, yaw, kw, sig = case(seed)
    xp, yp = frame(farm, wd)
    e, n = from_frame(xp, -yp, wd)
    mirrored = WindFarm(e, n, farm.diameter_m)
    p = m.turbine_powers(farm, wd, 8.0, yaw, kw, sig)
    pm = m.turbine_powers(mirrored, wd, 8.0, -yaw, kw, sig)
    np.testing.assert_allclose(pm, p, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_permutation(model, seed):
    rng, farm, wd, yaw, kw, sig = case(seed)
    perm = rng.permutation(farm.n_turbines)
    shuffled = WindFarm(farm.x_m[perm], farm.y_m[perm], farm.diameter_m)
    p = model.turbine_powers(farm, wd, 8.0, yaw, kw, sig)
    ps = model.turbine_powers(shuffled, wd, 8.0, yaw[perm], kw[perm], sig[perm])
    np.testing.assert_allclose(ps, p[perm], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_rotation_invariance(model, seed):
    rng, farm, wd, yaw, kw, sig = case(seed)
    theta = float(rng.uniform(-180, 180))
    t = np.deg2rad(theta)
    # turning the layout clockwise (compass) by theta and the wind with it changes nothing
    e = farm.x_m * np.cos(t) + farm.y_m * np.sin(t)
    n = -farm.x_m * np.sin(t) + farm.y_m * np.cos(t)
    rotated = WindFarm(e, n, farm.diameter_m)
    p = model.turbine_powers(farm, wd, 8.0, yaw, kw, sig)
    pr = model.turbine_powers(rotated, (wd + theta) % 360.0, 8.0, yaw, kw, sig)
    np.testing.assert_allclose(pr, p, rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize("opts", OPTION_SETS + [dict(power_exponent=2.0)])
def test_single_turbine_cosine_law(opts):
    m = LiftingLineModel(**opts)
    farm = WindFarm([10.0], [-5.0], 80.0)
    yaw = np.linspace(-89.0, 89.0, 37)
    p = m.turbine_powers(farm, np.full(yaw.size, 200.0), 8.0, yaw[:, None])
    np.testing.assert_allclose(p[:, 0], np.cos(np.deg2rad(yaw)) ** m.power_exponent,
                               rtol=1e-13)


@pytest.mark.parametrize("opts", OPTION_SETS)
def test_bounded_and_finite_on_many_conditions(opts):
    """Thousands of random valid conditions in one batched call: no NaN, nothing above the
    free stream, and no turbine faster than the wind."""
    m = LiftingLineModel(**opts)
    rng = np.random.default_rng(123)
    farm = WindFarm.grid(3, 4, 3.0, 100.0)
    s = 3000
    wd = rng.uniform(0, 360, s)
    yaw = rng.uniform(-89.9, 89.9, (s, farm.n_turbines))
    kw = rng.uniform(0.0, 0.4, (s, farm.n_turbines))
    sig = rng.uniform(0.05, 1.0, (s, farm.n_turbines))
    out = m.evaluate(farm, wd, rng.uniform(1, 25, s), yaw, kw, sig)
    assert np.all(np.isfinite(out["power"])) and np.all(np.isfinite(out["ue"]))
    assert out["power"].max() <= 1.0 + 1e-12
    assert out["ue"].max() <= 1.0 + 1e-12 and out["power"].min() >= 0.0
    np.testing.assert_array_less(out["power"], np.cos(np.deg2rad(yaw)) ** m.power_exponent
                                 + 1e-12)


def test_batched_equals_loop(model):
    rng = np.random.default_rng(5)
    farm = random_farm(rng, 5)
    s = 6
    wd = rng.uniform(0, 360, s)
    yaw = rng.uniform(-30, 30, (s, 5))
    kw = rng.uniform(0.03, 0.1, (s, 5))
    batch = model.turbine_powers(farm, wd, 8.0, yaw, kw, 0.25)
    for i in range(s):
        np.testing.assert_allclose(batch[i], model.turbine_powers(farm, wd[i], 8.0, yaw[i],
                                                                  kw[i], 0.25), rtol=1e-14)


def test_wake_losses_and_steering_direction(model):
    """Downstream power drops in a wake, recovers with distance, and yawing the front turbine
    deflects its wake to -y' (to the right looking downstream)."""
    d = 126.0
    p = [model.turbine_powers(WindFarm([0.0, s * d], [0.0, 0.0], d), 270.0, 8.0, [0.0, 0.0],
                              0.05, 0.25)[1] for s in (4, 7, 10)]
    assert p[0] < p[1] < p[2] < 1.0
    # downstream turbine offset 0.3 D to the south (right looking east): yaw > 0 pushes the
    # wake onto it, yaw < 0 away from it
    farm = WindFarm([0.0, 7 * d], [0.0, -0.3 * d], d)
    plus = model.turbine_powers(farm, 270.0, 8.0, [20.0, 0.0], 0.05, 0.25)[1]
    minus = model.turbine_powers(farm, 270.0, 8.0, [-20.0, 0.0], 0.05, 0.25)[1]
    assert plus < minus


def test_speed_independence_with_constant_ct(model):
    farm = WindFarm.grid(2, 3, 5.0)
    a = model.turbine_powers(farm, 275.0, 5.0, np.full(6, 10.0), 0.06, 0.25)
    b = model.turbine_powers(farm, 275.0, 11.0, np.full(6, 10.0), 0.06, 0.25)
    np.testing.assert_allclose(a, b, rtol=1e-14)


def test_footprint_excludes_far_lateral_turbines():
    d = 100.0
    farm = WindFarm([0.0, 5 * d], [0.0, 3 * d], d)  # 3 D to the side, d_w(5) about 1.4
    on = LiftingLineModel(footprint=True).turbine_powers(farm, 270.0, 8.0, [0, 0], 0.05, 0.25)
    off = LiftingLineModel(footprint=False).turbine_powers(farm, 270.0, 8.0, [0, 0], 0.05, 0.25)
    assert on[1] == 1.0 and off[1] < 1.0


@pytest.mark.parametrize("mode", ["clip", "allow"])
def test_negative_kw_modes(mode):
    farm = WindFarm([0.0, 700.0, 1400.0], [0.0, 0.0, 0.0], 100.0)
    m = LiftingLineModel(negative_kw=mode)
    p = m.turbine_powers(farm, 270.0, 8.0, [10.0, 0.0, 0.0], kw=-0.08, sigma0=0.25)
    assert np.all(np.isfinite(p))
    if mode == "clip":
        np.testing.assert_allclose(p, m.turbine_powers(farm, 270.0, 8.0, [10.0, 0.0, 0.0],
                                                       kw=0.0, sigma0=0.25))


def test_jit_compiled_graph_matches_the_virtual_machine():
    import shutil

    if not (shutil.which("gcc") or shutil.which("cc")):
        pytest.skip("no C compiler")
    rng = np.random.default_rng(9)
    farm = random_farm(rng, 4)
    yaw = rng.uniform(-25, 25, (50, 4))
    wd = rng.uniform(0, 360, 50)
    a = LiftingLineModel().farm_power_gradient(farm, wd, 8.0, yaw, 0.05, 0.25)
    b = LiftingLineModel(jit=True).farm_power_gradient(farm, wd, 8.0, yaw, 0.05, 0.25)
    assert b[0] == pytest.approx(a[0], rel=1e-13)
    np.testing.assert_allclose(b[1], a[1], rtol=1e-11, atol=1e-14)
