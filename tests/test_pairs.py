"""Pruned pair structures: the graph keeps only pairs that can interact, with results identical
to the dense graph."""

import numpy as np
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.control.setpoints import SetpointOptimizer
from casadi_wake.wake.pairs import (active_pairs, dense_structure, gather, make_structure,
                               sector_key, sector_structure)
from casadi_wake.wake.scenarios import ScenarioSet

MODEL = LiftingLineModel(power_exponent=2.0)
GRID = WindFarm.grid(5, 5, 7.0, 126.0)


def _terms(farm, wd, kw=0.06):
    wd = np.atleast_1d(np.asarray(wd, float))
    cond = MODEL.conditions(farm, wd, 8.0, np.zeros((wd.size, farm.n_turbines)), kw, 0.25)
    return MODEL.pair_terms(farm, cond)


def test_sector_structure_covers_every_interacting_pair_and_orders_them():
    key = sector_key([268.0, 275.0], 0.06)
    assert key == (255.0, 285.0, 0.1)
    st = sector_structure(GRID.x_m, GRID.y_m, GRID.diameter_m, key)
    terms = _terms(GRID, np.arange(256.0, 285.0, 0.5))
    assert active_pairs(terms) <= st.pair_ids
    pos = np.empty(GRID.n_turbines, int)
    pos[st.order_n] = np.arange(GRID.n_turbines)
    assert all(pos[u] < pos[d] for u, d in st.pair_ids)        # upstream first
    assert st.n_pairs < 0.4 * dense_structure(GRID.n_turbines).n_pairs
    # a direction outside the sector has pairs the structure lacks: gather refuses
    with pytest.raises(ValueError, match="misses"):
        gather(_terms(GRID, [0.0]), st)


def test_sector_key_wraps_through_north():
    lo, hi, _ = sector_key([355.0, 3.0], 0.05)
    assert (lo, hi) == (345.0, 375.0)
    assert sector_key([-5.0, 3.0], 0.05) == sector_key([355.0, 363.0], 0.05)


def test_a_cycle_has_no_order():
    assert make_structure({(0, 1), (1, 0)}, 2, np.arange(2)) is None


@pytest.mark.parametrize("rate_limited", [False, True])
def test_pruned_solves_equal_dense_solves(rate_limited):
    sc = ScenarioSet.uniform_direction(5.0, 5)
    kwargs = dict(dt_s=[60.0, 60.0], nacelle_deg=268.0) if rate_limited else {}
    wd = [270.0, 273.0] if rate_limited else 272.0
    res = {}
    for pairs in ("dense", "pruned"):
        opt = SetpointOptimizer(MODEL, GRID, sc.n, horizon=2 if rate_limited else 1,
                                rate_limited=rate_limited, pairs=pairs)
        res[pairs] = (opt.solve(wd, 8.0, 0.06, 0.25, sc, **kwargs), opt)
    d, p = res["dense"][0], res["pruned"][0]
    assert d.success and p.success
    assert np.allclose(d.yaw_deg, p.yaw_deg, atol=1e-7)
    assert np.isclose(d.expected_power, p.expected_power, rtol=1e-12)
    assert p.info["pruned"] and p.info["n_pairs"] < d.info["n_pairs"] / 2
    # a nearby direction in the same sector re-uses the built NLP
    opt = res["pruned"][1]
    opt.solve([271.0, 274.0] if rate_limited else 274.0, 8.0, 0.06, 0.25, sc, **kwargs)
    assert opt.n_built == 1


def test_pruned_needs_the_footprint():
    with pytest.raises(ValueError, match="footprint"):
        SetpointOptimizer(LiftingLineModel(footprint=False), GRID, 1, pairs="pruned")
    with pytest.raises(ValueError, match="pairs"):
        SetpointOptimizer(MODEL, GRID, 1, pairs="sparse")


def test_a_horizon_over_all_directions_falls_back_to_the_dense_graph():
    """A rate-aware table solves every direction in one horizon: no single turbine order
    serves all of them, so the optimizer uses the dense graph (and says so). The directions
    avoid the grid's axes, where zero yaw is an exact saddle point and L-BFGS's escape from it
    (and so the iteration count) hangs on round-off."""
    wd = np.arange(5.0, 360.0, 30.0)
    opt = SetpointOptimizer(MODEL, GRID, 1, horizon=wd.size, rate_limited=True,
                            soft_bounds=False, pairs="pruned")
    res = opt.solve(wd, 8.0, 0.06, 0.25, None, dt_s=np.ones(wd.size),
                    setpoint_step_limit_deg=5.0)
    assert res.success and not res.info["pruned"] and opt.n_built == 1


