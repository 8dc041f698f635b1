"""The peers' parts against hand computations: zones merged on paper, the default zone width,
which turbines wake nobody at the edges of the rule, the oracle's search on a plant whose
best offset is known in closed form (its candidates, bounds and stride), the table read at a
zone's edge, and the three peers' plans on a hand-made window."""

from types import SimpleNamespace

import numpy as np
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.closedloop.peers import (Aligned, FlorisTable, FlorisTableController, Oracle,
                                          _downstream_most, _merge, hysteresis_zones,
                                          oracle_offsets)

ROW = WindFarm([0.0, 500.0, 1000.0], [0.0, 0.0, 0.0], 100.0, names=["A", "B", "C"])


def test_zones_merged_on_paper():
    assert _merge([(0.0, 2.0), (1.0, 3.0), (5.0, 6.0), (5.5, 7.0)]) == [(0.0, 3.0), (5.0, 7.0)]
    assert _merge([(0.0, 5.0), (1.0, 2.0), (2.0, 2.5)]) == [(0.0, 5.0)]
    assert _merge([(0.0, 1.0), (1.0, 2.0)]) == [(0.0, 2.0)]            # touching zones merge
    assert _merge([(0.0, 1.0), (3.0, 4.0), (3.5, 3.6)]) == [(0.0, 1.0), (3.0, 4.0)]
    assert _merge([]) == []


def test_the_default_zone_is_8_degrees_wide_around_a_jump():
    wd = np.array([260.0, 262.0, 264.0])
    off = np.array([[20.0, 0.0], [-20.0, 0.0], [-20.0, 0.0]])        # a 40 deg jump in 2 deg
    assert hysteresis_zones(wd, off) == [[(257.0, 265.0)], []]
    assert hysteresis_zones(wd, off, yaw_rate_threshold=25.0) == [[], []]
    with pytest.raises(ValueError) as err:
        hysteresis_zones(wd[:1], off[:1])
    assert str(err.value) == ("hysteresis zones need at least two table directions and one "
                              "offset row per direction")


def test_who_wakes_nobody_at_the_edges_of_the_rule():
    # B exactly 1 D behind A: not "more than 1 D downstream"; A wakes nobody
    one = WindFarm([0.0, 100.0], [0.0, 0.0], 100.0)
    np.testing.assert_array_equal(_downstream_most(one, 270.0), [True, True])
    # B 5 D behind and 4.5 D to the side: outside 4 D cross-stream; A wakes nobody
    side = WindFarm([0.0, 500.0], [0.0, 450.0], 100.0)
    np.testing.assert_array_equal(_downstream_most(side, 270.0), [True, True])
    near = WindFarm([0.0, 500.0], [0.0, 350.0], 100.0)
    np.testing.assert_array_equal(_downstream_most(near, 270.0), [False, True])


class PeakPlant:
    """Turbine 0's power peaks at a misalignment of ``target`` deg, the others' at 0."""

    def __init__(self, target):
        self.target, self.calls = target, []

    def powers(self, t, wd, ws, gam):
        self.calls.append((np.array(t), np.array(gam)))
        p = 1.0 - 1e-3 * gam ** 2
        p[:, 0] = 100.0 - (gam[:, 0] - self.target) ** 2
        return p


def _window(n=120, wobble=0.0):
    t = np.arange(float(n))
    wd = np.full((n, 3), 270.0) + wobble * np.sin(t / 7.0)[:, None]
    return t, wd, np.full((n, 3), 8.0)


def test_the_oracles_search_on_a_plant_with_a_known_best():
    t, wd, ws = _window()
    # coarse: -30, -24, ..., 30 -> 6 is nearest 7.5; fine: 6 +- 1.5, 3 -> 7.5 exactly
    g = oracle_offsets(PeakPlant(7.5), ROW, 2, t, wd, ws)
    np.testing.assert_allclose(g, [7.5, 0.0, 0.0])
    # a fine pass of 5 values: steps of 1/2 and 1 of the half spacing (not of 2.5)
    g5 = oracle_offsets(PeakPlant(7.5), ROW, 2, t, wd, ws, passes=(11, 5))
    np.testing.assert_allclose(g5, [7.5, 0.0, 0.0])
    # a best beyond the bounds: the bound, never past it
    gb = oracle_offsets(PeakPlant(45.0), ROW, 2, t, wd, ws, bounds_deg=(-20.0, 20.0))
    np.testing.assert_allclose(gb, [20.0, 0.0, 0.0])
    # every 30th second is evaluated (the default), or every one
    plant = PeakPlant(7.5)
    oracle_offsets(plant, ROW, 2, t, wd, ws)
    assert all(tt.size % 4 == 0 and np.all(np.unique(tt) == [0.0, 30.0, 60.0, 90.0])
               for tt, _ in plant.calls)
    plant1 = PeakPlant(7.5)
    oracle_offsets(plant1, ROW, 2, t, wd, ws, stride_s=0)
    assert np.unique(plant1.calls[0][0]).size == 120
    # the reference is held at zero even when it is searched
    assert oracle_offsets(PeakPlant(7.5), ROW, 0, t, wd, ws)[0] == 0.0


