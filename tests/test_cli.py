"""Smoke tests of every command (run in-process, fast)."""

import subprocess
import sys

import pandas as pd
import pytest

from casadi_wake.cli import main


def test_demo_writes_outputs(tmp_path):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    for name in ("summary.md", "flow_aligned.png", "flow_steered.png", "turbine_powers.csv",
                 "metadata.json"):
        assert (tmp_path / name).stat().st_size > 0
    table = pd.read_csv(tmp_path / "turbine_powers.csv")
    assert set(table["case"]) == {"aligned", "steered"}
    aligned = table[table.case == "aligned"].set_index("turbine")["power"]
    assert aligned["T1"] == pytest.approx(1.0) and aligned["T2"] < 0.6


def test_help_for_every_command():
    for argv in (["--help"], ["demo", "--help"]):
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

    path = Path(__file__).resolve().parents[1] / "examples" / "compare_optimizers.py"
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
