"""Output folders: a command writes only what it owns (casadi_wake.runs.outputs).

A folder of user files survives every command, with and without --restart/--resume/
--overwrite; a finished result is replaced only with --overwrite and only its own files go; a
second run on a live folder is refused with the first one's PID and never disturbs it; an input
error leaves no folder; a mount point, ``.`` and ``..`` work as --out; inputs inside --out are
refused; the committed results/ folders count as their commands' own."""

import contextlib
import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from casadi_wake.cli.main import main
from casadi_wake.data.scada import shipped_path
from casadi_wake.runs.outputs import (MANIFEST, FolderLock, OutputError, OutputSet, file_digest,
                                 folder_state, stage_path)
from helpers import start_table_run, toml_text

ROOT = Path(__file__).resolve().parents[1]
TINY = {"farm": {"grid": {"rows": 1, "cols": 2, "spacing_d": 5.0, "diameter_m": 100.0}},
        "data": {"source": "prescribed", "kw": 0.05, "sigma0": 0.25},
        "bins": {"speeds_ms": [8.0], "directions_deg": [265.0, 270.0, 275.0]},
        "table": {"strategies": ["a0_det"]}}
SLOW = {**TINY, "farm": {"grid": {"rows": 3, "cols": 3, "spacing_d": 5.0, "diameter_m": 100.0}},
        "bins": {"speeds_ms": [6.0, 8.0, 10.0], "direction_step_deg": 2.0},
        "table": {"strategies": [{"name": "wide", "half_width_deg": 10.0, "n_direction": 41}]}}


def run(argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv)
    return rc, err.getvalue().strip()


def snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def user_folder(tmp_path, name="proj") -> Path:
    proj = tmp_path / name
    (proj / "notes").mkdir(parents=True)
    (proj / "report.txt").write_text("draft")
    (proj / "notes" / "summary.md").write_text("mine")        # a name commands also write
    (proj / "table.csv").write_text("my,own\n1,2\n")
    return proj


