"""A folder is data, not a command (issue 34): a crafted or damaged output folder never makes
a command delete, overwrite or reuse a file it did not write.

Every folder here is built by the test itself: manifests and run records that list paths
outside ``--out``, symbolic links on the way, listed files the user edited, an interrupted
commit killed (SIGKILL) at every one of its steps. Each case checks the files inside *and*
outside ``--out`` before and after."""

import contextlib
import hashlib
import io
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from casadi_wake.cli.main import main
from casadi_wake.runs.outputs import (MANIFEST, RUN, STAGE, OutputError, OutputSet, folder_state)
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


def sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def tree(folder: Path) -> dict:
    """Every file under ``folder`` (links not followed) with its bytes."""
    out = {}
    for dirpath, dirs, files in os.walk(folder):
        for f in files:
            p = Path(dirpath) / f
            out[p.relative_to(folder).as_posix()] = p.read_bytes() if not p.is_symlink() \
                else ("link", os.readlink(p))
    return out


@pytest.fixture
def world(tmp_path):
    """A scratch world: ``victim.txt`` and ``elsewhere/`` outside the output folder ``out``
    (an empty folder we own), and the tiny table config."""
    (tmp_path / "victim.txt").write_text("precious")
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "victim.txt").write_text("also precious")
    cfg = tmp_path / "c.toml"
    cfg.write_text(toml_text(TINY))
    return tmp_path


def table(world, out, *flags):
    return run(["table", "--config", str(world / "c.toml"), "--out", str(out), "--scheduler",
                "inprocess", "--no-progress", *flags])


def finished_table(world, name="t") -> Path:
    out = world / name
    rc, err = table(world, out)
    assert rc == 0, err
    return out


def edit_manifest(out: Path, **files):
    man = json.loads((out / MANIFEST).read_text())
    man["files"].update(files)
    (out / MANIFEST).write_text(json.dumps(man))


def outside(world) -> dict:
    return {"victim": (world / "victim.txt").read_text(),
            "elsewhere": tree(world / "elsewhere")}


# ------------------------------------------------------------- 1. manifest paths outside
@pytest.mark.parametrize("entry", ["../victim.txt", "ABS", "sub/../../victim.txt",
                                   "./table.csv", "LINK/victim.txt"])
@pytest.mark.parametrize("flag", ["--overwrite", "--resume"])
def test_a_manifest_path_outside_out_is_refused_before_anything(world, entry, flag):
    out = finished_table(world)
    digest = sha(b"precious")
    if entry == "ABS":
        entry = str(world / "victim.txt")
    if entry.startswith("LINK/"):
        (out / "LINK").symlink_to(world / "elsewhere")
        digest = sha(b"also precious")
    edit_manifest(out, **{entry: digest})
    before, before_out = tree(out), outside(world)
    rc, err = table(world, out, flag)
    assert rc == 2 and "manifest.json lists" in err and "inside --out" in err, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert tree(out) == before and outside(world) == before_out


def test_a_manifest_entry_without_its_digest_is_refused(world):
    out = finished_table(world)
    edit_manifest(out, **{"table.csv": None})
    rc, err = table(world, out, "--overwrite")
    assert rc == 2 and "without its sha256" in err, err
    assert outside(world)["victim"] == "precious"


def test_resume_never_copies_a_path_from_outside(world):
    out = finished_table(world)
    (world / "y").write_text("outside")
    edit_manifest(out, **{"../y": sha(b"outside")})
    rc, err = table(world, out, "--resume")
    assert rc == 2 and "../y" in err
    assert not (out / STAGE).exists() and not (world / "t" / ".." / ".." / "y").exists()


def test_a_manifest_without_the_package_key_is_not_ours(world):
    out = finished_table(world)
    man = json.loads((out / MANIFEST).read_text())
    del man["package"]
    (out / MANIFEST).write_text(json.dumps(man))
    before = tree(out)
    rc, err = table(world, out, "--overwrite")
    assert rc == 2 and "did not write" in err, err
    assert tree(out) == before


# ------------------------------------------------------- 2. run records with outside paths
def _unfinished(world, committing) -> Path:
    out = world / "u"
    (out / STAGE).mkdir(parents=True)
    (out / STAGE / RUN).write_text(json.dumps(dict(
        package="casadi-wake", command="table", fingerprint=None, pid=1,
        started_utc="2026-01-01T00:00:00+00:00", committing=committing)))
    return out


