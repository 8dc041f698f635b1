"""The campaign's set-points and the own-set-point gains against the solver and the gains
called directly: each block's set-points are IPOPT's bounded held-nacelle optimum for that
block (the reference aligned), a failed or out-of-bounds solve is handled as documented, and
the gains of several runs are the gains of each replay, indexed afresh."""

import numpy as np
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.closedloop import InflowSpec, ModelPlant, generate_inflow
from casadi_wake.control import campaign as camp
from casadi_wake.control.campaign import block_setpoints, own_setpoint_gains
from casadi_wake.control.setpoints import solve_setpoints
from casadi_wake.estimation.steering import (N_NODES, SteeringFit, replay_blocks,
                                             steering_campaign, steering_gains)
from casadi_wake.wake.scenarios import ScenarioSet

FARM = WindFarm([0.0, 500.0, 1000.0], [0.0, 0.0, 0.0], 126.0, names=["A", "B", "C"])
MODEL = LiftingLineModel(power_exponent=1.88)
REF = 2


@pytest.fixture(scope="module")
def campaign():
    plant = ModelPlant(FARM, MODEL, kw=0.07, sigma0=0.3)
    inflow = generate_inflow(FARM, InflowSpec(duration_s=2400, turbulence_intensity=0.06), 3)
    blocks = steering_campaign(plant, FARM, inflow, REF, seed=0)
    return plant, inflow, blocks[blocks.steered]


def test_each_blocks_set_points_are_the_solvers_bounded_optimum(campaign):
    _, _, st = campaign
    sp = block_setpoints(MODEL, FARM, st, REF, 0.07, 0.3, bound_deg=15.0)
    bounds = np.array([[-15.0, 15.0], [-15.0, 15.0], [0.0, 0.0]])
    for blk, got in zip(st.itertuples(), sp):
        nodes = np.array([getattr(blk, f"node_{k}") for k in range(N_NODES)])
        res = solve_setpoints(MODEL, FARM, blk.direction_deg, blk.speed_ms, kw=0.07,
                              sigma0=0.3, scenarios=ScenarioSet.held_nacelle(nodes),
                              yaw_bounds_deg=bounds)
        assert res.success
        np.testing.assert_allclose(got, np.clip(res.yaw_deg, bounds[:, 0], bounds[:, 1]),
                                   atol=1e-9)
    assert np.all(sp[:, REF] == 0.0) and np.abs(sp).max() > 1.0
    # every turbine may yaw without a reference; a bound below 1 deg is a bound
    free = block_setpoints(MODEL, FARM, st, None, 0.07, 0.3, bound_deg=0.5)
    assert np.all(np.abs(free) <= 0.5 + 1e-9)
    for bad in (0.0, -3.0, np.inf, np.nan):
        with pytest.raises(ValueError) as err:
            block_setpoints(MODEL, FARM, st, REF, 0.07, 0.3, bound_deg=bad)
        assert str(err.value) == f"bound_deg must be a positive number of degrees, got {bad}"


def test_a_failed_solve_stays_aligned_and_a_solve_past_its_bounds_is_clipped(campaign,
                                                                             monkeypatch):
    _, _, st = campaign
    outcomes = iter([(False, [30.0, -30.0, 5.0]), (True, [30.0, -30.0, 5.0])])

    class Result:
        def __init__(self, ok, yaw):
            self.success, self.yaw_deg = ok, np.array(yaw)

    monkeypatch.setattr(camp, "solve_setpoints", lambda *a, **k: Result(*next(outcomes)))
    sp = block_setpoints(MODEL, FARM, st, REF, 0.07, 0.3, bound_deg=20.0)
    np.testing.assert_array_equal(sp, [[0.0, 0.0, 0.0], [20.0, -20.0, 0.0]])


def test_the_own_set_point_gains_are_each_replays_gains(campaign):
    plant, inflow, st = campaign
    fit = SteeringFit(0.07, 0.8, 0.3, np.diag([1e-6, 1e-3]), 0.01, 0.2,
                      np.array([True, False, False]))
    runs = [(plant, inflow, st), (plant, inflow, st.iloc[:1])]
    gains, replays = own_setpoint_gains(MODEL, FARM, runs, REF, fit, bound_deg=15.0)
    assert list(gains.index) == list(range(len(st) + 1))
    assert len(replays) == len(st) + 1
    planner = MODEL.with_options(deflection_gain=0.8)      # the fit's response, not the model's
    want = []
    for pl, inf, blocks in runs:
        sp = block_setpoints(planner, FARM, blocks, REF, 0.07, 0.3, 15.0)
        rep = replay_blocks(pl, FARM, inf, blocks, sp)
        want.append(steering_gains(MODEL, FARM, rep, REF, fit))
    np.testing.assert_allclose(gains.predicted_pct, np.concatenate(
        [w.predicted_pct for w in want]), rtol=1e-9)
    np.testing.assert_allclose(gains.realised_pct, np.concatenate(
        [w.realised_pct for w in want]), rtol=1e-9)


def test_an_upstream_reference_stays_aligned_inside_the_solve(campaign):
    """With the upstream turbine as the reference, its bound of zero must hold inside the
    solve: the others' optimum behind an aligned A is not their optimum behind a yawed A."""
    _, _, st = campaign
    sp = block_setpoints(MODEL, FARM, st, 0, 0.07, 0.3, bound_deg=25.0)
    bounds = np.array([[0.0, 0.0], [-25.0, 25.0], [-25.0, 25.0]])
    for blk, got in zip(st.itertuples(), sp):
        nodes = np.array([getattr(blk, f"node_{k}") for k in range(N_NODES)])
        res = solve_setpoints(MODEL, FARM, blk.direction_deg, blk.speed_ms, kw=0.07,
                              sigma0=0.3, scenarios=ScenarioSet.held_nacelle(nodes),
                              yaw_bounds_deg=bounds)
        np.testing.assert_allclose(got, np.clip(res.yaw_deg, bounds[:, 0], bounds[:, 1]),
                                   atol=1e-6)
    assert np.all(sp[:, 0] == 0.0)
