"""The AEP's contract against computations that do not call it: Gauss-Legendre nodes and
weights written out, bin averages as explicit loops over the model's own turbine powers, a
lone turbine's free stream from its power table, a table's set-points placed by hand, and the
AEP, gain, interval and wake loss of a small rose summed on paper."""

import numpy as np
import pandas as pd
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.energy import HOURS_PER_YEAR, WindRose, aep_table, bin_mean_power
from casadi_wake.energy.aep import bin_nodes, free_stream_power, setpoints_from_table
from casadi_wake.wake.turbine import Turbine

T = Turbine("t", 100.0, 90.0, (3.0, 6.0, 9.0, 12.0, 25.0), (0.0, 300.0, 1200.0, 2000.0,
                                                          2000.0),
            (0.8, 0.8, 0.7, 0.4, 0.1), interpolation="linear")
FARM = WindFarm([0.0, 600.0], [0.0, 0.0], 100.0, turbines=T, names=["A", "B"])
MODEL = LiftingLineModel()
ROSE = WindRose(np.array([260.0, 270.0, 90.0]), np.array([7.0, 9.0]),
                np.array([[0.1, 0.2], [0.3, 0.0], [0.15, 0.05]]), 5.0, 1.0, "r")
G = 1.0 / np.sqrt(3.0)            # the two-point Gauss-Legendre node


def test_the_nodes_are_gauss_legendre_written_out():
    di, ui, wd, ws, w = bin_nodes(ROSE, (2, 2))
    # the populated bins in row order: (0,0), (0,1), (1,0), (2,0), (2,1)
    assert di.tolist() == [0, 0, 1, 2, 2] and ui.tolist() == [0, 1, 0, 0, 1]
    # node order: direction outer, speed inner
    np.testing.assert_allclose(wd[0], [260 - 5 * G, 260 - 5 * G, 260 + 5 * G, 260 + 5 * G])
    np.testing.assert_allclose(ws[0], [7 - G, 7 + G, 7 - G, 7 + G])
    np.testing.assert_allclose(wd[3], 90 + 5 * G * np.array([-1, -1, 1, 1]))
    np.testing.assert_allclose(ws[1], [9 - G, 9 + G, 9 - G, 9 + G])
    np.testing.assert_allclose(w, [0.25] * 4)
    # one node: the bin centre with weight one
    di, ui, wd, ws, w = bin_nodes(ROSE, (1, 1))
    np.testing.assert_allclose(wd[:, 0], [260, 260, 270, 90, 90])
    np.testing.assert_allclose(ws[:, 0], [7, 9, 7, 7, 9])
    np.testing.assert_allclose(w, [1.0])
    # three by one: nodes 0, +-sqrt(3/5) with weights 5/18, 8/18, 5/18
    _, _, wd, ws, w = bin_nodes(ROSE, (3, 1))
    np.testing.assert_allclose(wd[0], 260 + 5 * np.sqrt(0.6) * np.array([-1, 0, 1]))
    np.testing.assert_allclose(ws[0], [7, 7, 7])
    np.testing.assert_allclose(w, [5 / 18, 8 / 18, 5 / 18])
    # a mask picks the bins, even an empty one
    mask = np.zeros((3, 2), bool)
    mask[1, 1] = True
    di, ui, wd, ws, w = bin_nodes(ROSE, (1, 1), mask)
    assert (di.tolist(), ui.tolist()) == ([1], [1])
    # speeds are floored at 0.05 m/s
    slow = WindRose(np.array([0.0]), np.array([0.5]), np.array([[1.0]]), 5.0, 1.0)
    np.testing.assert_allclose(bin_nodes(slow, (1, 2))[3], [[0.05, 0.5 + G]])
    for bad in ((0, 3), (5, 0)):
        with pytest.raises(ValueError) as err:
            bin_nodes(ROSE, bad)
        assert str(err.value) == f"nodes must be two whole numbers >= 1, got {bad}"


