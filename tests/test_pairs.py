"""Pruned pair structures: the graph keeps only pairs that can interact, with results identical
to the dense graph."""

import numpy as np
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.control.setpoints import SetpointOptimizer
from casadi_wake.pairs import (active_pairs, dense_structure, gather, make_structure,
                               sector_key, sector_structure)
from casadi_wake.scenarios import ScenarioSet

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
    serves all of them, so the optimizer uses the dense graph (and says so)."""
    wd = np.arange(0.0, 360.0, 30.0)
    opt = SetpointOptimizer(MODEL, GRID, 1, horizon=wd.size, rate_limited=True,
                            soft_bounds=False, pairs="pruned")
    res = opt.solve(wd, 8.0, 0.06, 0.25, None, dt_s=np.ones(wd.size),
                    setpoint_step_limit_deg=5.0)
    assert res.success and not res.info["pruned"] and opt.n_built == 1
