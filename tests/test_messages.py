"""Problems said in words a user can act on: one line naming the file, key and value (no Python
reprs, no errno codes), config paths relative to the config file, SCADA time stamps with
daylight-saving offsets equal to their UTC version, a FLORIS YAML with a typo."""

import contextlib
import io
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from casadi_wake.cli.main import main
from casadi_wake.data.scada import read_scada, set_naive_timezone, shipped_path
from helpers import toml_text

TINY = {"farm": {"grid": {"rows": 1, "cols": 2, "spacing_d": 5.0, "diameter_m": 100.0}},
        "data": {"source": "prescribed", "kw": 0.05, "sigma0": 0.25},
        "bins": {"speeds_ms": [8.0], "directions_deg": [265.0, 270.0, 275.0]},
        "table": {"strategies": ["a0_det"]}}
REPR = re.compile(r"np\.float64|np\.int64|PosixPath|\[Errno|array\(|Traceback")


def run(argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv)
    return rc, err.getvalue().strip()


def one_line(rc, err, *words):
    lines = [ln for ln in err.splitlines() if "WARNING" not in ln]
    assert rc == 2 and len(lines) == 1, err
    assert not REPR.search(err), err
    for w in words:
        assert w in err, (w, err)
    return err


@pytest.mark.parametrize("change, words", [
    ({"table": {"strategies": ["a0_det"], "yaw_bounds_deg": [10.0, 10.0]}},
     ["yaw_bounds_deg", "contain 0", "[10, 10]"]),
    ({"bins": {"speeds_ms": [300.0], "directions_deg": [270.0]}},
     ["speed bins above 50 m/s", "300"]),
    ({"table": {"strategies": ["a0_det"], "rate_aware_strategies": ["a0_det"]}},
     ["rate_aware_strategies needs rate_aware_step_limit_deg"]),
    ({"data": {"source": "prescribed", "kw": -0.2}}, ["data.kw", "-0.2"]),
    ({"data": {"source": "prescribed", "timezone": "Mars/Olympus"}},
     ["data.timezone", "Mars/Olympus", "not a time zone"]),
])
def test_implausible_configs_are_refused_in_words(tmp_path, change, words):
    cfg = {**TINY, **change}
    path = tmp_path / "c.toml"
    path.write_text(toml_text(cfg))
    rc, err = run(["table", "--config", str(path), "--out", str(tmp_path / "o")])
    one_line(rc, err, *words)
    assert not (tmp_path / "o").exists()


def test_speeds_above_cut_out_are_flagged_not_called_no_wake(tmp_path):
    cfg = {**TINY, "farm": {"grid": {"rows": 1, "cols": 2, "spacing_d": 5.0},
                            "turbine": "floris:nrel_5MW"},
           "bins": {"speeds_ms": [8.0, 27.0, 2.0], "speed_half_width_ms": 1.0,
                    "directions_deg": [270.0]}}
    path = tmp_path / "c.toml"
    path.write_text(toml_text(cfg))
    assert run(["table", "--config", str(path), "--out", str(tmp_path / "o"), "--scheduler",
                "inprocess", "--no-progress"])[0] == 0
    tab = pd.read_csv(tmp_path / "o" / "table.csv")
    status = tab.groupby("wind_speed_ms").status.first()
    assert status[27.0] == "above cut-out" and status[2.0] == "below cut-in"
    assert status[8.0] not in ("above cut-out", "below cut-in", "no wake")
    assert (tab[tab.wind_speed_ms == 27.0].expected_gain == 0).all()


def test_relative_paths_in_a_config_are_relative_to_the_config_file(tmp_path, monkeypatch):
    proj = tmp_path / "proj"
    proj.mkdir()
    pd.DataFrame({"turbine": ["A", "B"], "x_m": [0.0, 500.0], "y_m": [0.0, 0.0],
                  "rotor_diameter_m": [100.0, 100.0]}).to_csv(proj / "turbines.csv",
                                                              index=False)
    cfg = {**TINY, "farm": {"layout": "turbines.csv"}}
    (proj / "c.toml").write_text(toml_text(cfg))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    rc, err = run(["table", "--config", str(proj / "c.toml"), "--out", str(tmp_path / "o"),
                   "--scheduler", "inprocess", "--no-progress"])
    assert rc == 0, err
    assert set(pd.read_csv(tmp_path / "o" / "table.csv").turbine) == {"A", "B"}
    (proj / "c2.toml").write_text(toml_text({**TINY, "farm": {"layout": "missing.csv"}}))
    rc, err = run(["table", "--config", str(proj / "c2.toml"), "--out", str(tmp_path / "p")])
    one_line(rc, err, "farm.layout", str(proj / "missing.csv"), "not found")


def test_a_floris_yaml_with_a_typo_is_one_line(tmp_path):
    pytest.importorskip("floris")
    import yaml

    from casadi_wake.bridges.floris import floris_input_dict

    d = floris_input_dict("defaults")
    d["farm"]["layout_xx"] = d["farm"].pop("layout_x")
    typo = tmp_path / "farm.yaml"
    typo.write_text(yaml.safe_dump(d))
    argv = ["closed-loop", "--floris", str(typo), "--hours", "0.25", "--out",
            str(tmp_path / "o")]
    one_line(*run(argv), "farm.yaml", "layout_xx", "farm section")
    d = floris_input_dict("defaults")
    d["wake"]["model_strings"]["velocity_model"] = "gausss"
    typo.write_text(yaml.safe_dump(d))
    one_line(*run(argv), "farm.yaml", "gausss")
    typo.write_text("farm: [1, 2\n")
    one_line(*run(argv), "farm.yaml", "not valid YAML")
    typo.write_text("")
    one_line(*run(argv), "farm.yaml", "not a FLORIS input file")
    assert not (tmp_path / "o").exists()
    # the table's route: the same typo through --floris, before any work
    d = floris_input_dict("defaults")
    d["farm"]["layout_xx"] = d["farm"].pop("layout_x")
    typo.write_text(yaml.safe_dump(d))
    cfg = tmp_path / "t.toml"
    cfg.write_text('[data]\nsource = "prescribed"\n[bins]\nspeeds_ms = [8.0]\n'
                   '[table]\nstrategies = ["a0_det"]\n')
    one_line(*run(["table", "--config", str(cfg), "--floris", str(typo), "--out",
                   str(tmp_path / "t")]), "farm.yaml", "layout_xx")
    assert not (tmp_path / "t").exists()


