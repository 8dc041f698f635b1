"""Property-based: random malformed configurations and SCADA tables fed to the CLI give either
a one-line error with exit code 2 and no output folder, or a complete, valid output set —
never a traceback, never a half-written folder; and whatever an --out folder holds (nothing,
user files, another command's result, an unfinished or a live run, an own result), no flag
makes a command change or remove a user's file."""

import contextlib
import io
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from casadi_wake.cli.main import main
from casadi_wake.data.scada import shipped_path
from helpers import toml_text

BASE = {"farm": {"grid": {"rows": 1, "cols": 2, "spacing_d": 5.0, "diameter_m": 100.0}},
        "data": {"source": "prescribed", "kw": 0.05, "sigma0": 0.25},
        "bins": {"speeds_ms": [8.0], "directions_deg": [265.0, 270.0, 275.0]},
        "table": {"strategies": ["a0_det"]}}
KEYS = [("farm", "grid"), ("farm", "layout"), ("model", "ct"), ("model", "power_exponent"),
        ("model", "superposition"), ("model", "footprint"), ("model", "negative_kw"),
        ("data", "source"), ("data", "kw"), ("data", "sigma0"), ("data", "n_scenarios"),
        ("data", "time_range"), ("data", "scada"), ("bins", "speeds_ms"),
        ("bins", "speed_half_width_ms"), ("bins", "directions_deg"),
        ("bins", "direction_half_width_deg"), ("table", "strategies"),
        ("table", "yaw_bounds_deg"), ("table", "yaw_error"), ("table", "yaw_error_nodes"),
        ("table", "rate_aware_step_limit_deg"), ("case_study", "train"), ("seed", None),
        ("bogus", None), ("bins", "bogus"), ("model", "jit")]
SCALARS = st.one_of(st.integers(-3, 4), st.floats(allow_nan=True, allow_infinity=True,
                                                   width=32),
                    st.sampled_from(["", "x", "a0_det", "a0_param", "calibration", "linear",
                                     "allow", "2014-01-01", "nan", "from_bins", "none"]),
                    st.booleans())
VALUES = st.one_of(SCALARS, st.lists(SCALARS, max_size=3),
                   st.dictionaries(st.sampled_from(["rows", "cols", "spacing_d", "mean_deg",
                                                    "sd_deg", "name", "x"]), SCALARS,
                                   max_size=3))


def examples(n: int) -> int:
    """``n`` examples, times ``FUZZ_SCALE`` (a wider local search; CI keeps 1)."""
    return n * max(1, int(os.environ.get("FUZZ_SCALE", "1")))


def run(argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv)
    return rc, err.getvalue()


def check_outcome(rc, err, out: Path, required):
    assert "Traceback" not in err
    assert not (out / ".casadi-wake-partial").exists(), "unfinished work is left"
    if rc == 0:
        for name in required:
            assert (out / name).exists(), f"{name} missing from a successful run"
    else:
        assert rc == 2, err
        lines = [ln for ln in err.strip().splitlines() if "WARNING" not in ln]
        assert len(lines) == 1 and "error" in lines[0], err
        assert not out.exists()


VALID = {("model", "ct"): [0.5, 0.8], ("model", "power_exponent"): [1.0, 3.0],
         ("model", "superposition"): ["linear"], ("model", "footprint"): [False],
         ("model", "negative_kw"): ["clip", "error"], ("data", "kw"): [0.03, 0.1],
         ("data", "sigma0"): [0.3], ("bins", "speeds_ms"): [[6.0, 8.0], [7.0]],
         ("bins", "directions_deg"): [[0.0, 359.5], [270.0]],
         ("bins", "direction_half_width_deg"): [5.0], ("table", "yaw_bounds_deg"): [[-20, 20]],
         ("table", "yaw_error"): ["none", {"mean_deg": 1.0, "sd_deg": 2.0}],
         ("table", "yaw_error_nodes"): [1, 3], ("table", "rate_aware_step_limit_deg"): [5.0],
         ("table", "strategies"): [["a0_det", "a5_det"]], ("seed", None): [3],
         ("model", "jit"): [False], ("case_study", "train"): [["2014-02-01", "2014-03-01"]]}