def _fine_sector_pairs(farm, lo, hi, kw, samples=2001):
    """Reference: the footprint test on a fine direction grid (no margin)."""
    from casadi_wake.wake.geometry import wake_diameter, wind_frame

    th = np.radians(np.linspace(lo, hi, samples))
    xp, yp = wind_frame(farm.x_m, farm.y_m, th, farm.diameter_m)
    found = set()
    for k in range(th.size):
        dx = xp[k][None, :] - xp[k][:, None]
        dy = yp[k][None, :] - yp[k][:, None]
        ok = dx > 1e-9
        ok[ok] = np.abs(dy[ok]) <= 0.5 * (1.0 + wake_diameter(dx[ok], kw))
        found |= set(zip(*(a.tolist() for a in np.nonzero(ok))))
    return found


@pytest.mark.parametrize("lo,hi,kw", [(255.0, 285.0, 0.1), (345.0, 375.0, 0.05),
                                      (100.0, 130.0, 0.3), (0.0, 360.0, 0.05)])
def test_sector_pairs_are_exact_not_sampled(lo, hi, kw):
    """The sector's pairs come from each pair's most aligned direction in the sector (exact):
    equal to a 2,001-direction search on a regular grid and on a random layout, and a pair at
    the edge of the footprint for only a sliver of directions is kept."""
    from casadi_wake.wake.pairs import _sector_pairs

    rng = np.random.default_rng(7)
    jitter = WindFarm.grid(6, 6, 5.0, 126.0)      # a grid moved by up to 1.5 D per turbine
    jitter = WindFarm(jitter.x_m + rng.uniform(-189, 189, 36),
                      jitter.y_m + rng.uniform(-189, 189, 36), 126.0)
    for farm in (GRID, jitter):
        pairs, _ = _sector_pairs(farm.x_m, farm.y_m, farm.diameter_m, lo, hi, kw)
        assert pairs == _fine_sector_pairs(farm, lo, hi, kw)
    # two turbines 10 D apart whose wake reaches the second rotor only within 0.05 deg of the
    # sector edge: |dy| = 10 sin(beta) <= (1 + d_w(10 cos beta)) / 2 for beta <~ 7.4 deg
    farm = WindFarm(np.array([0.0, 1260.0]), np.array([0.0, 0.0]), 126.0)
    from casadi_wake.wake.geometry import wake_diameter
    from scipy.optimize import brentq

    edge = np.degrees(brentq(lambda b: 10 * np.sin(b) - 0.5 * (1 + wake_diameter(
        10 * np.cos(b), 0.05)), 0.01, 0.5))
    # wind from 270 + beta: the sector [270 + edge - 0.05, 300] touches the footprint
    pairs, _ = _sector_pairs(farm.x_m, farm.y_m, farm.diameter_m, 270.0 + edge - 0.05,
                             300.0, 0.05)
    assert pairs == {(0, 1)}
    pairs, _ = _sector_pairs(farm.x_m, farm.y_m, farm.diameter_m, 270.0 + edge + 0.05,
                             300.0, 0.05)
    assert pairs == set()


