"""Fast smoke runs of the benchmark scripts (the timings themselves live in results/)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_bench_scaling_smoke(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_scaling.py"),
                           "--sizes", "9", "--no-floris", "--grid-sizes", "9", "--out",
                           str(tmp_path)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    data = json.loads((tmp_path / "scaling.json").read_text())
    cases = data["cases"]
    assert {(c["scenarios"], c["hessian"]) for c in cases} == {
        (1, "limited-memory"), (1, "exact"), (9, "limited-memory"), (9, "exact")}
    for c in cases:
        assert c["cold_success"] and c["warm_success"] and c["peak_rss_mb"] > 0
        assert c["pairs_pruned"] <= c["pairs_dense"] == 36
    # the two Hessians reach the same optimum
    gains = {c["hessian"]: c["gain"] for c in cases if c["scenarios"] == 9}
    assert abs(gains["exact"] - gains["limited-memory"]) < 1e-5
    assert (tmp_path / "scaling.md").is_file() and (tmp_path / "scaling.png").is_file()
    # the robustness grid, both settings: 2 x 2 scenario counts x 3 exponents x 8 cells
    grid = data["grid"]
    assert len(grid) == 96 and {r["settings"] for r in grid} == {"current", "previous"}
    assert all(r["success"] for r in grid if r["settings"] == "current")
    assert "Robustness grid" in (tmp_path / "scaling.md").read_text()


def test_bench_model_smoke(tmp_path):
    """The core-model benchmark runs end to end (2 repeats; peers if installed) and reports
    the pruned pair count of the 2,500-condition batch."""
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_model.py"),
                           "--repeats", "2", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode in (0, 1), proc.stderr[-2000:]      # 1: a target missed
    res = json.loads((tmp_path / "model.json").read_text())["results"]
    a = res["A_3x3_5D_S2500"]["ours"]
    assert a["graph_pairs"] < a["dense_pairs"] == 36
    assert a["turbine_powers_api_s"] > 0 and (tmp_path / "model.md").is_file()


def test_bench_setpoints_smoke(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_setpoints.py"),
                           "--repeats", "1", "--no-floris", "--no-jit", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    res = json.loads((tmp_path / "setpoints.json").read_text())["results"]
    assert all(r["ours"]["success"] for r in res.values())
    robust = res["3x3_5D_robust_405"]["ours"]
    assert robust["pruned"] and robust["graph_pairs"] < 36
    assert (tmp_path / "setpoints.md").is_file()


@pytest.mark.slow
def test_mutation_check_catches_every_blind_spot(tmp_path):
    """The tests issue's seven one-line bugs, each applied alone to a copy of src/: the suite's
    independent checks catch every one (tools/mutation_check.py)."""
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "mutation_check.py"),
                           "--out", str(tmp_path / "m.md")], capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    text = (tmp_path / "m.md").read_text()
    assert text.count("| caught |") == 7 and "NOT CAUGHT" not in text and "not applied" not in text


def test_bench_oracle_smoke(tmp_path):
    """The oracle-stride benchmark end to end on a short inflow: every stride's gain is the
    energy ratio of two runs of the same seed, and the plant's per-call cost is positive."""
    pytest.importorskip("floris")
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_oracle.py"),
                           "--seeds", "1", "--hours", "0.25", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    data = json.loads((tmp_path / "oracle.json").read_text())["results"]
    assert [r["stride_s"] for r in data["runs"]] == [30, 60, 90]
    assert all(c["call_s"] > c["set_s"] > 0 for c in data["plant_costs"])
    assert "stride (s)" in (tmp_path / "oracle.md").read_text()