@st.composite
def change(draw):
    key = draw(st.sampled_from(KEYS))
    if key in VALID and draw(st.booleans()):
        return key, draw(st.sampled_from(VALID[key]))
    return key, draw(VALUES)


@settings(max_examples=examples(40), deadline=None, suppress_health_check=list(HealthCheck))
@given(changes=st.lists(change(), min_size=1, max_size=3), as_yaml=st.booleans())
def test_random_configs(changes, as_yaml):
    cfg = {k: dict(v) for k, v in BASE.items()}
    for (section, key), value in changes:
        if key is None:
            cfg[section] = value
        else:
            if not isinstance(cfg.get(section), dict):
                cfg[section] = {}
            cfg[section][key] = value
    tmp = Path(tempfile.mkdtemp())
    try:
        if as_yaml:
            path = tmp / "c.yaml"
            path.write_text(yaml.safe_dump(cfg))
        else:
            path = tmp / "c.toml"
            try:
                path.write_text(toml_text(cfg))
            except Exception:     # a value TOML cannot hold: YAML carries it instead
                path = tmp / "c.yaml"
                path.write_text(yaml.safe_dump(cfg))
        out = tmp / "out"
        rc, err = run(["table", "--config", str(path), "--out", str(out), "--scheduler",
                       "inprocess", "--no-progress"])
        check_outcome(rc, err, out, ["table.csv", "table.parquet", "metadata.json", "run.json",
                                     "setpoints_vs_direction.png"])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


SCADA = pd.read_csv(shipped_path(), nrows=4 * 144 * 4)
COLUMNS = list(SCADA.columns)


@st.composite
def mutations(draw):
    kind = draw(st.sampled_from(["set", "drop", "duplicate", "delete_rows", "rename_turbine",
                                 "truncate", "shuffle", "junk_column", "set_rows"]))
    col = draw(st.sampled_from(COLUMNS))
    value = draw(st.one_of(st.sampled_from([np.nan, np.inf, -np.inf, -1.0, 0.0, 1e9, "x", ""]),
                           st.floats(-1e3, 1e3)))
    frac = draw(st.floats(0.0, 1.0))
    return kind, col, value, frac


@pytest.mark.slow
@settings(max_examples=examples(25), deadline=None, suppress_health_check=list(HealthCheck))
@given(muts=st.lists(mutations(), min_size=1, max_size=3))
def test_random_scada(muts):
    df = SCADA.copy()
    truncate = None
    for kind, col, value, frac in muts:
        n = max(1, int(frac * len(df))) if len(df) else 0
        if kind == "set":
            df[col] = value
        elif kind == "set_rows" and len(df) and col in df:
            df = df.astype({col: object})
            df.loc[df.index[:n], col] = value
        elif kind == "drop":
            df = df.drop(columns=col, errors="ignore")
        elif kind == "duplicate":
            df = pd.concat([df, df.iloc[:n]], ignore_index=True)
        elif kind == "delete_rows":
            df = df.iloc[n:]
        elif kind == "rename_turbine" and "turbine" in df:
            df = df.astype({"turbine": object})
            df.loc[df.index[:n], "turbine"] = "R99999"
        elif kind == "shuffle":
            df = df.sample(frac=1.0, random_state=int(1000 * frac))
        elif kind == "junk_column":
            df["junk"] = value
        elif kind == "truncate":
            truncate = frac
    tmp = Path(tempfile.mkdtemp())
    try:
        path = tmp / "s.csv"
        df.to_csv(path, index=False)
        if truncate is not None:
            raw = path.read_bytes()
            path.write_bytes(raw[: int(truncate * len(raw))])
        out = tmp / "out"
        rc, err = run(["calibrate", "--scada", str(path), "--out", str(out), "--no-figures"])
        check_outcome(rc, err, out, ["bins.csv", "scenarios.csv", "conditions.csv", "qc.csv",
                                     "northing.csv", "summary.md", "metadata.json"])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# ------------------------------------------------------------------------- --out states
