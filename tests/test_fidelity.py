"""Fidelity of the model and the studies: tests placed where the conclusions live (each names
the mutation of the audit it catches)."""

import numpy as np
import pytest

from casadi_wake import LiftingLineModel, ScenarioSet, WindFarm, estimate_parameters
from casadi_wake import solve_setpoints
from casadi_wake.wake.geometry import wake_diameter
from casadi_wake._util.statistics import block_bootstrap, paired_summary

D = 126.0
MODEL = LiftingLineModel(negative_kw="allow")


# ----------------------------------------------------------------------------- footprint
@pytest.mark.parametrize("dy_d", [0.0, 0.3, 0.7])
def test_power_is_continuous_in_kw_across_zero_with_the_footprint(dy_d):
    farm = WindFarm([0.0, 7 * D], [0.0, dy_d * D], D)   # westerly: y' = -northing
    kws = np.array([-2e-3, -1e-3, -1e-4, 0.0, 1e-4, 1e-3, 2e-3])
    p2 = np.array([MODEL.turbine_powers(farm, 270.0, 8.0, [0.0, 0.0], k, 0.25)[1] for k in kws])
    assert p2.max() < 0.999                                    # the wake acts on both sides
    assert np.max(np.abs(np.diff(p2))) < 0.01                  # no jump at kw = 0
    if dy_d == 0.0:
        assert np.all(np.diff(p2) > 0)                         # in line: wider wake, less deficit


@pytest.mark.parametrize("kw", [0.03, 0.08])
def test_footprint_edge_with_lateral_offsets(kw):
    """Mutation caught: doubling the footprint half-width (it would wake the 'outside' rotor)."""
    x = 6.0
    edge = 0.5 * (1.0 + wake_diameter(x, kw))                  # |dy| at which the rotor leaves
    for sign in (1.0, -1.0):
        inside = WindFarm([0.0, x * D], [0.0, sign * (edge - 0.02) * D], D)
        outside = WindFarm([0.0, x * D], [0.0, sign * (edge + 0.02) * D], D)
        p_in = MODEL.turbine_powers(inside, 270.0, 8.0, [0.0, 0.0], kw, 0.25)[1]
        p_out = MODEL.turbine_powers(outside, 270.0, 8.0, [0.0, 0.0], kw, 0.25)[1]
        assert p_in < 1.0 - 1e-9 and p_out == 1.0
        off = LiftingLineModel(negative_kw="allow", footprint=False)
        assert off.turbine_powers(outside, 270.0, 8.0, [0.0, 0.0], kw, 0.25)[1] < 1.0


# ----------------------------------------------------------------------------- Ct' mode
def test_ct_prime_mode_value_by_hand():
    """Mutation caught: thrust with cos(gamma) instead of cos^2(gamma) in Ct(gamma)."""
    ctp = 4.0 / 3.0
    model = LiftingLineModel(yaw_mode="ct-prime", ct_prime=ctp, power_exponent=2.0)
    farm = WindFarm([0.0], [0.0], D)
    for gamma in (0.0, 15.0, 30.0):
        g = np.radians(gamma)
        ct = 16 * ctp / (4 + ctp * np.cos(g) ** 2) ** 2
        a = 0.5 * (1 - np.sqrt(1 - ct * np.cos(g) ** 2))
        out = model.evaluate(farm, 270.0, 8.0, [gamma], 0.05, 0.25)
        assert out["du0"][0, 0] == pytest.approx(2 * a, rel=1e-12)
        assert out["power"][0, 0] == pytest.approx(np.cos(g) ** 2, rel=1e-12)


# ----------------------------------------------------------------------------- EnKF
def test_enkf_reaches_its_accuracy():
    """Mutation caught: halving the Kalman gain (fit error 3e-5 -> 5e-4)."""
    model = LiftingLineModel(power_exponent=2.0)
    farm = WindFarm([0.0, 420.0, 840.0], [0.0, 0.0, 0.0], 82.0)
    p = model.turbine_powers(farm, 272.0, 7.0, [0, 0, 0], [0.06, 0.04, 0.1], [0.22, 0.27, 0.25])
    errs = [estimate_parameters(model, farm, 272.0, 7.0, [0, 0, 0], p, [0, 0.05, 0.05],
                                seed=s).error_mean for s in range(3)]
    assert max(errs) < 2e-4


