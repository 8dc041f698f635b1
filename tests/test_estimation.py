"""EnKF parameter scenarios and the joint sector fit, on synthetic SCADA with known truth."""

import numpy as np
import pytest

from casadi_wake import LiftingLineModel, WindFarm, estimate_parameters
from casadi_wake.estimation.calibration import calibrate
from casadi_wake.data.synthetic import synthetic_scada
from casadi_wake.estimation import EstimationError, authors_settings, fit_sector
from casadi_wake.estimation.enkf import scenario_masses
from casadi_wake.tables.case_study import write_layout

D = 82.0
MODEL = LiftingLineModel(power_exponent=2.0)
ROW = WindFarm([0.0, 5 * D, 10 * D], [0.0, 0.0, 0.0], D, ("A", "B", "C"))


def test_api_shapes_and_masses():
    farm = WindFarm([0.0, 420.0, 840.0, 1260.0], [0.0, 0.0, 0.0, 0.0], D)
    p = MODEL.turbine_powers(farm, 270.0, 7.0, [0, 0, 0, 0], [0.05, 0.04, 0.06, 0.05], 0.24)
    est = estimate_parameters(MODEL, farm, wind_direction_deg=270.0, wind_speed_ms=7.0,
                              yaw_deg=[0, 0, 0, 0], power_mean=p,
                              power_std=[0.0, 0.05, 0.05, 0.05], n_scenarios=9, seed=0)
    assert est.kw.shape == (9, 4) and est.sigma0.shape == (9, 4)
    assert est.weights.shape == (9,) and est.weights.sum() == pytest.approx(1.0)
    assert est.kw_mean.shape == (4,) and est.sigma0_mean.shape == (4,)
    assert list(est.estimated) == [True, True, True, False]   # the last wake reaches nobody
    assert est.kw[:, 3] == pytest.approx(0.1) and est.sigma0[:, 3] == pytest.approx(0.25)
    np.testing.assert_allclose(np.abs(est.predicted_mean - p).max(), 0.0, atol=0.01)
    # masses: standard-normal cells, symmetric, largest in the middle
    w = scenario_masses(np.linspace(-1, 1, 9))
    np.testing.assert_allclose(w, w[::-1])
    assert np.argmax(w) == 4
    assert estimate_parameters(MODEL, farm, 270.0, 7.0, [0] * 4, p, [0, .05, .05, .05],
                               equal_weights=True).weights == pytest.approx(np.full(9, 1 / 9))
    sc = est.scenario_set()
    assert sc.n == 9 and sc.kw.shape == (9, 4)


def test_seeded_and_reproducible():
    farm = WindFarm([0.0, 420.0], [0.0, 0.0], D)
    args = (MODEL, farm, 270.0, 7.0, [0, 0], [1.0, 0.5], [0.0, 0.1])
    a = estimate_parameters(*args, seed=3)
    b = estimate_parameters(*args, seed=3)
    c = estimate_parameters(*args, seed=4)
    np.testing.assert_array_equal(a.kw, b.kw)
    assert not np.array_equal(a.kw, c.kw)


def test_defaults_fit_better_than_authors_settings():
    farm = WindFarm([0.0, 420.0, 840.0], [0.0, 0.0, 0.0], D)
    p = MODEL.turbine_powers(farm, 272.0, 7.0, [0, 0, 0], [0.06, 0.04, 0.1], [0.22, 0.27, 0.25])
    errs = {}
    for name, st in (("ours", None), ("authors", authors_settings())):
        e = [estimate_parameters(MODEL, farm, 272.0, 7.0, [0, 0, 0], p, [0, 0.05, 0.05],
                                 seed=s, settings=st).error_mean for s in range(3)]
        errs[name] = max(e)
    assert errs["ours"] < 0.002 < errs["authors"]


