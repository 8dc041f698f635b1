"""Lookup tables: schedulers agree, resume after interruption, presets, config strictness,
interpolation, rate-aware tables, case-study statistics."""

import json

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from casadi_wake import LiftingLineModel, WindFarm, solve_setpoints
from casadi_wake.tables import LookupTable, load_config, synthesize_table
from casadi_wake.tables.engine import BinStore, run_tasks
from casadi_wake.tables.synthesis import build_tasks, chain_tasks, to_frame

PRESCRIBED = {"farm": {"grid": {"rows": 1, "cols": 3, "spacing_d": 5.0, "diameter_m": 100.0}},
              "model": {"power_exponent": 2.0},
              "data": {"source": "prescribed", "kw": 0.05, "sigma0": 0.25},
              "bins": {"speeds_ms": [8.0], "directions_deg": [255.0, 260.0, 265.0, 270.0,
                                                              275.0, 280.0, 285.0]},
              "table": {"strategies": ["a0_det", "a5_det"]}}


def test_local_cluster_equals_inprocess(tmp_path):
    a = synthesize_table(PRESCRIBED, tmp_path / "a", scheduler="inprocess", progress=False)
    b = synthesize_table(PRESCRIBED, tmp_path / "b", scheduler="local", progress=False,
                         n_workers=2)
    pd.testing.assert_frame_equal(a, b)
    assert (tmp_path / "b" / "table.parquet").exists()
    meta = json.loads((tmp_path / "b" / "metadata.json").read_text())
    assert {"git_revision", "versions", "config", "seeds"} <= set(meta)


def test_interrupted_run_resumes_without_redoing(tmp_path):
    """Interrupted inside warm-start chains: the resumed bins start from the stored
    neighbours, so the table equals an uninterrupted run exactly."""
    cfg = load_config(PRESCRIBED)
    tasks = chain_tasks(build_tasks(cfg))

    def stop_after(k):
        if k == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_tasks(tasks, tmp_path, scheduler="inprocess", progress=False, on_done=stop_after)
    assert len(BinStore(tmp_path).done()) == 5
    with pytest.raises(ValueError, match="resume"):
        run_tasks(tasks, tmp_path, scheduler="inprocess", progress=False)
    counts = run_tasks(tasks, tmp_path, scheduler="inprocess", resume=True, progress=False)
    assert counts == {"total": len(tasks), "reused": 5, "computed": len(tasks) - 5}
    resumed = to_frame(BinStore(tmp_path).rows())
    fresh = synthesize_table(PRESCRIBED, tmp_path / "fresh", scheduler="inprocess",
                             progress=False)
    pd.testing.assert_frame_equal(resumed.drop(columns="key"), fresh.drop(columns="key"))


def test_warm_started_table_never_loses_to_the_cold_one(tmp_path):
    """Each bin is started from its direction neighbour's set-points and from the default
    start, the better kept: never below the cold table, chain heads cold, and on Dask the
    same numbers as in-process."""
    cfg = dict(PRESCRIBED, bins={"speeds_ms": [7.0, 9.0],
                                 "directions_deg": np.arange(250.0, 291.0, 2.5).tolist()})
    warm = synthesize_table(cfg, tmp_path / "w", scheduler="inprocess", progress=False)
    cold = synthesize_table(dict(cfg, table=dict(cfg["table"], warm_start=False)),
                            tmp_path / "c", scheduler="inprocess", progress=False)
    dask = synthesize_table(cfg, tmp_path / "d", scheduler="local", progress=False,
                            n_workers=2)
    pd.testing.assert_frame_equal(warm, dask)
    per = warm.drop_duplicates("key").set_index("key")
    heads = per[per.wind_direction_deg == 250.0]
    assert not heads.warm_start.any()                    # the first of every chain is cold
    steered = per[per.status.str.startswith("Solve")]
    assert steered.warm_start.mean() > 0.8
    cper = cold.drop_duplicates("key").set_index("key").loc[per.index]
    assert not cper.warm_start.fillna(False).any() and (cper.start.dropna() == "default").all()
    assert (per.expected_gain >= cper.expected_gain - 1e-9).all()


