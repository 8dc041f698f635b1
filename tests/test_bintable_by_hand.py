"""The bin table every predictor reads, against tables written by hand: bins placed from a
hand-made ``Bins``, aligned across periods, offset, subset; the period filter's edges; the
evaluation cells of a two-turbine row worked out from its bearing."""

import numpy as np
import pandas as pd
import pytest

from casadi_wake import WindFarm
from casadi_wake.data.binning import Bins
from casadi_wake.skill.bintable import BinTable, evaluation_cells, period_bins

NAMES = ("A", "B")


def _bins():
    # two bins, given out of order: (8 m/s, 275 deg) then (7 m/s, 270 deg)
    cond = pd.DataFrame(dict(wind_speed_ms=[8.0, 7.0], wind_direction_deg=[275.0, 270.0],
                             n=[30, 12], direction_mean_deg=[274.5, 269.0],
                             speed_mean_ms=[8.1, 6.9], reference=["A", "B"],
                             direction_std_deg=[1.5, 2.5]))
    rows = []
    for (u, d), vals in {(8.0, 275.0): ((1.0, 0.7), (0.0, 0.05), (1.0, -2.0)),
                         (7.0, 270.0): ((0.6, 1.0), (0.04, 0.0), (3.0, 0.5))}.items():
        for j, t in enumerate(NAMES):
            rows.append(dict(wind_speed_ms=u, wind_direction_deg=d, turbine=t,
                             power_ratio_mean=vals[0][j], power_ratio_std=vals[1][j],
                             yaw_mean_deg=vals[2][j]))
    # the turbines' columns come in the other order in the long table
    # a bin the conditions do not hold (too few samples there) is not the table's
    rows += [dict(wind_speed_ms=9.0, wind_direction_deg=280.0, turbine=t, power_ratio_mean=0.5,
                  power_ratio_std=0.1, yaw_mean_deg=0.0) for t in NAMES]
    power = pd.DataFrame(rows[::-1])
    return Bins(power, cond, pd.DataFrame(), pd.DataFrame(), pd.DataFrame())


def test_a_table_from_bins_placed_by_hand():
    t = BinTable.from_bins(_bins(), NAMES)
    # sorted by speed, then direction
    assert list(t.keys) == [(7.0, 270.0), (8.0, 275.0)] and t.size == 2
    np.testing.assert_array_equal(t.obs, [[0.6, 1.0], [1.0, 0.7]])
    np.testing.assert_array_equal(t.std, [[0.04, 0.0], [0.0, 0.05]])
    np.testing.assert_array_equal(t.yaw_deg, [[3.0, 0.5], [1.0, -2.0]])
    np.testing.assert_array_equal(t.n, [12.0, 30.0])
    np.testing.assert_array_equal(t.direction_deg, [269.0, 274.5])
    np.testing.assert_array_equal(t.speed_ms, [6.9, 8.1])
    np.testing.assert_array_equal(t.ref, [1, 0])
    np.testing.assert_array_equal(t.direction_sd_deg, [2.5, 1.5])
    assert t.names == NAMES and t.bins is not None
    # the names' order sets the columns
    r = BinTable.from_bins(_bins(), ("B", "A"))
    np.testing.assert_array_equal(r.obs, [[1.0, 0.6], [0.7, 1.0]])
    np.testing.assert_array_equal(r.ref, [0, 1])
    empty = Bins(pd.DataFrame(), pd.DataFrame(), pd.DataFrame(), pd.DataFrame(), pd.DataFrame())
    with pytest.raises(ValueError) as err:
        BinTable.from_bins(empty, NAMES)
    assert str(err.value) == "no bin has enough samples in this period"


def test_align_offset_and_subset_by_hand():
    t = BinTable.from_bins(_bins(), NAMES)
    other = t.subset(np.array([False, True]))
    assert list(other.keys) == [(8.0, 275.0)] and other.bins is None
    np.testing.assert_array_equal(other.obs, [[1.0, 0.7]])
    for name in ("std", "yaw_deg", "direction_deg", "speed_ms", "direction_sd_deg"):
        np.testing.assert_array_equal(getattr(other, name), getattr(t, name)[1:], name)
    np.testing.assert_array_equal(other.n, [30.0])
    np.testing.assert_array_equal(other.ref, [0])
    # values of the other table's bins on this table's: NaN where it has none
    placed = t.align(other, np.array([[5.0, 6.0]]))
    np.testing.assert_array_equal(placed, [[np.nan, np.nan], [5.0, 6.0]])
    # the other way: a table with more bins onto fewer
    np.testing.assert_array_equal(other.align(t, np.array([[1.0, 2.0], [3.0, 4.0]])),
                                  [[3.0, 4.0]])
    off = t.with_yaw_offset(np.array([2.0, -1.0]))
    np.testing.assert_array_equal(off.yaw_deg, t.yaw_deg + [2.0, -1.0])
    np.testing.assert_array_equal(off.obs, t.obs)
    assert off.bins is t.bins
    # a 0/1 mask is read as bools, not as row numbers
    np.testing.assert_array_equal(t.subset(np.array([0, 1])).n, [30.0])
    no_sd = BinTable(t.keys, t.obs, t.std, t.yaw_deg, t.n, t.direction_deg, t.speed_ms, t.ref,
                     t.names)
    assert no_sd.subset(np.array([True, False])).direction_sd_deg is None