def _by_hand(yaw_dvn, kw, sigma0, nodes=(2, 2)):
    """A bin's mean farm power as the explicit double loop over the nodes."""
    xd, wd = np.polynomial.legendre.leggauss(nodes[0])
    xs, wsw = np.polynomial.legendre.leggauss(nodes[1])
    out = np.zeros(ROSE.freq_dv.shape)
    for i, d in enumerate(ROSE.wind_direction_deg):
        for k, u in enumerate(ROSE.wind_speed_ms):
            if ROSE.freq_dv[i, k] <= 0:
                continue
            total = 0.0
            for a, wa in zip(xd, wd):
                for b, wb in zip(xs, wsw):
                    p = MODEL.turbine_powers(FARM, d + 5.0 * a, max(u + 1.0 * b, 0.05),
                                             yaw_dvn[i, k], np.broadcast_to(kw, (2,)),
                                             np.broadcast_to(sigma0, (2,)))
                    total += wa * wb / 4.0 * p.sum()
            out[i, k] = total
    return out


def test_a_bins_mean_power_is_the_explicit_average_over_its_nodes():
    yaw = np.zeros((3, 2, 2))
    yaw[0, :, 0] = 15.0
    yaw[1, 0, 0] = -20.0
    got = bin_mean_power(MODEL, FARM, ROSE, yaw, 0.06, 0.3, nodes=(2, 2))
    np.testing.assert_allclose(got, _by_hand(yaw, 0.06, 0.3), rtol=1e-10)
    assert got[1, 1] == 0.0                               # an empty bin is not evaluated
    # per-turbine parameters
    got = bin_mean_power(MODEL, FARM, ROSE, yaw, np.array([0.04, 0.08]), np.array([0.2, 0.3]),
                         nodes=(2, 2))
    np.testing.assert_allclose(got, _by_hand(yaw, np.array([0.04, 0.08]),
                                             np.array([0.2, 0.3])), rtol=1e-10)
    # per-bin parameters: each bin its own kw
    kw_dvn = np.full((3, 2, 2), 0.05)
    kw_dvn[0, 0] = 0.1
    got = bin_mean_power(MODEL, FARM, ROSE, yaw, kw_dvn, 0.25, nodes=(1, 1))
    one = MODEL.turbine_powers(FARM, 260.0, 7.0, yaw[0, 0], 0.1, 0.25).sum()
    other = MODEL.turbine_powers(FARM, 270.0, 7.0, yaw[1, 0], 0.05, 0.25).sum()
    np.testing.assert_allclose([got[0, 0], got[1, 0]], [one, other], rtol=1e-12)
    # a mask limits the bins, the rest are zero
    mask = np.zeros((3, 2), bool)
    mask[2, 1] = True
    m = bin_mean_power(MODEL, FARM, ROSE, yaw, 0.06, 0.3, nodes=(2, 2), mask_dv=mask)
    assert np.count_nonzero(m) == 1
    np.testing.assert_allclose(m[2, 1], _by_hand(yaw, 0.06, 0.3)[2, 1], rtol=1e-10)
    assert not bin_mean_power(MODEL, FARM, ROSE, yaw, mask_dv=np.zeros((3, 2), bool)).any()


@pytest.mark.parametrize("kw, message", [
    (np.full((3, 2), 0.05), "kw has shape (3, 2); expected a scalar, (2,) or (3, 2, 2) "
                            "(directions x speeds x turbines)"),
    (np.full(3, 0.05), "kw has shape (3,); expected a scalar, (2,) or (3, 2, 2) "
                       "(directions x speeds x turbines)"),
    (np.where(np.arange(12).reshape(3, 2, 2) == 5, np.nan, 0.05), "kw has non-finite values"),
])
def test_bad_per_bin_parameters_are_named(kw, message):
    with pytest.raises(ValueError) as err:
        bin_mean_power(MODEL, FARM, ROSE, np.zeros((3, 2, 2)), kw, 0.25)
    assert str(err.value) == message
    with pytest.raises(ValueError) as err:
        bin_mean_power(MODEL, FARM, ROSE, np.zeros((3, 2, 2)), 0.05, kw)
    assert str(err.value) == message.replace("kw", "sigma0")


def test_bad_set_points_and_abstract_farms_are_named():
    with pytest.raises(ValueError) as err:
        bin_mean_power(MODEL, FARM, ROSE, np.zeros((3, 2)))
    assert str(err.value) == "yaw_dvn has shape (3, 2), expected (3, 2, 2)"
    abstract = WindFarm([0.0, 600.0], [0.0, 0.0], 100.0)
    with pytest.raises(ValueError) as err:
        bin_mean_power(MODEL, abstract, ROSE, np.zeros((3, 2, 2)))
    assert str(err.value) == ("energy in kWh needs turbine curves: build the WindFarm with "
                              "turbines=Turbine(...) (the abstract farm's powers are "
                              "normalised)")
    with pytest.raises(ValueError) as err:
        free_stream_power(MODEL, abstract, ROSE)
    assert str(err.value) == "energy in kWh needs turbine curves"


