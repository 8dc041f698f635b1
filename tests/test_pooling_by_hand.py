"""The pooled fit and the shrunk table against ratios computed here from the model's own
turbine powers (never through the pooling module): known parameters recovered, the shared
fit's one pair, the bounds, the direction spread, missing bins (issue 36)."""

import numpy as np
import pandas as pd
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.estimation.pooling import (KW_BOUNDS, fit_pooled, reference_ratios,
                                            shrink_power_table, shrink_weights)

MODEL = LiftingLineModel()
ROW = WindFarm.grid(1, 3, spacing_d=6.0)
WD = np.array([262.0, 266.0, 270.0, 274.0, 278.0, 270.0])
YAW = np.zeros((WD.size, 3))
YAW[5, 0] = 15.0
REF = np.zeros(WD.size, int)


def ratios_by_hand(kw, sigma0, wd=WD, yaw=YAW, sd=None):
    """P_j / P_0 from turbine_powers, averaged over a dense normal spread of directions when
    ``sd`` is given (a trapezoid sum, not Gauss-Hermite)."""
    if sd is None:
        p = MODEL.turbine_powers(ROW, wd, 8.0, yaw, kw, sigma0)
        return p / p[:, [0]]
    x = np.linspace(-5 * sd, 5 * sd, 401)
    dens = np.exp(-0.5 * (x / sd) ** 2)
    out = []
    for d, y in zip(wd, yaw):
        p = MODEL.turbine_powers(ROW, d + x, 8.0, np.tile(y, (x.size, 1)), kw, sigma0)
        out.append(np.trapezoid(p / p[:, [0]] * dens[:, None], x, axis=0) /
                   np.trapezoid(dens, x))
    return np.array(out)


def test_the_default_is_one_pair_per_turbine_and_recovers_known_ones():
    """Observations made with a different pair for each of the two waking turbines: the
    default fit (no ``shared``) finds both pairs to 1e-4 (the last turbine wakes nobody: its
    pair is not identified and not checked)."""
    kw = np.array([0.04, 0.08, 0.08])
    sigma0 = np.array([0.22, 0.32, 0.3])
    obs = ratios_by_hand(kw, sigma0)
    got_kw, got_sg = fit_pooled(MODEL, ROW, WD, 8.0, YAW, REF, obs, np.full(WD.size, 50.0))
    np.testing.assert_allclose(got_kw[:2], kw[:2], atol=1e-4)
    np.testing.assert_allclose(got_sg[:2], sigma0[:2], atol=1e-4)


def test_the_shared_fit_is_one_pair_for_the_farm():
    obs = ratios_by_hand(0.06, 0.27)
    kw, sg = fit_pooled(MODEL, ROW, WD, 8.0, YAW, REF, obs, np.full(WD.size, 50.0),
                        shared=True)
    np.testing.assert_allclose(kw, 0.06, atol=1e-4)
    np.testing.assert_allclose(sg, 0.27, atol=1e-4)
    assert np.ptp(kw) == 0.0 and np.ptp(sg) == 0.0


def test_a_fit_the_data_push_past_a_bound_stops_at_the_bound():
    """Observations of a wake growing at kw 0.6 (beyond the fit's upper bound 0.4): the
    shared fit's kw is the bound."""
    obs = ratios_by_hand(0.6, 0.3)
    kw, _ = fit_pooled(MODEL, ROW, WD, 8.0, YAW, REF, obs, np.full(WD.size, 50.0),
                       shared=True)
    assert kw[0] == pytest.approx(KW_BOUNDS[1], abs=1e-4)      # trf stays strictly inside