def test_bench_sweep_smoke(tmp_path):
    """The sweep benchmark reruns a finished study's plant with its peer cache: the peers are
    reused and every run's energy equals the reference's."""
    from casadi_wake.closedloop.study import run_study

    cache, ref = tmp_path / "peers", tmp_path / "ref"
    run_study(ref, dict(hours=0.25, periods_min=[7.5], controllers=["aligned", "deterministic"],
                        plant="model"), progress=False, peer_cache=cache)
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_sweep.py"),
                           "--peer-cache", str(cache), "--reference", str(ref), "--workers", "1",
                           "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = json.loads((tmp_path / "out" / "sweep.json").read_text())["results"]
    assert [(r["plant"], r["runs"], r["reused"], r["matched_runs"]) for r in rows] == [
        ("model", 2, 1, 2)]
    assert rows[0]["max_energy_rel_diff"] == 0.0
    assert "yes, every run" in (tmp_path / "out" / "sweep.md").read_text()


def test_bench_bounds_smoke(tmp_path):
    """The oracle's decomposition on a finished study's set-up: the aligned rerun must equal the
    reference (else it refuses, exit 1), the new controllers' gains are written per seed, and a
    second run resumes from the finished parts without computing anything."""
    from casadi_wake.closedloop.study import run_study

    ref = tmp_path / "ref"
    run_study(ref, dict(hours=0.25, periods_min=[7.5], controllers=["aligned", "oracle"],
                        plant="model"), progress=False)
    cmd = [sys.executable, str(ROOT / "studies" / "closed_loop_bounds.py"), "--reference",
           str(ref), "--workers", "1", "--out", str(tmp_path / "out")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    import pandas as pd

    rows = pd.read_csv(tmp_path / "out" / "bounds.csv")
    assert len(rows) == 1 and rows.seed.tolist() == [0]
    for c in ("oracle_aligned", "causal_plant", "oracle"):
        assert np.isfinite(rows[f"gain_{c}_pct"]).all()
    assert rows.gain_floris_table_pct.isna().all()          # not in the reference: blank
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and "1 already done" in again.stdout
    assert "seed 0: done" not in again.stdout
    # a reference whose aligned energy is not this set-up's is refused
    runs = pd.read_csv(ref / "runs.csv")
    runs.loc[runs.controller == "aligned", "energy"] *= 1.01
    runs.to_csv(ref / "runs.csv", index=False)
    bad = subprocess.run(cmd[:-2] + ["--out", str(tmp_path / "out2")], capture_output=True,
                         text=True, timeout=600)
    assert bad.returncode == 1 and "aligned energies differ" in bad.stderr
    # a reference with another inflow is refused before any work
    original = (ref / "metadata.json").read_text()
    meta = json.loads(original)
    meta["config"]["inflow"]["mean_direction_deg"] = 250.0
    (ref / "metadata.json").write_text(json.dumps(meta))
    other = subprocess.run(cmd[:-2] + ["--out", str(tmp_path / "out3")], capture_output=True,
                           text=True, timeout=600)
    assert other.returncode == 2 and "inflow mean_direction_deg = 250.0" in other.stderr
    assert not (tmp_path / "out3").exists()
    (ref / "metadata.json").write_text(original)
    # a folder holding a user's summary.md is refused before any work, the file kept
    mine = tmp_path / "user"
    mine.mkdir()
    (mine / "summary.md").write_text("my notes\n")
    refused = subprocess.run(cmd[:-2] + ["--out", str(mine)], capture_output=True, text=True,
                             timeout=600)
    assert refused.returncode == 2 and "not written by bench_bounds" in refused.stderr
    assert (mine / "summary.md").read_text() == "my notes\n"
    assert not (mine / "parts").exists()


@pytest.mark.parametrize("stem, script", [("model", "bench_model.py"),
                                          ("calibration", "bench_calibration.py")])
def test_a_benchmark_never_replaces_a_file_it_did_not_write(tmp_path, stem, script):
    """The shared harness refuses, before any work, an --out whose <stem>.json is not this
    package's or whose <stem>.md stands without it (one line, exit 2, nothing changed)."""
    (tmp_path / f"{stem}.json").write_text('{"mine": true}')
    (tmp_path / f"{stem}.md").write_text("my notes")
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), "--out",
                           str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert f"{stem}.json was not written by casadi-wake" in proc.stderr
    assert (tmp_path / f"{stem}.md").read_text() == "my notes"
    (tmp_path / f"{stem}.json").unlink()
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), "--out",
                           str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and f"{stem}.md is there without" in proc.stderr