def test_restart_never_deletes_what_an_old_run_record_lists(world):
    out = _unfinished(world, ["../victim.txt", str(world / "elsewhere" / "victim.txt")])
    (out / "table.csv").write_text("mine, not a listed result")
    before = outside(world)
    rc, err = table(world, out, "--restart")
    assert outside(world) == before
    assert (out / "table.csv").read_text() == "mine, not a listed result"
    assert rc == 2 and "table.csv is in the way" in err, err


@pytest.mark.parametrize("entry", ["../victim.txt", "ABS"])
def test_a_commit_journal_with_outside_paths_is_refused(world, entry):
    out = _unfinished(world, [])
    rec = json.loads((out / STAGE / RUN).read_text())
    rel = str(world / "victim.txt") if entry == "ABS" else entry
    rec["commit"] = {"files": {"table.csv": sha(b"x")}, "old": {rel: sha(b"precious")},
                     "old_manifest": None}
    (out / STAGE / RUN).write_text(json.dumps(rec))
    before = outside(world)
    for flag in ("--restart", "--resume", "--overwrite"):
        rc, err = table(world, out, flag)
        assert rc == 2 and "inside --out" in err, (flag, err)
    assert outside(world) == before


# ------------------------------------------------------------------- 3. symbolic links
def test_a_symlinked_subfolder_is_never_written_through(world):
    out = finished_table(world)
    bins = out / "bins"
    for p in bins.iterdir():          # the user moves the bins elsewhere and links them
        p.rename(world / "elsewhere" / p.name)
    bins.rmdir()
    bins.symlink_to(world / "elsewhere")
    before = outside(world)
    for flag in ("--overwrite", "--resume"):
        rc, err = table(world, out, flag)
        assert rc == 2 and "symbolic link bins" in err, err
    assert outside(world) == before


def test_a_symlinked_staging_folder_is_refused(world):
    out = world / "s"
    out.mkdir()
    (world / "elsewhere" / RUN).write_text(json.dumps(dict(package="casadi-wake",
                                                           command="table")))
    (out / STAGE).symlink_to(world / "elsewhere")
    before = outside(world)
    for flag in ("--restart", "--resume"):
        rc, err = table(world, out, flag)
        assert rc == 2 and STAGE in err and "link" in err, err
    assert outside(world) == before


def test_a_link_inside_an_unfinished_run_is_refused_on_resume(world):
    out = _unfinished(world, [])
    (out / STAGE / "bins").symlink_to(world / "elsewhere")
    before = outside(world)
    rc, err = table(world, out, "--resume")
    assert rc == 2 and "link" in err, err
    assert outside(world) == before


def test_a_new_file_is_never_written_through_a_link_at_commit(tmp_path):
    out = tmp_path / "o"
    (tmp_path / "elsewhere").mkdir()
    with OutputSet(out, "x") as work:
        (work / "a.txt").write_text("1")
    with pytest.raises(OutputError, match="symbolic link sub"):
        with OutputSet(out, "x", overwrite=True) as work:
            (work / "sub").mkdir()
            (work / "sub" / "f.txt").write_text("2")
            (out / "sub").symlink_to(tmp_path / "elsewhere")     # appears during the run
    assert list((tmp_path / "elsewhere").iterdir()) == []
    assert (out / "a.txt").read_text() == "1"


# --------------------------------------------------------------- 4./5. edited listed files
def test_overwrite_refuses_a_listed_file_the_user_edited(world):
    out = finished_table(world)
    (out / "table.csv").write_text("my edits")
    before = tree(out)
    rc, err = table(world, out, "--overwrite")
    assert rc == 2 and "table.csv was changed" in err, err
    assert tree(out) == before


def test_resume_refuses_an_edited_stored_bin(world):
    out = finished_table(world)
    b = next(p for p in (out / "bins").iterdir() if p.name != "manifest.json")
    rec = json.loads(b.read_text())
    rec["rows"][0]["yaw_deg"] = 25.0
    b.write_text(json.dumps(rec))
    before = tree(out)
    rc, err = table(world, out, "--resume")
    assert rc == 2 and f"bins/{b.name} was changed" in err, err
    assert tree(out) == before


