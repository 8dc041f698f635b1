"""Out-of-sample validation (``casadi-wake validate``), bin shrinkage, the stability proxy and
the static-misalignment correction line."""

import numpy as np
import pandas as pd
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.data.stability import solar_elevation_deg
from casadi_wake.data.synthetic import synthetic_scada
from casadi_wake.estimation.pooling import (fit_pooled, reference_ratios, shrink_power_table,
                                            shrink_weights)
from casadi_wake.tables.correction import correction_table

D = 82.0
ROW = WindFarm([0.0, 0.0, 0.0], [0.0, 5 * D, 10 * D], D, ("N", "M", "S"))   # north-south line
MODEL = LiftingLineModel(power_exponent=2.0, negative_kw="allow")


@pytest.fixture(scope="module")
def stationary_world(tmp_path_factory):
    """A year-like record from the model itself (kw 0.06, sigma0 0.25), winds around north
    and south so the row's wakes are seen, power noise 3 %."""
    from casadi_wake.tables.case_study import write_layout

    tmp = tmp_path_factory.mktemp("skill")
    rng_dirs = []
    frames = []
    for k, (mean, start) in enumerate(((0.0, "2014-01-01"), (180.0, "2014-01-01 00:05"))):
        scada, _ = synthetic_scada(MODEL, ROW, n_samples=26000, seed=10 + k, start=start,
                                   kw=0.06, sigma0=0.25, direction_mean_deg=mean,
                                   direction_wander_deg=12.0, yaw_error_mean_deg=0.0,
                                   yaw_error_sd_deg=3.0, power_noise_sd=0.03)
        frames.append(scada)
        rng_dirs.append(mean)
    scada = pd.concat(frames, ignore_index=True)
    layout = write_layout(ROW, tmp / "turbines.csv")
    return scada, layout


def test_solar_elevation_noon_and_midnight():
    t = pd.to_datetime(["2014-06-21 11:38", "2014-06-21 23:38", "2014-12-21 11:38"], utc=True)
    el = solar_elevation_deg(t, 48.45, 5.59)
    assert abs(el[0] - (90 - 48.45 + 23.44)) < 1.0        # summer solstice noon
    assert el[1] < -10.0                                    # midnight
    assert abs(el[2] - (90 - 48.45 - 23.44)) < 1.0        # winter solstice noon
    with pytest.raises(ValueError, match="latitude"):
        solar_elevation_deg(t, 95.0, 5.59)


def test_shrink_weights_and_limits():
    assert np.allclose(shrink_weights([10, 30], 30.0), [0.25, 0.5])
    assert np.allclose(shrink_weights([10, 30], 0.0), 1.0)
    with pytest.raises(ValueError, match="shrinkage_samples"):
        shrink_weights([10], -1.0)


def _bins(scada, layout):
    from casadi_wake.data.binning import BinSpec, bin_scada
    from casadi_wake.data.prepare import prepare_scada
    from casadi_wake.data.scada import read_layout

    table, farm = read_layout(layout)
    prep = prepare_scada(scada, farm, table, northing=False,
                         time_range=("2014-01-01", "2014-05-01"))
    return bin_scada(prep.clean, farm, BinSpec(speed_centres_ms=(7.0,)),
                     direction_column=prep.direction_column, fit_weibull=False), farm


def test_shrunk_targets_by_hand(stationary_world):
    scada, layout = stationary_world
    binned, farm = _bins(scada, layout)
    k = 30.0
    power, pooled = shrink_power_table(MODEL, farm, binned.power, binned.conditions, k)
    assert np.allclose(power.power_ratio_observed, binned.power.power_ratio_mean)
    # one bin by hand: T = M + n / (n + k) (O - M)
    c = binned.conditions.sort_values("n").iloc[-1]
    rows = power[(power.wind_speed_ms == c.wind_speed_ms)
                 & (power.wind_direction_deg == c.wind_direction_deg)].set_index("turbine")
    names = list(farm.names)
    m = reference_ratios(MODEL, farm, [c.direction_mean_deg], [c.speed_mean_ms],
                         rows.loc[names, "yaw_mean_deg"].to_numpy()[None, :],
                         [names.index(c.reference)], np.array(pooled["kw"]),
                         np.array(pooled["sigma0"]), [c.direction_std_deg])[0]
    o = rows.loc[names, "power_ratio_observed"].to_numpy()
    w = c.n / (c.n + k)
    assert np.allclose(rows.loc[names, "power_ratio_mean"].to_numpy(), m + w * (o - m),
                       atol=1e-9)
    # k = 0 keeps the bin means
    p0, _ = shrink_power_table(MODEL, farm, binned.power, binned.conditions, 0.0)
    assert np.allclose(p0.power_ratio_mean, p0.power_ratio_observed)