def test_the_free_stream_is_every_turbine_on_its_power_table():
    got = free_stream_power(MODEL, FARM, ROSE, nodes=(2, 3))
    xs, ws = np.polynomial.legendre.leggauss(3)
    want = np.zeros((3, 2))
    for i in range(3):
        for k, u in enumerate(ROSE.wind_speed_ms):
            if ROSE.freq_dv[i, k] > 0:
                # no shear: the table read linearly, two turbines, every direction node alike
                want[i, k] = 2 * sum(w / 2 * np.interp(u + x, T.wind_speed_ms, T.power_kw)
                                     for x, w in zip(xs, ws))
    np.testing.assert_allclose(got, want, rtol=1e-6)
    # two turbine types: each counted once per turbine of its type
    big = Turbine("big", 100.0, 90.0, T.wind_speed_ms, tuple(2 * p for p in T.power_kw),
                  T.thrust_coefficient, interpolation="linear")
    mixed = WindFarm([0.0, 600.0, 1200.0], [0.0, 0.0, 0.0], 100.0, turbines=[T, big, big])
    np.testing.assert_allclose(free_stream_power(MODEL, mixed, ROSE, nodes=(1, 3)),
                               5 / 2 * want, rtol=1e-6)
    mask = np.zeros((3, 2), bool)
    assert not free_stream_power(MODEL, FARM, ROSE, mask_dv=mask).any()
    # no bins at all: the nodes are empty, of the quadrature's width
    di, ui, wd, ws, w = bin_nodes(ROSE, (2, 3), mask)
    assert di.size == 0 and wd.shape == (0, 6) and ws.shape == (0, 6) and w.size == 6


def test_set_points_are_placed_from_a_tidy_table_by_hand():
    table = pd.DataFrame([
        ("s", 7.0, 260.0, "A", 12.0), ("s", 7.0, 260.0, "B", 3.0),
        ("s", 9.0, 90.0, "A", -4.0),                        # B missing: the bin is absent
        ("s", 7.0, 270.0, "A", np.nan), ("s", 7.0, 270.0, "B", 1.0),   # a failed bin
        ("s", 8.0, 260.0, "A", 30.0),                       # no such bin: ignored
        ("s", 7.0, 90.0, "Z", 30.0),                        # no such turbine: ignored
        ("u", 7.0, 260.0, "A", 5.0), ("u", 7.0, 260.0, "B", 6.0),
        ("u", 9.0, 260.0, "A", 7.0), ("u", 9.0, 260.0, "B", 8.0),
        ("u", 7.0, 270.0, "A", 1.0), ("u", 7.0, 270.0, "B", 2.0),
        ("u", 9.0, 270.0, "A", 1.0), ("u", 9.0, 270.0, "B", 2.0),
        ("u", 7.0, 90.0, "A", 0.0), ("u", 7.0, 90.0, "B", 0.0),
        ("u", 9.0, 90.0, "A", 0.0), ("u", 9.0, 90.0, "B", 0.0),
    ], columns=["strategy", "wind_speed_ms", "wind_direction_deg", "turbine", "yaw_deg"])
    yaw, missing = setpoints_from_table(table, ROSE, ["A", "B"])
    assert list(yaw) == ["s", "u"]
    want = np.zeros((3, 2, 2))
    want[0, 0] = [12.0, 3.0]
    want[2, 1, 0] = -4.0
    want[1, 0, 1] = 1.0
    np.testing.assert_array_equal(yaw["s"], want)
    # absent: (0,1), (1,0) failed, (1,1), (2,0), (2,1) B missing: all of the rose's 0.8 but
    # the 0.1 of (0,0)
    assert missing["s"] == pytest.approx(0.8 - 0.1)
    assert missing["u"] == 0.0
    np.testing.assert_array_equal(yaw["u"][0, 1], [7.0, 8.0])
    # the farm's order, not the table's
    yaw_ba, _ = setpoints_from_table(table, ROSE, ["B", "A"])
    np.testing.assert_array_equal(yaw_ba["s"][0, 0], [3.0, 12.0])


