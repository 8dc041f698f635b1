"""Checks against independent computations for results users rely on, each written so that one
plausible one-line bug fails it (the mutation check of the tests issue):

1. the rate limit of a horizon with unequal steps uses each step's own duration;
2. the expected power weighs each speed scenario by ``(U_s / U)^3``;
3. the AEP gain interval is paired (one bootstrap replicate re-weights strategy and baseline);
4. the EnKF analysis perturbs the observations (spec section 6, same seeded draws);
5. the FLORIS export keeps the farm's turbine order, not the alphabet's;
6. the day/night prediction mixes its parts by their sample counts;
7. the graph's turbine curves hold their end values past the table (graph = Turbine).
"""

import numpy as np
import pandas as pd
import pytest

from casadi_wake import LiftingLineModel, WindFarm, solve_setpoints
from casadi_wake.control.setpoints import expected_power
from casadi_wake.energy import HOURS_PER_YEAR, WindRose, aep_table, bin_mean_power
from casadi_wake.estimation.enkf import SIGMA0_MIN, EnKFSettings, estimate_parameters
from casadi_wake.wake.scenarios import ScenarioSet
from casadi_wake.wake.turbine import Turbine


# ------------------------------------------------------------------- 1. unequal horizon steps
@pytest.mark.parametrize("dt_s, limit_active", [((600.0, 10.0), True), ((10.0, 600.0), False)])
def test_rate_limit_uses_each_steps_own_duration(dt_s, limit_active):
    """Two lone turbines (no wakes: each wants zero yaw at every step). The wind veers 10 deg
    between the steps and the nacelles start aligned with the first direction. A short second
    step (10 s at 0.5 deg/s: 5 deg of travel) cannot follow: the nacelle moves exactly 5 deg
    and the set-point takes the rest, ``gamma_2 - gamma_1 = 5``. With the long step second
    (300 deg allowed) both set-points are zero. A limit applied with the other step's duration
    gets one of the two cases wrong."""
    farm = WindFarm(np.array([0.0, 0.0]), np.array([0.0, 2000.0]), 100.0)
    model = LiftingLineModel(ct=0.75, power_exponent=2.0)
    res = solve_setpoints(model, farm, [270.0, 280.0], 8.0, 0.05, 0.25, dt_s=np.array(dt_s),
                          rate_limit_deg_s=0.5, yaw_bounds_deg=(-25.0, 25.0), soft_bounds=False)
    assert res.success, res.status
    gamma = np.asarray(res.yaw_deg)                    # (K, N)
    nacelle_move = np.abs(((res.nacelle_deg[1] - res.nacelle_deg[0]) + 180.0) % 360.0 - 180.0)
    if limit_active:
        assert nacelle_move == pytest.approx([5.0, 5.0], abs=1e-4)   # the limit is met, active
        assert gamma[1] - gamma[0] == pytest.approx([5.0, 5.0], abs=1e-4)
        # the long first step carries 600/610 of the weight: minimising
        # w1 g1^2 + w2 g2^2 with g2 - g1 = 5 (the small-angle form of cos^2) gives g1 ~ -0.08
        assert np.all(np.abs(gamma[0]) < 0.3)
    else:
        assert np.abs(gamma).max() < 1e-3
        assert nacelle_move == pytest.approx([10.0, 10.0], abs=1e-3)


# ----------------------------------------------------------------- 2. speed scenarios, (U_s/U)^3
def test_expected_power_weights_speed_scenarios_by_the_cube_of_the_speed_ratio():
    """Expected power over speed scenarios, in units of the nominal free-stream power, against
    ``sum_s w_s (U_s/U)^3 P_s`` with each ``P_s`` computed alone at its speed."""
    farm = WindFarm.grid(1, 3, 6.0, 126.0)
    model = LiftingLineModel(ct=0.75, power_exponent=2.0)
    u0, w = 8.0, np.array([0.2, 0.5, 0.3])
    u_s = np.array([6.0, 8.0, 11.0])
    sc = ScenarioSet(w, wind_speed_ms=u_s)
    yaw = np.array([15.0, 8.0, 0.0])
    by_hand = 0.0
    for ws, wt in zip(u_s, w):
        p = model.turbine_powers(farm, 270.0, ws, yaw[None, :], 0.05, 0.25)[0]
        by_hand += wt * (ws / u0) ** 3 * p.sum()
    got = expected_power(model, farm, yaw, 270.0, u0, 0.05, 0.25, sc)
    assert got == pytest.approx(by_hand, rel=1e-10)
    # the front turbine is unwaked: its normalised power is cos^2(15 deg) at every speed
    front = np.dot(w, (u_s / u0) ** 3) * np.cos(np.deg2rad(15.0)) ** 2
    assert front < by_hand < front + 2.0
    # the optimiser's own accounting (baseline at zero yaw) agrees with the same hand sum
    res = solve_setpoints(model, farm, 270.0, u0, 0.05, 0.25, scenarios=sc)
    base = sum(wt * (ws / u0) ** 3 * model.turbine_powers(farm, 270.0, ws, np.zeros((1, 3)),
                                                          0.05, 0.25)[0].sum()
               for ws, wt in zip(u_s, w))
    assert res.baseline_power == pytest.approx(base, rel=1e-9)


