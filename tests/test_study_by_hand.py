"""``casadi-wake validate``'s scores recomputed by hand (issue 36).

A small non-stationary world of the package's own model (three months whose wake expansion
differs: kw 0.04, 0.08, 0.06, so cross-validation over months sees a model discrepancy, and
one turbine with a static yaw misalignment) is validated in a few seconds; every score of the
result is then recomputed from its per-cell table with the formulas written out here in
plain numpy and ``math.erf`` (weighted RMSE, bias, central-interval coverage, the Gaussian
CRPS in closed form, the PIT, the noise floor), the choice from the cross-validated table,
and the helpers' arithmetic on small arrays whose answers are known. None of these calls the
scoring helpers it checks."""

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.data.synthetic import synthetic_scada
from casadi_wake.skill import study

D = 82.0
ROW = WindFarm([0.0, 0.0, 0.0], [0.0, 5 * D, 10 * D], D, ("N", "M", "S"))
MODEL = LiftingLineModel(power_exponent=2.0, negative_kw="allow")
METHODS = ["persistence", "no wake", "shrunk k=30"]
MONTHS = (("2014-01-01", 0.04), ("2014-02-01", 0.08), ("2014-03-01", 0.06))


def phi(x):
    return 0.5 * (1.0 + np.vectorize(math.erf)(np.asarray(x, float) / math.sqrt(2.0)))


def crps_by_hand(e, s):
    """The CRPS of N(pred, s^2) at the observation, pred - obs = e (Gneiting & Raftery 2007)."""
    z = -np.asarray(e, float) / s
    pdf = np.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi)
    return s * (z * (2.0 * phi(z) - 1.0) + 2.0 * pdf - 1.0 / math.sqrt(math.pi))


Z = {50: 0.6744897501960817, 80: 1.2815515655446004, 90: 1.6448536269514722}


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    from casadi_wake.tables.case_study import write_layout

    frames = []
    for k, (start, kw) in enumerate(MONTHS):
        days = pd.Period(start, "M").days_in_month
        for j, mean in enumerate((0.0, 180.0)):
            s, _ = synthetic_scada(MODEL, ROW, n_samples=days * 144, seed=20 + 2 * k + j,
                                   start=pd.Timestamp(start) + pd.Timedelta(minutes=5 * j),
                                   kw=kw, sigma0=0.25, direction_mean_deg=mean,
                                   direction_wander_deg=12.0, yaw_error_mean_deg=0.0,
                                   yaw_error_sd_deg=3.0, power_noise_sd=0.03,
                                   static_misalignment_deg=[0.0, 8.0, 0.0])
            frames.append(s)
    scada = pd.concat(frames, ignore_index=True)
    folder = tmp_path_factory.mktemp("study")
    plain = write_layout(ROW, folder / "plain.csv")
    layout = folder / "turbines.csv"
    pd.read_csv(plain).assign(latitude=[48.45, 48.46, 48.47],
                              longitude=[5.58, 5.59, 5.60]).to_csv(layout, index=False)
    # 7.5 m/s: a bin centre the binning's default (5, 7, 9) does not have, so that every
    # period's bins must be the configured ones
    val = study.validate(scada, layout, train=("2014-01-01", "2014-03-01"),
                         test=("2014-03-01", "2014-04-01"), methods=METHODS, folds=2,
                         speeds_ms=(7.5,), eval_speeds_ms=(7.5,), model=MODEL,
                         northing=False, n_boot=20)
    return scada, layout, val, plain


