"""A wind rose's contract against computations that do not call it: frequencies counted by
hand, half-widths from the spacing, every refusal's whole message, regridding sums and
turbulence-intensity means worked out on paper, the day bootstrap redrawn with the same
seeded generator, FLORIS's own WindRose and TimeSeries on the way in and out, and the SCADA
records of a hand-made three-turbine table."""

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from casadi_wake import WindFarm
from casadi_wake.energy import WindRose
from casadi_wake.energy.windrose import bin_index, scada_records

D4, U2 = np.array([0.0, 90.0, 180.0, 270.0]), np.array([8.0, 9.0])


def _rose(**kw):
    args = dict(wind_direction_deg=D4, wind_speed_ms=U2, freq_dv=np.full((4, 2), 0.1),
                direction_half_width_deg=45.0, speed_half_width_ms=0.5, source="r")
    return WindRose(**(args | kw))


@pytest.mark.parametrize("change, message", [
    (dict(wind_speed_ms=np.array([-1.0, 9.0])), "wind_speed_ms must be >= 0, got -1"),
    (dict(freq_dv=np.full((4, 3), 0.05)),
     "freq_dv has shape (4, 3), expected (4, 2) (directions x speeds)"),
    (dict(freq_dv=np.full((2, 4), 0.05)),
     "freq_dv has shape (2, 4), expected (4, 2) (directions x speeds)"),
    (dict(freq_dv=np.array([[0.1, -0.2], [0.1, 0.1], [0.1, 0.1], [0.1, 0.1]])),
     "freq_dv must be >= 0, got -0.2"),
    (dict(freq_dv=np.full((4, 2), 0.2)), "freq_dv sums to 1.6 > 1"),
    (dict(wind_speed_ms=np.array([9.0, 9.0])), "wind_speed_ms must increase strictly, got "
                                               "[9.0, 9.0]"),
    (dict(wind_speed_ms=np.array([9.0, 8.0])), "wind_speed_ms must increase strictly, got "
                                               "[9.0, 8.0]"),
    (dict(ti_dv=np.zeros((4, 2))), "ti_dv (turbulence intensity per bin) must lie in (0, 1)"),
    (dict(ti_dv=1.0), "ti_dv (turbulence intensity per bin) must lie in (0, 1)"),
    (dict(ti_dv=np.nan), "ti_dv (turbulence intensity per bin) must lie in (0, 1)"),
    (dict(wind_direction_deg=D4[:, None]),
     "wind_direction_deg must have 1 dimension(s), got shape (4, 1)"),
    (dict(wind_speed_ms=8.0), "wind_speed_ms must have 1 dimension(s), got shape ()"),
    (dict(freq_dv=np.full(8, 0.1)), "freq_dv must have 2 dimension(s), got shape (8,)"),
])
def test_every_refusal_of_a_rose_is_one_whole_message(change, message):
    with pytest.raises(ValueError) as err:
        _rose(**change)
    assert str(err.value) == message


def test_a_rose_keeps_its_fields_as_floats_and_wraps_its_directions():
    r = _rose(wind_direction_deg=np.array([0, 90, 540, -90]), wind_speed_ms=np.array([8, 9]),
              freq_dv=np.full((4, 2), 0.125), ti_dv=0.07)
    np.testing.assert_array_equal(r.wind_direction_deg, [0.0, 90.0, 180.0, 270.0])
    assert r.wind_direction_deg.dtype == float and r.wind_speed_ms.dtype == float
    assert r.freq_dv.dtype == float and r.outside == 0.0
    assert r.ti_dv.shape == (4, 2) and np.all(r.ti_dv == 0.07)
    # a total just above one (rounding) is accepted; its outside is 0, not negative
    assert _rose(freq_dv=np.full((4, 2), 0.125 + 1e-11)).outside == 0.0
    assert _rose().outside == pytest.approx(0.2)
    assert _rose().ti_dv is None


def test_samples_are_counted_by_hand_with_the_default_half_widths():
    wd = np.array([350.0, 44.0, 46.0, 100.0, 359.9, 200.0, 0.0])
    ws = np.array([8.0, 8.4, 9.6, 10.4, 7.5, 9.0, 8.0])
    r = WindRose.from_samples(wd, ws, D4, np.array([8.0, 9.0, 10.0]), source="hand")
    # default half-widths: 360 / 4 / 2 = 45 deg and the speeds' spacing / 2 = 0.5 m/s
    assert r.direction_half_width_deg == 45.0 and r.speed_half_width_ms == 0.5
    want = np.zeros((4, 3))
    want[0, 0] = 3            # 350 / 8.0, 44 / 8.4, 359.9 / 7.5 (7.5 is 0.5 from 8: inside),
    want[0, 0] += 1           # and 0 / 8.0
    want[1, 2] = 1 + 1        # 46 / 9.6 (nearer 10, in 90's bin) and 100 / 10.4
    want[2, 1] = 1            # 200 / 9.0
    np.testing.assert_allclose(r.freq_dv, want / 7)
    assert r.n_records == 7 and r.source == "hand" and r.record_day is None
    np.testing.assert_array_equal(r.record_dv, [0, 0, 5, 5, 0, 7, 0])
    # a speed farther than the half-width from every centre lies outside
    out = WindRose.from_samples([0.0, 0.0], [8.0, 10.6], [0.0], [8.0, 10.0], 5.0, 0.5)
    assert out.outside == pytest.approx(0.5) and out.record_dv.tolist() == [0, -1]
    # one speed centre: a half-width of 0.5 m/s; explicit half-widths win
    one = WindRose.from_samples([10.0], [8.4], [0.0, 180.0], [8.0])
    assert one.speed_half_width_ms == 0.5 and one.direction_half_width_deg == 90.0
    given = WindRose.from_samples([10.0], [8.4], [0.0, 180.0], [8.0], 5.0, 2.0)
    assert (given.direction_half_width_deg, given.speed_half_width_ms) == (5.0, 2.0)
    assert given.outside == pytest.approx(1.0)            # 10 deg is 10 from 0 (half 5)
    # times give each record its day
    t = pd.to_datetime(["2014-01-01 23:50", "2014-01-02 00:00"]).tz_localize("UTC")
    dr = WindRose.from_samples([0.0, 0.0], [8.0, 8.0], [0.0], [8.0], times=t)
    assert [str(pd.Timestamp(x).date()) for x in dr.record_day] == ["2014-01-01", "2014-01-02"]
    assert WindRose.from_samples([0.0], [8.0], [0.0], [8.0]).source == "samples"


