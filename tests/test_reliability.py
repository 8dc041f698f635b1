"""Trustworthy runs: typed configuration refused up front, stored results keyed by what
determined them, clean interrupts, atomic outputs, bad SCADA refused or counted."""

import gzip
import json
import os
import re
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from casadi_wake import LiftingLineModel, WindFarm, estimate_parameters, gradient_ascent
from casadi_wake import solve_setpoints
from casadi_wake.cli.main import main
from casadi_wake.config.schema import ConfigError, load_config
from casadi_wake.data.scada import shipped_path
from casadi_wake.runs.outputs import MANIFEST, stage_path
from casadi_wake.tables import synthesize_table
from casadi_wake.tables.engine import StaleStoreError, run_tasks
from casadi_wake.tables.run import table_summary
from casadi_wake.tables.synthesis import build_tasks
from helpers import start_table_run, toml_text

ROOT = Path(__file__).resolve().parents[1]
TINY = {"farm": {"grid": {"rows": 1, "cols": 2, "spacing_d": 5.0, "diameter_m": 100.0}},
        "data": {"source": "prescribed", "kw": 0.05, "sigma0": 0.25},
        "bins": {"speeds_ms": [8.0], "directions_deg": [265.0, 270.0, 275.0]},
        "table": {"strategies": ["a0_det"]}}


def one_line_error(capsys, code, rc):
    err = capsys.readouterr().err.strip()
    assert rc == code, err
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    return err


# ----------------------------------------------------------------------------- config
BAD_CONFIGS = [
    ({"bins": {"speeds_ms": "eight"}}, "bins.speeds_ms"),
    ({"farm": {"grid": {"rows": 1.5, "cols": 2, "spacing_d": 5.0}}}, "farm.grid.rows"),
    ({"data": {"kw": "0.05"}}, "data.kw"),
    ({"farm": {"grid": {"rows": 1, "cols": 2, "spacing_d": 5.0, "spacing": 3}}},
     "farm.grid.spacing"),
    ({"table": {"strategies": []}}, "table.strategies"),
    ({"data": {"source": "prescribed", "kw": -0.05}, "table": {"strategies": ["a0_det"]}},
     "data.kw"),
    ({"bins": {"directions_deg": [270.0, float("nan")]}}, "bins.directions_deg.1"),
    ({"model": {"ct": 1.5}}, "model.ct"),
    ({"bins": {"direction_step_deg": "5"}}, "bins.direction_step_deg"),
    ({"case_study": {"train": ["2014-01-01"]}}, "case_study.train"),
    ({"bins": {"speeds_ms": [7.0, 7.0]}}, "bins.speeds_ms"),
    ({"table": {"yaw_error": "null"}}, "table.yaw_error"),
    ({"table": {"rate_aware_strategies": ["a5_det"], "strategies": ["a0_det"]}},
     "rate_aware_strategies"),
    ({"seed": -1}, "seed"),
    ({"closed_loop": {"seeds": 0}}, "closed_loop.seeds"),
]


@pytest.mark.parametrize("bad, path", BAD_CONFIGS)
def test_bad_config_is_one_line_exit_2_and_no_output(tmp_path, capsys, bad, path):
    cfg = tmp_path / "c.toml"
    base = {k: (dict(v) if isinstance(v, dict) else v) for k, v in TINY.items()}
    for k, v in bad.items():
        base[k] = {**base.get(k, {}), **v} if isinstance(v, dict) else v
    cfg.write_text(toml_text(base))
    out = tmp_path / "out"
    rc = main(["table", "--config", str(cfg), "--out", str(out), "--scheduler", "inprocess",
               "--no-progress"])
    err = one_line_error(capsys, 2, rc)
    assert path in err
    assert not out.exists()