def test_a_neighbours_start_alone_would_lose_where_the_optimum_flips(tmp_path):
    """Cluster B at kw 0.03: from 260 to 265 deg the optimum changes branch. Started only
    from the 260-deg set-points IPOPT ends below zero yaw (gain -9 %); the cold start finds
    +53 %. The table keeps the better of the two starts, so its 265-deg bin is the cold
    optimum."""
    from casadi_wake.tables.case_study import cluster_b

    farm = cluster_b()
    model = LiftingLineModel(power_exponent=2.0)
    at_260 = solve_setpoints(model, farm, 260.0, 7.0, 0.03, 0.25, yaw_bounds_deg=(-30, 30))
    only_neighbour = solve_setpoints(model, farm, 265.0, 7.0, 0.03, 0.25,
                                     yaw_bounds_deg=(-30, 30), yaw_init_deg=at_260.yaw_deg)
    cold = solve_setpoints(model, farm, 265.0, 7.0, 0.03, 0.25, yaw_bounds_deg=(-30, 30))
    assert only_neighbour.gain < 0.0 < 0.5 < cold.gain          # the trap, measured
    both = solve_setpoints(model, farm, 265.0, 7.0, 0.03, 0.25, yaw_bounds_deg=(-30, 30),
                           yaw_init_deg=at_260.yaw_deg, also_default_start=True)
    assert both.info["start"] == "default" and both.gain == pytest.approx(cold.gain, rel=1e-9)
    assert both.iterations == cold.iterations + only_neighbour.iterations
    layout = {"x_m": farm.x_m.tolist(), "y_m": farm.y_m.tolist(),
              "diameter_m": float(farm.diameter_m), "names": list(farm.names)}
    cfg = {"farm": {"layout": layout}, "model": {"power_exponent": 2.0},
           "data": {"source": "prescribed", "kw": 0.03, "sigma0": 0.25},
           "bins": {"speeds_ms": [7.0], "directions_deg": [255.0, 260.0, 265.0, 270.0]},
           "table": {"strategies": ["a0_det"], "yaw_bounds_deg": [-30.0, 30.0],
                     "yaw_error": "none"}}
    tab = synthesize_table(cfg, tmp_path, scheduler="inprocess", progress=False)
    row = tab[tab.wind_direction_deg == 265.0].iloc[0]
    assert row.warm_start and row.start == "default"
    assert row.expected_gain == pytest.approx(cold.gain, rel=1e-6)


def test_one_node_preset_is_the_deterministic_solve(tmp_path):
    tab = synthesize_table(PRESCRIBED, tmp_path, scheduler="inprocess", progress=False)
    model = LiftingLineModel(power_exponent=2.0, negative_kw="allow")
    farm = WindFarm.grid(1, 3, 5.0, 100.0)
    for wd in (260.0, 275.0):
        det = solve_setpoints(model, farm, wd, 8.0, 0.05, 0.25)
        row = tab[(tab.strategy == "a0_det") & (tab.wind_direction_deg == wd)]
        # the table's bins start warm, this solve cold: the same optimum to IPOPT's tolerance
        # (1e-6 turbine powers per rad: set-points to ~1e-3 deg, power to ~1e-10)
        np.testing.assert_allclose(row.yaw_deg, det.yaw_deg, atol=1e-3)
        assert row.expected_power.iloc[0] == pytest.approx(det.expected_power, rel=1e-9)


@pytest.mark.parametrize("cfg, words", [
    ({"tabel": {}}, ["tabel", "unknown key"]),
    ({"table": {"strategy": ["a0_det"]}}, ["table.strategy", "unknown key"]),
    ({"table": {"strategies": ["a7_det"]}}, ["unknown strategy preset", "a7_det"]),
    ({"bins": {"speeds_ms": [0.5]}}, ["speed bins must lie above 0"]),
    ({"bins": {"direction_step_deg": 0.0}}, ["bins.direction_step_deg", "must lie in [0.01"]),
    ({"table": {"yaw_bounds_deg": [10.0, -10.0]}}, ["yaw_bounds_deg"]),
    ({"data": {"source": "prescribed"}, "table": {"strategies": ["a0_param"]}},
     ["parameter scenarios"]),
    ({"data": {"deflection_gain_sd": -0.5}}, ["data.deflection_gain_sd", "-0.5"]),
])
def test_bad_config_fails_before_work(tmp_path, cfg, words):
    with pytest.raises(ValueError) as err:
        synthesize_table(cfg, tmp_path / "out", scheduler="inprocess", progress=False)
    for w in words:
        assert w in str(err.value)
    assert not (tmp_path / "out").exists()


