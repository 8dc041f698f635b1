"""Wind roses, empirical power curves, AEP and tables over the whole speed range."""

import numpy as np
import pandas as pd
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.config.schema import ConfigError, load_config
from casadi_wake.data.power_curve import air_density, empirical_turbine, method_of_bins
from casadi_wake.energy import HOURS_PER_YEAR, WindRose, aep_table, bin_mean_power
from casadi_wake.wake.turbine import Turbine, floris_library_yaml

NREL = Turbine.from_floris_yaml(floris_library_yaml("nrel_5MW"))


def test_rose_from_samples_counts_and_wraps():
    wd = np.array([359.0, 1.0, 2.4, 90.0, 91.0, 180.0])
    ws = np.array([8.0, 8.2, 7.6, 8.0, 30.0, 8.4])
    rose = WindRose.from_samples(wd, ws, [0.0, 90.0, 180.0, 270.0], [8.0, 9.0], 2.5, 0.5)
    assert rose.freq_dv[0, 0] == pytest.approx(3 / 6)       # 359 and 1 and 2.4 deg -> 0 bin
    assert rose.freq_dv[1, 0] == pytest.approx(1 / 6)
    assert rose.freq_dv[2, 0] == pytest.approx(1 / 6)
    assert rose.outside == pytest.approx(1 / 6)              # 30 m/s is in no speed bin
    with pytest.raises(ValueError, match="one value per record"):
        WindRose.from_samples(wd, ws[:3], [0.0], [8.0])


def test_regrid_conserves_frequency_and_csv_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    f = rng.random((360, 25))
    rose = WindRose(np.arange(360.0), np.arange(25.0), f / f.sum(), 0.5, 0.5, "fine")
    coarse = rose.regrid(np.arange(0.0, 360.0, 5.0), np.arange(3.0, 26.0), 2.5, 0.5)
    # speeds 0-2 m/s are outside the coarse speed bins; every direction is covered
    assert coarse.freq_dv.sum() + coarse.outside == pytest.approx(1.0)
    assert coarse.freq_dv.sum() == pytest.approx(rose.freq_dv[:, 3:].sum())
    back = WindRose.from_csv(coarse.to_csv(tmp_path / "rose.csv"))
    # frequencies that sum to less than one are kept as they are: the rest stays outside
    assert np.allclose(back.freq_dv, coarse.freq_dv)
    assert back.outside == pytest.approx(coarse.outside)
    assert "moved by up to 2 deg" in coarse.source
    # counts (a sum above one) are divided by their sum, and the rose says so
    counts = coarse.to_frame().assign(frequency=lambda d: d.frequency * 1000)
    counts.to_csv(tmp_path / "counts.csv", index=False)
    c = WindRose.from_csv(tmp_path / "counts.csv")
    assert c.freq_dv.sum() == pytest.approx(1.0) and "divided by their sum" in c.source
    bad = tmp_path / "bad.csv"
    pd.DataFrame({"wind_direction_deg": [0.0], "wind_speed_ms": [8.0]}).to_csv(bad, index=False)
    with pytest.raises(ValueError, match="bad.csv: missing column"):
        WindRose.from_csv(bad)


def test_regrid_refuses_to_move_frequency_it_cannot_place(tmp_path):
    one = WindRose(np.arange(0.0, 360.0, 30.0), np.array([8.0]), np.full((12, 1), 1 / 12),
                   15.0, 0.5, "csv one_speed.csv")
    with pytest.raises(ValueError, match=r"one_speed.csv has a single wind speed \(8 m/s\)"):
        one.regrid(np.arange(0.0, 360.0, 30.0), np.arange(3.0, 26.0), 15.0, 0.5)
    with pytest.raises(ValueError, match="direction bins 30 deg wide, wider than the 5 deg"):
        one.regrid(np.arange(0.0, 360.0, 5.0), np.array([8.0]), 2.5, 0.5)