@pytest.fixture(scope="module")
def config(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "c.toml"
    path.write_text(toml_text(TINY))
    return str(path)


def commands(out, config):
    o = str(out)
    return {
        "table": ["table", "--config", config, "--out", o, "--scheduler", "inprocess",
                  "--no-progress"],
        "case-study": ["case-study", "--config", config, "--out", o, "--scheduler",
                       "inprocess"],
        "calibrate": ["calibrate", "--out", o, "--no-figures"],
        "validate": ["validate", "--out", o, "--no-floris"],
        "demo": ["demo", "--quick", "--out", o, "--scheduler", "inprocess"],
        "closed-loop": ["closed-loop", "--hours", "0.25", "--plant", "model", "--out", o,
                        "--no-progress"],
    }


FLAGS = {"table": ([], ["--restart"], ["--resume"], ["--overwrite"]),
         "case-study": ([], ["--restart"], ["--resume"], ["--overwrite"]),
         "demo": ([], ["--restart"], ["--resume"], ["--overwrite"]),
         "calibrate": ([], ["--restart"], ["--overwrite"]),
         "validate": ([], ["--restart"], ["--overwrite"]),
         "closed-loop": ([], ["--restart"], ["--overwrite"])}


@pytest.mark.parametrize("command, flags", [(c, f) for c, fs in FLAGS.items() for f in fs])
def test_a_folder_of_user_files_survives_every_command(tmp_path, config, command, flags):
    proj = user_folder(tmp_path)
    before = snapshot(proj)
    rc, err = run(commands(proj, config)[command] + flags)
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert "did not write" in err and "report.txt" in err or "notes" in err, err
    assert snapshot(proj) == before                       # nothing added, changed or removed
    assert sorted(p.name for p in proj.iterdir()) == ["notes", "report.txt", "table.csv"]


def test_own_result_is_replaced_only_with_overwrite_and_user_files_survive(tmp_path, config):
    out = tmp_path / "o"
    argv = commands(out, config)["table"]
    assert run(argv)[0] == 0
    man = json.loads((out / MANIFEST).read_text())
    assert man["command"] == "table" and "table.csv" in man["files"]
    assert all(file_digest(out / f) == h for f, h in man["files"].items())
    (out / "my_notes.txt").write_text("keep me")           # the user adds a file
    rc, err = run(argv)                                     # again, no flag: refused
    assert rc == 2 and "--overwrite" in err and "finished casadi-wake table" in err
    # a file the old result listed but the new one does not write is removed; the user's stays
    (out / "stale.csv").write_text("x")
    man["files"]["stale.csv"] = file_digest(out / "stale.csv")
    (out / MANIFEST).write_text(json.dumps(man))
    assert run(argv + ["--overwrite"])[0] == 0
    assert (out / "my_notes.txt").read_text() == "keep me"
    assert not (out / "stale.csv").exists() and (out / "table.csv").exists()
    assert "my_notes.txt" not in json.loads((out / MANIFEST).read_text())["files"]


def test_a_user_file_in_the_way_stops_the_commit_before_anything_moves(tmp_path, config):
    out = tmp_path / "o"
    argv = commands(out, config)["table"]
    assert run(argv)[0] == 0
    (out / "setpoints_vs_direction.png").unlink()            # the user replaces our figure
    (out / "setpoints_vs_direction.png").write_text("my figure")
    man = json.loads((out / MANIFEST).read_text())
    del man["files"]["setpoints_vs_direction.png"]          # ... and it is no longer listed
    (out / MANIFEST).write_text(json.dumps(man))
    rc, err = run(argv + ["--overwrite"])
    assert rc == 2 and "setpoints_vs_direction.png is in the way" in err, err
    assert (out / "setpoints_vs_direction.png").read_text() == "my figure"
    assert (out / MANIFEST).exists()                        # the old result still stands


def test_a_refused_resume_leaves_the_finished_result_as_it_was(tmp_path, config):
    out = tmp_path / "o"
    assert run(commands(out, config)["table"])[0] == 0
    before = snapshot(out)
    changed = tmp_path / "kw.toml"
    changed.write_text(toml_text({**TINY, "data": {**TINY["data"], "kw": 0.08}}))
    rc, err = run(["table", "--config", str(changed), "--out", str(out), "--resume"])
    assert rc == 2 and "--resume refused" in err and f"--out {out}" in err, err
    assert ".casadi-wake-partial" not in err
    assert snapshot(out) == before and folder_state(out)["kind"] == "finished"
    rc, err = run(commands(out, config)["table"])
    assert rc == 2 and "finished casadi-wake table result" in err, err


def test_another_commands_result_is_refused(tmp_path, config):
    out = tmp_path / "cl"
    assert run(commands(out, config)["closed-loop"])[0] == 0
    before = snapshot(out)
    for flags in ([], ["--resume"], ["--restart"], ["--overwrite"]):
        rc, err = run(commands(out, config)["table"] + flags)
        assert rc == 2 and "casadi-wake closed-loop, not of casadi-wake table" in err, err
    assert snapshot(out) == before


def test_an_input_error_after_the_folder_step_leaves_no_folder(tmp_path):
    bad_layout = tmp_path / "layout.csv"
    bad_layout.write_text("name,x\nA,1\n")
    cfg = tmp_path / "c.toml"
    cfg.write_text(toml_text({**TINY, "farm": {"layout": str(bad_layout)}}))
    out = tmp_path / "o"
    rc, err = run(["table", "--config", str(cfg), "--out", str(out), "--scheduler",
                   "inprocess", "--no-progress"])
    assert rc == 2 and "layout.csv" in err, err
    assert not out.exists()
    # an empty folder the user made stays (empty), and the next run is not blocked
    out.mkdir()
    assert run(["table", "--config", str(cfg), "--out", str(out)])[0] == 2
    assert out.is_dir() and not any(out.iterdir())


def test_unfinished_run_needs_resume_or_restart_and_restart_keeps_user_files(tmp_path):
    out = tmp_path / "o"
    with pytest.raises(RuntimeError):
        with OutputSet(out, "table") as work:
            (work / "bins").mkdir()
            (work / "bins" / "b.json").write_text("{}")
            raise RuntimeError("killed")
    assert folder_state(out)["kind"] == "unfinished"
    (out / "report.txt").write_text("mine")
    with pytest.raises(OutputError, match="unfinished casadi-wake table run"):
        OutputSet(out, "table")
    with pytest.raises(OutputError, match="not of casadi-wake demo"):
        OutputSet(out, "demo", restart=True)
    with OutputSet(out, "table", restart=True) as work:
        assert not (work / "bins").exists()                 # the old work is gone
        (work / "table.csv").write_text("a\n")
    assert (out / "report.txt").read_text() == "mine"
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "report.txt", "table.csv"]


def test_resume_refuses_another_fingerprint(tmp_path):
    out = tmp_path / "o"
    with pytest.raises(RuntimeError):
        with OutputSet(out, "x-study", fingerprint="aaa") as work:
            (work / "part.json").write_text("{}")
            raise RuntimeError
    with pytest.raises(OutputError, match="another configuration"):
        OutputSet(out, "x-study", resume=True, fingerprint="bbb")
    with OutputSet(out, "x-study", resume=True, fingerprint="aaa") as work:
        assert (work / "part.json").exists()