def test_toml_config_file(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[data]\nsource = "prescribed"\n[table]\nstrategies = ["a0_det"]\n'
                    '[bins]\nspeeds_ms = [7.0]\n')
    cfg = load_config(path)
    assert cfg.data.source == "prescribed" and cfg.bins.speeds_ms == (7.0,)
    path.write_text('[data]\nsourse = "x"\n')
    with pytest.raises(ValueError, match="data.sourse"):
        load_config(path)


def test_param_strategies_plan_over_the_steering_response_sd():
    """data.deflection_gain_sd: a *_param bin plans over 3 Gauss-Hermite nodes of the steering
    response around model.deflection_gain (masses 1/6, 2/3, 1/6 at -+sqrt(3) sd); its expected
    power at the solved set-points is that of three separately built models; a *_det bin of
    the same config keeps the one response."""
    from casadi_wake.tables.synthesis import solve_task, task_scenarios

    cfg = load_config(dict(PRESCRIBED, model={"power_exponent": 2.0, "deflection_gain": 2.0},
                           data=dict(PRESCRIBED["data"], deflection_gain_sd=0.5)))
    t = next(t for t in build_tasks(cfg) if t["wind_direction_deg"] == 265.0
             and t["strategy"] == "a0_det")
    assert t["deflection_gain_sd"] == 0.5 and task_scenarios(t).deflection_gain is None
    kw_p = np.array([[0.04] * 3, [0.07] * 3])
    t = dict(t, use_parameters=True, kw_scen=kw_p.tolist(), sigma0_scen=[[0.25] * 3] * 2,
             weights_scen=[0.3, 0.7], yaw_error_nodes=1)
    sc = task_scenarios(t)
    gains = 2.0 + 0.5 * np.sqrt(3.0) * np.array([-1.0, 0.0, 1.0])
    np.testing.assert_allclose(np.unique(sc.deflection_gain), gains)
    rows = solve_task(t)
    yaw = np.array([r["yaw_deg"] for r in rows])
    assert rows[0]["success"] and np.abs(yaw).max() > 5.0
    farm = WindFarm([0.0, 500.0, 1000.0], [0.0, 0.0, 0.0], 100.0)
    total = 0.0
    for g, w_g in zip(gains, (1 / 6, 2 / 3, 1 / 6)):
        m = LiftingLineModel(power_exponent=2.0, deflection_gain=float(g))
        for kw, w_p in zip(kw_p, (0.3, 0.7)):
            total += w_g * w_p * m.turbine_powers(farm, 265.0, 8.0, yaw, kw, 0.25).sum()
    assert rows[0]["expected_power"] == pytest.approx(total, rel=1e-9)
    one = LiftingLineModel(power_exponent=2.0, deflection_gain=2.0)
    mean_model = sum(w_p * one.turbine_powers(farm, 265.0, 8.0, yaw, kw, 0.25).sum()
                     for kw, w_p in zip(kw_p, (0.3, 0.7)))
    assert abs(total - mean_model) > 1e-6 * total      # the gain's spread is planned over


def test_empty_bins_are_reported_not_filled():
    from casadi_wake.tables.synthesis import solve_task

    cfg = load_config({"data": {"source": "calibration"}, "bins": {"speeds_ms": [7.0]},
                       "table": {"strategies": ["a0_det"]}})

    class FakeCal:  # one fitted bin at 270 deg, everything else empty
        bins = pd.DataFrame({"wind_speed_ms": 7.0, "wind_direction_deg": 270.0,
                             "turbine": ["R80711", "R80721", "R80736", "R80790"],
                             "kw": 0.05, "sigma0": 0.25})
        conditions = pd.DataFrame({"wind_speed_ms": [7.0], "wind_direction_deg": [270.0],
                                   "n": [40], "fit_status": ["no wake"],
                                   "direction_mean_deg": [270.0], "yaw_error_mean_deg": [0.0],
                                   "yaw_error_sd_deg": [4.0]})
        scenarios = pd.DataFrame()

    tasks = build_tasks(cfg, FakeCal())
    assert sum(t["status"] == "empty bin" for t in tasks) == 71
    empty = solve_task(next(t for t in tasks if t["status"] == "empty bin"))
    assert all(r["status"] == "empty bin" and np.isnan(r["yaw_deg"]) for r in empty)