def test_validate_by_hand(world, tmp_path):
    """Every check of the validation in one test: a mutation tool attributes the module
    fixture's run of ``validate`` to the first test that uses it, so every check of that run
    lives here."""
    import json

    scada, layout, val, plain = world
    for check in (_check_the_pooled_scores_are_the_cells_scores,
                  _check_the_per_pair_scores_are_their_cells,
                  _check_the_noise_floor_is_the_test_means_own_error,
                  _check_the_choice_is_the_lowest_cross_validated_crps,
                  _check_the_misaligned_turbine_is_found_in_both_periods,
                  _check_the_run_records_what_determined_it):
        check(val)
    # tidy tables: one row per cell / score / turbine and period, numbered 0..n-1
    for df in (val.cells, val.scores, val.misalignment, val.cv):
        assert list(df.index) == list(range(len(df)))
    allp = val.scores[val.scores.up == "all"]
    assert (allp.down == "all").all() and allp.spacing_d.isna().all()
    # each pair's bearing (deg, compass, from upstream to downstream) by hand from the layout
    xy = pd.read_csv(layout).set_index("turbine")
    for r in val.scores[val.scores.up != "all"].itertuples():
        dx, dy = (xy.loc[r.down, ["x_m", "y_m"]] - xy.loc[r.up, ["x_m", "y_m"]]).to_numpy()
        bearing = (np.degrees(np.arctan2(dx, dy)) + 180.0) % 360.0   # the wind comes from
        assert (r.bearing_deg - bearing + 180.0) % 360.0 - 180.0 == pytest.approx(0.0,
                                                                                 abs=1e-6)
        assert r.spacing_d == pytest.approx(np.hypot(dx, dy) / D, rel=1e-9)
    # the test period's misalignment: its own bins' free-stream samples, the run's draws
    from casadi_wake.data.binning import BinSpec
    from casadi_wake.data.misalignment import static_misalignment
    from casadi_wake.data.prepare import prepare_scada
    from casadi_wake.data.scada import read_layout

    table, farm = read_layout(layout)
    prep = prepare_scada(scada, farm, table, time_range=("2014-03-01", "2014-04-01"),
                         northing=False, what="test period")
    te = study._period_data(prep.clean, farm, BinSpec(speed_centres_ms=(7.5,)),
                            prep.direction_column, np.zeros(len(prep.clean), bool))
    by_hand = static_misalignment(te.all.bins.samples, farm, n_boot=20, seed=0)
    got = val.misalignment[val.misalignment.period == "test"].drop(columns="period")
    pd.testing.assert_frame_equal(got.reset_index(drop=True), by_hand.reset_index(drop=True))
    # the site the sun is placed at: the layout's mean latitude and longitude
    assert val.config["site_latitude_deg"] == pytest.approx(48.46)
    assert val.config["site_longitude_deg"] == pytest.approx(5.59)
    # the files write_validation promises, its metadata naming the choice and the timings
    study.write_validation(val, tmp_path / "v")
    assert sorted(p.name for p in (tmp_path / "v").iterdir()) == sorted([
        "summary.md", "validation.csv", "scores.csv", "cross_validation.csv",
        "misalignment.csv", "predicted_vs_observed.png", "pit.png", "metadata.json"])
    meta = json.loads((tmp_path / "v" / "metadata.json").read_text())
    assert meta["config"]["chosen"] == val.chosen
    assert meta["config"]["timings"] == pytest.approx(val.timings)
    assert meta["seeds"] == {"enkf_and_bootstrap": 0}
    assert len(pd.read_csv(tmp_path / "v" / "validation.csv")) == len(val.cells)
    # without latitude and longitude the sun is placed at 0, 0 and day/night is refused
    kw = dict(train=("2014-01-01", "2014-03-01"), test=("2014-03-01", "2014-04-01"),
              folds=2, speeds_ms=(7.5,), eval_speeds_ms=(7.5,), model=MODEL, northing=False,
              n_boot=5)
    bare = study.validate(scada, plain, methods=["persistence"], **kw)
    assert bare.config["site_latitude_deg"] == 0.0 and bare.config["site_longitude_deg"] == 0.0
    with pytest.raises(ValueError) as err:
        study.validate(scada, plain, methods=["day/night"], **kw)
    assert str(err.value) == ("method 'day/night' needs latitude and longitude columns in "
                              "the layout")


@pytest.mark.slow
def test_the_default_methods_say_why_one_is_not_run(world, monkeypatch):
    """methods=None: every method the data and the installation support (the list cut to
    four here), the others named in ``not_run`` with the reason; FLORIS's baselines are in
    by default."""
    import inspect
    import sys

    scada, plain = world[0], world[3]
    assert inspect.signature(study.validate).parameters["floris"].default is True
    monkeypatch.setattr(study, "METHODS", ["persistence", "shrunk k=30", "day/night",
                                           "floris TI=6 %"])
    kw = dict(train=("2014-01-01", "2014-03-01"), test=("2014-03-01", "2014-04-01"),
              folds=2, speeds_ms=(7.5,), eval_speeds_ms=(7.5,), model=MODEL, northing=False,
              n_boot=5)
    val = study.validate(scada, plain, floris=False, **kw)
    assert val.config["not_run"] == {
        "day/night": "the layout has no latitude/longitude columns",
        "floris TI=6 %": "not asked for (--no-floris)"}
    assert val.config["methods"][:2] == ["persistence", "shrunk k=30"]
    pytest.importorskip("floris")
    monkeypatch.setattr(study, "METHODS", ["persistence", "floris TI=6 %"])
    val = study.validate(scada, plain, **kw)                 # FLORIS's baselines by default
    assert "floris TI=6 %" not in val.config["not_run"]
    assert "floris TI=6 %" in val.config["methods"]
    monkeypatch.setattr(study, "METHODS", ["persistence", "shrunk k=30", "day/night",
                                           "floris TI=6 %"])
    monkeypatch.setitem(sys.modules, "floris", None)        # as if it were not installed
    val = study.validate(scada, plain, **kw)
    assert val.config["not_run"]["floris TI=6 %"] == "FLORIS is not installed (the floris extra)"


