"""The skill study's predictors against hand computations on hand-made bin tables of a
three-turbine row: persistence and its standard error, the pooled fit recovering the
parameters its data were made with, the shrunk shift ``n / (n + k)`` of the residual, the
day/night mix weighted by sample counts, the posterior method's mean and variance over given
draws, FLORIS's ratios from a direct FLORIS call and its fitted TI, and the method names."""

import numpy as np
import pandas as pd
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.estimation.pooling import reference_ratios
from casadi_wake.estimation.posterior import Posterior
from casadi_wake.skill.bintable import BinTable
from casadi_wake.skill.methods import (FLORIS_TI_GRID, METHODS, DayNight, Floris, NoWake,
                                       PerBinEnKF, Persistence, Pooled, PosteriorMethod,
                                       PeriodData, Shrunk, make_method, model_ratios)

FARM = WindFarm([0.0, 600.0, 1200.0], [0.0, 0.0, 0.0], 100.0, names=["A", "B", "C"])
MODEL = LiftingLineModel()
NAMES = ("A", "B", "C")


def _table(dirs, n, kw=0.05, sigma0=0.25, speed=8.0, sd=None, noise=0.0, seed=0):
    dirs = np.asarray(dirs, float)
    b = dirs.size
    keys = pd.MultiIndex.from_arrays([np.full(b, speed), np.round(dirs)],
                                     names=["wind_speed_ms", "wind_direction_deg"])
    ref = np.where(np.cos(np.radians(dirs - 270.0)) > 0, 0, 2)
    yaw = np.zeros((b, 3))
    sd_b = np.full(b, 2.0) if sd is None else np.asarray(sd, float)
    obs = reference_ratios(MODEL, FARM, dirs, np.full(b, speed), yaw, ref, np.full((b, 3), kw),
                           np.full((b, 3), sigma0), sd_b)
    obs = obs + np.random.default_rng(seed).normal(0.0, noise, obs.shape)
    obs[np.arange(b), ref] = 1.0
    std = np.full((b, 3), 0.05)
    return BinTable(keys, obs, std, yaw, np.asarray(n, float), dirs, np.full(b, speed), ref,
                    NAMES, sd_b)


DIRS = [262.0, 266.0, 270.0, 274.0, 278.0, 86.0, 90.0, 94.0]


def test_persistence_is_the_training_mean_and_its_standard_error():
    train = _table(DIRS[:6], [10, 0, 30, 40, 50, 60])
    test = _table(DIRS[2:], np.ones(6))
    m = Persistence().fit(PeriodData(train), MODEL, FARM)
    pred = m.predict(PeriodData(test), MODEL, FARM)
    np.testing.assert_array_equal(pred[:4], train.obs[2:6])
    assert np.isnan(pred[4:]).all()                      # bins the training period lacks
    var = m.predict_var(PeriodData(test), MODEL, FARM)
    np.testing.assert_allclose(var[:4], np.broadcast_to(
        0.05 ** 2 / np.array([30, 40, 50, 60])[:, None], (4, 3)))
    # a bin of no samples counts as one
    v1 = m.predict_var(PeriodData(train), MODEL, FARM)
    np.testing.assert_allclose(v1[1], 0.05 ** 2)
    assert m.kind == "baseline" and m.name == "persistence"
    nw = NoWake()
    np.testing.assert_array_equal(nw.predict(PeriodData(test), MODEL, FARM), np.ones((6, 3)))
    assert nw.kind == "baseline" and nw.name == "no wake" and nw.describe() == ""
    assert not nw.predict_var(PeriodData(test), MODEL, FARM).any()
    with pytest.raises(NotImplementedError):
        PosteriorMethod.__mro__[1]().predict(PeriodData(test), MODEL, FARM)