def test_turbulence_intensity_per_bin_survives_csv_and_regrid(tmp_path):
    f = np.full((4, 2), 1 / 8)
    ti = np.array([[0.05, 0.06], [0.07, 0.08], [0.09, 0.10], [0.11, 0.12]])
    rose = WindRose(np.array([0.0, 1.0, 90.0, 91.0]), np.array([8.0, 9.0]), f, 0.5, 0.5,
                    "fine", ti_dv=ti)
    back = WindRose.from_csv(rose.to_csv(tmp_path / "ti.csv"))
    assert np.allclose(back.ti_dv, ti)
    coarse = rose.regrid(np.array([0.0, 90.0]), np.array([8.0, 9.0]), 5.0, 0.5)
    # equal frequencies: each coarse bin's TI is the mean of its two sources
    assert np.allclose(coarse.ti_dv, [[0.06, 0.07], [0.10, 0.11]])


def test_bootstrap_by_days_and_multinomial():
    t = pd.date_range("2014-01-01", periods=6 * 144, freq="10min", tz="UTC")
    day = t.day.to_numpy()
    wd = np.where(day % 2 == 0, 270.0, 90.0)          # the direction changes by day
    rose = WindRose.from_samples(wd, np.full(t.size, 8.0), [90.0, 270.0], [8.0], 2.5, 0.5,
                                 times=t)
    b = rose.bootstrap(400, seed=1)
    assert b.shape == (400, 2, 1)
    assert np.allclose(b.sum((1, 2)), 1.0)
    # whole days are resampled: each replicate's 270-deg share is a multiple of 1/6
    assert np.allclose((b[:, 1, 0] * 6) % 1, 0, atol=1e-9) or \
        np.allclose(np.round(b[:, 1, 0] * 6), b[:, 1, 0] * 6)
    assert b[:, 1, 0].mean() == pytest.approx(0.5, abs=0.03)
    m = WindRose(rose.wind_direction_deg, rose.wind_speed_ms, rose.freq_dv, 2.5, 0.5,
                 n_records=100).bootstrap(200, seed=2)
    assert m.shape == (200, 2, 1) and 0 < m.std() < 0.1
    assert WindRose(rose.wind_direction_deg, rose.wind_speed_ms, rose.freq_dv, 2.5,
                    0.5).bootstrap(10) is None


def test_aep_of_a_lone_turbine_is_hours_times_power():
    farm = WindFarm([0.0], [0.0], NREL.rotor_diameter_m, turbines=NREL)
    rose = WindRose(np.array([270.0]), np.array([8.0, 12.0]), np.array([[0.3, 0.2]]), 2.5,
                    1e-9)
    m = LiftingLineModel(power_exponent=1.88)
    res = aep_table(m, farm, rose, {"zero": np.zeros((1, 2, 1)),
                                    "yawed": np.full((1, 2, 1), 20.0)}, n_boot=0)
    expect = HOURS_PER_YEAR * (0.3 * NREL.power(8.0) + 0.2 * NREL.power(12.0)) / 1000
    assert res.aep_baseline_mwh.iloc[0] == pytest.approx(expect, rel=1e-9)
    assert res.aep_gain_mwh.iloc[0] == pytest.approx(0.0, abs=1e-9)
    assert res.aep_gain_pct.iloc[1] == pytest.approx(100 * (np.cos(np.deg2rad(20)) ** 1.88 - 1),
                                                     rel=1e-9)
    with pytest.raises(ValueError, match="turbine curves"):
        bin_mean_power(m, WindFarm([0.0], [0.0], 126.0), rose, np.zeros((1, 2, 1)))