def test_pooled_fit_recovers_the_wake_it_was_generated_with(stationary_world):
    """Averaged over each bin's direction spread, the pooled fit recovers the true parameters
    (each end turbine's wake is seen at 5 and 10 D, so kw and sigma0 separate) and the true
    bin ratios better than the same parameters at the bin's mean direction alone (which would
    put bins that straddle a wake's edge on one side of the footprint)."""
    scada, layout = stationary_world
    binned, farm = _bins(scada, layout)
    c = binned.conditions.sort_values(["wind_speed_ms", "wind_direction_deg"])
    names = list(farm.names)
    piv = binned.power.pivot_table(index=["wind_speed_ms", "wind_direction_deg"],
                                   columns="turbine", values=["power_ratio_mean", "yaw_mean_deg"])
    piv = piv.reindex(pd.MultiIndex.from_frame(c[["wind_speed_ms", "wind_direction_deg"]]))
    ref = np.array([names.index(r) for r in c.reference])
    args = (c.direction_mean_deg.to_numpy(), c.speed_mean_ms.to_numpy(),
            piv["yaw_mean_deg"][names].to_numpy(), ref)
    sd = c.direction_std_deg.to_numpy()
    obs = piv["power_ratio_mean"][names].to_numpy()
    kw, sg = fit_pooled(MODEL, farm, *args, obs, c.n.to_numpy(), direction_sd_deg_b=sd)
    for j in (0, 2):
        assert abs(kw[j] - 0.06) < 0.01 and abs(sg[j] - 0.25) < 0.02, (kw, sg)
    fitted = reference_ratios(MODEL, farm, *args, kw, sg, sd)
    truth = reference_ratios(MODEL, farm, *args, 0.06, 0.25, sd)
    assert np.max(np.abs(fitted - truth)) < 0.015
    ok = np.isfinite(obs)
    assert np.sqrt(np.mean((fitted - obs)[ok] ** 2)) < 0.01
    at_mean = reference_ratios(MODEL, farm, *args, kw, sg)
    w = np.broadcast_to(c.n.to_numpy()[:, None], obs.shape)[ok]
    at_mean = reference_ratios(MODEL, farm, *args, kw, sg)
    assert np.sum(w * (fitted - obs)[ok] ** 2) < 0.8 * np.sum(w * (at_mean - obs)[ok] ** 2)