# -------------------------------------------------------------------- 3. paired AEP interval
def test_aep_gain_interval_is_the_paired_bootstrap_of_the_difference():
    turbine = Turbine("t", 100.0, 90.0, (3.0, 6.0, 9.0, 12.0, 25.0),
                      (0.0, 400.0, 1300.0, 2000.0, 2000.0), (0.8, 0.8, 0.75, 0.5, 0.2))
    farm = WindFarm.grid(1, 3, 5.0, turbine=turbine)
    model = LiftingLineModel(power_exponent=2.0)
    rng = np.random.default_rng(4)
    t = pd.date_range("2014-01-01", periods=20 * 144, freq="10min", tz="UTC")
    day = t.day.to_numpy()
    # days alternate between a waked (270) and an unwaked (0) direction, so the replicates'
    # share of the waked bin, and the gain with it, vary from replicate to replicate
    wd = np.where(rng.random(20)[day - 1] < 0.5, 270.0, 0.0) + rng.uniform(-2, 2, t.size)
    ws = rng.uniform(7.0, 9.0, t.size)
    rose = WindRose.from_samples(wd, ws, [0.0, 270.0], [8.0], 2.5, 1.0, times=t)
    yaw = np.zeros((2, 1, 3))
    yaw[1, 0] = [20.0, 12.0, 0.0]                      # steer at 270 only
    out = aep_table(model, farm, rose, {"steer": yaw}, kw=0.05, sigma0=0.25, n_boot=300,
                    seed=11).iloc[0]
    p = bin_mean_power(model, farm, rose, yaw, 0.05, 0.25)
    p0 = bin_mean_power(model, farm, rose, np.zeros_like(yaw), 0.05, 0.25)
    boots = rose.bootstrap(300, 11)                     # the rose's own day-block replicates
    gain_b = HOURS_PER_YEAR / 1000.0 * np.einsum("bdv,dv->b", boots, p - p0)
    lo, hi = np.percentile(gain_b, [5, 95])
    assert out.aep_gain_low_mwh == pytest.approx(lo, rel=1e-10)
    assert out.aep_gain_high_mwh == pytest.approx(hi, rel=1e-10)
    assert lo < out.aep_gain_mwh < hi and hi - lo > 1e-3 * abs(out.aep_gain_mwh)


# ------------------------------------------------------------------ 4. EnKF analysis, by hand
def test_enkf_step_equals_the_spec_equations_with_the_same_draws():
    """Two iterations of one run (n_scenarios = 1, z = 0), reproduced in plain numpy from the
    spec: members = mean + chi; perturbed targets Xi = target + eps; analysis
    Psi + Psi' Pi'^T (Pi' Pi'^T + Sigma Sigma^T)^-1 (Xi - Pi); the next mean is the analysed
    mean; the iterate with the smallest mean absolute error is kept."""
    farm = WindFarm.grid(1, 2, 6.0, 126.0)              # T0 waked T1 at 270: T0's pair estimated
    model = LiftingLineModel(ct=0.75, power_exponent=2.0, negative_kw="allow")
    st = EnKFSettings(n_members=30, n_iterations=3, param_var=4e-4, obs_var=2e-4, anneal=1.0)
    target = np.array([1.0, 0.62])
    est = estimate_parameters(model, farm, 270.0, 8.0, np.zeros(2), target, np.zeros(2),
                              n_scenarios=1, seed=5, settings=st)
    rng = np.random.default_rng(5)
    mean = np.array([st.prior_kw, st.prior_sigma0])     # (kw_T0, sigma0_T0)
    best = (np.inf, None)
    for _ in range(st.n_iterations):
        chi = rng.normal(0.0, np.sqrt(st.param_var), (1, st.n_members, 2))[0]
        mem = mean + chi
        mem[:, 1] = np.maximum(mem[:, 1], SIGMA0_MIN)
        kw = np.column_stack([mem[:, 0], np.full(st.n_members, st.prior_kw)])
        sg = np.column_stack([mem[:, 1], np.full(st.n_members, st.prior_sigma0)])
        pi = model.turbine_powers(farm, np.full(st.n_members, 270.0), 8.0,
                                  np.zeros((st.n_members, 2)), kw, sg)
        eps = rng.normal(0.0, np.sqrt(st.obs_var), (1, st.n_members, 2))[0]
        xi = target + eps
        dpsi, dpi = mem - mem.mean(0), pi - pi.mean(0)
        gain = dpsi.T @ dpi @ np.linalg.inv(dpi.T @ dpi + eps.T @ eps)
        mean = (mem + (xi - pi) @ gain.T).mean(0)
        mean[1] = max(mean[1], SIGMA0_MIN)
        p_mean = model.turbine_powers(farm, 270.0, 8.0, np.zeros((1, 2)),
                                      np.array([[mean[0], st.prior_kw]]),
                                      np.array([[mean[1], st.prior_sigma0]]))[0]
        err = np.mean(np.abs(p_mean - target))
        if err < best[0]:
            best = (err, mean.copy())
    assert est.kw_mean[0] == pytest.approx(best[1][0], abs=1e-12)
    assert est.sigma0_mean[0] == pytest.approx(best[1][1], abs=1e-12)
    assert est.error_mean == pytest.approx(best[0], abs=1e-12)
    assert est.kw_mean[1] == st.prior_kw                # the last turbine is not estimated