def test_bin_average_over_speed_width():
    """With a finite speed width the bin power is the Gauss-Legendre mean of the curve."""
    farm = WindFarm([0.0], [0.0], NREL.rotor_diameter_m, turbines=NREL)
    rose = WindRose(np.array([270.0]), np.array([8.0]), np.array([[1.0]]), 2.5, 1.0)
    p = bin_mean_power(LiftingLineModel(), farm, rose, np.zeros((1, 1, 1)), nodes=(5, 3))
    fine = NREL.power(np.linspace(7.0, 9.0, 20001)).mean()
    assert p[0, 0] == pytest.approx(fine, rel=2e-3)


def test_method_of_bins_recovers_a_known_curve():
    rng = np.random.default_rng(3)
    u = rng.uniform(2.0, 20.0, 40000)
    p = NREL.power(u) * 2050.0 / 5000.0 + rng.normal(0, 5.0, u.size)
    clean = pd.DataFrame({"turbine": "A", "wind_speed_ms": u, "power_kw": np.maximum(p, 0.1),
                          "ambient_temp_c": 15.0})
    curve = method_of_bins(clean, elevation_m=0.0)
    assert air_density(15.0, 0.0) == pytest.approx(1.225, rel=1e-3)
    mid = curve[(curve.wind_speed_ms > 5) & (curve.wind_speed_ms < 10)]
    truth = NREL.power(mid.wind_speed_ms) * 2050.0 / 5000.0
    assert np.max(np.abs(mid.power_kw - truth)) < 15.0       # within bin-averaging error
    t = empirical_turbine(curve, "A", 82.0, 80.0, 2050.0)
    assert t.cut_out_ms == 25.0 and t.rated_power_kw <= 2050.0
    assert 10.5 <= t.rated_speed_ms <= 12.5
    assert any("ASSUMED" in n for n in t.notes)
    # constant thrust above rated: Ct U^2 constant
    above = np.array([14.0, 18.0, 22.0])
    assert np.allclose(t.ct(above) * above ** 2, t.ct(above[0]) * above[0] ** 2, rtol=0.02)
    cold = clean.assign(ambient_temp_c=-10.0)            # denser air: normalised speed higher
    assert method_of_bins(cold).wind_speed_ms.mean() > curve.wind_speed_ms.mean()


def test_config_turbine_and_whole_speed_range():
    from casadi_wake.tables.synthesis import farm_from_config, speed_centres

    cfg = load_config({"farm": {"grid": {"rows": 1, "cols": 3, "spacing_d": 7.0},
                                "turbine": "floris:nrel_5MW"},
                       "data": {"source": "prescribed"},
                       "bins": {"speeds_ms": "turbine", "speed_half_width_ms": 0.5},
                       "table": {"strategies": ["a0_det"]}})
    farm = farm_from_config(cfg)
    assert farm.has_turbines and farm.diameter_m == NREL.rotor_diameter_m
    assert speed_centres(cfg, farm) == [float(x) for x in range(3, 26)]
    with pytest.raises(ConfigError, match="needs farm.turbine"):
        load_config({"bins": {"speeds_ms": "turbine"}})
    with pytest.raises(ConfigError, match="energy.wind_rose needs farm.turbine"):
        load_config({"energy": {"wind_rose": "scada"}})
    with pytest.raises(ConfigError, match="farm.turbine"):
        load_config({"farm": {"turbine": "nothere.yaml"}})