def test_day_and_night_split_every_period_by_the_sun(world):
    """The day and night tables of a period hold the samples with the sun above and below
    the horizon (solar elevation from the site's latitude and longitude): their counts add
    up to the whole period's in every bin."""
    from casadi_wake.data.binning import BinSpec
    from casadi_wake.data.prepare import prepare_scada
    from casadi_wake.data.scada import read_layout
    from casadi_wake.data.stability import solar_elevation_deg

    scada, layout = world[0], world[1]
    table, farm = read_layout(layout)
    prep = prepare_scada(scada, farm, table, time_range=("2014-01-01", "2014-02-01"),
                         northing=False, what="test")
    clean = prep.clean
    day = solar_elevation_deg(clean.time, 48.46, 5.59) > 0.0
    assert 0.3 < day.mean() < 0.7
    data = study._period_data(clean, farm, BinSpec(speed_centres_ms=(7.5,)),
                              prep.direction_column, day)
    n_all = pd.Series(data.all.n, index=data.all.keys)
    n_day = pd.Series(data.day.n, index=data.day.keys).reindex(n_all.index, fill_value=0)
    n_night = pd.Series(data.night.n, index=data.night.keys).reindex(n_all.index,
                                                                    fill_value=0)
    assert (n_day + n_night <= n_all).all()          # (bins under min_samples are dropped)
    assert (n_day + n_night).sum() > 0.95 * n_all.sum()
    assert n_day.sum() != n_night.sum()
    # the night table is the complement, not the day table again: January at 48 deg N has
    # about 8.5 h of day, and the tables split the binned samples about so
    share = n_day.sum() / (n_day + n_night).sum()
    assert share == pytest.approx(day.mean(), abs=0.08) and day.mean() < 0.4


def _check_the_pooled_scores_are_the_cells_scores(val):
    allp = val.scores[val.scores.up == "all"].set_index("method")
    assert list(allp.index) == val.config["methods"]
    for name, c in val.cells.groupby("method"):
        e, n, sd = c.error.to_numpy(), c.n.to_numpy(float), c.predictive_sd.to_numpy()
        row = allp.loc[name]
        assert row.n_cells == len(c) and row.n_samples == n.sum()
        assert row.rmse_weighted == pytest.approx(np.sqrt(np.sum(n * e ** 2) / n.sum()), 1e-12)
        assert row.rmse == pytest.approx(np.sqrt(np.mean(e ** 2)), 1e-12)
        assert row.bias == pytest.approx(np.mean(e), abs=1e-15)
        for q, z in Z.items():
            assert row[f"coverage_{q}"] == pytest.approx(
                np.sum(n * (np.abs(e) <= z * sd)) / n.sum(), 1e-12)
        assert row.crps == pytest.approx(np.sum(n * crps_by_hand(e, sd)) / n.sum(), 1e-10)
        np.testing.assert_allclose(c.pit, phi(-e / sd), rtol=1e-10)
        np.testing.assert_allclose(c.error, c.predicted - c.observed, rtol=0, atol=1e-15)
        # the predictive sd holds at least the test bin's noise and the discrepancy
        assert (sd ** 2 >= c.observed_se ** 2 + row.discrepancy_sd ** 2 - 1e-15).all()


def _check_the_per_pair_scores_are_their_cells(val):
    pairs = val.scores[val.scores.up != "all"]
    assert len(pairs) and set(pairs.up) <= set(ROW.names)
    for r in pairs.itertuples():
        c = val.cells[(val.cells.method == r.method) & (val.cells.turbine == r.down)
                      & val.cells.upstream.str.split(";").apply(lambda u, up=r.up: up in u)]
        assert r.n_cells == len(c)
        if len(c):
            e, n = c.error.to_numpy(), c.n.to_numpy(float)
            assert r.rmse_weighted == pytest.approx(np.sqrt(np.sum(n * e ** 2) / n.sum()),
                                                    1e-12)


def _check_the_noise_floor_is_the_test_means_own_error(val):
    c = val.cells[val.cells.method == "persistence"]
    se, n = c.observed_se.to_numpy(), c.n.to_numpy(float)
    assert val.noise_floor["weighted"] == pytest.approx(np.sqrt(np.sum(n * se ** 2) / n.sum()),
                                                        1e-10)
    assert val.noise_floor["unweighted"] == pytest.approx(np.sqrt(np.mean(se ** 2)), 1e-10)