def test_enkf_recovers_identifiable_parameters():
    """Where kw and sigma0 are identifiable (the sector fit over wakes at two distances) the
    fit returns the truth that generated the data."""
    from casadi_wake.estimation.enkf import fit_sector

    model = LiftingLineModel(power_exponent=2.0)
    farm = WindFarm([0.0, 5 * 82.0, 10 * 82.0], [0.0, 0.0, 0.0], 82.0)
    wd = np.arange(262.0, 279.0, 2.0)
    yaw = np.zeros((wd.size, 3))
    p = model.turbine_powers(farm, wd, 7.0, yaw, 0.045, 0.23)
    kw, sig = fit_sector(model, farm, wd, 7.0, yaw, p, shared=True)[:2]
    assert kw[0] == pytest.approx(0.045, abs=3e-3) and sig[0] == pytest.approx(0.23, abs=5e-3)


# ----------------------------------------------------------------------------- statistics
def test_block_bootstrap_recomputed_by_hand():
    """Mutation caught: an unpaired (or sample-wise) bootstrap gives other numbers."""
    rng = np.random.default_rng(5)
    day = np.repeat(np.arange(12), 20)
    common = rng.normal(0, 1, day.size)
    a = 10 + common + rng.normal(0, 0.05, day.size) + 0.03
    b = 10 + common + rng.normal(0, 0.05, day.size)
    res = block_bootstrap(a - b, day, n_boot=500, seed=3)
    # by hand: the same draws
    r = np.random.default_rng(3)
    sums = np.array([(a - b)[day == k].sum() for k in range(12)])
    pick = r.integers(0, 12, size=(500, 12))
    means = sums[pick].sum(1) / (20.0 * 12)
    lo, hi = np.quantile(means, [0.025, 0.975])
    assert (res["ci_low"], res["ci_high"]) == pytest.approx((lo, hi), rel=1e-12)
    assert res["ci_low"] > 0      # the pairing removes the common noise: the gain is resolved
    unpaired = np.quantile([rng.choice(a, a.size).mean() - rng.choice(b, b.size).mean()
                            for _ in range(300)], [0.025, 0.975])
    assert unpaired[0] < 0 < unpaired[1]


def test_paired_summary_by_hand():
    d = np.array([0.1, 0.3, -0.05, 0.2, 0.15])
    s = paired_summary(d)
    from scipy import stats

    half = stats.t.ppf(0.975, 4) * d.std(ddof=1) / np.sqrt(5)
    assert (s["ci_low"], s["ci_high"]) == pytest.approx((d.mean() - half, d.mean() + half))
    assert s["t_pvalue"] == pytest.approx(stats.ttest_1samp(d, 0).pvalue)


def test_setpoint_robustness_by_hand():
    """Mutation caught: |.| instead of squares in the robustness metric."""
    from casadi_wake.closedloop.simulate import LoopResult, setpoint_robustness

    def result(period, times, sp):
        n = sp.shape[1]
        z = np.zeros((2, n))
        return LoopResult("x", period, z, z, z, sp, np.asarray(times, float), n - 1, 0.0)

    fast = result(10.0, [600, 1200, 1800], np.array([[2.0, 1.0, 0.0], [4.0, -1.0, 0.0],
                                                     [0.0, 3.0, 0.0]]))
    slow = result(20.0, [600, 1800], np.array([[1.0, 1.0, 0.0], [3.0, 1.0, 0.0]]))
    # slow interpolated at 1200 s: [2, 1]; differences: T1 (1, 2, -3), T2 (0, -2, 2)
    expected = np.mean([np.mean([1.0, 4.0, 9.0]), np.mean([0.0, 4.0, 4.0])])
    assert setpoint_robustness(fast, slow) == pytest.approx(expected)
    assert setpoint_robustness(slow, fast) == pytest.approx(expected)


# ----------------------------------------------------------------------------- rate limits
def test_rate_limited_solve_under_a_veering_wind():
    """The wind veers 20 deg over a 3-step horizon of 10 s steps; at 0.5 deg/s the nacelle may
    move 5 deg per step: the limit is met and active, in the nacelle frame phi = alpha - gamma."""
    farm = WindFarm([0.0, 6 * D], [0.0, 0.0], D)
    wd = np.array([270.0, 280.0, 290.0])
    res = solve_setpoints(MODEL, farm, wd, 8.0, 0.05, 0.25, dt_s=[10.0, 10.0, 10.0],
                          rate_limit_deg_s=0.5, nacelle_deg=[270.0, 270.0])
    phi = np.vstack([[270.0, 270.0], (wd[:, None] - res.yaw_deg) % 360.0])
    step = np.abs((np.diff(phi, axis=0) + 180.0) % 360.0 - 180.0)
    assert step.max() <= 5.0 + 1e-6
    assert np.isclose(step, 5.0, atol=1e-4).any()          # the drive is at its limit
    assert res.success and res.rate_violation_deg < 1e-6