@pytest.fixture(scope="module")
def synthetic_calibration(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("syn")
    scada, truth = synthetic_scada(MODEL, ROW, n_samples=30000, seed=11, kw=0.05, sigma0=0.24,
                                   direction_range_deg=(250.0, 290.0), yaw_error_sd_deg=3.0,
                                   power_noise_sd=0.03)
    cal = calibrate(scada, write_layout(ROW, tmp / "turbines.csv"), model=MODEL, northing=False)
    return cal, truth


def test_per_bin_fit_matches_binned_means(synthetic_calibration):
    cal, _ = synthetic_calibration
    fitted = cal.bins[(cal.bins.fit_status == "fitted") & (cal.bins.power_ratio_mean < 0.97)]
    assert len(fitted) >= 20
    err = (fitted.model_power_ratio - fitted.power_ratio_mean).abs()
    assert err.max() < 0.02, fitted.loc[err.idxmax()]


def test_scenarios_follow_targets_in_order(synthetic_calibration):
    cal, _ = synthetic_calibration
    sc = cal.scenarios
    waked = cal.bins[(cal.bins.fit_status == "fitted") & (cal.bins.power_ratio_mean < 0.9)]
    checked = 0
    for row in waked.itertuples():
        s = sc[(sc.wind_speed_ms == row.wind_speed_ms)
               & (sc.wind_direction_deg == row.wind_direction_deg)
               & (sc.turbine == row.turbine)].sort_values("z")
        assert np.all(np.diff(s.target) > 0)
        assert np.all(np.diff(s.predicted) > -0.005), s[["z", "target", "predicted"]]
        checked += 1
    assert checked >= 10


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_joint_sector_fit_recovers_truth(seed):
    kw_true, sig_true = 0.045, 0.23
    scada, truth = synthetic_scada(MODEL, ROW, n_samples=6000, seed=seed, kw=kw_true,
                                   sigma0=sig_true, direction_range_deg=(255.0, 285.0),
                                   yaw_error_sd_deg=3.0, power_noise_sd=0.03)
    p = scada.pivot(index="time_utc", columns="turbine", values="power_kw")[list(ROW.names)]
    yaw = scada.pivot(index="time_utc", columns="turbine",
                      values="yaw_misalignment_deg")[list(ROW.names)]
    wd = truth["wind_direction_deg"].to_numpy()
    ratio = p.to_numpy() / p[["A"]].to_numpy()
    # wakes of A are seen at 5 D (B) and 10 D (C): separable
    kw, sig, res = fit_sector(MODEL, ROW, wd, 7.0, yaw.to_numpy(), ratio * np.cos(
        np.deg2rad(yaw[["A"]].to_numpy())) ** 2.0)
    assert abs(kw[0] - kw_true) < 0.01 and abs(sig[0] - sig_true) < 0.02
    kw_s, sig_s, _ = fit_sector(MODEL, ROW, wd, 7.0, yaw.to_numpy(), ratio * np.cos(
        np.deg2rad(yaw[["A"]].to_numpy())) ** 2.0, shared=True)
    assert abs(kw_s[0] - kw_true) < 0.01 and abs(sig_s[0] - sig_true) < 0.02


def test_no_wake_bin_is_reported():
    farm = WindFarm([0.0, 0.0], [0.0, 500.0], D)   # side by side for westerly flow
    with pytest.raises(EstimationError, match="no turbine's wake"):
        estimate_parameters(MODEL, farm, 270.0, 7.0, [0, 0], [1.0, 1.0], [0.0, 0.05],
                            bin_label="test bin")


@pytest.mark.parametrize("kwargs, words", [
    (dict(power_mean=[1.0, 0.5, 0.4]), ["power_mean", "3", "2"]),
    (dict(power_std=[0.0, -0.1]), ["power_std", "-0.1"]),
    (dict(power_mean=[1.0, np.nan]), ["power_mean", "nan"]),
    (dict(n_scenarios=0), ["n_scenarios", "0"]),
])
def test_bad_estimation_input(kwargs, words):
    farm = WindFarm([0.0, 420.0], [0.0, 0.0], D)
    args = dict(wind_direction_deg=270.0, wind_speed_ms=7.0, yaw_deg=[0, 0],
                power_mean=[1.0, 0.5], power_std=[0.0, 0.1])
    with pytest.raises(ValueError) as err:
        estimate_parameters(MODEL, farm, **{**args, **kwargs})
    for w in words:
        assert w in str(err.value)


def test_nan_members_raise_clear_error(monkeypatch):
    farm = WindFarm([0.0, 420.0], [0.0, 0.0], D)
    orig = LiftingLineModel.turbine_powers

    def broken(self, *a, **k):
        p = orig(self, *a, **k)
        if p.ndim == 2 and p.shape[0] > 5:
            p[0, 1] = np.nan
        return p

    monkeypatch.setattr(LiftingLineModel, "turbine_powers", broken)
    with pytest.raises(EstimationError, match="NaN"):
        estimate_parameters(MODEL, farm, 270.0, 7.0, [0, 0], [1.0, 0.5], [0.0, 0.1],
                            bin_label="bad bin")


def test_posterior_scenarios_for_the_tables_cover_the_truth(synthetic_calibration):
    """``data.parameter_scenarios = "posterior"``: every bin of a *_param strategy plans over
    the same equally weighted posterior draws, which bracket the synthetic truth."""
    from casadi_wake.config.schema import load_config
    from casadi_wake.tables.synthesis import build_tasks

    cal, truth = synthetic_calibration
    names = list(ROW.names)
    cfg = load_config({"data": {"parameter_scenarios": "posterior", "n_scenarios": 7,
                                "static_misalignment": "none"},
                       "farm": {"layout": {"x_m": ROW.x_m.tolist(), "y_m": ROW.y_m.tolist(),
                                           "diameter_m": ROW.diameter_m, "names": names}},
                       "model": {"power_exponent": 2.0},
                       "bins": {"speeds_ms": [7.0]},
                       "table": {"strategies": ["a0_param"]}})
    tasks = [t for t in build_tasks(cfg, cal) if t["status"] == "ok"]
    assert tasks and all(t.get("parameter_scenarios") == "posterior" for t in tasks)
    kw = np.asarray(tasks[0]["kw_scen"])
    assert kw.shape == (7, ROW.n_turbines)
    assert all(np.array_equal(np.asarray(t["kw_scen"]), kw) for t in tasks)
    np.testing.assert_allclose(tasks[0]["weights_scen"], 1 / 7)
    assert kw.min() <= 0.05 + 0.015 and kw.max() >= 0.05 - 0.015
