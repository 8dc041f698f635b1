"""The closed loop's parts against hand computations (issue 36): the paired differences and
their sign, the oracle's objective (the reference turbine's power never counts), the FLORIS
table's hysteresis threshold per degree of direction, the persistence widening (its prior
a variance, its Gauss-Hermite shifts at +-sqrt(3) s with masses 1/6, 2/3, 1/6) and the
filter's free-stream turbines (never a waked one)."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.closedloop import Controller
from casadi_wake.closedloop.pairing import paired_table
from casadi_wake.closedloop.peers import hysteresis_zones, oracle_offsets
from casadi_wake.closedloop.window import WindowStats


def test_paired_differences_by_hand_and_their_sign():
    e_a, e_b = np.array([101.0, 103.0, 99.0, 104.0]), np.array([100.0, 100.0, 100.0, 100.0])
    runs = pd.DataFrame(
        [dict(plant="model", turbulence_intensity=0.06, seed=s, period_min=12.5,
              controller=c, energy=e, energy_ratio=e / 200.0)
         for s in range(4) for c, e in (("stochastic_parameters", e_a[s]),
                                        ("aligned", e_b[s]))])
    t = paired_table(runs)
    row = t[(t.metric == "energy") & (t.controller == "stochastic_parameters")
            & (t.versus == "aligned")].iloc[0]
    d = 100 * (e_a / e_b - 1)                           # +1, +3, -1, +4 %: a over b
    half = stats.t.ppf(0.975, 3) * d.std(ddof=1) / 2.0
    assert row.diff_pct_mean == pytest.approx(d.mean()) and row.diff_pct_mean > 0
    assert (row.diff_pct_ci_low, row.diff_pct_ci_high) == pytest.approx(
        (d.mean() - half, d.mean() + half))
    assert row.n_seeds == 4 and row.plant == "model" and row.turbulence_intensity == 0.06
    assert row.diff_pct_t_pvalue == pytest.approx(stats.ttest_1samp(d, 0).pvalue)
    # a table with E_r only: its rows come (the missing headline metric is skipped)
    only_er = paired_table(runs.drop(columns="energy"))
    assert set(only_er.metric) == {"energy_ratio"} and len(only_er) == 1


class _ReferenceLovingPlant:
    """A plant in which yawing turbine 1 raises the reference turbine's (0) power a lot and
    costs turbine 1 a little (cos^2): an objective that counts the reference would yaw it."""

    def __init__(self, farm):
        self.farm = farm

    def powers(self, time_s, direction_deg_tn, speed_ms_tn, gamma_deg_tn):
        g = np.radians(gamma_deg_tn)
        p = np.ones_like(gamma_deg_tn)
        p[:, 0] = 1.0 + 5.0 * np.abs(gamma_deg_tn[:, 1]) / 30.0
        p[:, 1] = np.cos(g[:, 1]) ** 2
        p[:, 2] = 1.0 - 0.001 * np.abs(gamma_deg_tn[:, 1])
        return p


def test_the_oracle_never_counts_the_reference_turbines_power():
    farm = WindFarm(np.array([0.0, 0.0, 0.0]), np.array([1500.0, 0.0, -1500.0]), 126.0,
                    ("R", "A", "B"))            # a column across a westerly: no wakes
    t = np.arange(20.0)
    wd = np.full((20, 3), 270.0)
    ws = np.full((20, 3), 8.0)
    g = oracle_offsets(_ReferenceLovingPlant(farm), farm, 0, t, wd, ws, stride_s=1)
    assert g[0] == 0.0 and abs(g[1]) < 1e-9


def test_the_hysteresis_threshold_is_per_degree_of_direction():
    """Table directions 2 deg apart: a 15 deg jump is 7.5 deg per deg (below 10: no zone),
    a 25 deg jump 12.5 per deg (a zone of 8 deg centred between the two directions)."""
    wd = np.array([260.0, 262.0, 264.0, 266.0])
    off = np.array([[0.0, 0.0], [0.0, 0.0], [15.0, 25.0], [15.0, 25.0]])
    zones = hysteresis_zones(wd, off, min_zone_width=8.0, yaw_rate_threshold=10.0)
    assert zones[0] == [] and zones[1] == [(259.0, 267.0)]


def _controller(**kw):
    farm = WindFarm.grid(1, 3, spacing_d=7.0)
    return Controller("stochastic_conditions", farm, LiftingLineModel(), 0, **kw)


def test_the_persistence_error_shrinks_to_its_prior_as_a_variance():
    c = _controller(persistence_prior_sd=2.5, persistence_prior_n=3)
    c._window_means = [270.0, 272.0, 271.0, 275.0]      # changes +2, -1, +4 deg
    want = np.sqrt((3 * 2.5 ** 2 + 2 ** 2 + 1 ** 2 + 4 ** 2) / (3 + 3))
    assert c.persistence_sd_deg() == pytest.approx(want)
    c._window_means = [270.0]
    assert c.persistence_sd_deg() == pytest.approx(2.5)


def _window(n_t=600, dev=None, n=3):
    dev = np.zeros(n_t) if dev is None else dev
    return WindowStats(direction_deg=np.full(n, 270.0), speed_ms=8.0, direction_dev_deg=dev,
                       speed_samples_ms=np.full(n_t, 8.0), gamma_mean_deg=np.zeros(n),
                       power_ratio_mean=np.ones(n), power_ratio_std=np.zeros(n))


def test_the_widened_direction_nodes_carry_the_persistence_variance():
    """With no 1-s spread, the next window's direction nodes are the persistence error
    alone: a normal of variance s^2 stood for by the three shifts -sqrt(3) s, 0, +sqrt(3) s
    with masses 1/6, 2/3, 1/6 -- many quantile nodes of it have mean 0 and mean square s^2
    and reach +-sqrt(3) s."""
    c = _controller(n_direction_nodes=600, n_speed_nodes=1, persistence_prior_sd=3.0,
                    persistence_prior_n=1000)
    c._window_means = [270.0]
    s = c.persistence_sd_deg()
    nodes = np.unique(np.round(c.conditions(_window()).direction_offset_deg, 9))
    d = c.conditions(_window()).direction_offset_deg
    assert np.mean(d) == pytest.approx(0.0, abs=1e-9)
    assert np.mean(d ** 2) == pytest.approx(s ** 2, rel=0.02)
    assert nodes.max() == pytest.approx(np.sqrt(3.0) * s) and nodes.min() == pytest.approx(
        -np.sqrt(3.0) * s)


def test_the_filter_never_takes_a_waked_turbine_as_free_stream():
    """A row of three along a westerly: only the first is unwaked; the filter's observations
    are the two waked turbines over the first's aligned-equivalent power."""
    c = _controller()
    m = 10
    power = np.tile([1.0, 0.6, 0.5], (m, 1)) * (1 + 0.01 * np.arange(m))[:, None]
    st = _window(dev=np.zeros(600))
    st.power_mn, st.aligned_power_mn = power, power
    diag = c.observe(st)
    assert list(diag["free"]) == [0] and list(diag["observed_turbines"]) == [1, 2]
    np.testing.assert_allclose(diag["observed"], power[:, 1:].sum(0) / power[:, 0].sum())


def test_paired_rows_of_a_table_without_plant_or_turbulence_columns():
    """A study's runs without plant and TI columns (one FLORIS plant, TI unknown) and
    without E_r: every pair present in the data gets its row, in the data's period order,
    labelled plant "floris" and TI NaN; a pair absent from the data is skipped, not the end."""
    rows = []
    for period in (25.0, 12.5):
        for s in range(3):
            for c, e in (("deterministic", 102.0 + s), ("aligned", 100.0),
                         ("oracle", 110.0 + period / 25)):
                rows.append(dict(seed=s, period_min=period, controller=c, energy=e))
    t = paired_table(pd.DataFrame(rows))
    got = t[["plant", "metric", "period_min", "controller", "versus", "n_seeds"]]
    assert got.values.tolist() == [
        ["floris", "energy", 25.0, "deterministic", "aligned", 3],
        ["floris", "energy", 25.0, "oracle", "aligned", 3],
        ["floris", "energy", 12.5, "deterministic", "aligned", 3],
        ["floris", "energy", 12.5, "oracle", "aligned", 3]]
    assert t.turbulence_intensity.isna().all()
    np.testing.assert_allclose(t.diff_pct_mean, [3.0, 11.0, 3.0, 10.5])