@pytest.mark.parametrize("wd, ws, message", [
    ([0.0, 1.0], [8.0], "wind_direction_deg (2) and wind_speed_ms (1) need one value per "
                        "record"),
    ([], [], "a wind rose needs at least one record, got none"),
    ([[0.0]], [8.0], "wind_direction_deg must have 1 dimension(s), got shape (1, 1)"),
    ([0.0], [[8.0]], "wind_speed_ms must have 1 dimension(s), got shape (1, 1)"),
])
def test_bad_samples_are_named(wd, ws, message):
    with pytest.raises(ValueError) as err:
        WindRose.from_samples(wd, ws, D4, U2)
    assert str(err.value) == message


def test_bin_index_by_hand():
    idx = bin_index([359.0, 3.0, 180.0, 181.0, 90.0], [8.2, 9.0, 8.0, 8.0, 7.0],
                    [0.0, 180.0], [8.0, 9.0], 2.0, 0.5)
    # 359 -> 0 deg (1 away), 3 -> 3 away > 2: outside; 181 -> 180 (1 away); 90: outside
    np.testing.assert_array_equal(idx, [0, -1, 2, 2, -1])
    # exactly on the half-width is inside
    np.testing.assert_array_equal(bin_index([2.0, 0.0], [8.0, 8.5], [0.0], [8.0, 9.0], 2.0,
                                            0.5), [0, 0])


def test_bin_of_finds_exact_centres_only():
    find = _rose().bin_of()
    assert find(90.0, 9.0) == (1, 1) and find(270.0000001, 8.0) == (3, 0)
    assert find(91.0, 9.0) is None and find(90.0, 8.5) is None and find(45.0, 7.0) is None


def test_the_frame_and_csv_hold_every_bin_and_the_widths(tmp_path):
    r = _rose(ti_dv=np.arange(1, 9).reshape(4, 2) / 100)
    df = r.to_frame()
    assert list(df.columns) == ["wind_direction_deg", "wind_speed_ms", "frequency",
                                "turbulence_intensity", "direction_half_width_deg",
                                "speed_half_width_ms"]
    assert df.wind_direction_deg.tolist() == [0.0, 0.0, 90.0, 90.0, 180.0, 180.0, 270.0, 270.0]
    assert df.wind_speed_ms.tolist() == [8.0, 9.0] * 4
    np.testing.assert_allclose(df.turbulence_intensity, np.arange(1, 9) / 100)
    assert set(df.direction_half_width_deg) == {45.0} and set(df.speed_half_width_ms) == {0.5}
    assert "turbulence_intensity" not in _rose().to_frame()
    path = r.to_csv(tmp_path / "r.csv")
    assert path == tmp_path / "r.csv"
    back = pd.read_csv(path)
    assert list(back.columns) == list(df.columns) and len(back) == 8     # no index column
    again = WindRose.from_csv(path, n_records=40)
    np.testing.assert_allclose(again.freq_dv, r.freq_dv)
    np.testing.assert_allclose(again.ti_dv, r.ti_dv)
    assert (again.direction_half_width_deg, again.speed_half_width_ms) == (45.0, 0.5)
    assert again.n_records == 40 and again.source == "csv r.csv"


def _csv(tmp_path, name, **cols):
    path = tmp_path / name
    pd.DataFrame(cols).to_csv(path, index=False)
    return path