def test_the_table_read_at_a_zones_edge_keeps_the_side_it_was_on():
    wd = np.array([260.0, 262.0, 264.0])
    off = np.array([[20.0, 0.0], [-20.0, 0.0], [-20.0, 0.0]])[:, None, :]
    table = FlorisTable(wd, np.array([8.0]), off)
    assert table.zones == [[(257.0, 265.0)], []]
    # at the zone's upper edge, coming from the lower edge's offset (+20): stays there
    kept = table.lookup(265.0, 8.0, previous_deg=np.array([20.0, 0.0]))
    assert kept[0] == pytest.approx(table.value(257.0, 8.0)[0]) == 20.0
    assert table.lookup(265.0, 8.0)[0] == -20.0                      # no previous: the table
    # below the table's first direction the first row holds
    np.testing.assert_allclose(table.value(250.0, 8.0), [20.0, 0.0])


def _st():
    return SimpleNamespace(mean_direction_deg=261.5, speed_ms=8.0,
                           direction_deg=np.array([261.0, 261.5, 262.0]))


def test_the_peers_plans_on_a_hand_made_window():
    model = LiftingLineModel()
    g, heading, info = Aligned(ROW, model, 2).plan(_st(), None, 600.0, 0, None)
    np.testing.assert_array_equal(g, 0.0)
    np.testing.assert_array_equal(heading, _st().direction_deg)
    assert info["status"] == "aligned" and np.isnan(info["kw"])
    wd = np.array([260.0, 262.0, 264.0])
    off = np.array([[40.0, 10.0, 5.0], [30.0, 10.0, 5.0], [30.0, 10.0, 5.0]])[:, None, :]
    ctl = FlorisTableController(ROW, model, 2, bounds_deg=(-25.0, 25.0),
                                table=FlorisTable(wd, np.array([8.0]), off))
    g, heading, info = ctl.plan(_st(), None, 600.0, 0, None)
    # 261.5 deg: 40 -> 30 interpolated at 3/4 = 32.5, clipped to 25; the reference held at 0
    np.testing.assert_allclose(g, [25.0, 10.0, 0.0])
    assert info["status"] == "table" and np.isnan(info["kw"])
    with pytest.raises(ValueError) as err:
        FlorisTableController(ROW, model, 2)
    assert str(err.value) == "the floris_table controller needs its table (table=)"
    t, wdw, ws = _window()
    oracle = Oracle(ROW, model, 2, plant=PeakPlant(7.5), oracle_stride_s=10)
    g, heading, info = oracle.plan(_st(), None, 600.0, 0,
                                   dict(time_s=t, direction_deg_tn=wdw, speed_ms_tn=ws))
    np.testing.assert_allclose(g, [7.5, 0.0, 0.0])
    np.testing.assert_allclose(heading, [270.0, 270.0, 270.0])
    assert info["status"] == "oracle" and np.isnan(info["kw"])
    assert np.unique(oracle.plant.calls[0][0]).size == 12             # every 10th second
    with pytest.raises(ValueError) as err:
        oracle.plan(_st(), None, 600.0, 0, None)
    assert str(err.value) == "the oracle needs the coming window (future=)"
    with pytest.raises(ValueError) as err:
        Oracle(ROW, model, 2)
    assert str(err.value) == "the oracle controller needs the plant it optimises in (plant=)"
    assert Oracle(ROW, model, 2, plant=PeakPlant(0.0)).oracle_stride_s == 30