@pytest.mark.parametrize("text, suffix, words", [
    ("", ".toml", "empty"),
    ("[data]\nsource = 'prescribed'\n", ".yaml", "the text is TOML"),
    ("just a string", ".yaml", "top level must be a table"),
    ("[bins\n", ".toml", "not valid TOML"),
    ("a: [1,\n", ".yaml", "not valid YAML"),
    ("x = 1", ".json", ".toml, .yaml or .yml"),
])
def test_bad_config_files(tmp_path, capsys, text, suffix, words):
    cfg = tmp_path / f"c{suffix}"
    cfg.write_text(text)
    rc = main(["table", "--config", str(cfg), "--out", str(tmp_path / "o")])
    assert words in one_line_error(capsys, 2, rc)
    assert not (tmp_path / "o").exists()


def test_example_configs_and_readme_configs_parse():
    # floris_* are the FLORIS example's inputs (a FLORIS farm YAML, a wind rose), not configs
    files = sorted(f for f in (ROOT / "examples" / "configs").glob("*")
                   if not f.name.startswith("floris_"))
    assert len(files) >= 5
    for f in files:
        load_config(f)
    readme = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```(toml|yaml)\n(.*?)```", readme, re.S)
    assert blocks, "the README shows at least one config"
    for kind, text in blocks:
        import tomllib

        import yaml

        load_config(tomllib.loads(text) if kind == "toml" else yaml.safe_load(text))


def test_config_is_frozen_and_fingerprinted():
    a, b = load_config(TINY), load_config(TINY)
    with pytest.raises(Exception):
        a.seed = 3
    assert a.fingerprint() == b.fingerprint()
    assert a.replace(data={"kw": 0.08}).fingerprint() != a.fingerprint()


# ----------------------------------------------------------------------------- store
def test_resume_with_changed_config_refuses_and_says_what(tmp_path):
    synthesize_table(TINY, tmp_path / "t", scheduler="inprocess", progress=False)
    changed = {**TINY, "data": {**TINY["data"], "kw": 0.08}}
    with pytest.raises(StaleStoreError, match=r"data\.kw: 0\.05 -> 0\.08"):
        synthesize_table(changed, tmp_path / "t", scheduler="inprocess", progress=False,
                         resume=True)
    with pytest.raises(ValueError, match="--resume"):   # no silent recompute either
        synthesize_table(TINY, tmp_path / "t", scheduler="inprocess", progress=False)
    fresh = synthesize_table(changed, tmp_path / "t", scheduler="inprocess", progress=False,
                             overwrite=True)       # a finished result: replaced, not restarted
    assert json.loads((tmp_path / "t" / "run.json").read_text())["reused"] == 0
    direct = synthesize_table(changed, tmp_path / "u", scheduler="inprocess", progress=False)
    pd.testing.assert_frame_equal(fresh, direct)


def test_store_key_includes_the_input_data(tmp_path):
    cfg = load_config({**TINY, "data": {"source": "calibration"}})
    from casadi_wake.tables.run import store_description

    a = store_description(cfg)
    b = store_description(cfg, scada=pd.DataFrame({"x": [1.0]}))
    assert a["data"]["scada_sha256"] != b["data"]["scada_sha256"]
    assert a["versions"]["casadi-wake"]


def _interrupted(t):
    rows = [dict(key=t["key"], strategy=t["strategy"], wind_speed_ms=t["wind_speed_ms"],
                 wind_direction_deg=t["wind_direction_deg"], turbine=n, yaw_deg=0.0,
                 status="NonIpopt_Exception_Thrown", success=False) for n in t["names"]]
    return rows


def test_an_interrupted_solve_is_never_stored(tmp_path):
    tasks = build_tasks(load_config(TINY))
    with pytest.raises(KeyboardInterrupt):
        run_tasks(tasks, tmp_path, scheduler="inprocess", progress=False, solve=_interrupted)
    assert [p.name for p in (tmp_path / "bins").glob("*.json")] == ["manifest.json"]


INTERRUPT_CFG = {"farm": {"grid": {"rows": 3, "cols": 3, "spacing_d": 5.0, "diameter_m": 100.0}},
                 "data": {"source": "prescribed"},
                 "bins": {"speeds_ms": [8.0], "direction_step_deg": 0.5},
                 "table": {"strategies": [{"name": "wide", "half_width_deg": 10.0,
                                           "n_direction": 41}]}}