def test_structured_terms_equal_the_gathered_dense_terms():
    """Pair arrays computed directly on a structure's pairs equal the dense pair terms
    gathered into it, for per-turbine kw and sigma0, wherever a wake acts."""
    from casadi_wake.wake.pairs import structured_terms

    rng = np.random.default_rng(3)
    wd = 270.0 + rng.uniform(-8, 8, 300)
    kw = rng.uniform(0.02, 0.09, (wd.size, GRID.n_turbines))
    sig = rng.uniform(0.2, 0.3, (wd.size, GRID.n_turbines))
    st = sector_structure(GRID.x_m, GRID.y_m, GRID.diameter_m, sector_key(wd, kw.max()))
    cond = MODEL.conditions(GRID, wd, 8.0, np.zeros_like(kw), kw, sig)
    g = gather(MODEL.pair_terms(GRID, cond), st)
    q = structured_terms(GRID.x_m, GRID.y_m, GRID.diameter_m, np.radians(wd), kw, sig, st)
    on = g.amp_sq != 0
    assert on.any() and np.array_equal(on, q.amp_sq != 0)
    for a, b in ((g.amp_sq, q.amp_sq), (g.inv_width_sq, q.inv_width_sq),
                 (g.integral_sq, q.integral_sq), (g.y_sq, q.y_sq)):
        np.testing.assert_allclose(b[on], a[on], rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("farm", [WindFarm.grid(3, 3, 5.0), GRID], ids=["3x3", "5x5"])
def test_a_large_batch_in_one_sector_is_evaluated_on_its_pairs_only(farm, monkeypatch):
    """turbine_powers / evaluate on >= 256 conditions in one sector use a pruned graph, and
    every output equals the dense graph's (to round-off)."""
    import casadi_wake.wake.model as model_module

    rng = np.random.default_rng(5)
    wd = 265.0 + rng.uniform(-5, 5, 400)
    yaw = rng.uniform(-25, 25, (wd.size, farm.n_turbines))
    kw = rng.uniform(0.03, 0.08, (wd.size, farm.n_turbines))
    m = LiftingLineModel()
    st = m.batch_structure(farm, m.conditions(farm, wd, 8.0, yaw, kw, 0.25))
    assert st is not None and st.n_pairs <= 0.5 * farm.n_turbines * (farm.n_turbines - 1) / 2
    fast = m.evaluate(farm, wd, 8.0, yaw, kw, 0.25)
    assert any(k[2] == st.key for k in m._graphs)
    val, grad = m.farm_power_gradient(farm, wd, 8.0, yaw, kw, 0.25)
    monkeypatch.setattr(model_module, "BATCH_MIN_SCENARIOS", 10 ** 9)
    dense = m.evaluate(farm, wd, 8.0, yaw, kw, 0.25)
    for name in ("power", "ue", "du0", "tilt"):
        np.testing.assert_allclose(fast[name], dense[name], rtol=0, atol=1e-13)
    val_d, grad_d = m.farm_power_gradient(farm, wd, 8.0, yaw, kw, 0.25)
    assert np.isclose(val, val_d, rtol=1e-13) and np.abs(grad).max() > 1e-4
    np.testing.assert_allclose(grad, grad_d, rtol=0, atol=1e-13)
    # a batch over every direction keeps the dense graph
    wide = np.linspace(0.0, 359.0, 400)
    assert m.batch_structure(farm, m.conditions(farm, wide, 8.0, yaw, kw, 0.25)) is None


def test_a_small_farm_under_many_scenarios_is_pruned_with_equal_results():
    """3x3 with 405 scenarios (the robust benchmark): pairs='auto' prunes (scenarios x pairs
    >= 10,000) and the solution equals the dense optimizer's."""
    farm = WindFarm.grid(3, 3, 5.0)
    sc = (ScenarioSet.uniform_direction(3.0, 9)
          * ScenarioSet.parameters(np.linspace(0.03, 0.07, 9), np.linspace(0.22, 0.28, 9))
          * ScenarioSet.gaussian_yaw_error(0.4, 5.6, 5))
    auto = SetpointOptimizer(MODEL, farm, sc.n)
    dense = SetpointOptimizer(MODEL, farm, sc.n, pairs="dense")
    assert auto.pruned and not dense.pruned
    a = auto.solve(270.0, 8.0, 0.05, 0.25, sc, (-30.0, 30.0))
    d = dense.solve(270.0, 8.0, 0.05, 0.25, sc, (-30.0, 30.0))
    assert a.success and d.success and a.info["pruned"] and a.info["n_pairs"] < 36
    np.testing.assert_allclose(a.yaw_deg, d.yaw_deg, atol=1e-6)
    assert np.isclose(a.expected_power, d.expected_power, rtol=1e-12)
    assert not SetpointOptimizer(MODEL, farm, 9).pruned          # 9 x 36 pairs: dense


def test_the_mixed_diameter_footprint_counts_the_downstream_rotor():
    """A narrow wake (kw 1e-4: its diameter stays within 0.3 % of the rotor's over 5 D) 1.3
    upstream diameters off axis: it misses a rotor of the same size (edge at (1 + 1) / 2 = 1
    D) and reaches one twice as large (edge at (2 + 1) / 2 = 1.5 D); on axis both see it."""
    from casadi_wake.wake.geometry import mixed_diameter_pairs

    dx, dy = np.array([[5.0, 5.0]]), np.array([[1.3, 0.0]])
    same = mixed_diameter_pairs(dx, dy, 1.0, 1.0, 1e-4, 0.25)
    large = mixed_diameter_pairs(dx, dy, 1.0, 2.0, 1e-4, 0.25)
    assert same[0][0, 0] == 0.0 and large[0][0, 0] > 0.0      # amp off axis
    assert same[0][0, 1] > 0.0 and large[0][0, 1] > 0.0       # on axis
    # lengths in the downstream rotor's diameters: the offset halves for the rotor twice
    # the size, the wake's inverse width doubles, its amplitude halves
    assert large[3][0, 0] == pytest.approx(0.65)
    assert large[1][0, 1] == pytest.approx(2 * same[1][0, 1])
    assert large[0][0, 1] == pytest.approx(0.5 * same[0][0, 1])