def test_the_floris_users_table_is_floris_srs_on_the_uncertain_model():
    """A three-turbine row at 6 D, two directions, one speed: the table holds what FLORIS's
    own YawOptimizationSR finds on UncertainFlorisModel(wd_std) of the same layout, the
    reference held at zero, and the same arguments give the same (cached) table."""
    pytest.importorskip("floris")
    import warnings

    from floris import FlorisModel, UncertainFlorisModel
    from floris.optimization.yaw_optimization.yaw_optimizer_sr import YawOptimizationSR

    from casadi_wake.closedloop import peers
    from casadi_wake.closedloop.peers import floris_table

    peers._TABLES.clear()           # a table cached by an earlier test would answer instead
    d = 125.88
    farm = WindFarm([0.0, 6 * d, 12 * d], [0.0, 0.0, 0.0], d)
    table = floris_table(farm, 0.06, 3.0, 2, bounds_deg=(-25.0, 25.0),
                         directions_deg=[266.0, 272.0], speeds_ms=(8.0,))
    assert table.offsets_dsn.shape == (2, 1, 3)
    np.testing.assert_array_equal(table.directions_deg, [266.0, 272.0])
    np.testing.assert_array_equal(table.speeds_ms, [8.0])
    fm = FlorisModel("defaults")
    fm.set(layout_x=farm.x_m, layout_y=farm.y_m)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ufm = UncertainFlorisModel(fm.core.as_dict(), wd_std=3.0)
        ufm.set(wind_directions=[266.0, 272.0], wind_speeds=[8.0, 8.0],
                turbulence_intensities=[0.06, 0.06])
        df = YawOptimizationSR(ufm, minimum_yaw_angle=np.array([-25.0, -25.0, 0.0]),
                               maximum_yaw_angle=np.array([25.0, 25.0, 0.0])).optimize(
                                   print_progress=False)
    want = np.vstack(df["yaw_angles_opt"].to_numpy()).reshape(2, 1, 3)
    np.testing.assert_allclose(table.offsets_dsn, want)
    assert np.all(table.offsets_dsn[:, :, 2] == 0.0) and np.abs(want[:, :, :2]).max() > 5.0
    assert floris_table(farm, 0.06, 3.0, 2, bounds_deg=(-25.0, 25.0),
                        directions_deg=[266.0, 272.0], speeds_ms=(8.0,)) is table
    other = floris_table(farm, 0.06, 3.0, 2, bounds_deg=(-20.0, 20.0),
                         directions_deg=[266.0, 272.0], speeds_ms=(8.0,))
    assert other is not table and np.abs(other.offsets_dsn).max() <= 20.0


def test_the_floris_users_default_directions_and_speeds(monkeypatch):
    """FLORIS's optimiser replaced by one that records the conditions it is given: the
    default table spans 220-320 deg every 2 deg at 7, 8 and 9 m/s, direction-major."""
    pytest.importorskip("floris")
    import floris.optimization.yaw_optimization.yaw_optimizer_sr as sr

    from casadi_wake.closedloop import peers

    seen = {}

    class Fake:
        def __init__(self, ufm, minimum_yaw_angle, maximum_yaw_angle):
            fs = ufm.core.flow_field
            seen.update(wd=np.array(ufm.wind_directions if hasattr(ufm, "wind_directions")
                                    else fs.wind_directions),
                        lo=minimum_yaw_angle, hi=maximum_yaw_angle)
            self.n = len(seen["wd"])

        def optimize(self, print_progress=False):
            import pandas as pd
            return pd.DataFrame({"yaw_angles_opt": [np.array([1.0, 2.0, 0.0])] * self.n})

    monkeypatch.setattr(sr, "YawOptimizationSR", Fake)
    peers._TABLES.clear()
    farm = WindFarm([0.0, 755.28, 1510.56], [0.0, 0.0, 0.0], 125.88)
    table = peers.floris_table(farm, 0.08, 2.0, 1)
    np.testing.assert_array_equal(table.directions_deg, np.arange(220.0, 320.0 + 1e-9, 2.0))
    np.testing.assert_array_equal(table.speeds_ms, [7.0, 8.0, 9.0])
    assert table.offsets_dsn.shape == (51, 3, 3)
    np.testing.assert_array_equal(seen["lo"], [-30.0, 0.0, -30.0])
    np.testing.assert_array_equal(seen["hi"], [30.0, 0.0, 30.0])
    peers._TABLES.clear()