def _check_the_choice_is_the_lowest_cross_validated_crps(val):
    cv = val.cv.set_index("method")
    base = "shrunk k=30"                          # the only calibration candidate here
    variant = base + study.MISALIGNMENT
    assert val.chosen == (variant if cv.loc[variant, "crps"] < cv.loc[base, "crps"] else base)
    assert val.realisation == "shrunk EnKF k=30" + val.chosen[len(base):]
    assert val.config["methods"] == [*METHODS, variant, val.realisation]
    # the months differ, so the folds see more spread than their sampling noise
    assert cv.loc[base, "discrepancy_sd"] > 0
    allp = val.scores[val.scores.up == "all"].set_index("method")
    assert allp.loc[val.realisation, "discrepancy_sd"] == allp.loc[val.chosen, "discrepancy_sd"]
    assert allp.loc["no wake", "rmse_weighted"] == allp.rmse_weighted.max()
    # fold columns: one per fold, the pooled RMSE between them
    folds = cv[["fold_1", "fold_2"]]
    assert ((cv.rmse_weighted >= folds.min(axis=1) - 1e-12)
            & (cv.rmse_weighted <= folds.max(axis=1) + 1e-12)).all()


def _check_the_misaligned_turbine_is_found_in_both_periods(val):
    # (its size is the misalignment estimator's, tested with it; here: found, both periods)
    mis = val.misalignment.set_index(["period", "turbine"])
    assert set(val.misalignment.period) == {"train", "test"}
    for period in ("train", "test"):
        assert bool(mis.loc[(period, "M"), "significant"])
        assert mis.loc[(period, "M"), "static_misalignment_deg"] > 4.0


def _check_the_run_records_what_determined_it(val):
    c = val.config
    assert c["train"] == ["2014-01-01", "2014-03-01"] and c["folds"] == 2
    assert c["eval_speeds_ms"] == [7.5] and c["window_deg"] == 15.0 and c["seed"] == 0
    assert c["n_boot"] == 20 and c["northing"] is False and c["not_run"] == {}
    assert c["n_untrained_test_cells"] >= 0
    t = val.timings
    assert set(t) == {"prepare_s", "cross_validation_s", "test_s", "total_s"}
    assert t["total_s"] >= t["prepare_s"] + t["cross_validation_s"] + t["test_s"] - 1e-6
    assert (val.scores.fit_time_s > 0).all()


def test_the_summary_states_the_verdicts_with_their_numbers(world):
    from casadi_wake.skill.report import summary_markdown

    val = world[2]
    text = summary_markdown(val)
    allp = val.scores[val.scores.up == "all"].set_index("method")
    me, pe = allp.loc[val.chosen], allp.loc["persistence"]
    word = "below" if me.crps < pe.crps else "**not below**"
    assert (f"- CRPS: {val.chosen} {me.crps:.4f} vs persistence {pe.crps:.4f} -> {word} "
            f"persistence's") in text
    for col, label in (("rmse_weighted", "weighted"), ("rmse", "unweighted")):
        verb = "beats" if me[col] < pe[col] else "does NOT beat"
        assert (f"- {label} RMSE: {val.chosen} {me[col]:.4f} vs persistence {pe[col]:.4f} -> "
                f"{verb} persistence ({100 * (me[col] / pe[col] - 1):+.1f} %)") in text
    n = int(me.n_cells)
    assert (f"80 % interval {100 * me.coverage_80:.0f} %, 90 % interval "
            f"{100 * me.coverage_90:.0f} % (nominal 50 / 80 / 90; the test period's {n} "
            f"cells give a binomial error of about ±{100 * math.sqrt(0.85 * 0.15 / n):.0f} "
            f"points at 85 %)") in text
    cv = val.cv.set_index("method").loc[val.chosen]
    w_cv, w_te = cv.n_samples, me.n_samples
    for q in (80, 90):
        pooled = (cv[f"coverage_{q}"] * w_cv + me[f"coverage_{q}"] * w_te) / (w_cv + w_te)
        assert f"{q} % interval {100 * pooled:.0f} %" in text.split("- pooled over")[1]
    assert f"## Chosen by 2-fold cross-validated CRPS over training months: **{val.chosen}**" \
        in text
    assert (f"weighted RMSE {allp.loc[val.realisation, 'rmse_weighted']:.4f}, unweighted "
            f"{allp.loc[val.realisation, 'rmse']:.4f}.") in text
    assert f"**{val.noise_floor['weighted']:.4f}** (unweighted: " \
           f"{val.noise_floor['unweighted']:.4f})" in text
    assert (f"within 15 deg of its bearing, 7.5 +- 1 m/s bins present in both periods "
            f"({int(pe.n_cells)} cells, {int(pe.n_samples)} test samples; "
            f"{val.config['n_untrained_test_cells']} test cells without a training bin are "
            f"left out)") in text
    mis = val.misalignment.set_index(["turbine", "period"])
    m_tr, m_te = mis.loc[("M", "train")], mis.loc[("M", "test")]
    assert (f"| M | {m_tr.static_misalignment_deg:+.2f} [{m_tr.ci_low_deg:+.2f}, "
            f"{m_tr.ci_high_deg:+.2f}] | {m_te.static_misalignment_deg:+.2f} "
            f"[{m_te.ci_low_deg:+.2f}, {m_te.ci_high_deg:+.2f}] |") in text
    # the methods' table is sorted by the cross-validated CRPS, the uncross-validated last
    body = text.split("## All methods (sorted by the cross-validated score)")[1]
    order = [m for m in val.cv.sort_values("crps").method] + [val.realisation]
    at = [body.index(f"| {m} |") for m in order]
    assert at == sorted(at)