def test_a_csv_rose_by_hand(tmp_path):
    # rows in any order, a missing bin filled with zero, no half-width columns
    p = _csv(tmp_path, "a.csv", wind_direction_deg=[90.0, 0.0, 0.0],
             wind_speed_ms=[10.0, 10.0, 6.0], frequency=[0.2, 0.3, 0.1])
    r = WindRose.from_csv(p)
    np.testing.assert_array_equal(r.wind_direction_deg, [0.0, 90.0])
    np.testing.assert_array_equal(r.wind_speed_ms, [6.0, 10.0])
    np.testing.assert_allclose(r.freq_dv, [[0.1, 0.3], [0.0, 0.2]])
    # half-widths: half the smallest spacing of the centres (90 / 2, 4 / 2)
    assert (r.direction_half_width_deg, r.speed_half_width_ms) == (45.0, 2.0)
    assert r.source == "csv a.csv" and r.outside == pytest.approx(0.4) and r.ti_dv is None
    # one direction and one speed: 180 deg and 0.5 m/s
    one = WindRose.from_csv(_csv(tmp_path, "o.csv", wind_direction_deg=[10.0],
                                 wind_speed_ms=[8.0], frequency=[1.0]))
    assert (one.direction_half_width_deg, one.speed_half_width_ms) == (180.0, 0.5)
    # counts are divided by their sum and the source says by what
    c = WindRose.from_csv(_csv(tmp_path, "c.csv", wind_direction_deg=[0.0, 90.0],
                               wind_speed_ms=[8.0, 8.0], frequency=[30.0, 10.0]))
    np.testing.assert_allclose(c.freq_dv, [[0.75], [0.25]])
    assert c.source == "csv c.csv (frequencies divided by their sum, 40)"
    # a sum of exactly one (to rounding) is kept as it is
    s = WindRose.from_csv(_csv(tmp_path, "s.csv", wind_direction_deg=[0.0, 90.0],
                               wind_speed_ms=[8.0, 8.0], frequency=[0.5, 0.5 + 1e-12]))
    assert s.source == "csv s.csv"
    # the widths' columns, read as numbers
    w = WindRose.from_csv(_csv(tmp_path, "w.csv", wind_direction_deg=[0.0, 90.0],
                               wind_speed_ms=[8.0, 8.0], frequency=[0.5, 0.5],
                               direction_half_width_deg=["2.5", "2.5"],
                               speed_half_width_ms=[0.25, 0.25]))
    assert (w.direction_half_width_deg, w.speed_half_width_ms) == (2.5, 0.25)


@pytest.mark.parametrize("cols, message", [
    (dict(wind_direction_deg=[0.0, 0.0], wind_speed_ms=[8.0, 8.0], frequency=[0.2, 0.3]),
     "wind rose csv b.csv: a (direction, speed) bin appears twice"),
    (dict(wind_direction_deg=[0.0, None], wind_speed_ms=[8.0, 8.0], frequency=[0.2, 0.3]),
     "wind rose csv b.csv: empty cells in ['wind_direction_deg', 'wind_speed_ms', "
     "'frequency']"),
    (dict(wind_direction_deg=[0.0, 90.0], wind_speed_ms=[8.0, 9.0], frequency=[0.2, None]),
     "wind rose csv b.csv: empty cells in ['wind_direction_deg', 'wind_speed_ms', "
     "'frequency']"),
    (dict(wind_direction_deg=[0.0, 90.0, 180.0], wind_speed_ms=[8.0, 9.0, 7.0],
          frequency=[0.2, -0.1, -0.3]),
     "wind rose csv b.csv: frequency must be a number >= 0, got -0.1 at 90 deg, 9 m/s (row 3)"),
    (dict(wind_direction_deg=[0.0, 90.0], wind_speed_ms=[8.0, 9.0], frequency=[0.2, np.inf]),
     "wind rose csv b.csv: frequency must be a number >= 0, got inf at 90 deg, 9 m/s (row 3)"),
    (dict(wind_direction_deg=[0.0, 90.0], wind_speed_ms=[8.0, 9.0], frequency=[0.0, 0.0]),
     "wind rose csv b.csv: frequencies sum to zero"),
    (dict(wind_direction_deg=[0.0, 90.0], wind_speed_ms=[8.0, 9.0], frequency=[0.2, 0.3],
          turbulence_intensity=[0.06, 1.0]),
     "wind rose csv b.csv: turbulence_intensity must be a fraction in (0, 1) for every bin, "
     "got nan at 0 deg, 9 m/s"),
    (dict(wind_direction_deg=[0.0, 90.0], wind_speed_ms=[8.0, 8.0], frequency=[0.2, 0.3],
          turbulence_intensity=[0.06, 1.0]),
     "wind rose csv b.csv: turbulence_intensity must be a fraction in (0, 1) for every bin, "
     "got 1 at 90 deg, 8 m/s"),
    (dict(wind_direction_deg=[0.0, 90.0], wind_speed_ms=[8.0, 8.0], frequency=[0.2, 0.3],
          turbulence_intensity=[0.0, 0.1]),
     "wind rose csv b.csv: turbulence_intensity must be a fraction in (0, 1) for every bin, "
     "got 0 at 0 deg, 8 m/s"),
    (dict(wind_direction_deg=[0.0, 90.0], wind_speed_ms=[8.0, 8.0], frequency=[0.2, 0.3],
          direction_half_width_deg=[2.5, 3.0]),
     "wind rose csv b.csv: direction_half_width_deg must be one positive number on every row"),
    (dict(wind_direction_deg=[0.0, 90.0], wind_speed_ms=[8.0, 8.0], frequency=[0.2, 0.3],
          speed_half_width_ms=[0.0, 0.0]),
     "wind rose csv b.csv: speed_half_width_ms must be one positive number on every row"),
    (dict(wind_direction_deg=[0.0, 90.0], wind_speed_ms=[8.0, 8.0], frequency=[0.2, 0.3],
          speed_half_width_ms=["wide", "wide"]),
     "wind rose csv b.csv: speed_half_width_ms must be one positive number on every row"),
])
def test_a_bad_csv_rose_is_named(tmp_path, cols, message):
    with pytest.raises(ValueError) as err:
        WindRose.from_csv(_csv(tmp_path, "b.csv", **cols))
    assert str(err.value) == message


