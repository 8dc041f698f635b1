"""Smoke tests of every command (run in-process, fast)."""

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from casadi_wake.cli.main import main


def test_help_for_every_command():
    for argv in (["--help"], ["demo", "--help"], ["calibrate", "--help"], ["table", "--help"],
                 ["case-study", "--help"], ["closed-loop", "--help"],
                 ["validate", "--help"]):
        proc = subprocess.run([sys.executable, "-m", "casadi_wake", *argv], capture_output=True,
                              text=True)
        assert proc.returncode == 0 and "usage" in proc.stdout


def test_cli_errors_are_one_line(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    proc = subprocess.run([sys.executable, "-m", "casadi_wake", "demo", "--out",
                           str(blocker / "sub")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and "error" in proc.stderr


def test_compare_optimizers_quick(tmp_path):
    """Smoke run of the optimizer study; IPOPT is never beaten by more than rounding within
    bounds, and its rate-limited row never breaks the rate."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "studies" / "compare_optimizers.py"
    spec = importlib.util.spec_from_file_location("compare_optimizers", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    df = mod.main(["--quick", "--out", str(tmp_path)])
    assert (tmp_path / "optimizer_comparison.md").exists()
    assert (tmp_path / "optimizer_comparison.png").stat().st_size > 0
    for _, g in df.groupby(["layout", "problem"]):
        m = g.set_index("method")
        feasible = g[(g.bound_violation_deg == 0)]
        assert m.loc["ipopt", "expected_power"] >= feasible.expected_power.max() - 1e-6
        assert m.loc["ipopt rate-limited (15 deg step)", "rate_violation_deg"] < 1e-6


@pytest.fixture(scope="module")
def lhb_calibration(tmp_path_factory):
    out = tmp_path_factory.mktemp("lhb")
    assert main(["calibrate", "--out", str(out)]) == 0
    return out


def test_calibrate_la_haute_borne(lhb_calibration):
    out = lhb_calibration
    bins = pd.read_csv(out / "bins.csv")
    for col in ("wind_speed_ms", "wind_direction_deg", "turbine", "n", "power_ratio_mean",
                "power_ratio_std", "model_power_ratio", "kw", "sigma0"):
        assert col in bins.columns
    north = pd.read_csv(out / "northing.csv")
    assert set(north.turbine) == {"R80711", "R80721", "R80736", "R80790"}
    # the README: dips appear roughly 20 deg anticlockwise of the bearings
    assert 5.0 < north.offset_deg.median() < 40.0
    qc = pd.read_csv(out / "qc.csv")
    assert {"power<=0", "incomplete timestamp"} <= set(qc.reason)
    rmse = pd.read_csv(out / "alignment_rmse.csv")
    assert rmse.rmse.iloc[-1] <= 0.05
    assert len(list(out.glob("pair_*.png"))) == 8
    scen = pd.read_csv(out / "scenarios.csv")
    w = scen.groupby(["wind_speed_ms", "wind_direction_deg", "turbine"]).weight.sum()
    np.testing.assert_allclose(w, 1.0)


def test_calibrate_bad_input_is_one_line(tmp_path):
    bad = tmp_path / "bad.csv"
    pd.DataFrame({"time_utc": ["2014-01-01 00:00:00"], "turbine": ["R80711"]}).to_csv(bad)
    proc = subprocess.run([sys.executable, "-m", "casadi_wake", "calibrate", "--scada", str(bad),
                           "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "power_kw" in proc.stderr


def test_table_command(tmp_path):
    cfg = tmp_path / "t.toml"
    cfg.write_text('[farm]\ngrid = {rows = 1, cols = 2, spacing_d = 5.0}\n'
                   '[data]\nsource = "prescribed"\n'
                   '[bins]\nspeeds_ms = [8.0]\ndirections_deg = [265.0, 270.0, 275.0]\n'
                   '[table]\nstrategies = ["a0_det", "a2.5_det"]\n')
    out = tmp_path / "o"
    assert main(["table", "--config", str(cfg), "--out", str(out), "--scheduler", "inprocess",
                 "--no-progress"]) == 0
    tab = pd.read_parquet(out / "table.parquet")
    assert len(tab) == 2 * 3 * 2 and tab.success.all()
    assert (out / "setpoints_vs_direction.png").exists()
    # a second run without --resume refuses to mix, with --resume reuses every bin
    assert main(["table", "--config", str(cfg), "--out", str(out), "--scheduler", "inprocess",
                 "--no-progress"]) == 2
    assert main(["table", "--config", str(cfg), "--out", str(out), "--scheduler", "inprocess",
                 "--no-progress", "--resume"]) == 0
    assert '"computed": 0' in (out / "run.json").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text("[tabel]\n")
    proc = subprocess.run([sys.executable, "-m", "casadi_wake", "table", "--config", str(bad),
                           "--out", str(tmp_path / "b")], capture_output=True, text=True)
    assert proc.returncode == 2 and "tabel" in proc.stderr and "Traceback" not in proc.stderr


def test_case_study_command(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("model: {power_exponent: 2.0}\n"
                   "bins: {speeds_ms: [7.0], directions_deg: [325.0, 330.0, 335.0, 340.0]}\n"
                   "table: {strategies: [a0_det, a0_param]}\n"
                   "case_study: {name: lhb, train: ['2014-01-01', '2014-06-01'], "
                   "test: ['2014-06-01', '2014-09-01'], sector_deg: [325.0, 340.0], "
                   "max_test_samples: 80}\n")
    out = tmp_path / "out"
    assert main(["case-study", "--config", str(cfg), "--out", str(out),
                 "--scheduler", "inprocess"]) == 0
    summ = pd.read_csv(out / "lhb" / "summary.csv")
    assert list(summ.strategy) == ["a0_det", "a0_param"]
    assert (out / "lhb" / "table1.md").exists() and (out / "metadata.json").exists()
    assert not (out / ".casadi-wake-partial").exists() and (out / "manifest.json").exists()


@pytest.mark.slow
def test_demo_quick(tmp_path):
    assert main(["demo", "--quick", "--out", str(tmp_path), "--scheduler", "inprocess"]) == 0
    text = (tmp_path / "summary.md").read_text()
    assert "Table 1 analogue" in text and "a0_param" in text
    for name in ("flow_aligned.png", "flow_optimised.png", "metadata.json",
                 "la_haute_borne/time_averaged_power.png",
                 "la_haute_borne/table/table.parquet", "energy/aep.csv", "energy/table.csv"):
        assert (tmp_path / name).exists()
    # the energy section reports the AEP gain in MWh/yr, from the energy table's own file
    aep = pd.read_csv(tmp_path / "energy" / "aep.csv")
    assert "MWh/yr" in text and set(aep.strategy) == {"a0_det", "a0_param"}
    assert (aep.aep_baseline_mwh > 0).all() and np.isfinite(aep.aep_gain_mwh).all()
    best = aep.loc[aep.aep_gain_mwh.idxmax()]
    assert f"{best.aep_gain_mwh:+,.0f} MWh/yr" in text


def test_verbosity_flags(tmp_path, capsys):
    """-q: no result text and no messages; -v: debug messages with timings on stderr."""
    cfg = tmp_path / "t.toml"
    cfg.write_text('[farm]\ngrid = { rows = 1, cols = 2, spacing_d = 7.0 }\n[data]\n'
                   'source = "prescribed"\n[bins]\nspeeds_ms = [8.0]\n'
                   'directions_deg = [270.0]\n[table]\nstrategies = ["a0_det"]\n')
    assert main(["table", "-q", "--config", str(cfg), "--out", str(tmp_path / "q"),
                 "--scheduler", "inprocess"]) == 0
    out = capsys.readouterr()
    assert out.out == "" and "wrote" not in out.err
    assert main(["-v", "table", "--config", str(cfg), "--out", str(tmp_path / "v"),
                 "--scheduler", "inprocess"]) == 0
    out = capsys.readouterr()
    assert "a0_det" in out.out and "ms]: wrote" in out.err
    with pytest.raises(SystemExit):
        main(["table", "-q", "-v", "--config", str(cfg), "--out", str(tmp_path / "x")])


def test_closed_loop_command(tmp_path):
    assert main(["closed-loop", "--out", str(tmp_path), "--hours", "0.35", "--plant", "model",
                 "--controllers", "aligned", "deterministic", "stochastic_conditions",
                 "stochastic_parameters", "--no-progress"]) == 0
    er = pd.read_csv(tmp_path / "energy_ratio.csv")
    assert set(er.controller) == {"aligned", "deterministic", "stochastic_conditions",
                                  "stochastic_parameters"}
    assert len(er) == 12 and (tmp_path / "setpoints_deterministic.png").exists()
    assert len(pd.read_csv(tmp_path / "robustness.csv")) == 9


@pytest.mark.slow
def test_closed_loop_sweep_flags(tmp_path):
    """--turbulence-intensity, --periods, --controllers and several plants: one paired row per
    plant, TI, metric and pair; the peers beside the package's controllers."""
    pytest.importorskip("floris")
    assert main(["closed-loop", "--out", str(tmp_path), "--hours", "0.25", "--plant", "model",
                 "floris-cc", "--turbulence-intensity", "0.06", "0.1", "--periods", "7.5",
                 "--controllers", "aligned", "stochastic_parameters", "floris_table", "oracle",
                 "--no-progress"]) == 0
    paired = pd.read_csv(tmp_path / "paired.csv")
    for col in ("plant", "turbulence_intensity", "metric", "controller", "versus",
                "diff_pct_mean", "diff_pct_ci_low", "n_seeds"):
        assert col in paired
    assert set(paired.plant) == {"model", "floris-cc"}
    assert set(paired.turbulence_intensity) == {0.06, 0.1}
    assert set(paired.metric) == {"energy", "energy_ratio"}
    assert set(paired.period_min) == {7.5}
    vs_table = paired[(paired.controller == "stochastic_parameters")
                      & (paired.versus == "floris_table")]
    assert len(vs_table) == 2 * 2 * 2
    updates = pd.read_csv(tmp_path / "updates.csv")
    assert {"predicted_gain_pct", "realised_gain_pct", "kw", "deflection_gain"} <= set(updates)
    assert (tmp_path / "filter_trajectory.png").exists()
    assert (tmp_path / "predicted_vs_realised.png").exists()
    text = (tmp_path / "summary.md").read_text()
    assert "floris-cc" in text and "cumulative-curl" in text and "oracle" in text


@pytest.mark.slow
def test_aep_study_quick(tmp_path):
    """Smoke run of the AEP study: both farms, both evaluating models, one row each."""
    import importlib.util
    from pathlib import Path

    pytest.importorskip("floris")
    path = Path(__file__).resolve().parents[1] / "studies" / "aep_study.py"
    spec = importlib.util.spec_from_file_location("aep_study", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--quick", "--out", str(tmp_path), "--scheduler", "inprocess"]) == 0
    res = pd.read_csv(tmp_path / "aep.csv")
    assert set(res.farm) == {"La Haute Borne", "3x3 NREL 5 MW, 7 D", "3x3 IEA 15 MW, 7 D"}
    assert res.groupby(["farm", "strategy"]).model.nunique().eq(2).all()
    assert "floris_sr" in set(res.strategy)
    # the zero-yaw AEP is the same set-points in both models: they agree within 10 %
    res["side"] = np.where(res.model == "casadi-wake", "ours", "floris")
    base = res.groupby(["farm", "side"]).aep_baseline_mwh.first().unstack()
    assert ((base.ours / base.floris - 1).abs() < 0.1).all()
    # FLORIS's turbines with its rotor averaging: the free stream agrees within 0.05 %
    free = res.groupby(["farm", "side"]).aep_free_stream_mwh.first().unstack()
    for farm in ("3x3 NREL 5 MW, 7 D", "3x3 IEA 15 MW, 7 D"):
        assert abs(free.ours[farm] / free.floris[farm] - 1) < 5e-4
    text = (tmp_path / "summary.md").read_text()
    assert "side by side" in text and "free stream (no wakes)" in text


def test_floris_farm_to_table_example_quick(tmp_path, capsys):
    """The FLORIS user's path from Python: the YAML's farm to a table, its AEP in both models
    at the same free stream, and a df_opt that FLORIS itself runs."""
    import importlib.util
    from pathlib import Path

    pytest.importorskip("floris")
    path = Path(__file__).resolve().parents[1] / "examples" / "floris_farm_to_table.py"
    spec = importlib.util.spec_from_file_location("floris_farm_to_table", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--quick", "--out", str(tmp_path / "o")]) == 0
    aep = pd.read_csv(tmp_path / "o" / "aep.csv")
    assert set(aep.model) == {"casadi-wake", "FLORIS", "FLORIS (bin centres)"}
    free = aep.groupby("model").aep_free_stream_mwh.first()
    assert abs(free["casadi-wake"] / free["FLORIS"] - 1) < 5e-4
    df_opt = mod.load_df_opt(tmp_path / "o" / "table_floris.csv", "a0_det")
    assert len(df_opt) == 3 and df_opt.yaw_angles_opt.map(len).eq(6).all()
    assert "loaded in FLORIS" in capsys.readouterr().out


def test_closed_loop_peer_cache_flag(tmp_path, capsys):
    """--peer-cache DIR: a second study reads the aligned run from DIR (runs.csv says so); a
    file in its place is refused in one line before any work."""
    args = ["closed-loop", "--hours", "0.25", "--plant", "model", "--periods", "7.5",
            "--controllers", "aligned", "deterministic", "--no-progress",
            "--peer-cache", str(tmp_path / "peers")]
    assert main(args + ["--out", str(tmp_path / "a")]) == 0
    assert main(args + ["--out", str(tmp_path / "b")]) == 0
    runs = pd.read_csv(tmp_path / "b" / "runs.csv").set_index("controller")
    assert runs.from_peer_cache.to_dict() == {"aligned": True, "deterministic": False}
    capsys.readouterr()
    (tmp_path / "file").write_text("x")
    assert main(args[:-1] + [str(tmp_path / "file"), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert f"--peer-cache {tmp_path / 'file'}: is a file, not a folder" in err
    assert "Traceback" not in err and not (tmp_path / "c").exists()
