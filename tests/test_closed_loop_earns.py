"""Issue 20: the filter over time, the steering response, the peers, the headline metric."""

import numpy as np
import pandas as pd
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.closedloop import (Controller, InflowSpec, ModelPlant, generate_inflow,
                                    simulate, steady_inflow)
from casadi_wake.closedloop.peers import FlorisTable, hysteresis_zones, oracle_offsets
from casadi_wake.closedloop.simulate import LoopResult
from casadi_wake.estimation.tracking import ParameterFilter, TrackingSettings

FARM = WindFarm.les_layout()
REF = FARM.names.index("R")
MODEL = LiftingLineModel(negative_kw="allow", power_exponent=1.88)
NODES = np.linspace(-6.0, 6.0, 5)


def _ratios(model, kw, sigma0, gain, yaw_n):
    """(K,) power ratios of the six waked turbines over the three free ones (model truth)."""
    wd = 270.0 + NODES
    yaw = np.clip(np.asarray(yaw_n, float)[None, :] + NODES[:, None], -89, 89)
    p = model.turbine_powers(FARM, wd, 8.0, yaw, kw, sigma0, deflection_gain=gain)
    free = [0, 4, 8]
    ref = (p[:, free] / np.cos(np.radians(yaw[:, free])) ** model.power_exponent).mean()
    return p[:, [1, 2, 3, 5, 6, 7]].mean(0) / ref


def _predictor(yaw_n):
    def predict(members):
        return np.array([_ratios(MODEL, m[0], m[1], m[2], yaw_n) for m in members])
    return predict


def test_filter_tracks_a_slowly_drifting_kw_in_a_perfect_model():
    rng = np.random.default_rng(1)
    filt = ParameterFilter(TrackingSettings(n_members=32, prior=(0.06, 0.25, 1.0),
                                            estimate=("kw",)), seed=3)
    truth = np.linspace(0.04, 0.09, 40)          # kw drifts over 40 windows
    yaw = np.zeros(FARM.n_turbines)
    err = []
    for k, kw in enumerate(truth):
        if k:
            filt.forecast()
        y = _ratios(MODEL, kw, 0.25, 1.0, yaw) + rng.normal(0.0, 0.01, 6)
        filt.analyse(y, np.full(6, 0.01 ** 2), _predictor(yaw))
        err.append(filt.mean()[0] - kw)
    err = np.abs(np.array(err))
    # it follows the drift: the last 15 windows within 0.008 of the truth on average, far
    # better than holding the prior (whose error grows to 0.03)
    assert err[-15:].mean() < 0.008
    assert err[-15:].mean() < 0.5 * np.abs(truth[-15:] - 0.06).mean()


def test_steering_response_is_recovered_from_yawed_windows():
    rng = np.random.default_rng(2)
    # the data come from the model itself: a model-error floor of 0.005 (the default 0.02 is
    # as large as the gain's whole effect on a power ratio, 0.016 at 20 deg, and learns slower)
    filt = ParameterFilter(TrackingSettings(n_members=32, prior=(0.06, 0.25, 1.0),
                                            drift_sd=(0.02, 0.01, 0.02), model_error_sd=0.005),
                           seed=5)
    true_gain = 0.55
    for k in range(40):
        yaw = np.zeros(FARM.n_turbines)
        yaw[[0, 4]] = 20.0 if k % 2 else -20.0        # toggled steering blocks
        yaw[[1, 5]] = 12.0 if k % 2 else -12.0
        if k:
            filt.forecast()
        y = _ratios(MODEL, 0.06, 0.25, true_gain, yaw) + rng.normal(0.0, 0.005, 6)
        filt.analyse(y, np.full(6, 0.005 ** 2), _predictor(yaw))
    assert filt.mean()[2] == pytest.approx(true_gain, abs=0.08)


