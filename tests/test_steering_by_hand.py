"""The steering campaign, its replay, the block powers, the gains and the planning sd,
against hand computations on a three-turbine row: a hand-made 1-s inflow and a plant whose
power is a closed-form function of each turbine's misalignment, so every block statistic can
be written out with numpy; the model's block powers as an explicit loop over the direction
nodes; the predicted gain's spread redrawn with the same seeded generator."""

import numpy as np
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.closedloop.inflow import Inflow, InflowSpec
from casadi_wake.estimation import steering as st_mod
from casadi_wake.estimation.steering import (N_NODES, OFFSETS_DEG, SteeringFit,
                                             model_block_powers, planning_sd, replay_blocks,
                                             steering_campaign, steering_gains)

# a row A - B - C, 5 D apart, west to east: for a westerly A wakes B and B wakes C
FARM = WindFarm([0.0, 500.0, 1000.0], [0.0, 0.0, 0.0], 100.0, names=["A", "B", "C"])
MODEL = LiftingLineModel()
REF = 2                                       # the downstream-most turbine stays aligned


class CosPlant:
    """P_i = (1 + i / 10) cos(gamma_i)^2 (1 + 0.01 (U - 8)): no wake, closed form."""

    def __init__(self):
        self.calls = []

    def powers(self, t, wd_tn, ws_tn, gam_tn):
        self.calls.append(np.array(gam_tn))
        scale = 1.0 + np.arange(gam_tn.shape[1]) / 10.0
        return scale * np.cos(np.radians(gam_tn)) ** 2 * (1.0 + 0.01 * (ws_tn - 8.0))


def _inflow(blocks=4, block_s=60):
    t = np.arange(blocks * block_s, dtype=float)
    # each block has its own mean direction, the turbines differ by a fixed offset
    base = 270.0 + 3.0 * np.sin(2 * np.pi * t / 37.0) + np.repeat([0.0, 4.0, -2.0, 6.0][:blocks],
                                                                    block_s)
    wd = base[:, None] + np.array([0.0, 1.0, -1.0])[None, :]
    ws = 8.0 + 0.5 * np.cos(2 * np.pi * t / 23.0)[:, None] + np.array([0.0, 0.2, -0.1])
    return Inflow(t, wd, ws, InflowSpec(duration_s=t.size), seed=0)


def _circ(a, axis=None):
    r = np.radians(a)
    return np.degrees(np.arctan2(np.sin(r).mean(axis), np.cos(r).mean(axis))) % 360.0


def test_a_campaigns_blocks_by_hand():
    inflow = _inflow()
    plant = CosPlant()
    blocks = steering_campaign(plant, FARM, inflow, REF, block_min=1.0, seed=4)
    assert len(blocks) == 4 and blocks.block.tolist() == [0, 1, 2, 3]
    assert blocks.steered.tolist() == [False, True, False, True]
    rng = np.random.default_rng(4)
    offs = [float(rng.choice(OFFSETS_DEG)) for _ in range(2)]
    np.testing.assert_allclose(blocks.offset_deg, [0.0, offs[0], 0.0, offs[1]])
    for b in range(4):
        sl = slice(60 * b, 60 * (b + 1))
        wd = inflow.direction_deg_tn[sl]
        farm_dir = _circ(wd, 1)
        mean = _circ(farm_dir)
        row = blocks.iloc[b]
        assert row.direction_deg == pytest.approx(mean, abs=1e-9)
        assert row.speed_ms == pytest.approx(inflow.speed_ms_tn[sl].mean(), rel=1e-12)
        dev = (farm_dir - mean + 180.0) % 360.0 - 180.0
        nodes = np.quantile(dev, (np.arange(N_NODES) + 0.5) / N_NODES)
        np.testing.assert_allclose([row[f"node_{k}"] for k in range(N_NODES)], nodes,
                                   atol=1e-9)
        # the steered turbines: A and B have a turbine 5 D behind them; C is the reference.
        # The row is exactly along x: dy = 0, so the side is +1
        g = np.array([row.offset_deg, row.offset_deg, 0.0]) if row.steered else np.zeros(3)
        np.testing.assert_allclose([row[f"setpoint_{i}"] for i in range(3)], g)
        vane = (wd - _circ(wd, 0)[None, :] + 180.0) % 360.0 - 180.0
        gam = g[None, :] + vane
        p = CosPlant().powers(None, wd, inflow.speed_ms_tn[sl], gam)
        p0 = CosPlant().powers(None, wd, inflow.speed_ms_tn[sl], vane)
        for i in range(3):
            assert row[f"gamma_{i}"] == pytest.approx(gam[:, i].mean(), abs=1e-9)
            assert row[f"power_{i}"] == pytest.approx(p[:, i].mean(), rel=1e-12)
            # an aligned block's counterfactual is itself
            want0 = p0[:, i].mean() if row.steered else p[:, i].mean()
            assert row[f"aligned_power_{i}"] == pytest.approx(want0, rel=1e-12)
    # a steered block runs the plant twice (steered, aligned), an aligned one once
    assert len(plant.calls) == 6
    # a trailing part shorter than a block is left out; the default block is 10 min
    assert len(steering_campaign(CosPlant(), FARM, _inflow(blocks=4, block_s=65), REF,
                                 block_min=1.0)) == 4
    assert len(steering_campaign(CosPlant(), FARM, _inflow(blocks=4, block_s=150), REF)) == 1