def test_regrid_by_hand():
    # four 1-deg x 1 m/s bins around 0 and 10 deg, 8 and 9 m/s, onto 10-deg x 2 m/s bins
    src = WindRose(np.array([359.0, 1.0, 9.0, 200.0]), np.array([8.0, 9.0]),
                   np.array([[0.1, 0.2], [0.05, 0.05], [0.1, 0.1], [0.3, 0.1]]), 0.5, 0.5, "s",
                   ti_dv=np.array([[0.05, 0.07], [0.09, 0.11], [0.06, 0.06], [0.1, 0.1]]))
    r = src.regrid(np.array([0.0, 10.0]), np.array([8.5]), 5.0, 1.0)
    # 359 and 1 -> 0 deg; 9 -> 10 deg; 200 deg lies in neither: outside
    np.testing.assert_allclose(r.freq_dv, [[0.4], [0.2]])
    assert r.outside == pytest.approx(0.4)
    # TI: the frequency-weighted mean of the sources
    np.testing.assert_allclose(r.ti_dv, [[(0.1 * 0.05 + 0.2 * 0.07 + 0.05 * 0.09 + 0.05 * 0.11)
                                          / 0.4], [0.06]])
    assert r.source == ("s (regridded; bin centres moved by up to 0.5 m/s and 1 deg; 40 % of "
                        "the frequency outside the new bins)")
    assert (r.direction_half_width_deg, r.speed_half_width_ms) == (5.0, 1.0)
    # default half-widths: half of 360 / D and half the speed spacing
    d = src.regrid(np.arange(0.0, 360.0, 10.0), np.array([8.0, 9.0]))
    assert (d.direction_half_width_deg, d.speed_half_width_ms) == (5.0, 0.5)
    # an unmoved regrid says nothing but "regridded"
    same = src.regrid(src.wind_direction_deg, src.wind_speed_ms, 0.5, 0.5)
    assert same.source == "s (regridded)"
    np.testing.assert_allclose(same.freq_dv, src.freq_dv)
    np.testing.assert_allclose(same.ti_dv, src.ti_dv)
    # an empty target bin takes the rose's frequency-weighted mean TI
    e = src.regrid(np.array([0.0, 100.0]), np.array([8.5]), 5.0, 1.0)
    mean_ti = np.average(src.ti_dv, weights=src.freq_dv)
    np.testing.assert_allclose(e.ti_dv[1, 0], mean_ti)
    assert e.freq_dv[1, 0] == 0.0


def test_regrid_of_records_rebins_each_record_and_keeps_its_day():
    t = pd.date_range("2014-01-01", periods=4, freq="12h", tz="UTC")
    rose = WindRose.from_samples([0.0, 1.0, 10.0, 90.0], [8.0, 8.0, 8.0, 8.0],
                                 [0.0, 1.0, 10.0, 90.0], [8.0], 0.5, 0.5, times=t)
    r = rose.regrid(np.array([0.0, 10.0]), np.array([8.0]), 5.0, 0.5)
    np.testing.assert_array_equal(r.record_dv, [0, 0, 1, -1])
    np.testing.assert_array_equal(r.record_day, rose.record_day)
    assert r.n_records == 4
    # a record rose is re-binned even onto coarser... and finer bins (no width refusal)
    fine = rose.regrid(np.arange(0.0, 360.0, 0.5), np.array([8.0]), 0.25, 0.5)
    assert fine.freq_dv.sum() == pytest.approx(1.0)


def test_regrid_refusals_name_the_rose():
    one_dir = WindRose(np.array([0.0]), U2, np.array([[0.5, 0.5]]), 5.0, 0.5, "")
    with pytest.raises(ValueError) as err:
        one_dir.regrid(np.array([0.0, 90.0]), U2, 5.0, 0.5)
    assert str(err.value) == ("wind rose has a single wind direction (0 deg): it cannot be "
                              "spread over 2 direction bins (give its distribution over them)")
    one_speed = WindRose(D4, np.array([8.0]), np.full((4, 1), 0.25), 45.0, 0.5, "csv x.csv")
    with pytest.raises(ValueError) as err:
        one_speed.regrid(D4, np.array([7.0, 8.0, 9.0]), 45.0, 0.5)
    assert str(err.value) == ("csv x.csv has a single wind speed (8 m/s): it cannot be "
                              "spread over 3 speed bins (give its distribution over them)")
    # one bin onto one bin is fine however wide
    assert one_dir.regrid(np.array([0.0]), U2, 1.0, 0.5).freq_dv.sum() == pytest.approx(1.0)
    wide = WindRose(D4, U2, np.full((4, 2), 0.125), 45.0, 1.0, "w")
    with pytest.raises(ValueError) as err:
        wide.regrid(D4, U2, 45.0, 0.5)
    assert str(err.value) == ("w has speed bins 2 m/s wide, wider than the 1 m/s bins it is "
                              "put onto: give a rose at least as fine as the table's bins")
    # equal widths pass (to 1e-9)
    assert wide.regrid(D4, U2, 45.0, 1.0 - 1e-12).freq_dv.sum() == pytest.approx(1.0)