def test_overwrite_leaves_a_listed_file_it_would_remove_when_edited(tmp_path):
    out = tmp_path / "o"
    with OutputSet(out, "x") as work:
        (work / "a.txt").write_text("1")
        (work / "b.txt").write_text("2")
    with OutputSet(out, "x", overwrite=True) as work:
        (out / "b.txt").write_text("edited while the run went on")
        (work / "a.txt").write_text("3")
    assert (out / "a.txt").read_text() == "3"
    assert (out / "b.txt").read_text() == "edited while the run went on"
    assert "b.txt" not in json.loads((out / MANIFEST).read_text())["files"]


# --------------------------------------------------------------------- 7. SIGKILL in commit
CHILD = textwrap.dedent("""
    import os, signal, sys
    from pathlib import Path
    import casadi_wake.runs.outputs as o

    out, kill_at = Path(sys.argv[1]), int(sys.argv[2])
    calls = []
    def step(name):
        calls.append(name)
        if len(calls) == kill_at:
            os.kill(os.getpid(), signal.SIGKILL)
    with o.OutputSet(out, "x") as work:                 # the old result
        (work / "a.txt").write_text("old a")
        (work / "b.txt").write_text("old b")
        (work / "sub").mkdir()
        (work / "sub" / "c.txt").write_text("same c")
    o._step = step
    with o.OutputSet(out, "x", overwrite=True) as work:  # the new one, killed at step k
        (work / "a.txt").write_text("new a")
        (work / "sub").mkdir()
        (work / "sub" / "c.txt").write_text("same c")
        (work / "d.txt").write_text("new d")
    print(len(calls))
""")
OLD = {"a.txt": b"old a", "b.txt": b"old b", "sub/c.txt": b"same c"}
NEW = {"a.txt": b"new a", "sub/c.txt": b"same c", "d.txt": b"new d"}


def _results(out: Path) -> dict:
    return {k: v for k, v in tree(out).items()
            if not k.startswith(STAGE) and k not in (MANIFEST, ".casadi-wake.lock")}


def _crash(tmp_path, k) -> tuple[Path, int]:
    out = tmp_path / "o"
    (tmp_path / "victim.txt").write_text("precious")
    r = subprocess.run([sys.executable, "-c", CHILD, str(out), str(k)], capture_output=True,
                       text=True)
    return out, r.returncode


N_STEPS = 10     # journal, old manifest, 3 backups, 3 moves, manifest, done


def test_the_commit_has_the_steps_the_crash_tests_kill_at(tmp_path):
    out = tmp_path / "o"
    r = subprocess.run([sys.executable, "-c", CHILD, str(out), "0"], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout.split()[-1]) == N_STEPS
    assert _results(out) == NEW


@pytest.mark.parametrize("k", range(1, N_STEPS + 1))
def test_sigkill_at_every_commit_step_can_be_finished_or_undone(tmp_path, k):
    out, rc = _crash(tmp_path, k)
    assert rc == -signal.SIGKILL
    st = folder_state(out)
    # every file in the folder is tracked: by the manifest or by the journal
    if st["kind"] == "unfinished":
        journal = st["run"]["commit"]
        tracked = set(journal["files"]) | set(journal["old"])
        assert set(_results(out)) <= tracked
        with pytest.raises(OutputError, match="interrupted"):
            OutputSet(out, "x")                          # no flag: told what to do
        with pytest.raises(OutputError, match="casadi-wake x"):
            OutputSet(out, "y", overwrite=True)          # another command: refused
        # undo (--restart): exactly the old result before any new work
        undo = tmp_path / "undo"
        subprocess.run(["cp", "-a", str(out), str(undo)], check=True)
        with pytest.raises(RuntimeError):
            with OutputSet(undo, "x", restart=True):
                assert _results(undo) == OLD
                assert set(json.loads((undo / MANIFEST).read_text())["files"]) == set(OLD)
                raise RuntimeError("stop before any new work")
        assert _results(undo) == OLD and folder_state(undo)["kind"] == "finished"
        # finish (--resume, --overwrite): exactly the new result
        for flag in ("resume", "overwrite"):
            fin = tmp_path / f"fin_{flag}"
            subprocess.run(["cp", "-a", str(out), str(fin)], check=True)
            with pytest.raises(RuntimeError):
                with OutputSet(fin, "x", **{flag: True}):
                    assert _results(fin) == NEW
                    raise RuntimeError("stop")
            assert _results(fin) == NEW and folder_state(fin)["kind"] == "finished"
            assert set(json.loads((fin / MANIFEST).read_text())["files"]) == set(NEW)
    else:                                # killed after the staging folder went
        assert st["kind"] == "finished" and _results(out) == NEW
    assert (tmp_path / "victim.txt").read_text() == "precious"