def test_lookup_interpolation_is_circular():
    rows = [dict(strategy="s", wind_speed_ms=ws, wind_direction_deg=wd, turbine=t,
                 yaw_deg=(wd / 10.0 if wd > 0 else 40.0) + ws + (1.0 if t == "B" else 0.0))
            for ws in (6.0, 8.0) for wd in np.arange(0.0, 360.0, 5.0) for t in ("A", "B")]
    lut = LookupTable(pd.DataFrame(rows), "s", ["A", "B"])
    # between 355 (35.5) and 0 (40): halfway at 357.5 deg
    np.testing.assert_allclose(lut.setpoints([357.5], [6.0])[0], [6 + 37.75, 6 + 38.75])
    np.testing.assert_allclose(lut.setpoints([-2.5], [7.0])[0], [7 + 37.75, 7 + 38.75])
    np.testing.assert_allclose(lut.setpoints([100.0], [20.0])[0], [8 + 10.0, 8 + 11.0])


def test_rate_aware_table_limits_set_point_changes(tmp_path):
    cfg = {**PRESCRIBED, "bins": {"speeds_ms": [8.0], "directions_deg": list(
        np.arange(250.0, 290.1, 2.5))},
        "table": {"strategies": ["a0_det"], "rate_aware_step_limit_deg": 4.0}}
    tab = synthesize_table(cfg, tmp_path, scheduler="inprocess", progress=False)
    for name, limit in (("a0_det", None), ("a0_det_rate", 4.0)):
        g = tab[(tab.strategy == name) & (tab.turbine == "T0")].sort_values("wind_direction_deg")
        jump = np.abs(np.diff(g.yaw_deg)).max()
        if limit is None:
            assert jump > 10.0                 # the deterministic table flips sign
        else:
            assert jump <= limit + 1e-6 and jump == pytest.approx(limit, abs=1e-4)
    plain = tab[tab.strategy == "a0_det"].groupby("wind_direction_deg").expected_power.first()
    rate = tab[tab.strategy == "a0_det_rate"].groupby("wind_direction_deg").expected_power.first()
    assert (rate <= plain + 1e-9).all() and rate.mean() > 0.97 * plain.mean()


def test_rate_aware_table_with_a_single_direction_bin(tmp_path):
    """One direction bin: a horizon of one step, which the step limit does not bind (its first
    step is free), so the rate-aware rows equal the plain ones."""
    cfg = {**PRESCRIBED, "bins": {"speeds_ms": [8.0], "directions_deg": [270.0]},
           "table": {"strategies": ["a0_det"], "rate_aware_step_limit_deg": 5.0}}
    tab = synthesize_table(cfg, tmp_path / "t", scheduler="inprocess", progress=False)
    plain = tab[tab.strategy == "a0_det"].set_index("turbine")
    rate = tab[tab.strategy == "a0_det_rate"].set_index("turbine")
    assert len(rate) == 3 and rate.success.all()
    # at 270 deg the row is its own mirror image: the optimum holds up to the sign of every yaw
    sign = np.sign(rate.yaw_deg.iloc[0] * plain.yaw_deg.iloc[0])
    np.testing.assert_allclose(sign * rate.yaw_deg, plain.yaw_deg, atol=1e-3)
    np.testing.assert_allclose(rate.expected_power, plain.expected_power, rtol=1e-8)
    assert abs(plain.yaw_deg.iloc[0]) > 5.0       # a real steering optimum, not a no-op