def test_the_pooled_fit_recovers_its_parameters_and_says_them():
    train = PeriodData(_table(DIRS, np.full(8, 50.0), kw=0.07, sigma0=0.3))
    shared = Pooled(True).fit(train, MODEL, FARM)
    np.testing.assert_allclose(shared.kw, 0.07, atol=2e-3)
    np.testing.assert_allclose(shared.sigma0, 0.3, atol=1e-2)
    assert shared.name == "shared" and shared.kind == "calibration"
    assert shared.describe() == "kw " + " ".join(f"{k:.3f}" for k in np.unique(shared.kw))
    per = Pooled(False).fit(train, MODEL, FARM)
    assert per.name == "per-turbine"
    assert per.describe().startswith("kw " + ", ".join(f"{k:.3f}" for k in per.kw)
                                     + "; sigma0 " + ", ".join(f"{s:.3f}" for s in per.sigma0))
    # the fit is made once per (kind, model) and reused
    assert len(train.fits) == 2
    again = Pooled(True).fit(train, MODEL, FARM)
    assert again.kw is train.fits[("pooled", True, next(iter(train.fits))[2])][0]
    test = _table(DIRS, np.ones(8), kw=0.07, sigma0=0.3, sd=np.full(8, 3.0))
    want = reference_ratios(MODEL, FARM, test.direction_deg, test.speed_ms, test.yaw_deg,
                            test.ref, shared.kw, shared.sigma0, test.direction_sd_deg)
    np.testing.assert_allclose(shared.predict(PeriodData(test), MODEL, FARM), want, rtol=1e-12)
    # model_ratios without the smear: at the bins' mean directions
    bare = reference_ratios(MODEL, FARM, test.direction_deg, test.speed_ms, test.yaw_deg,
                            test.ref, shared.kw, shared.sigma0)
    np.testing.assert_allclose(model_ratios(MODEL, FARM, test, shared.kw, shared.sigma0,
                                            smear=False), bare, rtol=1e-12)


def test_a_fit_at_a_bound_is_named_in_its_description():
    p = Pooled(True)
    p.kw, p.sigma0 = np.full(3, 0.4), np.full(3, 0.25)
    assert p.describe() == "kw 0.400 (**at a bound**: kw = 0.400 (upper bound))"
    p.kw = np.full(3, 0.05)
    assert "at a bound" not in p.describe()


def test_the_shrunk_prediction_moves_toward_the_bins_own_mean_by_n_over_n_plus_k():
    train = _table(DIRS, [10, 20, 30, 40, 50, 60, 70, 80], kw=0.07, sigma0=0.3, noise=0.02)
    s = Shrunk(30.0).fit(PeriodData(train), MODEL, FARM)
    assert s.name == "shrunk k=30" and s.k == 30.0
    base_train = s.pooled.predict(PeriodData(train), MODEL, FARM)
    w = train.n / (train.n + 30.0)
    test = _table(DIRS[3:] + [100.0], np.ones(6), kw=0.07, sigma0=0.3)
    got = s.predict(PeriodData(test), MODEL, FARM)
    base = s.pooled.predict(PeriodData(test), MODEL, FARM)
    shift = w[3:, None] * (train.obs - base_train)[3:]
    np.testing.assert_allclose(got[:5], base[:5] + shift, rtol=1e-12)
    np.testing.assert_allclose(got[5], base[5])           # no training bin: no shift
    assert s.describe() == f"pooled {s.pooled.describe()}"
    assert Shrunk(30.0, shared=True).pooled.shared


def test_day_and_night_are_mixed_by_their_sample_counts():
    day = _table(DIRS, np.full(8, 40.0), kw=0.04)
    night = _table(DIRS, np.full(8, 40.0), kw=0.09)
    train = PeriodData(_table(DIRS, np.full(8, 80.0)), day, night)
    m = DayNight().fit(train, MODEL, FARM)
    all_ = _table(DIRS[:4], np.full(4, 10.0))
    tday = _table(DIRS[:3], [1.0, 3.0, 5.0])
    tnight = _table(DIRS[1:4], [9.0, 5.0, 2.0])
    pd_ = m.day.predict(PeriodData(tday), MODEL, FARM)
    pn = m.night.predict(PeriodData(tnight), MODEL, FARM)
    got = m.predict(PeriodData(all_, tday, tnight), MODEL, FARM)
    np.testing.assert_allclose(got[0], pd_[0], rtol=1e-12)                 # day only
    np.testing.assert_allclose(got[1], (3 * pd_[1] + 9 * pn[0]) / 12, rtol=1e-12)
    np.testing.assert_allclose(got[2], (5 * pd_[2] + 5 * pn[1]) / 10, rtol=1e-12)
    np.testing.assert_allclose(got[3], pn[2], rtol=1e-12)                  # night only
    # no night part at all: the day's prediction; neither: NaN
    only = m.predict(PeriodData(all_, tday, None), MODEL, FARM)
    np.testing.assert_allclose(only[:3], pd_, rtol=1e-12)
    assert np.isnan(only[3]).all()
    assert np.isnan(m.predict(PeriodData(all_), MODEL, FARM)).all()
    assert m.describe() == f"day: {m.day.describe()}; night: {m.night.describe()}"
    assert m.name == "day/night"
    for d, n_ in ((None, night), (day, None)):
        with pytest.raises(ValueError) as err:
            DayNight().fit(PeriodData(train.all, d, n_), MODEL, FARM)
        assert str(err.value) == "day/night needs the period's day and night bins"