# ----------------------------------------------------------------------------- closed loop
def test_floris_plant_takes_the_inflows_turbulence_and_the_farms_rotor():
    pytest.importorskip("floris")
    from casadi_wake.closedloop.inflow import InflowSpec
    from casadi_wake.closedloop.plant import FlorisPlant, floris_rotor_diameter
    from casadi_wake.closedloop.study import make_plant

    spec = InflowSpec(duration_s=60, turbulence_intensity=0.12)
    farm = WindFarm.les_layout(floris_rotor_diameter())
    plant = make_plant("floris", farm, spec)
    assert plant.ti == spec.turbulence_intensity
    assert plant.yaw_loss_exponent == pytest.approx(1.88)
    with pytest.raises(ValueError, match="rotor"):
        FlorisPlant(WindFarm.les_layout(100.0), 0.12)


def test_advection_delay_moves_the_downstream_response_by_dx_over_u():
    from casadi_wake.closedloop.inflow import steady_inflow
    from casadi_wake.closedloop.plant import ModelPlant
    from casadi_wake.closedloop.simulate import delayed_powers

    farm = WindFarm([0.0, 7 * D], [0.0, 0.0], D)
    u = 8.0
    inflow = steady_inflow(farm, 400, 270.0, u)
    plant = ModelPlant(farm, MODEL, kw=0.05, sigma0=0.25)
    gamma = np.zeros((400, 2))
    gamma[100:, 0] = 25.0                                    # the upstream turbine yaws at 100 s
    delayed = delayed_powers(plant, inflow, gamma, 0, 400)[:, 1]
    instant = plant.powers(inflow.time_s, inflow.direction_deg_tn, inflow.speed_ms_tn, gamma)[:, 1]
    t_instant = np.flatnonzero(np.abs(np.diff(instant)) > 1e-9)[0] + 1
    t_delayed = np.flatnonzero(np.abs(np.diff(delayed)) > 1e-9)[0] + 1
    assert t_instant == 100
    assert abs(t_delayed - (100 + 7 * D / u)) <= 1.0
    np.testing.assert_allclose(delayed[-1], instant[-1])    # same steady state


def test_condition_scenarios_describe_the_held_nacelle():
    """On a steady perfect-model plant with a direction spread, the stochastic-conditions
    controller (whose scenarios shift the misalignment with the wind, as the held nacelle does)
    earns at least the deterministic controller's power and, within noise, the aligned one's.
    Mutation caught: direction nodes that keep gamma fixed relative to the local wind (they
    lose about 0.8 % against aligned control here)."""
    from casadi_wake.closedloop.controllers import Controller
    from casadi_wake.closedloop.inflow import InflowSpec, generate_inflow
    from casadi_wake.closedloop.plant import ModelPlant
    from casadi_wake.closedloop.simulate import simulate

    farm = WindFarm.les_layout()
    ref = farm.names.index("R")
    plant = ModelPlant(farm, MODEL, kw=0.06, sigma0=0.25)
    spec = InflowSpec(duration_s=2 * 3600, direction_sd_deg=6.0, drift_sd_deg=0.0,
                      turbulence_intensity=0.05, coherence_length_m=1e5)
    er = {k: [] for k in ("aligned", "deterministic", "stochastic_conditions")}
    for seed in range(3):
        inflow = generate_inflow(farm, spec, seed)
        for kind in er:
            opts = {} if kind == "aligned" else dict(parameters="fixed", kw=0.06, sigma0=0.25,
                                                     n_speed_nodes=1)
            ctl = Controller(kind, farm, MODEL, ref, **opts)
            er[kind].append(simulate(inflow, plant, ctl, 12.5).energy_ratio(start_s=750))
    m = {k: np.mean(v) for k, v in er.items()}
    assert m["stochastic_conditions"] >= m["deterministic"]
    assert m["stochastic_conditions"] >= m["aligned"] * (1 - 0.002)