def test_deflection_gain_is_the_model_at_one_and_scales_the_deflection():
    yaw = np.zeros(FARM.n_turbines)
    yaw[0] = 25.0
    base = MODEL.turbine_powers(FARM, 270.0, 8.0, yaw, 0.06, 0.25)
    np.testing.assert_array_equal(MODEL.with_options(deflection_gain=1.0).turbine_powers(
        FARM, 270.0, 8.0, yaw, 0.06, 0.25), base)
    # gain 0: a yawed wake is not deflected, so +25 and -25 deg give the same waked power
    m0 = MODEL.with_options(deflection_gain=0.0)
    minus = yaw.copy()
    minus[0] = -25.0
    np.testing.assert_allclose(m0.turbine_powers(FARM, 270.0, 8.0, yaw, 0.06, 0.25),
                               m0.turbine_powers(FARM, 270.0, 8.0, minus, 0.06, 0.25),
                               rtol=1e-12)
    # more deflection, more power at the turbine behind (T2 sits in T1's wake)
    p = [MODEL.turbine_powers(FARM, 270.0, 8.0, yaw, 0.06, 0.25, deflection_gain=g)[1]
         for g in (0.0, 0.5, 1.0, 1.5)]
    assert np.all(np.diff(p) > 0)
    # the exact yaw gradient at a gain != 1 against central differences
    m = MODEL.with_options(deflection_gain=0.6)
    y0 = np.array([18.0, 9.0, 4.0, 0.0, -12.0, 6.0, 2.0, 0.0, 0.0])
    _, grad = m.farm_power_gradient(FARM, 268.0, 8.0, y0, 0.06, 0.25)
    h = 1e-4
    fd = [(m.turbine_powers(FARM, 268.0, 8.0, y0 + h * e, 0.06, 0.25).sum()
           - m.turbine_powers(FARM, 268.0, 8.0, y0 - h * e, 0.06, 0.25).sum()) / (2 * h)
          for e in np.eye(FARM.n_turbines)]
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-9)


def test_headline_metric_ignores_the_reference_turbine():
    rng = np.random.default_rng(0)
    p = rng.uniform(1.0, 2.0, (100, FARM.n_turbines))
    a = LoopResult("x", 10.0, p, p, p, np.zeros((0, 9)), np.zeros(0), REF, 0.0)
    q = p.copy()
    q[:, REF] *= 0.8                        # only R's power changes (its alignment, say)
    b = LoopResult("x", 10.0, q, q, q, np.zeros((0, 9)), np.zeros(0), REF, 0.0)
    assert b.energy() == a.energy()
    assert b.energy_ratio() == pytest.approx(a.energy_ratio() / 0.8)
    assert a.energy() == pytest.approx(p[:, [i for i in range(9) if i != REF]].sum())


def test_hysteresis_zones_by_hand_and_the_table_keeps_its_side():
    wd = np.arange(260.0, 281.0, 2.0)                          # 260, 262, ..., 280
    off = np.where(wd < 270.0, 20.0, -20.0)[:, None] * np.array([[1.0, 0.0]])
    off[:, 0] += 0.1 * (wd - 270.0)                            # a gentle slope elsewhere
    zones = hysteresis_zones(wd, off, min_zone_width=8.0, yaw_rate_threshold=10.0)
    assert zones[0] == [(265.0, 273.0)]                        # centred on the 268-270 jump
    assert zones[1] == []
    table = FlorisTable(wd, np.array([8.0]), off[:, None, :])
    # outside the zone: the table; inside: the side the turbine came from
    assert table.lookup(262.0, 8.0, None)[0] == pytest.approx(20.0 - 0.8)
    from_left = table.lookup(271.0, 8.0, np.array([19.5, 0.0]))[0]
    from_right = table.lookup(271.0, 8.0, np.array([-19.0, 0.0]))[0]
    assert from_left == pytest.approx(table.value(265.0, 8.0)[0])
    assert from_right == pytest.approx(table.value(273.0, 8.0)[0])
    assert from_left > 15.0 and from_right < -15.0


def test_oracle_beats_aligned_and_every_single_turbine_change_on_its_plant():
    plant = ModelPlant(FARM, MODEL, kw=0.06, sigma0=0.25)
    inflow = generate_inflow(FARM, InflowSpec(duration_s=600, turbulence_intensity=0.06), 4)
    g = oracle_offsets(plant, FARM, REF, inflow.time_s, inflow.direction_deg_tn,
                       inflow.speed_ms_tn, stride_s=30)
    assert g[REF] == 0.0 and np.all(np.abs(g) <= 30.0)
    from casadi_wake._util.angles import circular_mean_deg, wrap180

    wd = inflow.direction_deg_tn[::30]
    dev = wrap180(wd - circular_mean_deg(wd, 0))
    others = [i for i in range(9) if i != REF]

    def energy(off):
        return plant.powers(inflow.time_s[::30], wd, inflow.speed_ms_tn[::30],
                            off[None, :] + dev)[:, others].sum()

    best = energy(g)
    assert best > 1.01 * energy(np.zeros(9))
    for i in others:                        # no single turbine does better 3 deg away
        for d in (-3.0, 3.0):
            h = g.copy()
            h[i] = np.clip(h[i] + d, -30, 30)
            assert energy(h) <= best + 1e-9