def test_the_fit_over_a_direction_spread_finds_the_pair_that_made_it():
    """Bins whose samples spread 4 deg about their mean: fitted with the spread, the pair is
    found (to 2e-3, the Gauss-Hermite average against the dense one); fitted as if every
    sample sat at the mean, it is not."""
    sd = np.full(WD.size, 4.0)
    obs = ratios_by_hand(0.05, 0.28, sd=4.0)
    kw, sg = fit_pooled(MODEL, ROW, WD, 8.0, YAW, REF, obs, np.full(WD.size, 50.0),
                        shared=True, direction_sd_deg_b=sd)
    assert kw[0] == pytest.approx(0.05, abs=2e-3) and sg[0] == pytest.approx(0.28, abs=2e-3)
    kw0, sg0 = fit_pooled(MODEL, ROW, WD, 8.0, YAW, REF, obs, np.full(WD.size, 50.0),
                          shared=True)
    assert abs(kw0[0] - 0.05) + abs(sg0[0] - 0.28) > 0.01


def test_reference_ratios_use_the_given_sigma0():
    got = reference_ratios(MODEL, ROW, WD, 8.0, YAW, REF, 0.05, 0.4)
    np.testing.assert_allclose(got, ratios_by_hand(0.05, 0.4), rtol=1e-12)


def test_shrink_weights_at_zero_and_small_prior_worth():
    np.testing.assert_allclose(shrink_weights([0.0, 5.0], 0.0), [1.0, 1.0])
    np.testing.assert_allclose(shrink_weights([1.0, 3.0], 0.5), [1 / 1.5, 3 / 3.5])
    np.testing.assert_allclose(shrink_weights(np.array([2, 6]), 2.0), [0.5, 0.75])


def _tables(obs_by_dir, n, sd=2.0):
    names = list(ROW.names)
    dirs = list(obs_by_dir)
    cond = pd.DataFrame(dict(wind_speed_ms=8.0, wind_direction_deg=dirs,
                             reference=names[0], direction_mean_deg=dirs,
                             speed_mean_ms=8.0, direction_std_deg=sd, n=n))
    power = pd.DataFrame([dict(wind_speed_ms=8.0, wind_direction_deg=d, turbine=t,
                               power_ratio_mean=obs_by_dir[d][j], yaw_mean_deg=0.0)
                          for d in dirs for j, t in enumerate(names)])
    return power, cond


def test_the_shrunk_table_pools_toward_the_pair_that_made_the_data():
    """Bins made by one pair with a 3 deg spread (ratios by hand): the pooled pair is that
    pair and every bin's target is its own observation (nothing to shrink)."""
    dirs = [262.0, 266.0, 270.0, 274.0, 278.0]
    obs = ratios_by_hand(np.full(3, 0.06), np.full(3, 0.28), wd=np.array(dirs),
                         yaw=np.zeros((5, 3)), sd=3.0)
    power, cond = _tables(dict(zip(dirs, obs)), n=[40.0] * 5, sd=3.0)
    out, pooled = shrink_power_table(MODEL, ROW, power, cond, k=30.0)
    assert pooled["kw"][0] == pytest.approx(0.06, abs=8e-3)    # 5 Gauss-Hermite nodes
    assert pooled["sigma0"][0] == pytest.approx(0.28, abs=8e-3)  # against a dense average
    np.testing.assert_allclose(out.power_ratio_mean, out.power_ratio_observed, atol=3e-3)


def test_a_missing_observation_keeps_its_row_as_observed():
    """A turbine's NaN ratio in one bin: its row keeps NaN (no target from nothing), the
    other rows move toward the pooled fit."""
    obs = {270.0: [1.0, 0.55, np.nan], 275.0: [1.0, 0.8, 0.7]}
    power, cond = _tables(obs, n=[10.0, 90.0])
    out, _ = shrink_power_table(MODEL, ROW, power, cond, k=30.0)
    row = out[(out.wind_direction_deg == 270.0) & (out.turbine == ROW.names[2])]
    assert len(row) == 1 and np.isnan(row.power_ratio_mean.iloc[0])
    assert np.isfinite(out.drop(row.index).power_ratio_mean).all()