def test_the_period_filter_keeps_start_and_drops_end(monkeypatch):
    import casadi_wake.skill.bintable as bt

    seen = {}

    def fake_bin_scada(rows, farm, spec, direction_column):
        seen.update(times=sorted(pd.to_datetime(rows.time, utc=True).astype(str)),
                    column=direction_column, spec=spec, farm=farm)
        return _bins()

    monkeypatch.setattr(bt, "bin_scada", fake_bin_scada)
    clean = pd.DataFrame(dict(time=["2014-01-01 00:00", "2014-01-31 23:50", "2014-02-01 00:00",
                                    "2013-12-31 23:50"], turbine="A"))
    farm = WindFarm([0.0, 500.0], [0.0, 0.0], 100.0, names=list(NAMES))
    t = period_bins(clean, farm, "SPEC", "wd_cal", ("2014-01-01", "2014-02-01"))
    assert seen["times"] == ["2014-01-01 00:00:00+00:00", "2014-01-31 23:50:00+00:00"]
    assert seen["column"] == "wd_cal" and seen["spec"] == "SPEC" and t.names == NAMES
    assert seen["farm"] is farm
    period_bins(clean, farm, "SPEC", "wd_cal")              # no range: every row
    assert len(seen["times"]) == 4
    with pytest.raises(ValueError) as err:
        period_bins(clean, farm, "SPEC", "wd_cal", ("2015-01-01", "2015-02-01"))
    assert str(err.value) == "no SCADA rows in the period ('2015-01-01', '2015-02-01')"


def test_evaluation_cells_of_a_row_by_hand():
    # B 500 m (5 D) east of A: B is in A's wake for a westerly (270 deg), A in B's for 90 deg;
    # C 1200 m (12 D) east of A is beyond the default spacing from A, 7 D from B
    farm = WindFarm([0.0, 500.0, 1200.0], [0.0, 0.0, 0.0], 100.0, names=["A", "B", "C"])
    keys = pd.MultiIndex.from_tuples(
        [(7.0, 255.0), (7.0, 254.0), (7.0, 270.0), (7.0, 285.0), (8.0, 270.0), (7.0, 90.0),
         (7.0, 106.0)], names=["wind_speed_ms", "wind_direction_deg"])
    b = len(keys)
    t = BinTable(keys, np.ones((b, 3)), np.zeros((b, 3)), np.zeros((b, 3)), np.ones(b),
                 np.zeros(b), np.zeros(b), np.zeros(b, int), ("A", "B", "C"))
    union, pairs = evaluation_cells(t, farm)
    want = np.zeros((b, 3), bool)
    # westerlies within 15 deg of 270 at 7 m/s: B (behind A) and C (behind B); 254 is outside
    want[[0, 2, 3], 1] = True
    want[[0, 2, 3], 2] = True
    # easterlies within 15 deg of 90: A (behind B) and B (behind C); 106 deg is outside
    want[5, 0] = True
    want[5, 1] = True
    np.testing.assert_array_equal(union, want)
    assert sorted(zip(pairs.up, pairs.down)) == [("A", "B"), ("B", "A"), ("B", "C"),
                                                 ("C", "B")]
    assert list(pairs.columns) == ["up", "down", "bearing_deg", "spacing_d", "mask"]
    assert list(pairs.index) == [0, 1, 2, 3]
    # the default spacing is 10.5 D: a pair 11 D apart is not scored
    far = WindFarm([0.0, 500.0, 1100.0], [0.0, 0.0, 0.0], 100.0, names=["A", "B", "C"])
    assert len(evaluation_cells(t, far)[1]) == 4
    for pr in pairs.itertuples():
        j = ["A", "B", "C"].index(pr.down)
        assert pr.mask[:, [k for k in range(3) if k != j]].sum() == 0   # its own column only
    # a wider window and spacing and another speed: every pair, 8 m/s, 16 deg
    union2, pairs2 = evaluation_cells(t, farm, speeds_ms=(8.0,), window_deg=16.0,
                                      max_spacing_d=12.5)
    assert len(pairs2) == 6
    np.testing.assert_array_equal(np.nonzero(union2.any(1))[0], [4])
    union3, _ = evaluation_cells(t, farm, window_deg=16.0)
    assert union3[1, 1] and union3[6, 0]                   # 254 and 106 deg now inside