def test_filter_controller_in_the_loop_learns_and_earns_on_a_perfect_model():
    inflow = steady_inflow(FARM, 5400, 270.0, 8.0)
    plant = ModelPlant(FARM, MODEL, kw=0.09, sigma0=0.25)
    ctl = Controller("deterministic", FARM, MODEL, REF, kw=0.05)
    res = simulate(inflow, plant, ctl, 10.0)
    aligned = simulate(inflow, plant, Controller("aligned", FARM, MODEL, REF), 10.0)
    kws = [h["kw"] for h in res.history]
    assert abs(kws[-1] - 0.09) < abs(kws[0] - 0.09)           # moved towards the truth
    assert abs(kws[-1] - 0.09) < 0.015
    assert res.energy(3600) > 1.01 * aligned.energy(3600)
    assert all(h["n_observations"] == 6 for h in res.history)   # T1, T5, R free at 270


def test_offline_steering_fit_recovers_the_response_of_a_perfect_model_campaign():
    from casadi_wake.estimation.steering import fit_steering, steering_campaign, steering_gains

    truth = MODEL.with_options(deflection_gain=0.6)
    plant = ModelPlant(FARM, truth, kw=0.07, sigma0=0.25)
    inflow = generate_inflow(FARM, InflowSpec(duration_s=8 * 3600, turbulence_intensity=0.06),
                             5)
    blocks = steering_campaign(plant, FARM, inflow, REF, seed=1)
    assert blocks.steered.sum() == len(blocks) // 2          # toggled blocks
    steered = blocks[blocks.steered]
    assert (steered[[f"setpoint_{i}" for i in range(9)]].abs().sum(axis=1) > 0).all()
    assert (steered[f"setpoint_{REF}"] == 0).all()
    cut = 2 * len(blocks) // 3
    fit = fit_steering(MODEL, FARM, blocks.iloc[:cut], REF)
    # the forward model is the filter's (farm-mean direction nodes, mean speed), not the
    # plant's per-second evaluation: recovered to about 0.1
    assert fit.kw == pytest.approx(0.07, abs=0.012)
    assert fit.deflection_gain == pytest.approx(0.6, abs=0.15)
    before = fit_steering(MODEL, FARM, blocks.iloc[:cut], REF, fit_gain=False)
    assert before.deflection_gain == 1.0
    gains = steering_gains(MODEL, FARM, blocks.iloc[cut:], REF, fit)
    assert len(gains) == (len(blocks) - cut) // 2 or len(gains) == (len(blocks) - cut + 1) // 2
    assert np.mean(np.abs(gains.predicted_pct - gains.realised_pct)) < 1.0


def test_replayed_campaign_blocks_reproduce_their_powers_and_counterfactuals():
    """Replaying steered blocks on their own seconds: at the campaign's set-points the powers
    are the campaign's, at zero set-points they are the aligned counterfactual; a wrong shape
    is refused before any plant call."""
    from casadi_wake.estimation.steering import replay_blocks, steering_campaign

    plant = ModelPlant(FARM, MODEL, kw=0.07, sigma0=0.25)
    inflow = generate_inflow(FARM, InflowSpec(duration_s=3600, turbulence_intensity=0.08), 2)
    st = steering_campaign(plant, FARM, inflow, REF, seed=3).query("steered")
    cols = [f"setpoint_{i}" for i in range(9)]
    same = replay_blocks(plant, FARM, inflow, st, st[cols].to_numpy())
    for i in range(9):
        np.testing.assert_allclose(same[f"power_{i}"], st[f"power_{i}"], rtol=1e-12)
        np.testing.assert_allclose(same[f"aligned_power_{i}"], st[f"aligned_power_{i}"],
                                   rtol=1e-12)
    zero = replay_blocks(plant, FARM, inflow, st, np.zeros((len(st), 9)))
    for i in range(9):
        np.testing.assert_allclose(zero[f"power_{i}"], st[f"aligned_power_{i}"], rtol=1e-12)
    assert (zero.offset_deg == 0).all() and (same.offset_deg == st.offset_deg).all()
    with pytest.raises(ValueError, match=r"\(3, 9\) array of degrees"):
        replay_blocks(plant, FARM, inflow, st, np.zeros((2, 9)))