def test_whole_range_table_steers_below_rated_only(tmp_path):
    """A table from cut-in to cut-out: set-points fade to zero above rated, where waked
    turbines reach rated, and the AEP report is written beside it."""
    from casadi_wake.tables.run import synthesize_table

    rose = WindRose(np.array([270.0]), np.arange(4.0, 26.0, 3.0),
                    np.full((1, 8), 1.0 / 8), 2.5, 1.5)
    path = rose.to_csv(tmp_path / "rose.csv")
    cfg = load_config({"farm": {"grid": {"rows": 1, "cols": 3, "spacing_d": 7.0},
                                "turbine": "floris:nrel_5MW"},
                       "model": {"power_exponent": 1.88},
                       "data": {"source": "prescribed", "kw": 0.05, "sigma0": 0.25},
                       "bins": {"speeds_ms": np.arange(4.0, 26.0, 3.0).tolist(),
                                "speed_half_width_ms": 1.5, "directions_deg": [270.0]},
                       "table": {"strategies": ["a0_det"], "yaw_error": "none"},
                       "energy": {"wind_rose": str(path), "bootstrap": 0}})
    table = synthesize_table(cfg, tmp_path / "t", scheduler="inprocess", progress=False)
    yaw = table.pivot(index="wind_speed_ms", columns="turbine", values="yaw_deg")
    assert (yaw.loc[[4.0, 7.0, 10.0]].abs().max(axis=1) > 5).all()
    assert np.allclose(yaw.loc[[16.0, 19.0, 22.0, 25.0]], 0.0, atol=1e-4)
    aep = pd.read_csv(tmp_path / "t" / "aep.csv")
    assert aep.aep_gain_mwh.iloc[0] > 0
    assert (tmp_path / "t" / "aep.md").read_text().count("a0_det") == 1


def test_the_day_bootstrap_keeps_the_mass_outside_the_bins():
    """Each day a quarter of the records blow at 30 m/s (outside every speed bin, which AEP
    counts at zero power) and a varying share of the rest from 90 deg: every day-bootstrap
    replicate holds 75 % of the record in the bins, never renormalised to 100 %; the
    multinomial bootstrap keeps the outside share in expectation."""
    t = pd.date_range("2014-01-01", periods=4 * 144, freq="10min", tz="UTC")
    slot = np.arange(t.size) % 144
    ws = np.where(slot % 4 == 0, 30.0, 8.0)
    wd = np.where((slot < 36 * (1 + t.day.to_numpy() % 3)), 90.0, 270.0)
    rose = WindRose.from_samples(wd, ws, [90.0, 270.0], [8.0], 2.5, 0.5, times=t)
    assert rose.outside == pytest.approx(0.25)
    b = rose.bootstrap(50, seed=3)
    np.testing.assert_allclose(b.sum((1, 2)), 0.75, atol=1e-12)
    assert b[:, 0, 0].std() > 0                           # the days differ
    m = WindRose(rose.wind_direction_deg, rose.wind_speed_ms, rose.freq_dv, 2.5, 0.5,
                 n_records=400).bootstrap(400, seed=4)          # freq sums to 0.75
    assert m.sum((1, 2)).mean() == pytest.approx(0.75, abs=0.01)


@pytest.mark.parametrize("src_step, dst_step, ok", [(10.0, 5.0, False), (5.0, 5.0, True),
                                                     (5.0, 10.0, True)])
def test_regrid_refuses_source_bins_wider_than_the_target_even_twice(src_step, dst_step, ok):
    src = np.arange(0.0, 360.0, src_step)
    rose = WindRose(src, np.array([6.0, 8.0]), np.full((src.size, 2), 0.5 / src.size),
                    src_step / 2, 1.0, "csv r.csv")
    dst = np.arange(0.0, 360.0, dst_step)
    if ok:
        back = rose.regrid(dst, np.array([6.0, 8.0]), dst_step / 2, 1.0)
        assert back.freq_dv.sum() == pytest.approx(1.0)
    else:
        with pytest.raises(ValueError, match=f"direction bins {2 * src_step / 2:g} deg wide"):
            rose.regrid(dst, np.array([6.0, 8.0]), dst_step / 2, 1.0)
    speeds = WindRose(src, np.array([6.0, 8.0]), np.full((src.size, 2), 0.5 / src.size),
                      src_step / 2, 1.0, "csv r.csv")
    with pytest.raises(ValueError, match="speed bins 2 m/s wide, wider than the 1 m/s"):
        speeds.regrid(src, np.arange(5.0, 10.0), src_step / 2, 0.5)