def test_the_day_bootstrap_redrawn_by_hand():
    t = pd.to_datetime(["2014-01-01 01:00", "2014-01-01 02:00", "2014-01-02 01:00",
                        "2014-01-03 01:00", "2014-01-03 02:00", "2014-01-03 03:00"]
                       ).tz_localize("UTC")
    wd = np.array([0.0, 90.0, 0.0, 90.0, 90.0, 45.0])          # 45 deg: outside both bins
    rose = WindRose.from_samples(wd, np.full(6, 8.0), [0.0, 90.0], [8.0], 10.0, 0.5, times=t)
    per_day = np.array([[1.0, 1.0], [1.0, 0.0], [0.0, 2.0]])    # days x bins, by hand
    n_day = np.array([2.0, 1.0, 3.0])
    rng = np.random.default_rng(11)
    want = []
    for _ in range(5):
        pick = rng.integers(0, 3, 3)
        want.append(per_day[pick].sum(0) / n_day[pick].sum())
    got = rose.bootstrap(5, seed=11)
    np.testing.assert_allclose(got[:, :, 0], np.array(want), rtol=1e-12)
    # the multinomial bootstrap keeps the outside share as a category of its own
    m = WindRose(np.array([0.0, 90.0]), np.array([8.0]), np.array([[0.5], [0.3]]), 10.0, 0.5,
                 n_records=50)
    rng = np.random.default_rng(4)
    draws = rng.multinomial(50, np.array([0.5, 0.3, 0.2]), size=3)[:, :2] / 50
    np.testing.assert_allclose(m.bootstrap(3, seed=4)[:, :, 0], draws)
    # records without days: the record count's multinomial, not days
    nodays = WindRose.from_samples(wd, np.full(6, 8.0), [0.0, 90.0], [8.0], 10.0, 0.5)
    rng = np.random.default_rng(2)
    p = np.array([2 / 6, 3 / 6, 1 / 6])
    np.testing.assert_allclose(nodays.bootstrap(2, seed=2)[:, :, 0],
                               rng.multinomial(6, p, size=2)[:, :2] / 6)
    assert _rose().bootstrap(3) is None


def test_from_and_to_floris_roses():
    floris = pytest.importorskip("floris")
    wd, ws = np.array([0.0, 90.0, 180.0]), np.array([6.0, 8.0])
    freq = np.array([[1.0, 2.0], [3.0, 0.0], [2.0, 2.0]])
    ti = np.array([[0.05, 0.06], [0.07, np.nan], [0.09, 0.10]])
    fr = floris.WindRose(wind_directions=wd, wind_speeds=ws, freq_table=freq, ti_table=0.06)
    r = WindRose.from_floris(fr)
    np.testing.assert_allclose(r.freq_dv, freq / freq.sum())
    assert (r.direction_half_width_deg, r.speed_half_width_ms) == (45.0, 1.0)
    assert r.source == "FLORIS WindRose" and np.all(r.ti_dv == 0.06)
    given = WindRose.from_floris(fr, direction_half_width_deg=2.5, speed_half_width_ms=0.25)
    assert (given.direction_half_width_deg, given.speed_half_width_ms) == (2.5, 0.25)
    # an empty bin's missing TI becomes the rose's frequency-weighted mean TI
    holey = SimpleNamespace(wind_directions=wd, wind_speeds=ws, freq_table=freq, ti_table=ti)
    h = WindRose.from_floris(holey)
    ok = np.isfinite(ti)
    np.testing.assert_allclose(h.ti_dv[1, 1], np.average(ti[ok], weights=freq[ok]))
    np.testing.assert_allclose(h.ti_dv[ok], ti[ok])
    # no TI table: no TI; a single direction and speed: 180 deg and 0.5 m/s half-widths
    single = WindRose.from_floris(SimpleNamespace(wind_directions=[270.0], wind_speeds=[8.0],
                                                  freq_table=np.array([[1.0]])))
    assert single.ti_dv is None
    assert (single.direction_half_width_deg, single.speed_half_width_ms) == (180.0, 1.0 / 2)
    bad_ti = ti.copy()
    bad_ti[1, 0] = 0.0                     # a bin with frequency 3 and no valid TI
    with pytest.raises(ValueError) as err:
        WindRose.from_floris(SimpleNamespace(wind_directions=wd, wind_speeds=ws,
                                             freq_table=freq, ti_table=bad_ti))
    assert str(err.value) == ("FLORIS wind rose has no valid turbulence intensity in a bin "
                              "with frequency")
    with pytest.raises(ValueError) as err:
        WindRose.from_floris(SimpleNamespace(wind_directions=wd, wind_speeds=ws,
                                             freq_table=np.ones((3, 2, 2))))
    assert str(err.value) == ("FLORIS wind rose has a 3-d frequency table; only WindRose "
                              "(direction x speed) is supported")
    # a TimeSeries: its samples binned at 1 deg x 1 m/s
    ts = floris.TimeSeries(wind_directions=np.array([10.2, 10.4, 200.0, 359.8]),
                           wind_speeds=np.array([7.9, 8.4, 3.2, 8.0]), turbulence_intensities=0.06)
    t = WindRose.from_floris(ts)
    assert t.source == "FLORIS TimeSeries" and t.freq_dv.shape == (360, 9)
    # 10.2 deg / 7.9 m/s and 10.4 deg / 8.4 m/s -> 10 deg, 8 m/s (speeds 1, 2, ... 9 m/s)
    assert t.freq_dv[10, 7] == pytest.approx(0.5)
    assert t.freq_dv[200, 2] == pytest.approx(0.25) and t.freq_dv[0, 7] == pytest.approx(0.25)
    # out to FLORIS: the bins, frequencies and TI kept
    back = r.to_floris()
    np.testing.assert_allclose(back.freq_table, r.freq_dv)
    np.testing.assert_allclose(back.wind_directions, wd)
    np.testing.assert_allclose(back.wind_speeds, ws)
    np.testing.assert_allclose(back.ti_table, 0.06)
    bare = WindRose(wd, ws, freq / freq.sum(), 45.0, 1.0)
    np.testing.assert_allclose(bare.to_floris().ti_table, 0.06)
    np.testing.assert_allclose(bare.to_floris(turbulence_intensity=0.1).ti_table, 0.1)
    np.testing.assert_allclose(h.to_floris(turbulence_intensity=0.2).ti_table, h.ti_dv)
    part = WindRose(wd, ws, 0.5 * freq / freq.sum(), 45.0, 1.0, "half")
    with pytest.raises(ValueError) as err:
        part.to_floris()
    assert str(err.value) == (
        "wind rose half: 50 % of its frequency lies outside its bins, and a FLORIS WindRose "
        "would spread it over them (pass renormalise=True to accept that, or use "
        "casadi_wake.bridges.floris.floris_conditions and get_farm_AEP(freq=...) to keep it)")
    np.testing.assert_allclose(part.to_floris(renormalise=True).freq_table,
                               freq / freq.sum())