def test_raw_reprs_never_reach_the_user():
    from casadi_wake.cli.main import _error_text

    msg = _error_text(ValueError("kw must be >= 0, got np.float64(-0.2) in PosixPath('a.csv')"))
    assert msg == "kw must be >= 0, got -0.2 in a.csv"
    assert _error_text(PermissionError(13, "Permission denied", "/x/y")) == \
        "permission denied: /x/y"


def test_os_errors_and_long_paths_are_short_and_plain(tmp_path):
    long_name = "x" * 6000
    rc, err = run(["table", "--config", str(tmp_path / long_name) + ".toml", "--out",
                   str(tmp_path / "o")])
    one_line(rc, err, "config")
    assert len(err) < 800
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        import os

        if os.geteuid() != 0:     # root writes anywhere; the permission case needs a user
            cfg = tmp_path / "c.toml"
            cfg.write_text(toml_text(TINY))
            one_line(*run(["table", "--config", str(cfg), "--out", str(locked / "o")]),
                     "no permission")
    finally:
        locked.chmod(0o700)


# -------------------------------------------------------------------------- time stamps
@pytest.fixture(scope="module")
def spring():
    """Two months of the shipped SCADA around the 30 March 2014 change to summer time."""
    df = pd.read_csv(shipped_path())
    return df[(df.time_utc >= "2014-03-01") & (df.time_utc < "2014-05-01")].reset_index(
        drop=True)


def _as_paris(df, naive: bool):
    t = pd.to_datetime(df.time_utc, utc=True).dt.tz_convert("Europe/Paris")
    out = df.copy()
    out["time_utc"] = (t.dt.strftime("%Y-%m-%d %H:%M:%S") if naive else
                       t.map(lambda x: x.isoformat()))
    return out


def test_daylight_saving_offsets_equal_their_utc_version(spring):
    set_naive_timezone("UTC")
    utc = read_scada(spring)
    dst = _as_paris(spring, naive=False)                 # "+01:00" then "+02:00"
    assert dst.time_utc.str.endswith("+01:00").any() and dst.time_utc.str.endswith(
        "+02:00").any()
    pd.testing.assert_frame_equal(read_scada(dst), utc)
    z = spring.copy()
    z["time_utc"] = pd.to_datetime(z.time_utc).dt.strftime("%Y-%m-%dT%H:%M:%SZ")
    mixed = pd.concat([dst.iloc[: len(dst) // 2], z.iloc[len(z) // 2:]], ignore_index=True)
    pd.testing.assert_frame_equal(read_scada(mixed), utc)   # "Z" and offsets mixed


@pytest.mark.slow
def test_calibrate_on_dst_offsets_and_on_local_naive_times_equals_utc(tmp_path, spring):
    """The same records as UTC, with DST offsets, and as naive local times read with
    --timezone Europe/Paris (the first week of April, away from the ambiguous autumn hour)
    calibrate identically."""
    april = spring[(spring.time_utc >= "2014-04-01") & (spring.time_utc < "2014-04-09")
                   ].reset_index(drop=True)
    files = {"utc": april, "dst": _as_paris(april, naive=False),
             "local": _as_paris(april, naive=True)}
    out = {}
    for name, df in files.items():
        path = tmp_path / f"{name}.csv"
        df.to_csv(path, index=False)
        extra = ["--timezone", "Europe/Paris"] if name == "local" else []
        rc, err = run(["calibrate", "--scada", str(path), "--out", str(tmp_path / name),
                       "--no-figures", "--no-northing"] + extra)
        assert rc == 0, err
        out[name] = pd.read_csv(tmp_path / name / "bins.csv")
    pd.testing.assert_frame_equal(out["dst"], out["utc"])
    pd.testing.assert_frame_equal(out["local"], out["utc"])
    set_naive_timezone("UTC")


def test_ambiguous_local_times_and_mixed_stamps_are_refused(tmp_path, spring):
    autumn = pd.DataFrame({"time_utc": ["2014-10-26 01:50:00", "2014-10-26 02:10:00"],
                           **{c: spring[c].iloc[:2].to_numpy() for c in spring.columns
                              if c != "time_utc"}})
    path = tmp_path / "a.csv"
    autumn.to_csv(path, index=False)
    one_line(*run(["calibrate", "--scada", str(path), "--out", str(tmp_path / "o"),
                   "--timezone", "Europe/Paris"]), "2014-10-26 02:10:00", "ambiguous")
    one_line(*run(["calibrate", "--scada", str(path), "--out", str(tmp_path / "o"),
                   "--timezone", "Nowhere/City"]), "--timezone", "not a time zone")
    mixed = spring.iloc[:4].copy()
    mixed.loc[0, "time_utc"] = "2014-03-01 00:00:00+01:00"
    mixed.to_csv(path, index=False)
    one_line(*run(["calibrate", "--scada", str(path), "--out", str(tmp_path / "o")]),
             "mix offsets and none")
    assert not (tmp_path / "o").exists()
    set_naive_timezone("UTC")