def test_campaign_block_setpoints_are_the_models_held_nacelle_optimum():
    """block_setpoints: the reference aligned, the bounds met, and no single turbine's
    set-point 2 deg away (within the bounds) or aligned operation does better in the model's
    expected power over the block's direction nodes with the nacelle held (evaluated directly,
    not by the solver)."""
    from casadi_wake.control.campaign import block_setpoints
    from casadi_wake.estimation.steering import N_NODES, steering_campaign

    model = MODEL.with_options(deflection_gain=1.5)
    plant = ModelPlant(FARM, model, kw=0.07, sigma0=0.25)
    inflow = generate_inflow(FARM, InflowSpec(duration_s=2400, turbulence_intensity=0.06), 4)
    st = steering_campaign(plant, FARM, inflow, REF, seed=0).query("steered")
    sp = block_setpoints(model, FARM, st, REF, 0.07, 0.25, bound_deg=20.0)
    assert len(st) == 2 and sp.shape == (2, 9) and np.all(sp[:, REF] == 0)
    assert np.all(np.abs(sp) <= 20.0 + 1e-9) and np.abs(sp).max() > 5.0

    for blk, g in zip(st.itertuples(), sp):
        nodes = np.array([getattr(blk, f"node_{k}") for k in range(N_NODES)])

        def expected(h):
            p = model.turbine_powers(FARM, blk.direction_deg + nodes,
                                     np.full(N_NODES, blk.speed_ms), h[None, :] + nodes[:, None],
                                     0.07, 0.25)
            return p.sum(1).mean()

        best = expected(g)
        assert best >= expected(np.zeros(9)) - 1e-9
        for i in set(range(9)) - {REF}:
            for d in (-2.0, 2.0):
                h = g.copy()
                h[i] = np.clip(h[i] + d, -20.0, 20.0)
                assert expected(h) <= best + 1e-6 * abs(best)
    with pytest.raises(ValueError, match="bound_deg must be a positive number of degrees"):
        block_setpoints(model, FARM, st, REF, 0.07, 0.25, bound_deg=0.0)


def test_a_perfect_models_own_setpoints_earn_what_it_predicts_in_its_own_plant():
    """own_setpoint_gains on a campaign in the model's own plant (kw and response known): the
    replayed blocks earn at the model's set-points, and the predicted gain matches the realised
    one pooled to the filter's farm-mean forward model: the set-points maximise the gain over the
    block's farm-mean direction nodes, the plant runs every second and turbine, so the model
    promises somewhat more than it gets (the optimiser's curse), never several times more."""
    from casadi_wake.control.campaign import own_setpoint_gains
    from casadi_wake.estimation.steering import SteeringFit, steering_campaign

    truth = MODEL.with_options(deflection_gain=1.5)
    plant = ModelPlant(FARM, truth, kw=0.07, sigma0=0.25)
    inflow = generate_inflow(FARM, InflowSpec(duration_s=4 * 3600, turbulence_intensity=0.06),
                             6)
    st = steering_campaign(plant, FARM, inflow, REF, seed=2).query("steered")
    fit = SteeringFit(0.07, 1.5, 0.25, np.zeros((2, 2)), 0.0, 0.0, np.zeros(9, bool))
    gains, replay = own_setpoint_gains(MODEL, FARM, [(plant, inflow, st)], REF, fit, 20.0)
    assert len(gains) == len(replay) == len(st) == 12
    assert (replay[f"setpoint_{REF}"] == 0).all()
    # planned with the fit's response (1.5), not the model's own (1.0)
    from casadi_wake.control.campaign import block_setpoints

    cols = [f"setpoint_{i}" for i in range(FARM.n_turbines)]
    want = block_setpoints(MODEL.with_options(deflection_gain=1.5), FARM, st, REF, 0.07, 0.25,
                           20.0)
    np.testing.assert_allclose(replay[cols].to_numpy(float), want, atol=1e-6)
    assert np.abs(want - block_setpoints(MODEL, FARM, st, REF, 0.07, 0.25, 20.0)).max() > 0.5
    assert gains.realised_pct.mean() > 1.0 and (gains.realised_pct > 0).mean() >= 0.9
    ratio = gains.predicted_pct.sum() / gains.realised_pct.sum()
    assert 0.9 <= ratio <= 1.2
    assert np.mean(np.abs(gains.predicted_pct - gains.realised_pct)) < \
        0.15 * gains.realised_pct.mean()