def test_case_study_statistics_come_from_stored_samples(tmp_path):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "studies" / "open_loop_case_studies.py"
    spec = importlib.util.spec_from_file_location("olcs", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(["--quick", "--out", str(tmp_path), "--scheduler", "inprocess"])
    case = tmp_path / "cluster_b_low_ti"
    per = pd.read_csv(case / "per_sample_powers.csv")
    summ = pd.read_csv(case / "summary.csv").set_index("strategy")
    from casadi_wake._util.statistics import block_bootstrap

    waked = per.waked.to_numpy(bool)
    assert 0 < waked.sum() < len(per)
    day = pd.to_datetime(per.time).dt.floor("D").to_numpy()
    base = per["P_aligned"].mean()
    for st in ("a5_det", "a10_param"):
        ks = stats.ks_2samp(per[f"P_{st}"][waked], per["P_a0_det"][waked])
        assert summ.loc[st, "ks_pvalue"] == pytest.approx(ks.pvalue)
        assert summ.loc[st, "power_change_pct"] == pytest.approx(
            100 * (per[f"P_{st}"].mean() / base - 1))
        assert summ.loc[st, "power_change_nearest_pct"] == pytest.approx(
            100 * (per[f"Pnearest_{st}"].mean() / base - 1))
        boot = block_bootstrap((per[f"P_{st}"] - per["P_a0_det"]).to_numpy(), day, n_boot=2000,
                               seed=0, scale=100 / base)
        assert summ.loc[st, "diff_ci_low_pct"] == pytest.approx(boot["ci_low"])
        assert summ.loc[st, "diff_ci_high_pct"] == pytest.approx(boot["ci_high"])
        assert summ.loc[st, "diff_pvalue"] == pytest.approx(boot["pvalue"])
    text = (tmp_path / "table1.md").read_text()
    assert text.count("|") > 20
    # the footer names the command that made it, with the options off their defaults
    assert f"`python studies/open_loop_case_studies.py --quick --out {tmp_path}`" in text


CRASHY = '''
import os
from pathlib import Path

from casadi_wake.tables.synthesis import solve_task


def crash_once(task, previous=None):
    """Kill the worker process the first time it meets a marked bin."""
    marker = Path(os.environ["CRASH_DIR"]) / (str(abs(hash(task["key"]))) + ".done")
    if task["wind_direction_deg"] in (260.0, 275.0) and not marker.exists():
        marker.write_text("x")
        os._exit(1)
    return solve_task(task, previous)
'''


def test_dead_worker_costs_only_its_bins(tmp_path, monkeypatch):
    import os
    import sys

    (tmp_path / "crashy.py").write_text(CRASHY)
    (tmp_path / "crash").mkdir()
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", str(tmp_path) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    monkeypatch.setenv("CRASH_DIR", str(tmp_path / "crash"))
    monkeypatch.setenv("PYTHONHASHSEED", "0")
    import crashy

    cfg = load_config(PRESCRIBED)
    tasks = chain_tasks(build_tasks(cfg))       # warm starts, as the table command runs them
    counts = run_tasks(tasks, tmp_path / "out", scheduler="local", progress=False, n_workers=2,
                       solve=crashy.crash_once)
    assert counts["computed"] == len(tasks)
    assert len(list((tmp_path / "crash").glob("*.done"))) >= 2   # workers really died
    got = to_frame(BinStore(tmp_path / "out").rows()).drop(columns="key")
    ref = synthesize_table(PRESCRIBED, tmp_path / "ref", scheduler="inprocess", progress=False)
    pd.testing.assert_frame_equal(got, ref.drop(columns="key"))
    sys.modules.pop("crashy", None)


def test_scheduler_file_and_worker_version_check(tmp_path, monkeypatch):
    """A Dask scheduler file (the SLURM/dask-mpi convention) works like an address, and
    workers running another casadi-wake are refused before any bin is solved."""
    from dask.distributed import LocalCluster

    import casadi_wake

    sched = tmp_path / "scheduler.json"
    tasks = build_tasks(load_config(PRESCRIBED))[:4]
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None, scheduler_kwargs={"scheduler_file": str(sched)}):
        counts = run_tasks(tasks, tmp_path / "a", scheduler=f"file:{sched}", progress=False)
        assert counts["computed"] == 4
        run_tasks(tasks, tmp_path / "b", scheduler="inprocess", progress=False)
        a = to_frame(BinStore(tmp_path / "a").rows())
        b = to_frame(BinStore(tmp_path / "b").rows())
        pd.testing.assert_frame_equal(a, b)
        import casadi_wake._util.version as version

        monkeypatch.setattr(version, "__version__", "0.0.0-other")   # this client only
        with pytest.raises(ValueError, match="workers run another casadi-wake"):
            run_tasks(tasks, tmp_path / "c", scheduler=f"file:{sched}", progress=False)
    assert not list((tmp_path / "c" / "bins").glob("*.json")) or \
        [p.name for p in (tmp_path / "c" / "bins").glob("*.json")] == ["manifest.json"]


@pytest.mark.parametrize("argv, words", [
    (["--scheduler", "nonsense"], "--scheduler must be"),
    (["--scheduler-file", "missing.json"], "not found"),
    (["--scheduler", "tcp://127.0.0.1:1", "--scheduler-file", "x.json"], "not both"),
])
def test_bad_scheduler_is_refused_before_work(tmp_path, capsys, argv, words):
    from casadi_wake.cli.main import main

    cfg = tmp_path / "c.toml"
    cfg.write_text('[data]\nsource = "prescribed"\n[table]\nstrategies = ["a0_det"]\n')
    rc = main(["table", "--config", str(cfg), "--out", str(tmp_path / "o"), *argv])
    err = capsys.readouterr().err
    assert rc == 2 and words in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()