def test_scada_records_of_a_hand_made_table():
    """Three turbines on a west-east line: for a westerly the most upstream is the western
    one, for an easterly the eastern one; a time stamp with a missing turbine is left out;
    the direction is the circular mean of the turbines' directions."""
    farm = WindFarm([0.0, 500.0, 1000.0], [0.0, 0.0, 0.0], 100.0, names=["W", "M", "E"])
    times = pd.date_range("2014-03-01", periods=3, freq="10min", tz="UTC")
    rows = []
    dirs = {0: (268.0, 272.0, 270.0), 1: (88.0, 92.0, 90.0), 2: (359.0, 1.0, 0.0)}
    speeds = {"W": 7.0, "M": 6.0, "E": 9.0}
    for k, t in enumerate(times):
        for j, name in enumerate(farm.names):
            rows.append(dict(time=t, turbine=name, power_kw=500.0,
                             wind_speed_ms=speeds[name] + k, wind_direction_cal_deg=dirs[k][j],
                             vane_deg=0.0))
    clean = pd.DataFrame(rows)
    # the third stamp loses the eastern turbine: incomplete, left out
    clean = clean[~((clean.time == times[2]) & (clean.turbine == "E"))]
    prepared = SimpleNamespace(clean=clean, direction_column="wind_direction_cal_deg")
    wd, ws, t = scada_records(prepared, farm)
    np.testing.assert_allclose(wd, [270.0, 90.0], atol=1e-9)
    np.testing.assert_allclose(ws, [7.0, 9.0 + 1])            # W at 270 deg, E at 90 deg
    assert list(t) == list(times[:2])
    rose = WindRose.from_scada(prepared, farm, [90.0, 270.0], [7.0, 10.0], 5.0, 0.5)
    np.testing.assert_allclose(rose.freq_dv, [[0.0, 0.5], [0.5, 0.0]])
    assert (rose.direction_half_width_deg, rose.speed_half_width_ms) == (5.0, 0.5)
    # the defaults: half the spacing (90 deg, 1.5 m/s)
    d = WindRose.from_scada(prepared, farm, [90.0, 270.0], [7.0, 10.0])
    assert (d.direction_half_width_deg, d.speed_half_width_ms) == (90.0, 1.5)
    assert rose.source == ("SCADA 2014-03-01 to 2014-03-01: farm-mean direction "
                           "(wind_direction_cal_deg), most-upstream nacelle speed; 2 records")
    assert rose.record_day is not None and rose.n_records == 2


def test_the_first_bad_value_is_named_and_lists_become_arrays():
    with pytest.raises(ValueError) as err:
        _rose(wind_speed_ms=np.array([0.5, -1.0]))
    assert str(err.value) == "wind_speed_ms must be >= 0, got -1"
    with pytest.raises(ValueError) as err:
        _rose(wind_speed_ms=np.array([0.0, -1.0]))
    assert str(err.value) == "wind_speed_ms must be >= 0, got -1"
    with pytest.raises(ValueError) as err:
        _rose(freq_dv=np.array([[0.0, -0.2], [0.1, 0.1], [0.1, 0.1], [0.1, 0.1]]))
    assert str(err.value) == "freq_dv must be >= 0, got -0.2"
    r = WindRose([0, 90, 180, 270], [8, 9], [[0.1, 0.1]] * 4, 45.0, 0.5, ti_dv=[[0.1, 0.1]] * 4)
    for name in ("wind_direction_deg", "wind_speed_ms", "freq_dv", "ti_dv"):
        assert isinstance(getattr(r, name), np.ndarray), name
        assert getattr(r, name).dtype == float, name