def test_steering_calibration_example_quick(tmp_path):
    from helpers import load_example

    pytest.importorskip("floris")
    table = load_example("steering_calibration").main(["--quick", "--out", str(tmp_path / "s")])
    assert set(table.fit) == {"before", "after"}
    assert (table[table.fit == "before"].deflection_gain == 1.0).all()
    for name in ("summary.md", "gains.csv", "blocks.csv", "steering_gain.png",
                 "metadata.json", "own_setpoints.csv", "own_setpoint_gains.csv"):
        assert (tmp_path / "s" / name).exists()
    own = pd.read_csv(tmp_path / "s" / "own_setpoint_blocks.csv")
    sp = own[[f"setpoint_{i}" for i in range(9)]].to_numpy()
    assert (own[f"setpoint_{REF}"] == 0).all() and np.all(np.abs(sp) <= 25.0 + 1e-6)
    assert set(own.fit) == {"before", "after"} and (np.abs(sp).max(1) > 1.0).all()


def test_open_loop_cluster_steering_campaign_smoke(tmp_path):
    """The open-loop study's per-cluster steering calibration (--steering-hours): a short
    toggled campaign in FLORIS, before/after fits, the planning sd and the files it writes."""
    from helpers import load_example

    pytest.importorskip("floris")
    from casadi_wake.closedloop.plant import floris_rotor_diameter
    from casadi_wake.tables.case_study import cluster_b

    mod = load_example("open_loop_case_studies")
    out = mod.steering_case(cluster_b(floris_rotor_diameter()), 260.0, (0.05, 0.08), tmp_path,
                            3.0, 0)
    table = out["table"].set_index("fit")
    assert table.loc["before", "deflection_gain"] == 1.0
    assert 0.0 <= out["deflection_gain"] <= 5.0 and out["deflection_gain_sd"] > 0.0
    assert table.loc["after", "planning_sd"] >= table.loc["after", "gain_sd"]
    blocks = pd.read_csv(tmp_path / "steering" / "blocks.csv")
    assert sorted(blocks.turbulence_intensity.unique()) == pytest.approx([0.05, 0.065, 0.08])
    assert set(blocks.part) == {"train", "test"}
    assert (tmp_path / "steering" / "gains.csv").exists()
    own = pd.read_csv(tmp_path / "steering" / "own_setpoint_gains.csv")
    assert set(own.fit) == {"before", "after"}
    assert table.loc["after", "own_n_blocks"] == (own.fit == "after").sum() > 0


def test_the_planning_sd_is_a_difference_quotient_in_gain_units():
    """planning_sd's sensitivity is the predicted gain's change per unit of response: about
    the same for a step of 0.1 and of 0.05 (the gain is smooth in the response), and the sd
    is the parameter sd and the discrepancy over that sensitivity added in quadrature."""
    from casadi_wake.estimation.steering import SteeringFit, planning_sd, steering_campaign

    plant = ModelPlant(FARM, MODEL.with_options(deflection_gain=1.5), kw=0.07, sigma0=0.25)
    inflow = generate_inflow(FARM, InflowSpec(duration_s=2 * 3600, turbulence_intensity=0.06),
                             6)
    blocks = steering_campaign(plant, FARM, inflow, REF, seed=2)
    fit = SteeringFit(0.07, 1.5, 0.25, np.array([[1e-4, 0.0], [0.0, 0.04]]), 0.0, 0.6,
                      np.zeros(9, bool))
    sd1, slope1 = planning_sd(MODEL, FARM, blocks, REF, fit, step=0.1)
    sd2, slope2 = planning_sd(MODEL, FARM, blocks, REF, fit, step=0.05)
    assert slope1 > 0.1 and slope2 == pytest.approx(slope1, rel=0.15)
    assert sd1 == pytest.approx(np.hypot(0.2, 0.6 / slope1), rel=1e-12)