def test_the_figures_are_written(world, tmp_path):
    from casadi_wake.skill.report import plot_pit, plot_predicted_vs_observed

    val = world[2]
    for f in (plot_pit, plot_predicted_vs_observed):
        p = f(val, tmp_path / f"{f.__name__}.png")
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


def test_validate_refuses_bad_periods_and_folds_with_their_values(world):
    scada, layout = world[0], world[1]
    kw = dict(methods=["persistence"], northing=False, speeds_ms=(7.5,), folds=2)
    cases = [
        (dict(train=("2014-03-01", "2014-01-01")),
         "train period must be (start, end) with start < end, got ('2014-03-01', "
         "'2014-01-01')"),
        (dict(train=("2014-01-01", "2014-03-01"), test=("2014-02-01", "2014-04-01")),
         "the test period ('2014-02-01', '2014-04-01') must start after the training period "
         "('2014-01-01', '2014-03-01') ends"),
        (dict(train=("2014-01-01", "2014-03-01"), test=("2014-03-01", "2014-04-01"),
              folds=3), "folds must be between 2 and the 2 training months, got 3"),
        (dict(train=("2014-01-01", "2014-03-01"), test=("2014-03-01", "2014-04-01"),
              folds=1), "folds must be between 2 and the 2 training months, got 1"),
    ]
    for args, message in cases:
        with pytest.raises(ValueError) as err:
            study.validate(scada, layout, **{**kw, **args})
        assert str(err.value) == message


# ------------------------------------------------------------------ helpers on small arrays
def test_stats_by_hand():
    e, w = np.array([0.1, -0.2, 0.3]), np.array([1.0, 2.0, 3.0])
    s = study._stats(e, w)
    assert s == dict(n_cells=3, n_samples=6,
                     rmse_weighted=pytest.approx(math.sqrt((0.01 + 0.08 + 0.27) / 6)),
                     rmse=pytest.approx(math.sqrt(0.14 / 3)), bias=pytest.approx(0.2 / 3))
    empty = study._stats(np.array([]), np.array([]))
    assert empty["n_cells"] == 0 and empty["n_samples"] == 0
    assert all(math.isnan(empty[k]) for k in ("rmse_weighted", "rmse", "bias"))


def _table(obs, std, n):
    return SimpleNamespace(obs=np.asarray(obs, float), std=np.asarray(std, float),
                           n=np.asarray(n, float))


def test_errors_variances_and_the_scored_mask_by_hand():
    t = _table([[0.9, np.nan], [0.8, 0.7]], [[0.1, 0.2], [0.3, 0.4]], [4, 9])
    pred = np.array([[1.0, 1.0], [0.5, np.inf]])
    np.testing.assert_allclose(study._se2(t), [[0.01 / 4, 0.04 / 4], [0.09 / 9, 0.16 / 9]])
    assert study._se2(_table([[0.5]], [[0.2]], [0]))[0, 0] == pytest.approx(0.04)   # n 0 -> 1
    mask = np.array([[True, True], [True, False]])
    ok = study._scored_mask({"a": pred}, t, mask)
    assert ok.tolist() == [[True, False], [True, False]]
    e, se2, v, w = study._parts(pred, np.array([[0.5, 0.5], [2.0, 2.0]]), t, ok)
    np.testing.assert_allclose(e, [0.1, -0.3], atol=1e-15)
    np.testing.assert_allclose(se2, [0.0025, 0.01])
    np.testing.assert_allclose(v, [0.5, 2.0])
    np.testing.assert_allclose(w, [4, 9])
    sig2 = 0.25
    sc = study._pscore(pred, np.array([[0.5, 0.5], [2.0, 2.0]]), sig2, t, ok)
    sd = np.sqrt(se2 + v + sig2)
    assert sc["crps"] == pytest.approx(np.sum(w * crps_by_hand(e, sd)) / w.sum(), 1e-12)
    assert sc["rmse_weighted"] == pytest.approx(math.sqrt((4 * 0.01 + 9 * 0.09) / 13))


def test_month_blocks_split_whole_months():
    times = pd.Series(pd.date_range("2014-01-01", "2014-04-30 23:50", freq="10min"))
    blocks = study._month_blocks(times, 2)
    months = times.dt.month.to_numpy()
    assert [sorted(set(months[b])) for b in blocks] == [[1, 2], [3, 4]]
    assert sum(b.sum() for b in blocks) == len(times)
    three = study._month_blocks(times.dt.tz_localize("UTC"), 3)
    assert [sorted(set(months[b])) for b in three] == [[1, 2], [3], [4]]
    for folds in (1, 5):
        with pytest.raises(ValueError) as err:
            study._month_blocks(times, folds)
        assert str(err.value) == f"folds must be between 2 and the 4 training months, got {folds}"


