"""Inputs read wrongly or without bound (issue 34): each is refused in one line naming the
file, key and value, before any work, or read as the user meant it."""

import contextlib
import io
import subprocess
import sys

import pandas as pd
import pytest

from casadi_wake.cli.main import _error_text, _interrupt_line, main
from casadi_wake.data.scada import _parse_times, read_scada, shipped_path
from helpers import toml_text

TINY = {"farm": {"grid": {"rows": 1, "cols": 2, "spacing_d": 5.0, "diameter_m": 100.0}},
        "data": {"source": "prescribed", "kw": 0.05, "sigma0": 0.25},
        "bins": {"speeds_ms": [8.0], "directions_deg": [265.0, 270.0, 275.0]},
        "table": {"strategies": ["a0_det"]}}


def run(argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv)
    return rc, err.getvalue().strip()


def cli(argv, cwd, timeout=120):
    """A fresh ``casadi-wake`` process (a hang fails the test instead of the suite)."""
    r = subprocess.run([sys.executable, "-m", "casadi_wake", *argv], cwd=cwd,
                       capture_output=True, text=True, timeout=timeout)
    return r.returncode, r.stderr.strip()


def bomb(levels: int = 9) -> list[str]:
    lines = ['l0: &l0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, levels):
        lines.append(f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]")
    return lines


# ---------------------------------------------------------------------------- 10, 11 YAML
def test_a_yaml_alias_bomb_in_a_config_is_refused_at_once(tmp_path):
    f = tmp_path / "bomb.yaml"
    f.write_text("data:\n  source: prescribed\n" + "\n".join(bomb()) + "\n")
    rc, err = cli(["table", "--config", str(f), "--out", "o"], tmp_path, timeout=60)
    assert rc == 2 and "aliases" in err and "bomb.yaml" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_a_yaml_alias_bomb_in_a_floris_input_is_refused_before_floris_reads_it(tmp_path):
    import yaml

    from casadi_wake.bridges.floris import floris_input_dict

    d = floris_input_dict("defaults")
    d["farm"]["layout_x"] = "HERE"
    text = "\n".join(bomb()) + "\n" + yaml.safe_dump(d).replace("layout_x: HERE",
                                                                  "layout_x: *l8")
    (tmp_path / "farm.yaml").write_text(text)
    rc, err = cli(["closed-loop", "--floris", "farm.yaml", "--hours", "0.25", "--out", "o"],
                  tmp_path, timeout=60)
    assert rc == 2 and "FLORIS input" in err and "aliases" in err, err
    assert not (tmp_path / "o").exists()


def test_a_config_far_too_large_is_refused_by_its_size(tmp_path):
    f = tmp_path / "big.yaml"
    with open(f, "w") as fh:
        fh.write("data:\n  source: prescribed\n")
        fh.write(("# " + "x" * 98 + "\n") * 50_000)        # 5 MB of comments
    rc, err = run(["table", "--config", str(f), "--out", str(tmp_path / "o")])
    assert rc == 2 and "MB" in err and "big.yaml" in err, err


def test_a_duplicate_yaml_key_is_refused_naming_it(tmp_path):
    f = tmp_path / "dup.yaml"
    f.write_text("data:\n  source: prescribed\n  kw: 0.05\n  kw: 0.08\n")
    rc, err = run(["table", "--config", str(f), "--out", str(tmp_path / "o")])
    assert rc == 2 and "the key kw appears twice" in err and "lines 3 and 4" in err, err


def test_yaml_merge_keys_and_shared_anchors_stay_allowed(tmp_path):
    from casadi_wake._util.safe_yaml import check_yaml

    check_yaml("base: &b {kw: 0.05}\ndata:\n  <<: *b\n  source: prescribed\n", "x")
    check_yaml("a: &a [1, 2]\nb: *a\nc: *a\n", "x")


def test_a_toml_config_with_a_byte_order_mark_is_read(tmp_path):
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf" + toml_text(TINY).encode())
    rc, err = run(["table", "--config", str(f), "--out", str(tmp_path / "o"), "--scheduler",
                   "inprocess", "--no-progress"])
    assert rc == 0, err


# ---------------------------------------------------------------------------- 12-14 SCADA
def _two_months():
    df = pd.read_csv(shipped_path())
    return df[df.time_utc < "2014-03-01"].copy()


def test_day_month_time_stamps_are_refused_unless_their_format_is_given(tmp_path):
    df = _two_months()
    t = pd.to_datetime(df.time_utc)
    df["time_utc"] = t.dt.strftime("%d/%m/%Y %H:%M")
    df.to_csv(tmp_path / "dm.csv", index=False)
    rc, err = run(["calibrate", "--scada", str(tmp_path / "dm.csv"), "--out",
                   str(tmp_path / "o"), "--no-figures"])
    assert rc == 2 and "--time-format" in err and "not ISO 8601" in err, err
    assert not (tmp_path / "o").exists()
    got = _parse_times(df.time_utc, "UTC", "%d/%m/%Y %H:%M")
    assert (got == t.dt.tz_localize("UTC").reset_index(drop=True)).all()
    assert got.dt.month.max() == 2 and got.dt.day.max() == 31


def test_a_time_format_that_cannot_be_a_date_is_refused(tmp_path):
    rc, err = run(["calibrate", "--out", str(tmp_path / "o"), "--time-format", "%H:%M"])
    assert rc == 2 and "--time-format" in err and "year, month and day" in err, err


def test_power_in_watts_is_refused_naming_the_column(tmp_path):
    df = _two_months()
    df["power_kw"] *= 1000.0
    df.to_csv(tmp_path / "w.csv", index=False)
    rc, err = run(["calibrate", "--scada", str(tmp_path / "w.csv"), "--out",
                   str(tmp_path / "o"), "--no-figures"])
    assert rc == 2 and "SCADA column power_kw" in err and "rated power" in err, err
    assert not (tmp_path / "o").exists()


def test_date_only_stamps_are_read_in_the_given_zone():
    got = _parse_times(pd.Series(["2014-01-01", "2014-07-01"]), "Europe/Paris")
    assert got.tolist() == [pd.Timestamp("2013-12-31 23:00", tz="UTC"),
                            pd.Timestamp("2014-06-30 22:00", tz="UTC")]
    exact = _parse_times(pd.Series(["2014-01-01 10:00-01:00"]), "Europe/Paris")
    assert exact.tolist() == [pd.Timestamp("2014-01-01 11:00", tz="UTC")]


def test_iso_stamps_of_the_shipped_file_are_read_as_before():
    raw = pd.read_csv(shipped_path(), nrows=50)
    got = read_scada(raw).time
    want = pd.to_datetime(raw.time_utc, utc=True).sort_values().to_numpy()
    assert (got.sort_values().to_numpy() == want).all()


# ------------------------------------------------------------------------ 9, 15 closed loop
def test_a_period_below_two_seconds_is_refused_before_any_folder(tmp_path):
    out = tmp_path / "cl"
    rc, err = run(["closed-loop", "--periods", "1e-6", "--plant", "model", "--hours", "0.25",
                   "--out", str(out)])
    assert rc == 2 and "--periods" in err and "2 s" in err, err
    assert not out.exists()


@pytest.mark.slow
def test_the_model_plant_with_aligned_alone_runs(tmp_path):
    rc, err = run(["closed-loop", "--plant", "model", "--hours", "0.3", "--controllers",
                   "aligned", "--out", str(tmp_path / "cl"), "--no-progress"])
    assert rc == 0, err
    assert (tmp_path / "cl" / "summary.md").exists()


# ------------------------------------------------------------------------------ small ones
def test_loopback_is_parsed_as_an_address():
    from casadi_wake.runs.dask import _is_loopback

    assert _is_loopback("tcp://127.0.0.1:8786") and _is_loopback("tcp://127.3.4.5:1")
    assert _is_loopback("tcp://[::1]:8786") and _is_loopback("localhost:8786")
    assert not _is_loopback("tcp://127.evil.example:8786")
    assert not _is_loopback("tcp://10.0.0.1:8786")


def test_a_websocket_scheduler_is_not_called_plain_tcp(caplog):
    import logging

    from casadi_wake.runs import dask as engine

    engine._WARNED.clear()
    with caplog.at_level(logging.WARNING):
        engine._warn_if_open("wss://farm.example:8786")
        engine._warn_if_open("tcp://127.evil.example:8786")
    assert "wss://farm.example:8786 is WebSocket over TLS" in caplog.text
    assert "tcp://127.evil.example:8786 is plain TCP" in caplog.text


def test_tls_flags_with_a_tcp_scheduler_are_refused(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(toml_text(TINY))
    (tmp_path / "ca.pem").write_text("x")
    rc, err = run(["table", "--config", str(cfg), "--out", str(tmp_path / "o"),
                   "--scheduler", "tcp://10.0.0.1:8786", "--tls-ca-file",
                   str(tmp_path / "ca.pem")])
    assert rc == 2 and "--tls-ca-file given" in err and "tls://" in err, err


@pytest.mark.parametrize("section, key, value, words", [
    ("bins", "direction_step_deg", 1e-9, "direction step"),
    ("farm", "grid", {"rows": 100000, "cols": 2, "spacing_d": 5.0}, "at most 2,000"),
])
def test_sizes_that_would_exhaust_memory_are_refused_first(tmp_path, section, key, value,
                                                          words):
    cfg = {**TINY, section: {**TINY[section], key: value}}
    f = tmp_path / "c.toml"
    f.write_text(toml_text(cfg))
    rc, err = run(["table", "--config", str(f), "--out", str(tmp_path / "o")])
    assert rc == 2 and words in err and len(err.splitlines()) == 1, err


def test_an_empty_out_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = tmp_path / "c.toml"
    cfg.write_text(toml_text(TINY))
    rc, err = run(["table", "--config", str(cfg), "--out", ""])
    assert rc == 2 and "--out is empty" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]


def test_an_os_error_without_a_file_names_the_out_folder():
    import errno

    text = _error_text(OSError(errno.ENOSPC, "No space left on device"), "results/x")
    assert text == "no space left on device (while writing in --out results/x)"


def test_a_stage_file_name_that_is_not_utf8_is_named(tmp_path):
    import json

    from casadi_wake.runs.outputs import RUN, STAGE, OutputError, OutputSet

    out = tmp_path / "o"
    (out / STAGE).mkdir(parents=True)
    (out / STAGE / RUN).write_text(json.dumps({"package": "casadi-wake", "command": "x"}))
    os_name = (out / STAGE).as_posix().encode() + b"/bad\xff.json"
    with open(os_name, "wb") as fh:
        fh.write(b"{}")
    with pytest.raises(OutputError, match="not UTF-8"):
        OutputSet(out, "x", resume=True)


def test_workers_zero_is_one_line(tmp_path):
    rc, err = cli(["closed-loop", "--workers", "0", "--out", "x"], tmp_path)
    assert rc == 2 and len(err.splitlines()) == 1 and "--workers" in err, err


def test_an_interrupt_with_no_finished_bin_says_so(tmp_path):
    import argparse

    args = argparse.Namespace(command="table", out=str(tmp_path / "o"))
    assert _interrupt_line(args).endswith("no bin had finished, nothing kept")
    bins = tmp_path / "o" / ".casadi-wake-partial" / "bins"
    bins.mkdir(parents=True)
    (bins / "manifest.json").write_text("{}")
    (bins / "abc.json").write_text("{}")
    assert "1 finished bins kept" in _interrupt_line(args)