def test_the_aep_table_summed_on_paper():
    yaw = np.zeros((3, 2, 2))
    yaw[1, 0, 0] = 20.0
    yaw[0, 0, 0] = 10.0
    p0 = _by_hand(np.zeros((3, 2, 2)), 0.05, 0.25)
    p1 = _by_hand(yaw, 0.05, 0.25)
    t = aep_table(MODEL, FARM, ROSE, {"steer": yaw, "zero": np.zeros((3, 2, 2))}, n_boot=0,
                  nodes=(2, 2), missing={"steer": 0.125})
    assert t.strategy.tolist() == ["steer", "zero"]
    r = t.iloc[0]
    aep0 = (ROSE.freq_dv * p0).sum() * HOURS_PER_YEAR / 1000
    aep1 = (ROSE.freq_dv * p1).sum() * HOURS_PER_YEAR / 1000
    assert r.aep_mwh == pytest.approx(aep1, rel=1e-10)
    assert r.aep_baseline_mwh == pytest.approx(aep0, rel=1e-10)
    assert r.aep_gain_mwh == pytest.approx(aep1 - aep0, rel=1e-8)
    assert r.aep_gain_pct == pytest.approx(100 * (aep1 / aep0 - 1), rel=1e-8)
    assert np.isnan(r.aep_gain_low_mwh) and np.isnan(r.aep_gain_high_mwh)
    free = (ROSE.freq_dv * free_stream_power(MODEL, FARM, ROSE, (2, 2))).sum() * 8.766
    assert r.aep_free_stream_mwh == pytest.approx(free, rel=1e-12)
    assert r.wake_loss_pct == pytest.approx(100 * (1 - aep0 / free), rel=1e-10)
    assert r.freq_without_setpoint == 0.125 and t.iloc[1].freq_without_setpoint == 0.0
    assert r.freq_outside_rose_bins == pytest.approx(0.2)
    assert r.quadrature == "2x2 Gauss nodes per bin"
    assert t.iloc[1].aep_gain_mwh == pytest.approx(0.0, abs=1e-9)
    assert HOURS_PER_YEAR == 365.25 * 24
    # the default quadrature is 5 x 3 nodes
    assert aep_table(MODEL, FARM, ROSE, {"zero": np.zeros((3, 2, 2))}, n_boot=0
                     ).quadrature.iloc[0] == "5x3 Gauss nodes per bin"


def test_the_aep_interval_is_the_5_95_percentile_of_the_paired_replicates():
    rose = WindRose(ROSE.wind_direction_deg, ROSE.wind_speed_ms, ROSE.freq_dv, 5.0, 1.0,
                    n_records=80)
    yaw = np.zeros((3, 2, 2))
    yaw[1, 0, 0] = 20.0
    t = aep_table(MODEL, FARM, rose, {"steer": yaw}, n_boot=30, seed=7, nodes=(1, 1))
    p0 = bin_mean_power(MODEL, FARM, rose, np.zeros((3, 2, 2)), nodes=(1, 1))
    p1 = bin_mean_power(MODEL, FARM, rose, yaw, nodes=(1, 1))
    rng = np.random.default_rng(7)
    p = np.append(rose.freq_dv.ravel(), rose.outside)
    boots = (rng.multinomial(80, p / p.sum(), size=30)[:, :-1] / 80).reshape(30, 3, 2)
    g = (boots * (p1 - p0)).sum((1, 2)) * HOURS_PER_YEAR / 1000
    assert t.aep_gain_low_mwh.iloc[0] == pytest.approx(np.percentile(g, 5), rel=1e-10)
    assert t.aep_gain_high_mwh.iloc[0] == pytest.approx(np.percentile(g, 95), rel=1e-10)
    # a rose without records has no interval even when one is asked for
    assert np.isnan(aep_table(MODEL, FARM, ROSE, {"steer": yaw}, n_boot=30,
                              nodes=(1, 1)).aep_gain_low_mwh.iloc[0])
    # a different seed, different replicates
    t2 = aep_table(MODEL, FARM, rose, {"steer": yaw}, n_boot=30, seed=8, nodes=(1, 1))
    assert t2.aep_gain_low_mwh.iloc[0] != t.aep_gain_low_mwh.iloc[0]