OUT_STATES = ("absent", "empty", "user files", "foreign result", "unfinished", "locked",
              "own result", "own result + user file")


def _make_state(out: Path, state: str):
    import json as _json

    from casadi_wake.runs.outputs import FolderLock, OutputSet

    if state == "absent":
        return None
    out.mkdir()
    if state == "user files":
        (out / "notes.txt").write_text("mine")
        (out / "table.csv").write_text("my,table\n")
    if state == "foreign result":
        (out / "runs.csv").write_text("x\n")
        (out / "manifest.json").write_text(_json.dumps(
            {"package": "casadi-wake", "command": "closed-loop", "files": {"runs.csv": ""}}))
    if state == "unfinished":            # a real run that failed after storing its bins
        from unittest import mock

        with mock.patch("casadi_wake.plots.figures.plot_table", side_effect=OSError("disk full")):
            assert run(["table", "--config", str(OWN_CFG), "--out", str(out), "--scheduler",
                        "inprocess", "--no-progress"])[0] == 2
        assert (out / ".casadi-wake-partial" / "bins").is_dir()
    if state in ("own result", "own result + user file", "locked"):
        assert run(["table", "--config", str(OWN_CFG), "--out", str(out), "--scheduler",
                    "inprocess", "--no-progress"])[0] == 0
    if state == "own result + user file":
        (out / "notes.txt").write_text("mine")
    if state == "locked":
        return FolderLock(out).acquire()
    return None


OWN_CFG = Path(tempfile.mkdtemp(prefix="cw-fuzz-")) / "own.toml"
OWN_CFG.write_text(toml_text(BASE))


@settings(max_examples=examples(60), deadline=None, suppress_health_check=list(HealthCheck))
@given(state=st.sampled_from(OUT_STATES),
       flags=st.sampled_from([[], ["--resume"], ["--restart"], ["--overwrite"],
                              ["--resume", "--overwrite"]]))
def test_out_states_never_lose_a_users_file(state, flags):
    """Whatever the folder holds and whatever the flags: a user's file is never changed or
    removed, a refusal is one line with exit code 2 and leaves the folder as it was, and a
    success is a complete result with its manifest."""
    tmp = Path(tempfile.mkdtemp())
    lock = None
    try:
        out = tmp / "out"
        lock = _make_state(out, state)
        mine = ["notes.txt"] + (["table.csv"] if state == "user files" else []) + (
            ["runs.csv"] if state == "foreign result" else [])
        user = {out / n: (out / n).read_bytes() for n in mine if (out / n).is_file()}
        if state in ("user files", "foreign result"):
            before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
        rc, err = run(["table", "--config", str(OWN_CFG), "--out", str(out), "--scheduler",
                       "inprocess", "--no-progress"] + flags)
        assert "Traceback" not in err
        for p, data in user.items():
            assert p.exists() and p.read_bytes() == data, f"{p.name} changed ({state})"
        expect_ok = {"absent": True, "empty": True, "user files": False,
                     "foreign result": False, "locked": False,
                     "unfinished": bool({"--resume", "--restart"} & set(flags)),
                     "own result": bool({"--overwrite", "--resume"} & set(flags)),
                     "own result + user file": bool({"--overwrite", "--resume"} & set(flags))
                     }[state]
        if "--resume" in flags and "--restart" in flags:
            expect_ok = False
        if expect_ok:
            assert rc == 0, (state, flags, err)
            assert (out / "table.csv").exists() and (out / "manifest.json").exists()
            assert not (out / ".casadi-wake-partial").exists()
        else:
            lines = [ln for ln in err.strip().splitlines() if "WARNING" not in ln]
            assert rc == 2 and len(lines) == 1 and "error" in lines[0], (state, flags, err)
            if state in ("user files", "foreign result"):
                assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    finally:
        if lock is not None:
            lock.release()
        shutil.rmtree(tmp, ignore_errors=True)