def test_offsets_apply_only_significant_misalignments_in_the_farm_order():
    mis = pd.DataFrame(dict(turbine=["S", "N", "M"], static_misalignment_deg=[3.0, -2.0, 5.0],
                            significant=[True, False, np.nan]))
    np.testing.assert_array_equal(study._offsets(mis, ("N", "M", "S")), [0.0, 0.0, 3.0])
    mis.loc[1, "significant"] = True
    np.testing.assert_array_equal(study._offsets(mis, ("N", "M", "S")), [-2.0, 0.0, 3.0])


def test_shift_moves_every_table_and_keeps_a_missing_one():
    class T:
        def __init__(self, name):
            self.name = name

        def with_yaw_offset(self, off):
            return (self.name, tuple(off))

    shifted = study._shift(study.PeriodData(T("all"), None, T("night")), [1.0, 2.0])
    assert (shifted.all, shifted.day, shifted.night) == (("all", (1.0, 2.0)), None,
                                                          ("night", (1.0, 2.0)))


def _folds(errors):
    """cv_preds / cv_vars of one method whose fold k has predictions ``errors[k]`` against
    observations 0 (sampling sd 0.01 with n 1, own variance 1e-4)."""
    preds, vars_ = [], []
    for e in errors:
        e = np.asarray(e, float)[:, None]
        t = _table(np.zeros_like(e), np.full_like(e, 0.01), np.ones(len(e)))
        preds.append((e, t, np.ones_like(e, bool)))
        vars_.append(np.full_like(e, 1e-4))
    return {"m": preds}, {"m": vars_}


def _min_crps_var(e, base_var):
    """The minimum-CRPS discrepancy variance by brute force on a fine grid."""
    grid = np.linspace(0.0, 0.5, 50001)
    mean = [np.mean(crps_by_hand(e, np.sqrt(base_var + g * g))) for g in grid[::50]]
    g0 = grid[::50][int(np.argmin(mean))]
    fine = np.linspace(max(0.0, g0 - 0.001), g0 + 0.001, 2001)
    g = fine[int(np.argmin([np.mean(crps_by_hand(e, np.sqrt(base_var + x * x)))
                            for x in fine]))]
    return g * g


def test_the_discrepancy_leaves_its_own_fold_out():
    rng = np.random.default_rng(3)
    errors = [rng.normal(0, 0.05, 40), rng.normal(0, 0.2, 40), rng.normal(0, 0.05, 40)]
    cp, cvv = _folds(errors)
    base = 1e-4 + 1e-4
    full = study._discrepancy(cp, cvv, "m")
    assert full == pytest.approx(_min_crps_var(np.concatenate(errors), base), rel=2e-3)
    out1 = study._discrepancy(cp, cvv, "m", leave_out=1)
    assert out1 == pytest.approx(_min_crps_var(np.concatenate([errors[0], errors[2]]), base),
                                 rel=2e-3)
    assert out1 < 0.5 * full                      # the wide fold left out
    # fold 1's own errors do not enter the discrepancy it is scored with
    errors2 = [errors[0], 3.0 * errors[1], errors[2]]
    cp2, cvv2 = _folds(errors2)
    assert study._discrepancy(cp2, cvv2, "m", leave_out=1) == out1
    assert study._discrepancy(cp, cvv, "other") == 0.0
    assert study._discrepancy(*_folds([np.zeros(5)]), "m", leave_out=0) == 0.0
    assert study._discrepancy(*_folds([np.zeros(5)]), "m") == 0.0       # no excess spread


def test_the_pooled_cross_validation_scores_each_fold_with_the_others_discrepancy():
    rng = np.random.default_rng(4)
    errors = [rng.normal(0, 0.05, 30), rng.normal(0, 0.15, 30)]
    cp, cvv = _folds(errors)
    row = study._pooled_cv(cp, cvv).loc["m"]
    e = np.concatenate(errors)
    assert row.rmse_weighted == pytest.approx(math.sqrt(np.mean(e ** 2)))
    assert row.n_cells == 60 and row.n_samples == 60
    base = 2e-4
    sd = np.concatenate([np.full(30, math.sqrt(base + study._discrepancy(cp, cvv, "m", k)))
                         for k in (0, 1)])
    assert row.crps == pytest.approx(np.mean(crps_by_hand(e, sd)), rel=1e-10)
    for q, z in Z.items():
        assert row[f"coverage_{q}"] == pytest.approx(np.mean(np.abs(e) <= z * sd))
    assert row.discrepancy_sd == pytest.approx(math.sqrt(_min_crps_var(e, base)), rel=1e-3)
    # without variances: the RMSE scores only
    assert "crps" not in study._pooled_cv(cp).columns