@pytest.mark.parametrize("scheduler, sig, group", [("inprocess", signal.SIGINT, True),
                                                   ("local", signal.SIGINT, True),
                                                   ("local", signal.SIGTERM, False)])
def test_signal_stops_within_seconds_exit_130_and_resume_continues(tmp_path, scheduler, sig,
                                                                   group, port_8787_taken):
    cfg = tmp_path / "c.toml"
    cfg.write_text(toml_text(INTERRUPT_CFG))
    out = tmp_path / "o"
    proc = start_table_run(cfg, out, n_bins=20, scheduler=scheduler)
    bins = stage_path(out) / "bins"
    assert proc.poll() is None, proc.communicate()
    t_sig = time.time()
    (os.killpg if group else os.kill)(proc.pid, sig)    # a terminal's Ctrl-C hits the group
    _, err = proc.communicate(timeout=30)
    assert time.time() - t_sig < 8
    assert proc.returncode == 130, err
    lines = [ln for ln in err.strip().splitlines()]
    assert len(lines) == 1 and "interrupted" in lines[0] and "--resume" in lines[0], err
    stored = [json.loads(p.read_text()) for p in bins.glob("*.json") if p.name != "manifest.json"]
    assert stored and all(r["status"] not in ("NonIpopt_Exception_Thrown", "User_Requested_Stop")
                          and r["success"] for b in stored for r in b["rows"])
    assert not (out / MANIFEST).exists() and not (out / "table.csv").exists()  # not a result
    n_stored = len(stored)
    if scheduler == "inprocess":   # resume the rest on the local cluster: equal to a fresh run
        cfg_small = {**INTERRUPT_CFG}
        counts = run_tasks(build_tasks(load_config(cfg_small)), stage_path(out),
                           scheduler="inprocess", resume=True, progress=False,
                           description=json.loads((bins / "manifest.json").read_text())
                           ["description"])
        assert counts["reused"] == n_stored and counts["computed"] == counts["total"] - n_stored


@pytest.fixture
def port_8787_taken():
    """Port 8787 (Dask's default dashboard port) occupied, as on a machine where another
    cluster or a notebook server runs: bound here when free, else taken already."""
    import socket

    sock = socket.socket()
    try:
        sock.bind(("127.0.0.1", 8787))
        sock.listen()
    except OSError:
        pass                              # someone else holds it: occupied all the same
    yield
    sock.close()