def test_sigkill_in_a_table_overwrite_commit_then_resume(world):
    """The same through the command line: a real table result, its --overwrite killed after
    the old files were backed up, finished by --resume into the result a clean run gives."""
    out = finished_table(world)
    cfg2 = world / "c2.toml"
    cfg2.write_text(toml_text({**TINY, "bins": {"speeds_ms": [8.0],
                                                "directions_deg": [270.0, 280.0]}}))
    child = textwrap.dedent(f"""
        import os, signal, sys
        import casadi_wake.runs.outputs as o
        from casadi_wake.cli.main import main
        n = []
        def step(name):
            n.append(name)
            if name.startswith("move "):
                os.kill(os.getpid(), signal.SIGKILL)
        o._step = step
        sys.exit(main(["table", "--config", {str(cfg2)!r}, "--out", {str(out)!r},
                       "--scheduler", "inprocess", "--no-progress", "--overwrite"]))
    """)
    r = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True)
    assert r.returncode == -signal.SIGKILL, r.stderr
    assert folder_state(out)["kind"] == "unfinished"
    rc, err = run(["table", "--config", str(cfg2), "--out", str(out), "--scheduler",
                   "inprocess", "--no-progress"])
    assert rc == 2 and "interrupted" in err and "--restart" in err, err
    rc, err = run(["table", "--config", str(cfg2), "--out", str(out), "--scheduler",
                   "inprocess", "--no-progress", "--resume"])
    assert rc == 0, err
    man = json.loads((out / MANIFEST).read_text())
    assert set(man["files"]) == set(k for k in tree(out) if k != MANIFEST)
    import pandas as pd

    assert sorted(pd.read_csv(out / "table.csv").wind_direction_deg.unique()) == [270.0, 280.0]


# ------------------------------------------------------------------- 8. failed commits
def test_enospc_writing_the_manifest_is_never_a_finished_result(tmp_path, monkeypatch):
    import errno

    import casadi_wake.runs.outputs as o

    out = tmp_path / "o"
    with OutputSet(out, "x") as work:
        (work / "a.txt").write_text("old")
    real = o._write_json

    def full(path, obj):
        if Path(path).name == MANIFEST:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        real(path, obj)

    monkeypatch.setattr(o, "_write_json", full)
    with pytest.raises(OSError):
        with OutputSet(out, "x", overwrite=True) as work:
            (work / "a.txt").write_text("new")
    monkeypatch.setattr(o, "_write_json", real)
    assert folder_state(out)["kind"] == "unfinished"
    with pytest.raises(OutputError, match="already holds a finished|interrupted"):
        OutputSet(out, "x")
    with OutputSet(out, "x", overwrite=True) as work:        # finishes, then replaces
        (work / "a.txt").write_text("newer")
    assert (out / "a.txt").read_text() == "newer" and folder_state(out)["kind"] == "finished"


def test_a_listed_file_replaced_by_a_folder_stops_overwrite_before_work(tmp_path):
    out = tmp_path / "o"
    with OutputSet(out, "x") as work:
        (work / "bins.csv").write_text("old")
        (work / "other.csv").write_text("old")
    (out / "bins.csv").unlink()
    (out / "bins.csv").mkdir()
    (out / "bins.csv" / "mine.txt").write_text("user")
    before = tree(out)
    with pytest.raises(OutputError, match="bins.csv is in the way: it is a folder"):
        with OutputSet(out, "x", overwrite=True) as work:
            (work / "bins.csv").write_text("new")
            (work / "other.csv").write_text("new")
    assert tree(out) == before and folder_state(out)["kind"] == "finished"


def test_metadata_alone_is_not_a_pre_manifest_result(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "metadata.json").write_text(json.dumps({"package": "casadi-wake",
                                                   "command": "calibrate"}))
    assert folder_state(out)["kind"] == "foreign"
    for f in ("scenarios.csv", "bins.csv", "conditions.csv"):
        (out / f).write_text("x")
    assert folder_state(out) == {"kind": "legacy", "command": "calibrate"}
    (out / STAGE).mkdir()                             # staging leftovers: not a result
    assert folder_state(out)["kind"] == "foreign"