def test_cells_carry_their_bin_and_predictive_distribution():
    keys = pd.MultiIndex.from_tuples([(7.0, 0.0), (7.0, 5.0)])
    te = SimpleNamespace(keys=keys, names=("N", "M"), n=np.array([4.0, 9.0]),
                         obs=np.array([[1.0, 0.8], [1.0, 0.7]]),
                         std=np.array([[0.0, 0.2], [0.0, 0.3]]),
                         direction_deg=np.array([0.5, 4.5]))
    ok = np.array([[False, True], [False, True]])
    pairs = pd.DataFrame(dict(up=["N"], mask=[ok]))
    preds = {"a": np.array([[1.0, 0.9], [1.0, 0.6]])}
    cells = study._cells(preds, te, ok, pairs, {"a": np.array([[0.0, 0.01], [0.0, 0.04]])},
                         {"a": 0.0009})
    assert cells.turbine.tolist() == ["M", "M"] and cells.upstream.tolist() == ["N", "N"]
    assert cells.wind_direction_deg.tolist() == [0.0, 5.0]
    assert cells.direction_mean_deg.tolist() == [0.5, 4.5] and cells.n.tolist() == [4, 9]
    np.testing.assert_allclose(cells.observed_se, [0.2 / 2, 0.3 / 3])
    np.testing.assert_allclose(cells.error, [0.1, -0.1], atol=1e-15)
    sd = np.sqrt(np.array([0.01, 0.01]) + np.array([0.01, 0.04]) + 0.0009)
    np.testing.assert_allclose(cells.predictive_sd, sd)
    np.testing.assert_allclose(cells.pit, phi(-np.array([0.1, -0.1]) / sd))
    bare = study._cells(preds, te, ok, pairs)          # no variances: the bins' noise only
    np.testing.assert_allclose(bare.predictive_sd, [0.1, 0.1])


def _variant(val, **changes):
    """A copy of a validation with some of its tables or config changed."""
    import dataclasses

    return dataclasses.replace(val, **changes)


def test_the_summary_reads_as_written(world):
    """The summary's sections, paragraphs and tables, each line written out here (the text a
    user reads), with the verdict words following the numbers both ways."""
    from casadi_wake.skill.report import summary_markdown

    val = world[2]
    text = summary_markdown(val)
    c = val.config
    assert text.startswith("# Out-of-sample validation of the calibration\n\n"
                           f"Training {c['train'][0]} .. {c['train'][1]}, test "
                           f"{c['test'][0]} .. {c['test'][1]} (UTC). Scored: ")
    for para in [
        "Predictive distributions (`coverage_*`, `crps`, `pit.png`): every method's "
        "prediction with its own variance (persistence: the training bin's standard error), a "
        "model-discrepancy term fitted on the training period's cross-validated errors by "
        "minimum CRPS (`discrepancy_sd`) and the test bin's own sampling noise; coverage and "
        "CRPS are weighted by the test samples like the RMSE.\n\n## Chosen by",
        "The choice uses only the training period: each method is fitted on the other blocks "
        "of months and scored on the held-out block (`cv_rmse_weighted`). Whether to apply the "
        "static yaw misalignment is decided the same way (variant `... + static "
        "misalignment`: every vane mean shifted by the training estimate of turbines whose "
        "interval excludes 0).\n\n## All methods (sorted by the cross-validated score)\n\n"
        "| method | kind | n_cells |",
        "\n\n## Fitted on the whole training period\n\n- **",
        "\n\n## Static yaw misalignment per turbine (deg, 95 % day-block bootstrap interval)"
        "\n\n| turbine | training period | test period |\n|---|---|---|\n| M |",
        "Figures: `predicted_vs_observed.png` (test bins at the first scored speed, per pair), "
        "`pit.png` (PIT histograms of the test cells). Per-cell predictions of every method: "
        "`validation.csv`; cross-validation per fold: `cross_validation.csv`.\n"]:
        assert para in text, para[:60]
    assert f"**{val.chosen}**\n\n- CRPS: " in text
    # the methods' kinds; the tables' realisation is named as such
    for m, kind in [("persistence", "baseline"), ("shrunk k=30", "calibration"),
                    (val.realisation, "tables' realisation")]:
        assert f"| {m} | {kind} |" in text, m
    # the EnKF beside the MCMC: the realisation is an EnKF calibration
    enkf = text.split("## EnKF and MCMC side by side")[1].split("## Per pair")[0]
    allp = val.scores[val.scores.up == "all"].set_index("method")
    r = allp.loc[val.realisation]
    assert (f"| {val.realisation} | {r.coverage_50:.4f} | {r.coverage_80:.4f} | "
            f"{r.coverage_90:.4f} | {r.crps:.4f} | {r.fit_time_s:.4f} |") in enkf
    # the per-pair table: weighted RMSE with four decimals
    pairs = text.split("## Per pair (weighted RMSE on the test period)\n\n")[1]
    s = val.scores[(val.scores.up != "all") & (val.scores.method == "persistence")].iloc[0]
    assert f"| {s.up} | {s.down} | {s.spacing_d:.4f} | {int(s.n_cells)} |" in pairs
    assert f"{s.rmse_weighted:.4f} |" in pairs.split("\n\n")[0]
    assert "Not run:" not in text
    assert " |\n\n## EnKF and MCMC side by side" in text      # a blank line after the table
    # the verdicts follow the numbers: persistence made worse, the chosen method beats it
    worse = val.scores.copy()
    sel = worse.method == "persistence"
    worse.loc[sel, ["rmse_weighted", "rmse", "crps"]] *= 10.0
    t2 = summary_markdown(_variant(val, scores=worse,
                                   config={**c, "not_run": {"floris TI=6 %": "not asked for "
                                                                            "(--no-floris)"}}))
    assert "-> beats persistence (" in t2 and "does NOT beat" not in t2
    assert f"vs persistence {10 * allp.loc['persistence', 'crps']:.4f} -> below persistence's" \
        in t2
    assert "Not run: floris TI=6 % (not asked for (--no-floris)).\n\n" in t2