def test_local_cluster_says_nothing_when_port_8787_is_taken(tmp_path, port_8787_taken):
    cfg = tmp_path / "c.toml"
    cfg.write_text(toml_text(TINY))
    proc = subprocess.run([sys.executable, "-m", "casadi_wake", "-q", "table", "--config",
                           str(cfg), "--out", str(tmp_path / "o"), "--scheduler", "local",
                           "--no-progress"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.strip() == "", proc.stderr      # no dashboard warning, nothing else
    assert (tmp_path / "o" / "table.csv").exists()


# ----------------------------------------------------------------------------- outputs
def test_even_number_of_speeds_works(tmp_path):
    cfg = {**TINY, "bins": {"speeds_ms": [6.0, 8.0], "directions_deg": [265.0, 270.0]}}
    tab = synthesize_table(cfg, tmp_path / "t", scheduler="inprocess", progress=False)
    assert set(tab.wind_speed_ms) == {6.0, 8.0} and tab.success.all()
    assert (tmp_path / "t" / "setpoints_vs_direction.png").stat().st_size > 0


def test_failed_counts_only_failed_solves():
    rows = []
    for wd, status, ok in ((0.0, "Solve_Succeeded", True), (5.0, "empty bin", False),
                           (10.0, "Maximum_Iterations_Exceeded", False),
                           (15.0, "Solve_Succeeded", True)):
        rows += [dict(key=f"s|{wd}", strategy="s", wind_speed_ms=7.0, wind_direction_deg=wd,
                      turbine=t, status=status, success=ok,
                      expected_gain=np.nan if status == "empty bin" else 0.01) for t in "AB"]
    s = table_summary(pd.DataFrame(rows)).loc["s"]
    assert (s["bins"], s["empty"], s["failed"]) == (4, 1, 1)   # not Series.empty
    assert s.mean_expected_gain_pct == pytest.approx(1.0)


def test_a_failing_write_leaves_no_result_and_keeps_the_finished_bins(tmp_path, monkeypatch):
    import casadi_wake.plots.figures as plotting

    def broken(*a, **k):
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(plotting, "plot_table", broken)
    with pytest.raises(OSError, match="disk full"):
        synthesize_table(TINY, tmp_path / "t", scheduler="inprocess", progress=False)
    assert sorted(p.name for p in (tmp_path / "t").iterdir()) == [".casadi-wake-partial"]
    assert (stage_path(tmp_path / "t") / "bins").is_dir()   # finished bins kept, no result
    monkeypatch.undo()
    synthesize_table(TINY, tmp_path / "t", scheduler="inprocess", progress=False, resume=True)
    assert json.loads((tmp_path / "t" / "run.json").read_text())["reused"] == 3
    assert not stage_path(tmp_path / "t").exists() and (tmp_path / "t" / MANIFEST).exists()


def test_a_failing_calibrate_leaves_nothing(tmp_path, monkeypatch, capsys):
    import casadi_wake.estimation.calibration as calibration

    def broken(*a, **k):
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(calibration, "write_calibration", broken)
    rc = main(["calibrate", "--scada", str(small_scada(tmp_path)), "--out",
               str(tmp_path / "cal"), "--no-figures"])
    one_line_error(capsys, 2, rc)
    assert not (tmp_path / "cal").exists()


@pytest.mark.parametrize("command", [["table", "--config", "CFG"], ["demo"],
                                     ["calibrate"], ["closed-loop", "--hours", "0.25"],
                                     ["case-study", "--config", "CFG"], ["validate"]])
def test_out_path_problems_are_found_before_any_work(tmp_path, capsys, command):
    cfg = tmp_path / "c.toml"
    cfg.write_text(toml_text(TINY))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    argv = [str(cfg) if a == "CFG" else a for a in command]
    for out in (blocker, blocker / "sub"):
        t0 = time.time()
        rc = main(argv + ["--out", str(out)])
        err = one_line_error(capsys, 2, rc)
        assert "file" in err and time.time() - t0 < 5


# ----------------------------------------------------------------------------- SCADA
def small_scada(tmp_path, days=12, mutate=None, name="s.csv") -> Path:
    df = pd.read_csv(shipped_path(), nrows=4 * 144 * days)
    if mutate:
        df = mutate(df)
    path = tmp_path / name
    df.to_csv(path, index=False)
    return path


@pytest.mark.parametrize("mutate, words", [
    (lambda d: d.assign(power_kw=np.nan), "no SCADA rows left after quality control"),
    (lambda d: d.iloc[:0], "no rows"),
    (lambda d: d.drop(columns="pitch_deg"), "pitch_deg"),
    (lambda d: d.assign(time_utc="not a time"), "time stamp"),
])
def test_calibrate_bad_scada_is_one_line(tmp_path, capsys, mutate, words):
    path = small_scada(tmp_path, mutate=mutate)
    rc = main(["calibrate", "--scada", str(path), "--out", str(tmp_path / "o"), "--no-figures"])
    assert words in one_line_error(capsys, 2, rc)
    assert not (tmp_path / "o").exists()


def test_calibrate_truncated_gzip_and_empty_file_name_the_file(tmp_path, capsys):
    raw = shipped_path().read_bytes()
    (tmp_path / "cut.csv.gz").write_bytes(raw[: len(raw) // 50])
    (tmp_path / "empty.csv").write_text("")
    for name, words in (("cut.csv.gz", "truncated"), ("empty.csv", "is empty")):
        rc = main(["calibrate", "--scada", str(tmp_path / name), "--out", str(tmp_path / "o")])
        err = one_line_error(capsys, 2, rc)
        assert words in err and name in err


def test_inf_directions_and_negative_speeds_are_counted_by_qc(tmp_path):
    from casadi_wake.data.scada import quality_filter, read_scada

    df = pd.read_csv(shipped_path(), nrows=4 * 144 * 3)
    df.loc[3:12, "wind_direction_deg"] = np.inf
    df.loc[20:24, "wind_speed_ms"] = -3.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        clean, rep = quality_filter(read_scada(df), 2050.0)
    counts = rep.counts()
    assert counts["inf"] == 10 and counts["negative wind speed"] == 5
    assert np.isfinite(clean.wind_direction_deg).all() and (clean.wind_speed_ms >= 0).all()
    assert rep.n_kept + int(rep.table.n_removed.sum()) == rep.n_input


def test_rated_power_comes_from_the_layout(tmp_path):
    from casadi_wake.data.prepare import rated_power_kw
    from casadi_wake.data.scada import read_layout

    table, _ = read_layout()
    assert rated_power_kw(table) == 2050.0
    assert rated_power_kw(table.assign(rated_power_kw=3000)) == 3000.0
    with pytest.raises(ValueError, match="rated_power_kw"):
        rated_power_kw(table.drop(columns="rated_power_kw"))
    src = (ROOT / "src" / "casadi_wake").rglob("*.py")
    assert not [p.name for p in src if "2050" in p.read_text() and p.name != "synthetic.py"
                and p.name != "case_study.py"]


# ----------------------------------------------------------------------------- closed loop
def test_closed_loop_zero_seeds_and_model_plant_summary(tmp_path, capsys):
    rc = main(["closed-loop", "--seeds", "0", "--out", str(tmp_path / "z")])
    assert "--seeds = 0" in one_line_error(capsys, 2, rc)
    assert not (tmp_path / "z").exists()
    from casadi_wake.closedloop.study import run_study

    res = run_study(tmp_path / "m", dict(hours=0.25, periods_min=[12.5],
                                          controllers=["aligned", "deterministic"],
                                          plant="model"), progress=False)
    text = res["summary"]
    assert "own lifting-line model" in text and "FLORIS" not in text
    assert "Not applicable: Δγ_s compares two update periods" in text


# ----------------------------------------------------------------------------- cache
def test_no_module_hangs_caches_on_the_users_model():
    model = LiftingLineModel(negative_kw="error")
    farm = WindFarm.grid(1, 2, 5.0, 100.0)
    before = set(vars(model))
    solve_setpoints(model, farm, 270.0, 8.0, 0.05, 0.25)
    gradient_ascent(model, farm, 270.0, 8.0, 0.05, 0.25, max_iter=5)
    estimate_parameters(model, farm, 270.0, 8.0, [0.0, 0.0], [1.0, 0.6], [0.0, 0.1],
                        n_scenarios=3, seed=0)
    assert set(vars(model)) == before


def test_reliability_report_script_quick(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("reliability",
                                                  ROOT / "tools" / "reliability.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    df = mod.main(["--quick", "--out", str(tmp_path)])
    assert list(df.exit_code) == [2, 2] and not df.traceback.any()
    assert (df.stderr_lines == 1).all()
    text = (tmp_path / "reliability.md").read_text()
    assert 'data.kw = "0.05"' in text and "is empty" in text


def test_closed_loop_example_quick(tmp_path):
    from helpers import load_example

    mod = load_example("closed_loop")
    pytest.importorskip("floris")
    res = mod.main(["--quick", "--out", str(tmp_path / "cl"), "--periods-out",
                    str(tmp_path / "periods")])
    assert set(res["sweep"]["runs"].controller) == {
        "aligned", "deterministic", "stochastic_conditions", "stochastic_parameters",
        "floris_table", "oracle"}
    assert set(res["sweep"]["runs"].plant) == {"floris", "floris-cc"}
    assert set(res["periods"]["runs"].period_min) == {5.0, 7.5}
    assert (tmp_path / "cl" / "summary.md").exists()
    assert (tmp_path / "periods" / "summary.md").exists()