def test_bin_of_rounds_to_six_digits_on_both_sides():
    r = WindRose(np.array([10.1234567, 200.0]), np.array([8.12345678, 9.0]),
                 np.full((2, 2), 0.25), 5.0, 0.5)
    find = r.bin_of()
    assert find(10.1234571, 8.1234571) == (0, 0)      # equal to 6 digits
    assert find(10.12346, 8.12346) is None            # not equal to 6 digits
    assert find(200.4, 9.0) is None and find(200.0, 9.4) is None
    assert find(200.0000004, 9.0000004) == (1, 1)


def test_the_bootstraps_default_seed_is_zero():
    # five days, day d with 20 d records from 90 deg and the rest from 270 deg
    t = pd.date_range("2014-01-01", periods=5 * 144, freq="10min", tz="UTC")
    slot = np.arange(t.size) % 144
    d = t.day.to_numpy()
    wd = np.where(slot < 20 * d, 90.0, 270.0)
    rose = WindRose.from_samples(wd, np.full(t.size, 8.0), [90.0, 270.0], [8.0], 2.5, 0.5,
                                 times=t)
    per_day = np.array([[20.0 * k, 144.0 - 20.0 * k] for k in range(1, 6)])
    rng = np.random.default_rng(0)
    want = [per_day[rng.integers(0, 5, 5)].sum(0) / 720.0 for _ in range(6)]
    np.testing.assert_allclose(rose.bootstrap(6)[:, :, 0], np.array(want))


def test_csv_roses_name_their_kind_and_divide_sums_between_one_and_two(tmp_path):
    p = _csv(tmp_path, "m.csv", wind_direction_deg=[0.0], wind_speed_ms=[8.0])
    with pytest.raises(ValueError) as err:
        WindRose.from_csv(p)
    assert str(err.value) == ("wind rose csv m.csv: missing column(s) ['frequency']; has "
                              "['wind_direction_deg', 'wind_speed_ms']")
    r = WindRose.from_csv(_csv(tmp_path, "h.csv", wind_direction_deg=[0.0, 90.0],
                               wind_speed_ms=[8.0, 8.0], frequency=[0.9, 0.6]))
    np.testing.assert_allclose(r.freq_dv, [[0.6], [0.4]])
    assert r.source == "csv h.csv (frequencies divided by their sum, 1.5)"


def test_floris_roses_at_their_edges():
    floris = pytest.importorskip("floris")
    two = WindRose.from_floris(SimpleNamespace(wind_directions=[0.0, 90.0], wind_speeds=[8.0],
                                               freq_table=np.array([[0.5], [0.5]])))
    assert two.direction_half_width_deg == 45.0
    # a TimeSeries sample below 0.5 m/s lies outside the 1 m/s bins' half-width of 0.5
    ts = floris.TimeSeries(wind_directions=np.array([10.0, 20.0]),
                           wind_speeds=np.array([0.3, 8.0]), turbulence_intensities=0.06)
    r = WindRose.from_floris(ts)
    assert (r.direction_half_width_deg, r.speed_half_width_ms) == (0.5, 0.5)
    assert r.outside == pytest.approx(0.5) and r.freq_dv[20, 7] == pytest.approx(0.5)
    # normalised frequencies: an invalid TI in a bin of frequency 0.25 is refused, and an
    # empty bin's TI is the frequency-weighted mean of the valid ones
    wd, ws = np.array([0.0, 90.0, 180.0]), np.array([6.0, 8.0])
    f = np.array([[0.1, 0.2], [0.3, 0.0], [0.2, 0.2]])
    ti = np.array([[0.05, 0.06], [0.07, np.nan], [0.09, 0.10]])
    h = WindRose.from_floris(SimpleNamespace(wind_directions=wd, wind_speeds=ws, freq_table=f,
                                             ti_table=ti))
    ok = np.isfinite(ti)
    np.testing.assert_allclose(h.ti_dv[1, 1], np.average(ti[ok], weights=f[ok]))
    bad = ti.copy()
    bad[0, 1] = np.nan
    with pytest.raises(ValueError):
        WindRose.from_floris(SimpleNamespace(wind_directions=wd, wind_speeds=ws, freq_table=f,
                                             ti_table=bad))