def test_the_posterior_method_over_given_draws():
    test = _table(DIRS, np.ones(8))
    m = PosteriorMethod(seed=1, n_draws=3)
    m.draws = np.array([[0.04, 0.2, 0.01], [0.06, 0.3, 0.03], [0.08, 0.25, 0.02]])
    r = np.array([reference_ratios(MODEL, FARM, test.direction_deg, test.speed_ms,
                                   test.yaw_deg, test.ref, np.full(3, k), np.full(3, s),
                                   test.direction_sd_deg) for k, s, _ in m.draws])
    np.testing.assert_allclose(m.predict(PeriodData(test), MODEL, FARM), r.mean(0), rtol=1e-12)
    np.testing.assert_allclose(m.predict_var(PeriodData(test), MODEL, FARM),
                               r.var(0) + np.mean([0.01 ** 2, 0.03 ** 2, 0.02 ** 2]),
                               rtol=1e-12)
    # the draws' ratios are kept per test table, recomputed for another
    other = _table(DIRS[:2], np.ones(2))
    assert m.predict(PeriodData(other), MODEL, FARM).shape == (2, 3)
    assert m.predict(PeriodData(test), MODEL, FARM).shape == (8, 3)
    s = np.column_stack([np.linspace(0.04, 0.06, 101), np.linspace(0.2, 0.3, 101),
                         np.linspace(0.01, 0.03, 101)])
    m.post = Posterior(s, 0.31, 12.4, dict(n_walkers=12, n_steps=300))
    assert m.describe() == (
        "MCMC (emcee, 12 walkers x 300 steps, 12 s, acceptance 0.31): kw 0.050 "
        "[0.041, 0.059], sigma0 0.250 [0.205, 0.295], model inadequacy sd 0.020 "
        "[0.011, 0.029] (90 %)")
    assert (m.seed, m.n_draws, m.name) == (1, 3, "posterior")
    d = PosteriorMethod()
    assert (d.seed, d.n_draws) == (0, 40)


def test_the_posterior_method_fits_with_its_settings(monkeypatch):
    import casadi_wake.estimation.posterior as post_mod

    seen = {}
    s = np.column_stack([np.linspace(0.04, 0.06, 60), np.full(60, 0.25), np.full(60, 0.02)])

    def fake(model, farm, wd, ws, yaw, ref, obs, se2, sd, **kw):
        seen.update(kw=kw, se2=se2, sd=sd, wd=wd, ws=ws, yaw=yaw, ref=ref, obs=obs)
        return Posterior(s, 0.3, 1.0, dict(kw))

    monkeypatch.setattr(post_mod, "sample_posterior", fake)
    train = _table(DIRS, [0, 10, 20, 30, 40, 50, 60, 70])
    m = PosteriorMethod(seed=5, n_draws=7).fit(PeriodData(train), MODEL, FARM)
    assert seen["kw"] == dict(n_walkers=12, n_steps=300, burn=150, thin=3, seed=5)
    np.testing.assert_allclose(seen["se2"], np.broadcast_to(
        0.05 ** 2 / np.maximum(train.n, 1.0)[:, None], (8, 3)))
    np.testing.assert_array_equal(seen["sd"], train.direction_sd_deg)
    for name in ("wd", "ws", "yaw", "ref", "obs"):
        np.testing.assert_array_equal(seen[name], {"wd": train.direction_deg,
                                                   "ws": train.speed_ms, "yaw": train.yaw_deg,
                                                   "ref": train.ref, "obs": train.obs}[name])
    pick = np.random.default_rng(5).choice(60, 7, replace=False)
    np.testing.assert_array_equal(m.draws, s[pick])