# --------------------------------------------------------------------- 5. FLORIS export order
def test_floris_export_keeps_the_farm_order_not_the_alphabet():
    from casadi_wake.bridges.floris import table_to_floris

    names = ["WT2", "WT10", "WT1"]                      # farm order, not sorted either way
    yaw = {"WT2": 20.0, "WT10": -5.0, "WT1": 7.5}
    table = pd.DataFrame([dict(strategy="a", wind_speed_ms=8.0, wind_direction_deg=270.0,
                               turbine=n, yaw_deg=yaw[n]) for n in ["WT1", "WT10", "WT2"]])
    df = table_to_floris(table, names=names)
    assert list(df.yaw_angles_opt.iloc[0]) == [20.0, -5.0, 7.5]


# --------------------------------------------------------------- 6. day/night sample weighting
def test_day_night_prediction_is_weighted_by_sample_counts():
    from casadi_wake.skill.bintable import BinTable
    from casadi_wake.skill.methods import DayNight, PeriodData

    keys = pd.MultiIndex.from_tuples([(7.0, 270.0), (7.0, 275.0)],
                                     names=["wind_speed_ms", "wind_direction_deg"])

    def table(n):
        b = len(n)
        return BinTable(keys[:b], np.ones((b, 2)), np.zeros((b, 2)), np.zeros((b, 2)),
                        np.asarray(n, float), np.array([270.0, 275.0][:b]), np.full(b, 7.0),
                        np.zeros(b, int), ("A", "B"))

    class Constant:
        def __init__(self, value):
            self.value = value

        def predict(self, data, model, farm):
            return np.full((data.all.size, 2), self.value)

    dn = DayNight()
    dn.day, dn.night = Constant(0.8), Constant(0.6)
    test = PeriodData(table([40, 5]), day=table([30, 5]), night=table([10]))
    pred = dn.predict(test, None, None)
    assert pred[0] == pytest.approx([0.75, 0.75])      # (30 * 0.8 + 10 * 0.6) / 40
    assert pred[1] == pytest.approx([0.8, 0.8])        # only daytime samples in that bin


# -------------------------------------------------------------- 7. past the end of the table
def test_graph_curves_hold_the_tables_end_values_past_its_last_speed():
    """A turbine table that stops at 12 m/s, run at 15 and 18 m/s: the free-stream turbine
    makes the table's last power, and the wake behind it uses the table's last Ct, so the
    waked turbine's rotor speed ratio is the same at both speeds (graph = Turbine = table)."""
    turbine = Turbine("short", 100.0, 90.0, (3.0, 6.0, 9.0, 12.0),
                      (0.0, 300.0, 1100.0, 1800.0), (0.85, 0.8, 0.7, 0.45))
    farm = WindFarm.grid(1, 2, 6.0, turbine=turbine)
    model = LiftingLineModel(power_exponent=2.0)
    out = {u: model.evaluate(farm, 270.0, u, np.zeros((1, 2)), 0.05, 0.25) for u in
           (12.0, 15.0, 18.0)}
    for u in (15.0, 18.0):
        assert out[u]["power"][0, 0] == pytest.approx(1800.0, rel=1e-12)
        assert out[u]["ue"][0, 1] == pytest.approx(out[12.0]["ue"][0, 1], rel=1e-12)
    # the waked turbine sees 15 * ue(12) > 12 m/s: also the table's last power
    assert 15.0 * out[15.0]["ue"][0, 1] > 12.0
    assert out[15.0]["power"][0, 1] == pytest.approx(1800.0, rel=1e-12)
    assert float(turbine.power_curve(15.0)) == pytest.approx(1800.0)