def test_the_default_half_widths_of_samples_and_regrids_follow_the_spacing():
    r = WindRose.from_samples([0.0, 0.0], [7.1, 9.9], [0.0], [6.0, 8.0, 10.0])
    assert r.speed_half_width_ms == 1.0 and r.outside == 0.0        # half of 2 m/s
    two = WindRose.from_samples([0.0], [7.1], [0.0], [6.0, 8.0])
    assert two.speed_half_width_ms == 1.0
    src = WindRose(np.array([0.0]), np.array([6.0, 8.0]), np.array([[0.5, 0.5]]), 5.0, 1.0)
    assert src.regrid(np.array([0.0]), np.array([6.0, 8.0])).speed_half_width_ms == 1.0
    assert src.regrid(np.array([0.0]), np.array([6.0, 8.0, 10.0, 12.0])).speed_half_width_ms \
        == 1.0
    one = WindRose(np.array([0.0]), np.array([8.0]), np.array([[1.0]]), 5.0, 0.5)
    assert one.regrid(np.array([0.0]), np.array([8.0])).speed_half_width_ms == 0.5


def test_regrid_of_an_empty_rose_and_the_moved_text_counts_every_bin():
    empty = WindRose(np.array([0.0, 10.0]), np.array([8.0]), np.zeros((2, 1)), 5.0, 0.5, "e",
                     ti_dv=np.array([[0.05], [0.15]]))
    r = empty.regrid(np.array([0.0, 10.0]), np.array([8.0]), 5.0, 0.5)
    np.testing.assert_allclose(r.ti_dv, 0.1)                     # the plain mean
    # the only moved centre goes to target bin 0
    s = WindRose(np.array([2.0, 10.0]), np.array([8.0]), np.array([[0.5], [0.5]]), 1.0, 0.5,
                 "s")
    assert s.regrid(np.array([0.0, 10.0]), np.array([8.0]), 5.0, 0.5).source == \
        "s (regridded; bin centres moved by up to 2 deg)"
    # an empty source bin's move is not a move of frequency
    z = WindRose(np.array([2.0, 10.0]), np.array([8.0]), np.array([[0.0], [1.0]]), 1.0, 0.5,
                 "z")
    assert z.regrid(np.array([0.0, 10.0]), np.array([8.0]), 5.0, 0.5).source == \
        "z (regridded)"


def test_a_regridded_rose_is_still_refused_onto_finer_bins():
    fine = WindRose(np.arange(0.0, 360.0, 1.0), np.array([8.0]), np.full((360, 1), 1 / 360),
                    0.5, 0.5, "f")
    coarse = fine.regrid(np.arange(0.0, 360.0, 10.0), np.array([8.0]), 5.0, 0.5)
    assert coarse.record_dv is None
    with pytest.raises(ValueError, match="direction bins 10 deg wide, wider than the 2 deg"):
        coarse.regrid(np.arange(0.0, 360.0, 2.0), np.array([8.0]), 1.0, 0.5)


def test_a_record_outside_the_source_bins_stays_outside_after_a_regrid():
    t = pd.date_range("2014-01-01", periods=3, freq="12h", tz="UTC")
    rose = WindRose.from_samples([0.0, 180.0, 10.0], [8.0, 8.0, 8.0], [0.0, 10.0], [8.0],
                                 0.5, 0.5, times=t)
    assert rose.record_dv.tolist() == [0, -1, 1]
    r = rose.regrid(np.array([0.0, 10.0]), np.array([8.0]), 5.0, 0.5)
    assert r.record_dv.tolist() == [0, -1, 1]


def test_a_rose_without_a_source_is_named_plainly():
    part = WindRose(D4, U2, np.full((4, 2), 0.0625), 45.0, 0.5)
    with pytest.raises(ValueError) as err:
        part.to_floris()
    assert str(err.value).startswith("wind rose : 50 % of its frequency lies outside")


def test_scada_records_take_the_upstream_turbine_of_the_5_degree_sector():
    """An irregular five-turbine farm and records at every 7 deg: each record's speed is the
    one of the turbine most upstream for the record's direction rounded to 5 deg, found here
    by projecting the positions on that direction; the direction column is named."""
    # E is 1000 m east of A and 10 m north: A or E is upstream of a northerly, the flip
    # lying between the 355 and 0 deg sectors
    x = np.array([0.0, 200.0, 700.0, 300.0, 1000.0])
    y = np.array([1000.0, 990.0, 0.0, 400.0, 1010.0])
    farm = WindFarm(x, y, 100.0, names=["A", "B", "C", "D", "E"])
    dirs = np.arange(0.0, 360.0, 7.0) + 0.3
    times = pd.date_range("2014-05-01", periods=dirs.size, freq="10min", tz="UTC")
    rows = []
    for k, t in enumerate(times):
        for j, name in enumerate(farm.names):
            rows.append(dict(time=t, turbine=name, power_kw=100.0,
                             wind_speed_ms=5.0 + j + 0.01 * k, wd_cal=dirs[k], vane_deg=0.0))
    prepared = SimpleNamespace(clean=pd.DataFrame(rows), direction_column="wd_cal")
    wd, ws, _ = scada_records(prepared, farm)
    np.testing.assert_allclose(wd, dirs, atol=1e-9)
    want, first = [], []
    for k, d in enumerate(dirs):
        a = np.radians(5.0 * np.round(d / 5.0))
        xp = -x * np.sin(a) - y * np.cos(a)           # downstream coordinate
        first.append(int(np.argmin(xp)))
        want.append(5.0 + first[-1] + 0.01 * k)
    np.testing.assert_allclose(ws, want)
    assert len(set(first)) >= 3                       # the upstream turbine changes