def test_the_steering_side_follows_the_cross_stream_offset():
    # C is 5 D behind A and 1 D to the south (y < 0): for a westerly A is steered; the side
    # is the sign of C's cross-stream offset in A's wind frame
    farm = WindFarm([0.0, 500.0, 2000.0], [0.0, -100.0, 3000.0], 100.0, names=["A", "C", "X"])
    inflow = _inflow(blocks=2)
    blocks = steering_campaign(CosPlant(), farm, inflow, 1, offsets_deg=(20.0,),
                               block_min=1.0)
    row = blocks.iloc[1]
    from casadi_wake.wake.geometry import wind_frame

    xp, yp = wind_frame(farm.x_m, farm.y_m, np.radians([row.direction_deg]), farm.diameter_m)
    side = np.sign(yp[0][1] - yp[0][0])
    assert side != 0
    assert row.setpoint_0 == 20.0 * side and row.setpoint_1 == 0.0 and row.setpoint_2 == 0.0


def test_a_replay_runs_only_the_new_set_points_and_keeps_the_counterfactual():
    inflow = _inflow()
    blocks = steering_campaign(CosPlant(), FARM, inflow, REF, block_min=1.0, seed=1)
    steered = blocks[blocks.steered]
    plant = CosPlant()
    sp = np.array([[5.0, -7.0, 0.0], [12.0, 3.0, 1.0]])
    out = replay_blocks(plant, FARM, inflow, steered, sp, block_min=1.0)
    assert len(plant.calls) == 2                      # no aligned run: the campaign's is kept
    assert list(out.index) == list(steered.index) and list(out.columns) == list(blocks.columns)
    for (_, row), (_, old), g in zip(out.iterrows(), steered.iterrows(), sp):
        b = int(row.block)
        sl = slice(60 * b, 60 * (b + 1))
        wd = inflow.direction_deg_tn[sl]
        vane = (wd - _circ(wd, 0)[None, :] + 180.0) % 360.0 - 180.0
        p = CosPlant().powers(None, wd, inflow.speed_ms_tn[sl], g[None, :] + vane)
        for i in range(3):
            assert row[f"setpoint_{i}"] == g[i]
            assert row[f"power_{i}"] == pytest.approx(p[:, i].mean(), rel=1e-12)
            assert row[f"aligned_power_{i}"] == old[f"aligned_power_{i}"]
        assert row.offset_deg == np.abs(g).max() and row.steered
        assert row.direction_deg == old.direction_deg
    for bad in (np.zeros((3, 3)), np.zeros((2, 2)), np.full((2, 3), np.nan)):
        with pytest.raises(ValueError) as err:
            replay_blocks(plant, FARM, inflow, steered, bad, block_min=1.0)
        assert str(err.value) == (f"setpoint_bn must be a finite (2, 3) array of degrees, "
                                  f"got shape {bad.shape}")