def _figure(monkeypatch, plot, val, tmp_path):
    """The matplotlib figure a plot function saves (its savefig intercepted)."""
    import matplotlib.figure

    got = {}
    real = matplotlib.figure.Figure.savefig

    def keep(fig, path, **kw):
        got["fig"] = fig
        real(fig, path, **kw)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    plot(val, tmp_path / "f.png")
    return got["fig"]


def test_the_figures_show_the_cells(world, tmp_path, monkeypatch):
    """The PIT histogram's bars are the sample-weighted PIT densities of 10 equal bins,
    computed here; the predicted-vs-observed panels plot each pair's test bins at their
    direction (unwrapped about the pair's bearing) and each method's predictions there."""
    from casadi_wake.skill.report import plot_pit, plot_predicted_vs_observed

    val = world[2]
    fig = _figure(monkeypatch, plot_pit, val, tmp_path)
    names = [val.chosen, "persistence"]
    assert [ax.get_title() for ax in fig.axes] == names
    for ax, name in zip(fig.axes, names):
        c = val.cells[val.cells.method == name]
        dens, _ = np.histogram(c.pit, bins=np.linspace(0.0, 1.0, 11), weights=c.n)
        dens = dens / c.n.sum() * 10.0
        np.testing.assert_allclose([p.get_height() for p in ax.patches], dens, rtol=1e-12)
        assert [p.get_width() for p in ax.patches] == pytest.approx([0.1] * 10)
    # this world's pairs lie north-south (bearings 0 and 180 deg, where unwrapping about the
    # bearing or its opposite is the same): the figure is drawn for them and again as if
    # every pair's bearing were 90 deg further round
    turned = val.scores.copy()
    turned.loc[turned.up != "all", "bearing_deg"] += 90.0
    for v in (val, _variant(val, scores=turned)):
        _check_panels(_figure(monkeypatch, plot_predicted_vs_observed, v, tmp_path), v)


def _check_panels(fig, val):
    shown = [a for a in fig.axes if a.get_visible()]
    pairs = val.scores[(val.scores.up != "all")].drop_duplicates(["up", "down"])
    pairs = pairs[pairs.n_cells > 0]
    assert len(shown) == len(pairs)
    cells = val.cells[val.cells.wind_speed_ms == val.config["eval_speeds_ms"][0]]
    for ax, pr in zip(shown, pairs.itertuples()):
        sel = cells[(cells.turbine == pr.down)
                    & cells.upstream.map(lambda u, up=pr.up: up in u.split(";"))]
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        for name in (val.chosen, "persistence"):
            s = sel[sel.method == name]
            x = pr.bearing_deg + (s.wind_direction_deg - pr.bearing_deg + 180.0) % 360.0 - 180.0
            o = np.argsort(x.to_numpy())
            np.testing.assert_allclose(lines[name].get_xdata(), x.to_numpy()[o])
            np.testing.assert_allclose(lines[name].get_ydata(), s.predicted.to_numpy()[o])
        obs = sel[sel.method == "persistence"]
        x = pr.bearing_deg + (obs.wind_direction_deg - pr.bearing_deg + 180.0) % 360.0 - 180.0
        o = np.argsort(x.to_numpy())
        bars = ax.containers[0].lines[0]                 # the test bins' error bars
        np.testing.assert_allclose(bars.get_xdata(), x.to_numpy()[o])
        np.testing.assert_allclose(bars.get_ydata(), obs.observed.to_numpy()[o])
        assert ax.get_title() == f"{pr.up} → {pr.down}, {pr.spacing_d:.1f} D"