def test_floris_ratios_are_a_direct_floris_call_and_its_ti_is_fitted():
    floris = pytest.importorskip("floris")
    table = _table(DIRS, np.full(8, 10.0))
    m = Floris(0.08)
    assert m.name == "floris TI=8 %" and m.kind == "baseline" and not m.fitted
    got = m.predict(PeriodData(table), MODEL, FARM)
    fm = floris.FlorisModel("defaults")
    d = float(fm.core.farm.turbine_definitions[0]["rotor_diameter"])
    fm.set(layout_x=FARM.x_m * d / 100.0, layout_y=FARM.y_m * d / 100.0,
           wind_directions=table.direction_deg, wind_speeds=table.speed_ms,
           turbulence_intensities=np.full(8, 0.08), yaw_angles=np.zeros((8, 3)))
    fm.run()
    p = fm.get_turbine_powers()
    np.testing.assert_allclose(got, p / p[np.arange(8), table.ref][:, None], rtol=1e-10)
    assert m.describe() == (f"FLORIS defaults, turbine nrel_5MW (layout scaled to its "
                            f"{d:.2f} m rotor), TI 8 %")
    # fitted: the TI of the grid whose ratios match the training bins best
    truth = table.obs.copy()
    truth[:] = Floris(0.12)._ratios(table, FARM, 0.12)
    fit = Floris(None).fit(PeriodData(BinTable(table.keys, truth, table.std, table.yaw_deg,
                                               table.n, table.direction_deg, table.speed_ms,
                                               table.ref, NAMES)), MODEL, FARM)
    assert fit.ti == 0.12 and fit.name == "floris fitted"
    assert fit.describe().endswith("TI 12 % (chosen on the training period from "
                                   + ", ".join(f"{100 * t:g}" for t in FLORIS_TI_GRID) + " %)")
    assert Floris(0.06).fit(PeriodData(table), MODEL, FARM).ti == 0.06   # not refitted
    # yaw beyond 60 deg is clipped before FLORIS sees it
    yawed = BinTable(table.keys, table.obs, table.std, np.full((8, 3), 75.0), table.n,
                     table.direction_deg, table.speed_ms, table.ref, NAMES)
    fm.set(yaw_angles=np.full((8, 3), 60.0))
    fm.run()
    p60 = fm.get_turbine_powers()
    np.testing.assert_allclose(Floris(0.08)._ratios(yawed, FARM, 0.08),
                               p60 / p60[np.arange(8), table.ref][:, None], rtol=1e-10)


def test_every_method_name_makes_its_method():
    kinds = {"persistence": Persistence, "no wake": NoWake, "shared": Pooled,
             "per-turbine": Pooled, "day/night": DayNight, "per-bin EnKF": PerBinEnKF,
             "posterior": PosteriorMethod, "floris TI=6 %": Floris, "floris fitted": Floris}
    for name in METHODS:
        m = make_method(name, seed=3)
        assert m.name == name, name
        if name in kinds:
            assert type(m) is kinds[name]
        elif name.startswith("shrunk k="):
            assert type(m) is Shrunk and m.k == float(name.split("=")[1])
    assert make_method("shared").shared and not make_method("per-turbine").shared
    assert make_method("posterior", seed=3).seed == 3 and make_method("per-bin EnKF", 4).seed == 4
    e = make_method("shrunk EnKF k=30", seed=2)
    assert type(e) is PerBinEnKF and e.k == 30.0 and e.seed == 2 and e.name == "shrunk EnKF k=30"
    assert make_method("per-bin EnKF").k is None
    assert make_method("floris TI=10 %").ti == pytest.approx(0.10)
    assert make_method("floris fitted").ti is None
    assert make_method("shrunk k=2.5").k == 2.5
    with pytest.raises(ValueError) as err:
        make_method("magic")
    assert str(err.value) == f"unknown method 'magic'; methods {list(METHODS)}"
    assert METHODS[:6] == ("persistence", "no wake", "shared", "per-turbine", "day/night",
                           "per-bin EnKF")


