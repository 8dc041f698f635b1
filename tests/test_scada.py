"""SCADA ingestion, QC, northing, binning: real La Haute Borne data and synthetic truth."""

import numpy as np
import pandas as pd
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.data.binning import BinSpec, bin_scada
from casadi_wake._util.angles import wrap180
from casadi_wake.data.northing import apply_northing, calibrate_northing, find_spells
from casadi_wake.data.scada import quality_filter, read_layout, read_scada, shipped_path
from casadi_wake.data.synthetic import synthetic_scada

D = 82.0
MODEL = LiftingLineModel(power_exponent=2.0)
ROW = WindFarm([0.0, 5 * D, 10 * D], [0.0, 0.0, 0.0], D, ("A", "B", "C"))


@pytest.fixture(scope="module")
def lhb():
    table, farm = read_layout()
    return read_scada(shipped_path(), turbines=farm.names), farm


def test_shipped_data_and_attribution():
    readme = (shipped_path("README.md")).read_text()
    assert "Licence Ouverte" in readme and "La Haute Borne" in readme
    table, farm = read_layout()
    assert farm.names == ("R80711", "R80721", "R80736", "R80790") and farm.diameter_m == 82


def test_read_shipped_scada(lhb):
    df, farm = lhb
    assert len(df) == 210216
    assert str(df.time.dt.tz) == "UTC"
    assert set(df.columns) >= {"time", "turbine", "power_kw", "vane_deg", "nacelle_deg"}


def test_qc_counts_every_removed_row(lhb):
    df, _ = lhb
    clean, rep = quality_filter(df, 2050.0)
    assert rep.n_input == len(df) and rep.n_kept == len(clean)
    assert rep.table.n_removed.sum() == len(df) - len(clean)
    assert {"nan", "power<=0", "pitched/stopped"} <= set(rep.table.reason)
    assert clean[["power_kw", "pitch_deg"]].notna().all().all()
    assert (clean.power_kw > 0).all()


def test_stuck_sensor_detected():
    scada, _ = synthetic_scada(MODEL, ROW, n_samples=200, seed=0)
    df = read_scada(scada, turbines=ROW.names)
    idx = df.index[df.turbine == "B"][50:60]
    df.loc[idx, "vane_deg"] = 3.21
    clean, rep = quality_filter(df, 2050.0, stuck_records=6)
    row = rep.table[(rep.table.reason == "stuck vane_deg")]
    assert row.turbine.tolist() == ["B"] and row.n_removed.sum() == 10


@pytest.mark.parametrize("mutate, words", [
    (lambda d: d.drop(columns="pitch_deg"), ["pitch_deg", "missing"]),
    (lambda d: d.assign(time_utc=d.time_utc.where(d.index != 5, "not a time")),
     ["unparseable", "not a time"]),
    (lambda d: pd.concat([d, d.iloc[[3]]]), ["duplicate", "time"]),
    (lambda d: d.assign(turbine=d.turbine.replace("C", "Z")), ["not in the layout", "Z"]),
    (lambda d: d[d.turbine != "C"], ["not in the data", "C"]),
])
def test_bad_scada(mutate, words):
    scada, _ = synthetic_scada(MODEL, ROW, n_samples=50, seed=0)
    with pytest.raises(ValueError) as err:
        read_scada(mutate(scada), turbines=ROW.names)
    for w in words:
        assert w in str(err.value)


def test_wide_table_equals_long():
    scada, _ = synthetic_scada(MODEL, ROW, n_samples=40, seed=0)
    long = read_scada(scada, turbines=ROW.names)
    wide = scada.pivot(index="time_utc", columns="turbine").reset_index()
    wide.columns = ["time" if a == "time_utc" else f"{a}|{b}" for a, b in wide.columns]
    cols = {"time": "time", "power_kw": "power_kw|{turbine}",
            "wind_speed_ms": "wind_speed_ms|{turbine}",
            "wind_direction_deg": "wind_direction_deg|{turbine}",
            "nacelle_deg": "nacelle_position_deg|{turbine}",
            "vane_deg": "yaw_misalignment_deg|{turbine}", "pitch_deg": "pitch_deg|{turbine}"}
    w = read_scada(wide, columns=cols, turbines=ROW.names, wide=True)
    pd.testing.assert_frame_equal(w[long.columns], long)