def test_validate_in_a_stationary_world_beats_persistence(stationary_world):
    """Where the model is true and the world does not change, the pooled and shrunk
    calibrations beat persistence out of sample (persistence carries the training bins'
    sampling noise), 'no wake' is worst, persistence is the training bin means, and the
    choice is made on the training folds."""
    from casadi_wake.skill import validate

    scada, layout = stationary_world
    methods = ["persistence", "no wake", "per-turbine", "shrunk k=30", "shrunk k=300"]
    val = validate(scada, layout, train=("2014-01-01", "2014-05-01"),
                   test=("2014-05-01", "2014-07-01"), methods=methods, folds=2,
                   speeds_ms=(7.0,), eval_speeds_ms=(7.0,), model=MODEL, northing=False,
                   n_boot=30)
    sc = val.scores[val.scores.up == "all"].set_index("method")
    assert sc.n_cells.nunique() == 1 and sc.n_cells.iloc[0] >= 10
    for m in ("per-turbine", "shrunk k=300"):
        assert sc.loc[m, "rmse_weighted"] < sc.loc["persistence", "rmse_weighted"]
    assert sc.rmse_weighted.idxmax() == "no wake"
    assert val.chosen in methods + [m + " + static misalignment" for m in methods]
    assert set(val.cv.method) >= set(methods)
    assert (val.cv.filter(like="fold_").notna()).all().all()
    # no static bias was injected: the variant is not significant anywhere
    assert not val.misalignment.significant.any()
    cells = val.cells[val.cells.method == "persistence"]
    assert np.isfinite(cells.predicted).all() and len(cells) == sc.loc["persistence", "n_cells"]
    assert val.noise_floor["weighted"] < sc.loc["per-turbine", "rmse_weighted"] + 0.02
    # predictive scores (issue 21): fractions 0-1, CRPS > 0, the choice is the lowest CV CRPS
    for col in ("coverage_50", "coverage_80", "coverage_90"):
        assert sc[col].between(0.0, 1.0).all()
    assert (sc.coverage_50 <= sc.coverage_80).all() and (sc.coverage_80 <= sc.coverage_90).all()
    assert (sc.crps > 0).all()
    cv = val.cv.set_index("method")
    base = val.chosen.removesuffix(" + static misalignment")
    cand = [m for m in methods if m not in ("persistence", "no wake")]
    assert base == cv.loc[cand, "crps"].idxmin()
    # the model is true here: the model methods' 90 % intervals cover most test cells
    assert sc.loc["per-turbine", "coverage_90"] > 0.7
    assert {"predictive_sd", "pit"} <= set(val.cells.columns)
    assert (sc.fit_time_s > 0).all()              # every method's fit is timed


def test_the_enkf_and_mcmc_calibrations_stand_in_one_table():
    """The summary's side-by-side table: EnKF rows and the posterior with coverage, CRPS,
    cross-validated CRPS and time; nothing when neither was run."""
    from casadi_wake.skill.report import _enkf_vs_mcmc

    cols = dict(coverage_50=[0.5, 0.4, 0.6], coverage_80=[0.8, 0.7, 0.9],
                coverage_90=[0.9, 0.85, 0.95], crps=[0.04, 0.05, 0.06],
                fit_time_s=[3.0, 9.0, 0.1])
    allp = pd.DataFrame(cols, index=pd.Index(["per-bin EnKF", "posterior", "persistence"],
                                             name="method"))
    cv = pd.DataFrame(dict(crps=[0.05, 0.06, 0.07]), index=allp.index)
    text = "\n".join(_enkf_vs_mcmc(allp, cv))
    assert "| per-bin EnKF | 0.5000 | 0.8000 | 0.9000 | 0.0400 | 3.0000 | 0.0500 |" in text
    assert "| posterior |" in text and "persistence" not in text
    assert _enkf_vs_mcmc(allp.loc[["persistence"]], cv) == []


def test_validate_refuses_bad_periods_and_methods(stationary_world):
    from casadi_wake.skill import validate

    scada, layout = stationary_world
    with pytest.raises(ValueError, match="start < end"):
        validate(scada, layout, train=("2014-05-01", "2014-01-01"), northing=False)
    with pytest.raises(ValueError, match="must start after"):
        validate(scada, layout, train=("2014-01-01", "2014-05-01"),
                 test=("2014-03-01", "2014-06-01"), northing=False)
    with pytest.raises(ValueError, match="folds"):
        validate(scada, layout, train=("2014-01-01", "2014-03-01"),
                 test=("2014-03-01", "2014-06-01"), folds=3, northing=False)
    with pytest.raises(ValueError, match="unknown method 'magic'"):
        validate(scada, layout, methods=["magic"], northing=False)
    with pytest.raises(ValueError, match="latitude"):
        validate(scada, layout, methods=["day/night"], northing=False,
                 train=("2014-01-01", "2014-05-01"), test=("2014-05-01", "2014-07-01"))