def test_the_per_bin_enkf_places_each_bins_fit_and_predicts_at_the_bins_mean(monkeypatch):
    """The EnKF fits replaced by a table written here: the method places each training bin's
    kw and sigma0 on its bins, predicts a test bin with its own training bin's parameters at
    the test bin's mean direction (no smear), and NaN where the training period lacks it;
    with k, it fits the shrunk targets (``shrink_power_table``'s power table)."""
    import casadi_wake.estimation.calibration as cal
    import casadi_wake.estimation.pooling as pool
    from casadi_wake.data.binning import Bins

    train_t = _table(DIRS[:4], np.full(4, 20.0))
    power = pd.DataFrame([dict(wind_speed_ms=8.0, wind_direction_deg=d, turbine=t,
                               power_ratio_mean=1.0) for d in np.round(DIRS[:4]) for t in NAMES])
    binned = Bins(power, pd.DataFrame(dict(x=[1])), pd.DataFrame(), pd.DataFrame(),
                  pd.DataFrame())
    train_t = BinTable(train_t.keys, train_t.obs, train_t.std, train_t.yaw_deg, train_t.n,
                       train_t.direction_deg, train_t.speed_ms, train_t.ref, NAMES,
                       train_t.direction_sd_deg, binned)
    kw = {(d, t): 0.03 + 0.01 * i + 0.001 * j for i, d in enumerate(np.round(DIRS[:4]))
          for j, t in enumerate(NAMES)}
    seen = {}

    def fake_fit_bins(model, farm, b, n_scenarios, seed):
        seen.update(b=b, n=n_scenarios, seed=seed)
        rows = [dict(wind_speed_ms=8.0, wind_direction_deg=d, turbine=t, kw=v, sigma0=0.3)
                for (d, t), v in kw.items()]
        return pd.DataFrame(rows), None, None, None

    def fake_shrink(model, farm, p, cond, k):
        seen.update(k=k)
        return p.assign(power_ratio_mean=0.5), {"pooled": k}

    monkeypatch.setattr(cal, "fit_bins", fake_fit_bins)
    monkeypatch.setattr(pool, "shrink_power_table", fake_shrink)
    m = PerBinEnKF(seed=7).fit(PeriodData(train_t), MODEL, FARM)
    assert seen["n"] == 1 and seen["seed"] == 7 and seen["b"] is binned and "k" not in seen
    np.testing.assert_allclose(m.kw[2], [kw[(270.0, t)] for t in NAMES])
    np.testing.assert_allclose(m.sigma0, 0.3)
    test = _table([266.0, 270.0, 100.0], np.ones(3), sd=np.full(3, 4.0))
    got = m.predict(PeriodData(test), MODEL, FARM)
    for b, d in enumerate([266.0, 270.0]):
        k_n = np.array([kw[(d, t)] for t in NAMES])
        want = reference_ratios(MODEL, FARM, test.direction_deg[b:b + 1], test.speed_ms[b:b + 1],
                                test.yaw_deg[b:b + 1], test.ref[b:b + 1], k_n[None, :],
                                np.full((1, 3), 0.3))
        np.testing.assert_allclose(got[b], want[0], rtol=1e-12)
    assert np.isnan(got[2]).all()
    # nothing to predict with: all NaN
    none = m.predict(PeriodData(_table([100.0], np.ones(1))), MODEL, FARM)
    assert np.isnan(none).all()
    s = PerBinEnKF(seed=1, k=30.0).fit(PeriodData(train_t), MODEL, FARM)
    assert seen["k"] == 30.0 and (seen["b"].power.power_ratio_mean == 0.5).all()
    assert s.pooled == {"pooled": 30.0} and s.name == "shrunk EnKF k=30"


def test_floris_says_what_it_does_not_know_yet():
    assert Floris(0.06).describe() == ("FLORIS defaults, turbine ? (layout scaled to its nan m "
                                       "rotor), TI 6 %")