def test_model_block_powers_are_the_mean_over_the_nodes():
    wd_b, ws_b = np.array([270.0, 275.0]), np.array([8.0, 9.0])
    nodes = np.array([[-3.0, 0.0, 2.0], [-1.0, 1.0, 4.0]])
    sp = np.array([[10.0, 5.0, 0.0], [-20.0, 88.0, 0.0]])
    got = model_block_powers(MODEL, FARM, wd_b, ws_b, nodes, sp, 0.06, 0.3, 1.4)
    want = np.zeros((2, 3))
    for b in range(2):
        for d in nodes[b]:
            yaw = np.clip(sp[b] + d, -89.0, 89.0)       # 88 + 4 is clipped to 89
            want[b] += MODEL.turbine_powers(FARM, wd_b[b] + d, ws_b[b], yaw, 0.06, 0.3,
                                            deflection_gain=1.4) / 3
    np.testing.assert_allclose(got, want, rtol=1e-12)


def _fit(cov=((1e-5, 2e-5), (2e-5, 4e-2)), gd=0.0):
    return SteeringFit(0.06, 1.2, 0.25, np.array(cov), 0.01, gd,
                       np.array([True, False, False]))


def _blocks():
    inflow = _inflow()
    return steering_campaign(CosPlant(), FARM, inflow, REF, block_min=1.0, seed=2)


def test_the_gains_by_hand():
    blocks = _blocks()
    fit = _fit()
    out = steering_gains(MODEL, FARM, blocks, REF, fit, n_draws=6, seed=3)
    st = blocks[blocks.steered]
    assert out.block.tolist() == st.block.tolist()
    np.testing.assert_allclose(out.direction_deg, st.direction_deg)
    np.testing.assert_allclose(out.offset_deg, st.offset_deg)
    others = [0, 1]
    p = st[[f"power_{i}" for i in others]].to_numpy().sum(1)
    p0 = st[[f"aligned_power_{i}" for i in others]].to_numpy().sum(1)
    np.testing.assert_allclose(out.realised_pct, 100 * (p / p0 - 1), rtol=1e-12)
    nodes = st[[f"node_{k}" for k in range(N_NODES)]].to_numpy()
    sp = st[[f"setpoint_{i}" for i in range(3)]].to_numpy()
    wd, ws = st.direction_deg.to_numpy(), st.speed_ms.to_numpy()

    def predicted(kw, g):
        out_b = []
        for b in range(len(st)):
            on = off = 0.0
            for d in nodes[b]:
                pw_on = MODEL.turbine_powers(FARM, wd[b] + d, ws[b], sp[b] + d, kw, 0.25,
                                             deflection_gain=g)
                pw_off = MODEL.turbine_powers(FARM, wd[b] + d, ws[b], np.zeros(3) + d, kw,
                                              0.25, deflection_gain=g)
                on += pw_on[others].sum()
                off += pw_off[others].sum()
            out_b.append(100 * (on / off - 1))
        return np.array(out_b)

    np.testing.assert_allclose(out.predicted_pct, predicted(0.06, 1.2), rtol=1e-9)
    draws = np.random.default_rng(3).multivariate_normal([0.06, 1.2], fit.covariance, 6)
    draws = np.clip(draws, [0.005, 0.0], [0.4, 5.0])
    spread = np.array([predicted(*d) for d in draws]).std(0)
    np.testing.assert_allclose(out.predicted_sd_pct, spread, rtol=1e-8)
    # NaN covariance entries count as zero: no spread
    flat = steering_gains(MODEL, FARM, blocks, REF, _fit(cov=((np.nan, 0), (0, np.nan))),
                          n_draws=4)
    np.testing.assert_allclose(flat.predicted_sd_pct, 0.0, atol=1e-12)
    # the defaults: 40 draws of seed 0
    d = steering_gains(MODEL, FARM, blocks, REF, fit)
    draws = np.clip(np.random.default_rng(0).multivariate_normal([0.06, 1.2], fit.covariance,
                                                                 40), [0.005, 0.0], [0.4, 5.0])
    np.testing.assert_allclose(d.predicted_sd_pct,
                               np.array([predicted(*x) for x in draws]).std(0), rtol=1e-8)
    # no steered block: an empty frame with the columns
    none = steering_gains(MODEL, FARM, blocks[~blocks.steered], REF, fit)
    assert none.empty and list(none.columns) == ["block", "direction_deg", "offset_deg",
                                                 "predicted_pct", "realised_pct",
                                                 "predicted_sd_pct"]


