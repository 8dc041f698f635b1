"""Closed loop: rate-limited yaw drives, convergence with a perfect-model plant, determinism."""

import numpy as np
import pandas as pd
import pytest

from casadi_wake import LiftingLineModel, WindFarm, solve_setpoints
from casadi_wake.closedloop import (Controller, InflowSpec, ModelPlant, generate_inflow,
                                    setpoint_robustness, simulate, steady_inflow, yaw_drive)
from casadi_wake._util.angles import wrap180

FARM = WindFarm.les_layout()
REF = FARM.names.index("R")
MODEL = LiftingLineModel(negative_kw="allow")


def test_yaw_drive_tracks_at_the_limit():
    phi = yaw_drive(np.array([350.0, 10.0]), np.array([20.0, 10.0]), 200, 0.5)
    step = np.abs(wrap180(np.diff(phi, axis=0)))
    assert step.max() <= 0.5 + 1e-12
    assert phi[-1, 0] == pytest.approx(20.0) and np.all(phi[:, 1] == 10.0)
    assert wrap180(phi[30, 0] - 350.0) == pytest.approx(15.0)  # the short way through north


@pytest.mark.parametrize("kind", ["aligned", "stochastic_parameters"])
def test_turbulent_loop_never_exceeds_the_rate(kind):
    inflow = generate_inflow(FARM, InflowSpec(duration_s=2400), seed=3)
    plant = ModelPlant(FARM, LiftingLineModel(), kw=0.06)
    res = simulate(inflow, plant, Controller(kind, FARM, MODEL, REF, rate_deg_s=0.3), 10.0)
    step = np.abs(wrap180(np.diff(res.nacelle_deg_tn, axis=0)))
    assert step.max() <= 0.3 + 1e-9
    assert res.saturation_fraction(0.3) > 0
    assert np.all(res.setpoints_kn[:, REF] == 0.0)


def test_steady_inflow_perfect_model_converges_to_open_loop_optimum():
    inflow = steady_inflow(FARM, 3600, 270.0, 8.0)
    plant = ModelPlant(FARM, MODEL, kw=0.06, sigma0=0.25)
    ctl = Controller("deterministic", FARM, MODEL, REF, parameters="fixed", kw=0.06,
                     sigma0=0.25)
    res = simulate(inflow, plant, ctl, 10.0)
    bounds = np.tile([-30.0, 30.0], (FARM.n_turbines, 1))
    bounds[REF] = 0.0
    opt = solve_setpoints(MODEL, FARM, 270.0, 8.0, 0.06, 0.25, yaw_bounds_deg=bounds)
    np.testing.assert_allclose(res.setpoints_kn[-1], opt.yaw_deg, atol=0.05)
    # the applied misalignment reaches the set-points and the power the open-loop optimum
    np.testing.assert_allclose(res.gamma_deg_tn[-1], opt.yaw_deg, atol=0.05)
    p_end = res.power_tn[-1].sum() / (8.0 / 8.0) ** 3
    assert p_end == pytest.approx(opt.expected_power, rel=1e-4)


def test_estimating_controller_on_steady_perfect_model_improves_power():
    inflow = steady_inflow(FARM, 3600, 270.0, 8.0)
    plant = ModelPlant(FARM, MODEL, kw=0.06, sigma0=0.25)
    aligned = simulate(inflow, plant, Controller("aligned", FARM, MODEL, REF), 10.0)
    det = simulate(inflow, plant, Controller("deterministic", FARM, MODEL, REF), 10.0)
    assert det.power_tn[-600:].sum() > 1.02 * aligned.power_tn[-600:].sum()


def test_same_seed_same_result():
    spec = InflowSpec(duration_s=1800)
    runs = []
    for _ in range(2):
        inflow = generate_inflow(FARM, spec, seed=11)
        plant = ModelPlant(FARM, LiftingLineModel(), kw=0.06)
        runs.append(simulate(inflow, plant, Controller("stochastic_parameters", FARM, MODEL,
                                                       REF, seed=11), 10.0))
    np.testing.assert_array_equal(runs[0].power_tn, runs[1].power_tn)
    np.testing.assert_array_equal(runs[0].setpoints_kn, runs[1].setpoints_kn)
    other = generate_inflow(FARM, spec, seed=12)
    assert not np.array_equal(other.direction_deg_tn, generate_inflow(FARM, spec, 11)
                              .direction_deg_tn)


def test_inflow_statistics():
    inflow = generate_inflow(FARM, InflowSpec(duration_s=6 * 3600, drift_sd_deg=0.0), seed=0)
    u = inflow.speed_ms_tn
    assert u.std() / u.mean() == pytest.approx(0.15, rel=0.15)
    a = wrap180(inflow.direction_deg_tn[:, 0] - 270.0)
    a = a - a.mean()
    lag = 90
    rho = np.corrcoef(a[:-lag], a[lag:])[0, 1]
    assert rho == pytest.approx(np.exp(-1.0), abs=0.12)       # integral time scale ~90 s
    c_near = np.corrcoef(inflow.direction_deg_tn[:, 0], inflow.direction_deg_tn[:, 4])[0, 1]
    c_far = np.corrcoef(inflow.direction_deg_tn[:, 0], inflow.direction_deg_tn[:, 3])[0, 1]
    assert c_near > c_far                                       # coherence decays with distance


def test_robustness_metric_zero_for_identical_series():
    inflow = steady_inflow(FARM, 1800, 270.0, 8.0)
    plant = ModelPlant(FARM, MODEL, kw=0.06)
    ctl = lambda: Controller("deterministic", FARM, MODEL, REF, parameters="fixed")  # noqa
    a = simulate(inflow, plant, ctl(), 5.0)
    b = simulate(inflow, plant, ctl(), 10.0)
    assert setpoint_robustness(a, b) < 1e-6


def test_bad_controller_input():
    with pytest.raises(ValueError, match="unknown controller"):
        Controller("greedy", FARM, MODEL, REF)
    with pytest.raises(ValueError, match="rate_deg_s"):
        Controller("aligned", FARM, MODEL, REF, rate_deg_s=0.0)
    with pytest.raises(ValueError, match="duration_s"):
        InflowSpec(duration_s=1)


def test_seeds_on_workers_give_the_in_process_numbers(tmp_path):
    """The study's seeds run in parallel on a Dask local cluster (``workers=2``): each seed is
    independent, so every run's energy ratio, travel and set-points equal the in-process run's."""
    from casadi_wake.closedloop.study import run_study

    cfg = dict(hours=0.25, seeds=2, periods_min=[12.5],
               controllers=["aligned", "deterministic"], plant="model")
    a = run_study(tmp_path / "a", cfg, progress=False)
    b = run_study(tmp_path / "b", cfg, progress=False, workers=2)
    cols = ["seed", "period_min", "controller", "energy_ratio", "yaw_travel_deg", "updates"]
    pd.testing.assert_frame_equal(a["runs"][cols], b["runs"][cols])
    for key, res in a["results"].items():
        np.testing.assert_array_equal(res.setpoints_kn, b["results"][key].setpoints_kn)
    with pytest.raises(ValueError, match="workers must be a whole number"):
        run_study(tmp_path / "c", cfg, progress=False, workers=0)
