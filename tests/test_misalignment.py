"""Yaw-error statistics that are not noise: static misalignment from the vane (OpenOA's
method) and zero wake-steering set-points where no wake reaches any turbine."""

import numpy as np
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.data.binning import wide_samples
from casadi_wake.data.misalignment import static_misalignment
from casadi_wake.data.scada import quality_filter, read_scada
from casadi_wake.data.synthetic import synthetic_scada

D = 82.0
ROW = WindFarm([0.0, 5 * D, 10 * D], [0.0, 0.0, 0.0], D, ("A", "B", "C"))
MODEL = LiftingLineModel(power_exponent=2.0, negative_kw="allow")


def samples(static):
    scada, _ = synthetic_scada(MODEL, ROW, n_samples=20000, seed=1,
                               direction_range_deg=(0.0, 359.9), yaw_error_mean_deg=0.0,
                               static_misalignment_deg=static)
    clean, _ = quality_filter(read_scada(scada, turbines=ROW.names), 2050.0)
    return scada, wide_samples(clean, ROW, "wind_direction_deg")[0]


def test_static_misalignment_recovers_an_injected_bias_within_its_interval():
    _, w = samples([0.0, 4.0, 0.0])
    est = static_misalignment(w, ROW, n_boot=100, seed=0).set_index("turbine")
    b = est.loc["B"]
    assert b.significant and b.ci_low_deg <= 4.0 <= b.ci_high_deg
    assert abs(b.static_misalignment_deg - 4.0) < 0.3
    for t in ("A", "C"):       # no bias: the interval covers zero, not used as a yaw error
        assert not est.loc[t, "significant"]
        assert est.loc[t, "ci_low_deg"] <= 0.0 <= est.loc[t, "ci_high_deg"]


def test_no_wake_bins_get_zero_setpoints_and_zero_gain(tmp_path):
    from casadi_wake.estimation.calibration import calibrate
    from casadi_wake.tables import synthesize_table
    from casadi_wake.tables.case_study import write_layout

    scada, _ = samples([0.0, 0.0, 0.0])
    layout = write_layout(ROW, tmp_path / "turbines.csv")
    cfg = {"farm": {"layout": str(layout)}, "model": {"power_exponent": 2.0},
           "data": {"source": "calibration", "northing": False},
           "bins": {"speeds_ms": [7.0]}, "table": {"strategies": ["a0_det", "a5_param"]}}
    from casadi_wake.config.schema import load_config
    from casadi_wake.tables.run import bin_spec

    c = load_config(cfg)
    cal = calibrate(scada, layout, model=LiftingLineModel(**c.model.options()),
                    spec=bin_spec(c), northing=False)
    assert (cal.conditions.yaw_error_mean_deg.abs() > 0.05).any()   # per-bin vane noise
    tab = synthesize_table(cfg, tmp_path / "t", calibration=cal, scheduler="inprocess",
                           progress=False)
    nowake = tab[tab.status == "no wake"]
    waked = tab[tab.success & (tab.status != "no wake")]
    assert len(nowake) > 0 and len(waked) > 0
    assert (nowake.yaw_deg == 0.0).all() and (nowake.expected_gain == 0.0).all()
    # no-wake bins are those far from the row's axis (wind from 0/180 deg +- a sector)
    d = nowake.wind_direction_deg.unique()
    assert np.all(np.abs(d % 180.0 - 90.0) > 10.0)          # >= 10 deg off the E-W row
    assert np.abs(waked.yaw_deg).max() > 1.0


def test_injected_bias_becomes_a_correction_column_not_a_setpoint(tmp_path):
    """A 4 deg static bias on B: the calibration finds it significant, the table carries the
    correction -s for B only (0 for A and C) beside the wake-steering set-point, no-wake bins
    keep zero set-points and zero gain, and the vane set-point is set-point + correction."""
    from casadi_wake.estimation.calibration import calibrate
    from casadi_wake.config.schema import load_config
    from casadi_wake.tables import synthesize_table
    from casadi_wake.tables.case_study import write_layout
    from casadi_wake.tables.run import bin_spec

    scada, _ = samples([0.0, 4.0, 0.0])
    layout = write_layout(ROW, tmp_path / "turbines.csv")
    cfg = {"farm": {"layout": str(layout)}, "model": {"power_exponent": 2.0},
           "data": {"source": "calibration", "northing": False},
           "bins": {"speeds_ms": [7.0]}, "table": {"strategies": ["a0_det"]}}
    c = load_config(cfg)
    cal = calibrate(scada, layout, model=LiftingLineModel(**c.model.options()),
                    spec=bin_spec(c), northing=False)
    est = cal.misalignment.set_index("turbine")
    assert est.loc["B", "significant"] and not est.loc["A", "significant"]
    tab = synthesize_table(cfg, tmp_path / "t", calibration=cal, scheduler="inprocess",
                           progress=False)
    corr = tab.groupby("turbine").static_correction_deg.unique()
    assert list(corr["A"]) == [0.0] and list(corr["C"]) == [0.0]
    assert np.isclose(corr["B"][0], -est.loc["B", "static_misalignment_deg"])
    assert abs(corr["B"][0] + 4.0) < 0.5
    assert np.allclose(tab.vane_setpoint_deg, tab.yaw_deg + tab.static_correction_deg,
                       equal_nan=True)
    nowake = tab[tab.status == "no wake"]
    assert len(nowake) and (nowake.yaw_deg == 0.0).all() and (nowake.expected_gain == 0).all()
    # with the correction switched off the column is zero everywhere
    cfg["data"]["static_misalignment"] = "none"
    tab2 = synthesize_table(cfg, tmp_path / "t2", calibration=cal, scheduler="inprocess",
                            progress=False)
    assert (tab2.static_correction_deg == 0.0).all()