def test_the_planning_sd_by_hand():
    blocks = _blocks()
    fit = _fit(gd=0.3)
    sd, slope = planning_sd(MODEL, FARM, blocks, REF, fit, step=0.2)
    st = blocks[blocks.steered]
    nodes = st[[f"node_{k}" for k in range(N_NODES)]].to_numpy()
    sp = st[[f"setpoint_{i}" for i in range(3)]].to_numpy()
    arrays = (st.direction_deg.to_numpy(), st.speed_ms.to_numpy(), nodes, sp)
    others = np.arange(3) != REF
    lo = st_mod._predicted(MODEL, FARM, arrays, others, 0.06, 0.25, 1.2)
    hi = st_mod._predicted(MODEL, FARM, arrays, others, 0.06, 0.25, 1.4)
    want_slope = np.sqrt(np.mean(((hi - lo) / 0.2) ** 2))
    assert slope == pytest.approx(want_slope, rel=1e-10)
    assert sd == pytest.approx(np.hypot(np.sqrt(4e-2), 0.3 / want_slope), rel=1e-10)
    # the default step is 0.1; a negative variance counts as zero
    _, s01 = planning_sd(MODEL, FARM, blocks, REF, fit)
    hi01 = st_mod._predicted(MODEL, FARM, arrays, others, 0.06, 0.25, 1.3)
    assert s01 == pytest.approx(np.sqrt(np.mean(((hi01 - lo) / 0.1) ** 2)), rel=1e-10)
    neg = _fit(cov=((1e-5, 0.0), (0.0, -1.0)), gd=0.3)
    sd_neg, _ = planning_sd(MODEL, FARM, blocks, REF, neg, step=0.2)
    assert sd_neg == pytest.approx(0.3 / want_slope, rel=1e-10)
    # reference None: every turbine's power counts
    _, s_all = planning_sd(MODEL, FARM, blocks, None, fit, step=0.2)
    every = np.ones(3, bool)
    lo_a = st_mod._predicted(MODEL, FARM, arrays, every, 0.06, 0.25, 1.2)
    hi_a = st_mod._predicted(MODEL, FARM, arrays, every, 0.06, 0.25, 1.4)
    assert s_all == pytest.approx(np.sqrt(np.mean(((hi_a - lo_a) / 0.2) ** 2)), rel=1e-10)


def test_the_ratios_divide_by_the_free_turbines_aligned_equivalent():
    p = np.array([[2.0, 1.0, 0.5], [4.0, 3.0, 1.0]])
    sp = np.array([[20.0, 0.0, 0.0], [0.0, 10.0, 0.0]])
    free = np.array([True, True, False])
    got = st_mod._ratios(p, free, sp, 1.88)
    ref = np.array([(2.0 / np.cos(np.radians(20.0)) ** 1.88 + 1.0) / 2,
                    (4.0 + 3.0 / np.cos(np.radians(10.0)) ** 1.88) / 2])
    np.testing.assert_allclose(got, (p[:, 2] / ref)[:, None], rtol=1e-12)
    # a cosine below 1e-3 is floored there
    far = st_mod._ratios(np.array([[1.0, 1.0]]), np.array([True, False]),
                         np.array([[89.99, 0.0]]), 2.0)
    np.testing.assert_allclose(far, [[1e-3]], rtol=1e-12)


def test_the_fits_gain_discrepancy_is_the_rms_of_its_training_gain_errors():
    from casadi_wake.closedloop import InflowSpec, ModelPlant, generate_inflow
    from casadi_wake.estimation.steering import fit_steering

    farm = WindFarm([0.0, 500.0, 1000.0], [0.0, 0.0, 0.0], 126.0, names=["A", "B", "C"])
    plant = ModelPlant(farm, MODEL.with_options(deflection_gain=0.7), kw=0.07, sigma0=0.25)
    inflow = generate_inflow(farm, InflowSpec(duration_s=4800, turbulence_intensity=0.06), 2)
    blocks = steering_campaign(plant, farm, inflow, REF, seed=0)
    fit = fit_steering(MODEL, farm, blocks, REF)
    g = steering_gains(MODEL, farm, blocks, REF, fit)
    assert len(g) == 4
    want = np.sqrt(np.mean((g.predicted_pct - g.realised_pct) ** 2))
    assert fit.gain_discrepancy_sd == pytest.approx(want, rel=1e-10)
    # the reference's own power is left out of the training gains too
    g_all = steering_gains(MODEL, farm, blocks, None, fit)
    assert not np.allclose(g_all.realised_pct, g.realised_pct)