def test_correction_line_by_hand():
    train = pd.DataFrame(dict(turbine=["A", "B"], static_misalignment_deg=[4.0, 1.0],
                              ci_low_deg=[3.0, -1.0], ci_high_deg=[5.0, 3.0],
                              significant=[True, False]))
    test = train.assign(static_misalignment_deg=[0.0, 1.0])
    t = correction_table(train, test, 2.0).set_index("turbine")
    assert t.loc["A", "correction_deg"] == -4.0 and t.loc["B", "correction_deg"] == 0.0
    g = 100 * (1 / np.cos(np.radians(4.0)) ** 2 - 1)
    assert np.isclose(t.loc["A", "gain_if_estimate_holds_pct"], g)
    # the test period's own misalignment is 0: correcting by -4 deg costs cos^2(4 deg)
    assert np.isclose(t.loc["A", "gain_in_test_period_pct"],
                      100 * (np.cos(np.radians(4.0)) ** 2 - 1))
    assert np.isclose(t.loc["farm", "gain_if_estimate_holds_pct"], g / 2)


def test_validate_cli_smoke(stationary_world, tmp_path, capsys):
    """The command end to end on files: one-line errors, a complete output set."""
    from casadi_wake.cli.main import main

    scada, layout = stationary_world
    path = tmp_path / "scada.csv"
    scada.to_csv(path, index=False)
    out = tmp_path / "val"
    args = ["validate", "--scada", str(path), "--layout", str(layout), "--train", "2014-01-01",
            "2014-05-01", "--test", "2014-05-01", "2014-07-01", "--folds", "2", "--no-northing",
            "--methods", "persistence,no wake,per-turbine,shrunk k=30,floris TI=6 %",
            "--out", str(out)]
    assert main(args + ["--folds", "1"]) == 2
    assert "--folds must be >= 2" in capsys.readouterr().err and not out.exists()
    assert main(args[:-2] + ["--methods", "magic", "--out", str(out)]) == 2
    assert "unknown method 'magic'" in capsys.readouterr().err and not out.exists()
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "chosen by 2-fold cross-validation" in text and "floris" in text
    for name in ("summary.md", "validation.csv", "scores.csv", "cross_validation.csv",
                 "misalignment.csv", "predicted_vs_observed.png", "metadata.json"):
        assert (out / name).is_file(), name
    summary = (out / "summary.md").read_text()
    assert "noise floor" in summary and "FLORIS defaults, turbine nrel_5MW" in summary
    cells = pd.read_csv(out / "validation.csv")
    assert {"persistence", "no wake", "floris TI=6 %"} <= set(cells.method)


def test_the_chosen_calibration_is_the_default_everywhere():
    """The calibrate CLI, the function and the configuration share one default shrinkage."""
    from casadi_wake.estimation.calibration import DEFAULT_SHRINKAGE_SAMPLES
    from casadi_wake.cli.main import build_parser
    from casadi_wake.config.schema import RunConfig

    args = build_parser().parse_args(["calibrate", "--out", "x"])
    assert float(args.shrinkage_samples) == DEFAULT_SHRINKAGE_SAMPLES
    assert RunConfig().data.shrinkage_samples == DEFAULT_SHRINKAGE_SAMPLES
    assert args.static_misalignment == RunConfig().data.static_misalignment == "significant"


def test_validate_keeps_nothing_after_a_failure(stationary_world, tmp_path, capsys,
                                                monkeypatch):
    """A failure while writing leaves no output folder (atomic output set)."""
    from casadi_wake.cli.main import main
    from casadi_wake.skill import study

    scada, layout = stationary_world
    path = tmp_path / "scada.csv"
    scada.to_csv(path, index=False)

    def broken(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(study, "write_validation", broken)
    import casadi_wake.skill as skill
    monkeypatch.setattr(skill, "write_validation", broken)
    out = tmp_path / "val"
    rc = main(["validate", "--scada", str(path), "--layout", str(layout), "--train",
               "2014-01-01", "2014-05-01", "--test", "2014-05-01", "2014-07-01", "--folds", "2",
               "--no-northing", "--methods", "persistence,per-turbine", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()     # progress lines, then the error
    assert rc == 2 and err[-1] == (f"casadi-wake validate: error: disk full (while writing in "
                                   f"--out {out})")
    assert not any("Traceback" in line for line in err)
    assert not out.exists()