def test_northing_recovers_injected_offsets_and_spell():
    offsets = np.array([22.0, 17.0, 27.0])
    scada, truth = synthetic_scada(MODEL, ROW, n_samples=9000, seed=5, kw=0.05, sigma0=0.24,
                                   direction_range_deg=(200.0, 340.0), yaw_error_sd_deg=2.0,
                                   northing_offset_deg=offsets)
    df = read_scada(scada, turbines=ROW.names)
    spell = (df.turbine == "B") & (df.time >= "2014-01-20") & (df.time < "2014-01-24")
    df.loc[spell, "wind_direction_deg"] = (df.loc[spell, "wind_direction_deg"] + 60) % 360
    clean, _ = quality_filter(df, 2050.0)
    off, spells = calibrate_northing(clean, ROW, period="MS")
    assert len(spells) == 1 and spells.turbine.iloc[0] == "B" and spells.days.iloc[0] >= 3
    got = off.groupby("turbine").offset_deg.median()[list(ROW.names)].to_numpy()
    np.testing.assert_allclose(wrap180(got + offsets), 0.0, atol=1.5)  # corrected = logged + offset
    cal, removed = apply_northing(clean, off, spells)
    assert removed.n_removed.sum() == int((spell & df.index.isin(clean.index)).sum()) or \
        removed.n_removed.sum() > 400
    err = wrap180(cal.merge(truth, on="time").pipe(
        lambda m: m.wind_direction_cal_deg - m.wind_direction_deg_y))
    assert np.median(np.abs(err)) < 2.0


def test_spell_detector_ignores_steady_data():
    idx = pd.date_range("2014-01-01", periods=3000, freq="10min", tz="UTC")
    rng = np.random.default_rng(0)
    base = rng.uniform(0, 360, idx.size)
    w = pd.DataFrame({t: (base + rng.normal(0, 2, idx.size)) % 360 for t in "ABC"}, index=idx)
    assert find_spells(w, 10.0, 2).empty


def test_binning_reports_empty_and_sparse_bins():
    scada, _ = synthetic_scada(MODEL, ROW, n_samples=400, seed=2,
                               direction_range_deg=(260.0, 280.0))
    clean, _ = quality_filter(read_scada(scada, turbines=ROW.names), 2050.0)
    b = bin_scada(clean, ROW, BinSpec(speed_centres_ms=(5.0, 7.0, 9.0), min_samples=30),
                  direction_column="wind_direction_deg")
    assert (b.skipped.n < 30).all() and len(b.skipped) > 0
    assert set(b.power.turbine) == set(ROW.names)
    ref = b.power[b.power.turbine == b.power.reference]
    assert (ref.power_ratio_mean == 1.0).all() and (ref.power_ratio_std == 0.0).all()
    assert (b.conditions.yaw_error_sd_deg > 3).all()


@pytest.mark.parametrize("kwargs, words", [
    (dict(speed_half_width_ms=0.0), ["half-width"]),
    (dict(direction_step_deg=0.0), ["direction_step_deg"]),
    (dict(speed_centres_ms=(0.5,)), ["above 0"]),
    (dict(min_samples=1), ["min_samples"]),
])
def test_bad_bin_spec(kwargs, words):
    with pytest.raises(ValueError) as err:
        BinSpec(**kwargs)
    for w in words:
        assert w in str(err.value)


def test_ti_bin_selects_samples():
    scada, _ = synthetic_scada(MODEL, ROW, n_samples=3000, seed=4,
                               direction_range_deg=(260.0, 280.0), turbulence_intensity=(0.02, 0.2))
    from casadi_wake.data.scada import LA_HAUTE_BORNE_COLUMNS

    cols = {**LA_HAUTE_BORNE_COLUMNS, "speed_std_ms": "wind_speed_std_ms"}
    clean, _ = quality_filter(read_scada(scada, columns=cols, turbines=ROW.names), 2050.0)
    every = bin_scada(clean, ROW, BinSpec(), direction_column="wind_direction_deg")
    low = bin_scada(clean, ROW, BinSpec(ti_centre_pct=5.0), direction_column="wind_direction_deg")
    n_all, n_low = every.conditions.n.sum(), low.conditions.n.sum()
    assert 0 < n_low < 0.4 * n_all
    sel = low.samples[low.samples.speed_bin >= 0]
    assert sel.TI_ref.between(2.5, 7.5).all()
    no_ti = bin_scada(clean.drop(columns="speed_std_ms"), ROW, BinSpec(),
                      direction_column="wind_direction_deg")
    with pytest.raises(ValueError, match="speed_std_ms"):
        bin_scada(clean.drop(columns="speed_std_ms"), ROW, BinSpec(ti_centre_pct=5.0),
                  direction_column="wind_direction_deg")
    assert len(no_ti.conditions)
