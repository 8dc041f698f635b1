"""Fast smoke runs of the benchmark scripts (the timings themselves live in results/)."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_bench_scaling_smoke(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_scaling.py"),
                           "--sizes", "9", "--no-floris", "--out", str(tmp_path)],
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