def test_the_defaults_are_the_documented_ones():
    rose = WindRose(ROSE.wind_direction_deg, ROSE.wind_speed_ms, ROSE.freq_dv, 5.0, 1.0,
                    n_records=80)
    yaw = np.zeros((3, 2, 2))
    yaw[1, 0, 0] = 20.0
    # bin_mean_power: kw 0.05, sigma0 0.25, 5 x 3 nodes
    np.testing.assert_array_equal(bin_mean_power(MODEL, FARM, rose, yaw),
                                  bin_mean_power(MODEL, FARM, rose, yaw, 0.05, 0.25, (5, 3)))
    np.testing.assert_array_equal(free_stream_power(MODEL, FARM, rose),
                                  free_stream_power(MODEL, FARM, rose, (5, 3)))
    # aep_table: kw 0.05, sigma0 0.25, 200 replicates of seed 0, 5 x 3 nodes
    a = aep_table(MODEL, FARM, rose, {"s": yaw})
    b = aep_table(MODEL, FARM, rose, {"s": yaw}, 0.05, 0.25, n_boot=200, seed=0,
                  nodes=(5, 3))
    pd.testing.assert_frame_equal(a, b)
    c = aep_table(MODEL, FARM, rose, {"s": yaw}, n_boot=201)
    assert c.aep_gain_low_mwh.iloc[0] != a.aep_gain_low_mwh.iloc[0] or \
        c.aep_gain_high_mwh.iloc[0] != a.aep_gain_high_mwh.iloc[0]


def test_strategies_keep_the_tables_order():
    rows = [(s, u, d, t, 0.0) for s in ("zeta", "alpha") for u in (7.0, 9.0)
            for d in (260.0, 270.0, 90.0) for t in ("A", "B")]
    table = pd.DataFrame(rows, columns=["strategy", "wind_speed_ms", "wind_direction_deg",
                                        "turbine", "yaw_deg"])
    yaw, missing = setpoints_from_table(table, ROSE, ["A", "B"])
    assert list(yaw) == ["zeta", "alpha"] and list(missing) == ["zeta", "alpha"]
    t = aep_table(MODEL, FARM, ROSE, yaw, n_boot=0, nodes=(1, 1))
    assert t.strategy.tolist() == ["zeta", "alpha"]


def test_a_rose_without_energy_and_a_rose_of_one_bin():
    # every bin below the cut-in speed: no energy, no wake loss, no relative gain (not a crash)
    calm = WindRose(np.array([270.0]), np.array([2.0]), np.array([[1.0]]), 5.0, 0.4)
    t = aep_table(MODEL, FARM, calm, {"s": np.zeros((1, 1, 2))}, n_boot=0, nodes=(1, 1))
    assert t.aep_mwh.iloc[0] == 0.0 and t.aep_free_stream_mwh.iloc[0] == 0.0
    assert np.isnan(t.wake_loss_pct.iloc[0]) and np.isnan(t.aep_gain_pct.iloc[0])
    # a rose of a tiny frequency: a free stream below 1 MWh still has its wake loss
    tiny = WindRose(np.array([270.0]), np.array([9.0]), np.array([[1e-6]]), 5.0, 1.0)
    t = aep_table(MODEL, FARM, tiny, {"s": np.zeros((1, 1, 2))}, n_boot=0, nodes=(1, 1))
    assert 0 < t.aep_free_stream_mwh.iloc[0] < 1.0
    assert t.wake_loss_pct.iloc[0] > 0
    assert t.aep_baseline_mwh.iloc[0] < 1.0 and t.aep_gain_pct.iloc[0] == pytest.approx(0.0)
    # one bin: its free stream is computed, not skipped
    one = free_stream_power(MODEL, FARM, tiny, nodes=(1, 1))
    np.testing.assert_allclose(one, [[2 * np.interp(9.0, T.wind_speed_ms, T.power_kw)]],
                               rtol=1e-6)


def test_no_replicates_means_no_interval_even_with_records():
    rose = WindRose(ROSE.wind_direction_deg, ROSE.wind_speed_ms, ROSE.freq_dv, 5.0, 1.0,
                    n_records=80)
    t = aep_table(MODEL, FARM, rose, {"s": np.zeros((3, 2, 2))}, n_boot=0, nodes=(1, 1))
    assert np.isnan(t.aep_gain_low_mwh.iloc[0]) and np.isnan(t.aep_gain_high_mwh.iloc[0])