def test_inputs_inside_out_are_refused(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    scada = out / "scada.csv"
    pd.read_csv(shipped_path(), nrows=10).to_csv(scada, index=False)
    rc, err = run(["calibrate", "--scada", str(scada), "--out", str(out)])
    assert rc == 2 and "--scada" in err and "lies inside --out" in err, err
    assert sorted(p.name for p in out.iterdir()) == ["scada.csv"]
    cfg = out / "c.toml"
    cfg.write_text(toml_text(TINY))
    rc, err = run(["table", "--config", str(cfg), "--out", str(out)])
    assert rc == 2 and "--config" in err and "lies inside --out" in err, err


@pytest.mark.slow
def test_a_live_run_is_never_disturbed_by_a_second_one(tmp_path):
    cfg = tmp_path / "slow.toml"
    cfg.write_text(toml_text(SLOW))
    out = tmp_path / "o"
    first = start_table_run(cfg, out, n_bins=3, quiet=True, new_session=False)
    assert first.poll() is None, first.communicate()
    for flags in ([], ["--restart"], ["--resume"], ["--overwrite"]):
        rc, err = run(["table", "--config", str(cfg), "--out", str(out), "--scheduler",
                       "inprocess", "--no-progress"] + flags)
        assert rc == 2 and f"in use by another casadi-wake run (PID {first.pid})" in err, err
    _, err = first.communicate(timeout=600)
    assert first.returncode == 0, err                  # the first run finished undisturbed
    man = json.loads((out / MANIFEST).read_text())
    assert (out / "table.csv").exists() and man["command"] == "table"
    assert not (out / ".casadi-wake.lock").exists()


def test_a_dead_runs_lock_does_not_block(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / ".casadi-wake.lock").write_text("999999\n")       # left by a killed run
    with OutputSet(out, "table") as work:
        (work / "a.txt").write_text("a")
    assert (out / "a.txt").exists()
    lock = FolderLock(out).acquire()                         # a live holder in this process
    try:
        with pytest.raises(OutputError, match=f"PID {os.getpid()}"):
            with OutputSet(out, "table", overwrite=True):
                pass
    finally:
        lock.release()


def _bind_mount(src: Path, dst: Path) -> bool:
    try:
        r = subprocess.run(["mount", "--bind", str(src), str(dst)], capture_output=True,
                           timeout=10)
    except (OSError, subprocess.SubprocessError):
        return False
    return r.returncode == 0


def test_a_mount_point_as_out_keeps_its_results(tmp_path, config, monkeypatch):
    """A container volume's root: the folder itself cannot be renamed (EBUSY). A real bind
    mount where this process may make one (root), else every rename of the folder itself
    fails with EBUSY, as it does on a mount point."""
    src, mnt = tmp_path / "volume", tmp_path / "mnt"
    src.mkdir()
    mnt.mkdir()
    mounted = _bind_mount(src, mnt)
    try:
        if not mounted:
            import errno

            real = os.replace

            def busy(a, b, *k, **kw):
                if Path(a).resolve() == mnt.resolve() or Path(b).resolve() == mnt.resolve():
                    raise OSError(errno.EBUSY, "Device or resource busy")
                return real(a, b, *k, **kw)

            monkeypatch.setattr(os, "replace", busy)
            monkeypatch.setattr(os, "rename", busy)
        assert run(commands(mnt, config)["table"])[0] == 0
        assert (mnt / "table.csv").exists() and (mnt / MANIFEST).exists()
        assert not stage_path(mnt).exists()
    finally:
        if mounted:
            subprocess.run(["umount", str(mnt)], capture_output=True, timeout=10)
    if mounted:
        assert (src / "table.csv").exists()          # written through the mount


def test_dot_and_dotdot_as_out(tmp_path, config, monkeypatch):
    here = tmp_path / "a"
    here.mkdir()
    monkeypatch.chdir(here)
    assert run(commands(".", config)["table"])[0] == 0          # an empty current folder
    assert (here / "table.csv").exists() and (here / MANIFEST).exists()
    (here / "b").mkdir()                                        # the user's folder inside
    monkeypatch.chdir(here / "b")
    rc, err = run(commands("..", config)["table"])
    assert rc == 2 and "--overwrite" in err, err
    assert run(commands("..", config)["table"] + ["--overwrite"])[0] == 0
    assert (here / "b").is_dir() and (here / MANIFEST).exists()


def test_the_committed_results_count_as_their_commands_own():
    expected = {"demo": "demo", "validation": "validate", "closed_loop": "closed-loop",
                "closed_loop_periods": "closed-loop", "closed_loop_risk": "closed-loop-risk",
                "la_haute_borne": "calibrate",
                **{f"steering/{v}": "steering-calibration" for v in ("seed0", "seed1")},
                **{f"open_loop/{v}": "open-loop-case-studies"
                   for v in ("seed0", "seed1", "posterior", "steering", "steering_seed1")}}
    for folder, command in expected.items():
        st = folder_state(ROOT / "results" / folder)
        assert st["kind"] in ("legacy", "finished") and st["command"] == command, (folder, st)
        with pytest.raises(OutputError, match="--overwrite"):
            OutputSet(ROOT / "results" / folder, command)      # refused without the flag
        OutputSet(ROOT / "results" / folder, command, overwrite=True)   # checks only


@pytest.mark.slow
def test_calibrate_on_a_three_month_record(tmp_path):
    """January-March 2014: the pooled fit's best kw is slightly negative there; the pooled fit
    and the per-bin EnKF evaluate it the same way (a contracting wake), so the run succeeds."""
    df = pd.read_csv(shipped_path())
    sub = tmp_path / "q1.csv"
    df[df.time_utc < "2014-04-01"].to_csv(sub, index=False)
    rc, err = run(["calibrate", "--scada", str(sub), "--out", str(tmp_path / "cal"),
                   "--no-figures"])
    assert rc == 0, err
    pooled = json.loads((tmp_path / "cal" / "metadata.json").read_text())["config"]
    assert (tmp_path / "cal" / "scenarios.csv").exists() and pooled
