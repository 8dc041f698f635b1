"""The output layer's commit journal, crashed and recovered in this process (issue 36).

The SIGKILL tests of ``test_crafted_folders.py`` run the commit in a child process, which a
mutation tool cannot reach; these run the same journalled commit here, stopped at each named
step by an exception that, like a kill, nothing in the package catches (``Crash`` is a
``BaseException``), and check every file, every record and every message against values
written out by hand: the step order of the module docstring, the manifest's keys with the
version the installed distribution reports, the journal's run record, and each refusal's
whole text."""

import errno
import hashlib
import importlib.metadata
import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import casadi_wake.runs.outputs as o
from casadi_wake.runs.outputs import MANIFEST, RUN, STAGE, OutputError, OutputSet, folder_state

BACKUP = f"{STAGE}/.casadi-wake-old"


class Crash(BaseException):
    """Stands for a kill: not an ``Exception``, so no ``except Exception`` swallows it."""


def sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def results(out: Path) -> dict:
    """The result files in ``out`` (records, stage and lock left out) with their bytes."""
    found = {}
    for dirpath, _, files in os.walk(out):
        for f in files:
            rel = (Path(dirpath) / f).relative_to(out).as_posix()
            if not rel.startswith(STAGE) and rel not in (MANIFEST, ".casadi-wake.lock"):
                found[rel] = (Path(dirpath) / f).read_bytes()
    return found


OLD = {"a.txt": b"old a", "b.txt": b"old b"}
NEW = {"a.txt": b"new a", "c.txt": b"new c"}
#: the commit of NEW over OLD, step by step as the module docstring numbers them: the journal
#: (2), the old manifest and the old files into the backup (3: a.txt is replaced, b.txt is
#: no longer written), the new files into place (4), the manifest (5), the stage removed (6)
STEPS = ["journal", "old manifest", "backup a.txt", "backup b.txt", "move a.txt",
         "move c.txt", "manifest", "done"]


def write(work: Path, files: dict):
    for rel, data in files.items():
        (work / rel).parent.mkdir(parents=True, exist_ok=True)
        (work / rel).write_bytes(data)


def old_result(out: Path) -> dict:
    with OutputSet(out, "x") as work:
        write(work, OLD)
    return json.loads((out / MANIFEST).read_text())


def crash_at(monkeypatch, out: Path, step: str, new=NEW, during=None, **flags):
    """Write ``new`` into ``out`` (replacing its result: ``overwrite`` unless ``flags`` say
    otherwise), calling ``during(work)`` first if given; stop at ``step``. Returns the steps
    seen."""
    seen = []

    def stop(name):
        seen.append(name)
        if name == step:
            raise Crash(name)

    monkeypatch.setattr(o, "_step", stop)
    with pytest.raises(Crash):
        with OutputSet(out, "x", **{"overwrite": True, **flags}) as work:
            if during is not None:
                during(work)
            write(work, new)
    monkeypatch.setattr(o, "_step", lambda name: None)
    return seen


def journal(out: Path) -> dict:
    return json.loads((out / STAGE / RUN).read_text())


def test_the_commit_runs_its_steps_in_the_documented_order(tmp_path, monkeypatch):
    out = tmp_path / "o"
    old_result(out)
    seen = []
    monkeypatch.setattr(o, "_step", seen.append)
    with OutputSet(out, "x", overwrite=True) as work:
        write(work, NEW)
    assert seen == STEPS
    assert results(out) == NEW


def test_the_manifest_names_package_version_command_and_digests(tmp_path):
    out = tmp_path / "o"
    with OutputSet(out, "x", fingerprint="f1") as work:
        write(work, NEW)
    man = json.loads((out / MANIFEST).read_text())
    assert set(man) == {"package", "version", "command", "fingerprint", "created_utc", "files"}
    assert man["package"] == "casadi-wake" and man["command"] == "x"
    assert man["version"] == importlib.metadata.version("casadi-wake")
    assert man["fingerprint"] == "f1"
    assert man["files"] == {rel: sha(data) for rel, data in NEW.items()}


@pytest.mark.parametrize("step", STEPS[:-1])
def test_a_commit_stopped_at_any_step_is_undone_or_finished(tmp_path, monkeypatch, step):
    out = tmp_path / "o"
    old_man = old_result(out)
    assert crash_at(monkeypatch, out, step) == STEPS[:STEPS.index(step) + 1]
    st = folder_state(out)
    assert st["kind"] == "unfinished" and st["command"] == "x"
    assert st["run"]["commit"]["old_manifest"] == old_man
    assert set(results(out)) <= set(OLD) | set(NEW)      # every file tracked by the journal
    snapshot = {p.relative_to(out).as_posix(): p.read_bytes()
                for p in out.rglob("*") if p.is_file()}

    def copy(name):
        dst = tmp_path / name
        for rel, data in snapshot.items():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            (dst / rel).write_bytes(data)
        return dst

    undo = copy("undo")
    s = OutputSet(undo, "x", restart=True)
    assert s.recovered is None                     # nothing happens before the lock is held
    with pytest.raises(RuntimeError):
        with s:
            assert s.recovered == "undone"
            assert results(undo) == OLD
            assert json.loads((undo / MANIFEST).read_text()) == old_man
            raise RuntimeError("stop before any new work")
    assert results(undo) == OLD and folder_state(undo)["kind"] == "finished"
    for flag in ("resume", "overwrite"):
        fin = copy(flag)
        s = OutputSet(fin, "x", **{flag: True})
        with pytest.raises(RuntimeError):
            with s:
                assert s.recovered == "finished"
                assert results(fin) == NEW
                raise RuntimeError("stop")
        man = json.loads((fin / MANIFEST).read_text())
        assert man["files"] == {rel: sha(data) for rel, data in NEW.items()}
        assert man["version"] == importlib.metadata.version("casadi-wake")


def test_a_plain_run_recovers_nothing(tmp_path):
    s = OutputSet(tmp_path / "o", "x")
    with s as work:
        write(work, NEW)
    assert s.recovered is None


def test_the_journal_keeps_the_run_record_it_was_written_into(tmp_path, monkeypatch):
    out = tmp_path / "o"
    old_result(out)
    kept = {}
    crash_at(monkeypatch, out, "journal", fingerprint="f2",
             during=lambda work: kept.update(json.loads((work / RUN).read_text())))
    before = kept
    rec = journal(out)
    assert set(rec) == set(before) | {"commit"}
    assert {k: rec[k] for k in before} == before         # started_utc, pid, ... as they were
    assert rec["package"] == "casadi-wake" and rec["command"] == "x"
    assert rec["commit"]["files"] == {rel: sha(d) for rel, d in NEW.items()}
    assert rec["commit"]["old"] == {rel: sha(d) for rel, d in OLD.items()}


def test_a_run_record_lost_during_the_run_is_written_again_as_ours(tmp_path, monkeypatch):
    out = tmp_path / "o"
    crash_at(monkeypatch, out, "journal", overwrite=False, fingerprint="f3",
             during=lambda work: (work / RUN).unlink())
    rec = journal(out)
    assert rec["package"] == "casadi-wake" and rec["command"] == "x"
    assert rec["fingerprint"] == "f3" and rec["pid"] == os.getpid()
    assert folder_state(out)["kind"] == "unfinished"


def test_a_journal_without_its_manifest_is_finished_with_one_written_from_its_files(
        tmp_path, monkeypatch):
    out = tmp_path / "o"
    old_result(out)
    crash_at(monkeypatch, out, "backup b.txt")
    rec = journal(out)
    del rec["commit"]["manifest"]
    (out / STAGE / RUN).write_text(json.dumps(rec))
    with OutputSet(out, "x", resume=True) as work:
        # finished, then resumed from: the new result's files are copied for reuse
        assert sorted(p.name for p in work.iterdir()) == sorted([RUN, *NEW])
    man = json.loads((out / MANIFEST).read_text())
    assert man["package"] == "casadi-wake" and man["command"] == "x"
    assert man["version"] == importlib.metadata.version("casadi-wake")
    assert results(out) == NEW


def test_a_journal_that_only_removes_old_files_is_finished(tmp_path, monkeypatch):
    out = tmp_path / "o"
    old_result(out)
    crash_at(monkeypatch, out, "journal")
    rec = journal(out)
    for key in ("files", "manifest"):
        del rec["commit"][key]
    (out / STAGE / RUN).write_text(json.dumps(rec))
    for rel in NEW:
        (out / STAGE / rel).unlink()
    o._finish(out, rec["commit"], "x")
    assert results(out) == {}
    man = json.loads((out / MANIFEST).read_text())
    assert man == {"package": "casadi-wake", "command": "x",
                   "version": importlib.metadata.version("casadi-wake"), "files": {}}
    assert not (out / STAGE).exists()


def test_an_old_file_edited_during_an_interrupted_commit_is_named(tmp_path, monkeypatch):
    out = tmp_path / "o"
    old_result(out)
    crash_at(monkeypatch, out, "old manifest")
    (out / "b.txt").write_bytes(b"the user's edit")
    with pytest.raises(OutputError) as err:
        with OutputSet(out, "x", resume=True):
            pass
    assert str(err.value) == (f"--out {out}: b.txt changed during an interrupted commit; move "
                              f"it away, then run again")
    assert (out / "b.txt").read_bytes() == b"the user's edit"
    # the refusal keeps the journal and the backup: moved away as told, the commit finishes
    assert folder_state(out)["kind"] == "unfinished"
    (out / "b.txt").rename(tmp_path / "b.txt")
    with OutputSet(out, "x", resume=True):
        pass
    assert results(out) == NEW
    # and undone instead, the old result comes back but for the file the user moved away
    out2 = tmp_path / "o2"
    old_result(out2)
    crash_at(monkeypatch, out2, "old manifest")
    (out2 / "b.txt").write_bytes(b"the user's edit")
    with pytest.raises(OutputError):
        with OutputSet(out2, "x", resume=True):
            pass
    (out2 / "b.txt").rename(tmp_path / "b2.txt")
    with OutputSet(out2, "x", restart=True) as work:
        assert results(out2) == {"a.txt": OLD["a.txt"]}
        write(work, OLD)
    assert results(out2) == OLD


def test_undo_writes_the_old_manifest_from_the_journal_when_its_backup_is_gone(
        tmp_path, monkeypatch):
    out = tmp_path / "o"
    old_man = old_result(out)
    crash_at(monkeypatch, out, "old manifest")
    assert not (out / MANIFEST).exists()
    (out / BACKUP / MANIFEST).unlink()
    o._undo(out, journal(out)["commit"])
    assert json.loads((out / MANIFEST).read_text()) == old_man
    assert results(out) == OLD and not (out / STAGE).exists()


def test_undo_of_a_first_run_leaves_a_manifest_that_is_not_its_own(tmp_path, monkeypatch):
    out = tmp_path / "o"
    crash_at(monkeypatch, out, "journal", overwrite=False)
    commit = journal(out)["commit"]
    foreign = b'{"tool": "another program"}\n'
    (out / MANIFEST).write_bytes(foreign)
    o._undo(out, commit)
    assert (out / MANIFEST).read_bytes() == foreign
    assert results(out) == {}
    # ours, but listing other files than the journal's: not the step-5 manifest, kept too
    out2 = tmp_path / "p"
    crash_at(monkeypatch, out2, "journal", overwrite=False)
    other = json.dumps({"package": "casadi-wake", "files": {"z.txt": "0" * 64}}).encode()
    (out2 / MANIFEST).write_bytes(other)
    o._undo(out2, journal(out2)["commit"])
    assert (out2 / MANIFEST).read_bytes() == other
    # and the step-5 manifest itself is removed: the folder is empty again
    out3 = tmp_path / "q"
    crash_at(monkeypatch, out3, "manifest", overwrite=False)
    o._undo(out3, journal(out3)["commit"])
    assert not (out3 / MANIFEST).exists() and results(out3) == {}


def test_a_move_across_devices_copies_then_swaps(tmp_path, monkeypatch):
    src, dst = tmp_path / "s.txt", tmp_path / "d.txt"
    src.write_bytes(b"payload")
    real, calls = os.replace, []

    def replace(a, b):
        calls.append((Path(a).name, Path(b).name))
        if Path(a) == src:
            raise OSError(errno.EXDEV, "Invalid cross-device link")
        real(a, b)

    monkeypatch.setattr(o.os, "replace", replace)
    o._move(src, dst)
    assert dst.read_bytes() == b"payload" and not src.exists()
    assert calls == [("s.txt", "d.txt"), ("d.txt.casadi-wake-tmp", "d.txt")]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.txt"]

    def denied(a, b):
        raise OSError(errno.EACCES, "Permission denied")

    src.write_bytes(b"again")
    monkeypatch.setattr(o.os, "replace", denied)
    with pytest.raises(PermissionError):
        o._move(src, dst)
    assert src.read_bytes() == b"again" and dst.read_bytes() == b"payload"


def test_a_folder_without_write_permission_is_refused(tmp_path, monkeypatch):
    # root may write anywhere, so the permission is simulated: write (W) is denied, the rest
    # (existence, search) allowed
    monkeypatch.setattr(o.os, "access", lambda path, mode: not mode & os.W_OK)
    with pytest.raises(OutputError) as err:
        o.check_out_path(tmp_path / "new" / "o")
    assert str(err.value) == (f"--out {tmp_path / 'new' / 'o'}: no permission to write in "
                              f"{tmp_path}")
    monkeypatch.setattr(o.os, "access", lambda path, mode: not mode & os.X_OK)
    with pytest.raises(OutputError):
        o.check_out_path(tmp_path / "o")


def test_a_result_of_another_command_is_named_in_the_refusal(tmp_path):
    out = tmp_path / "o"
    old_result(out)
    with pytest.raises(OutputError) as err:
        OutputSet(out, "y", overwrite=True)
    assert str(err.value) == (f"--out {out} holds the result of casadi-wake x, not of "
                              f"casadi-wake y; choose another --out")


def test_an_unfinished_run_without_its_start_time_says_so(tmp_path):
    out = tmp_path / "o"
    with pytest.raises(RuntimeError):
        with OutputSet(out, "x") as work:
            write(work, {"bins/1.csv": b"half"})
            raise RuntimeError("interrupted")
    rec = json.loads((out / STAGE / RUN).read_text())
    del rec["started_utc"]
    (out / STAGE / RUN).write_text(json.dumps(rec))
    with pytest.raises(OutputError) as err:
        OutputSet(out, "x")
    assert str(err.value) == (f"--out {out} holds an unfinished casadi-wake x run (started ?); "
                              f"pass --resume to continue it or --restart to discard it (only "
                              f"its own files)")


@pytest.mark.parametrize("resumable, flags", [
    (True, "--resume or --overwrite to finish it"), (False, "--overwrite to finish it")])
def test_an_interrupted_commit_names_the_flags_that_finish_it(tmp_path, monkeypatch,
                                                              resumable, flags):
    out = tmp_path / "o"
    old_result(out)
    crash_at(monkeypatch, out, "move a.txt")
    with pytest.raises(OutputError) as err:
        OutputSet(out, "x", resumable=resumable)
    assert str(err.value) == (f"--out {out} holds a casadi-wake x result whose commit was "
                              f"interrupted; pass {flags}, or --restart to undo it (the "
                              f"earlier result, if any, comes back as it was)")


def test_resume_from_a_finished_result_copies_nested_files(tmp_path):
    out = tmp_path / "o"
    deep = {"s1/s2/c.txt": b"deep", "a.txt": b"top"}
    with OutputSet(out, "x") as work:
        write(work, deep)
    with OutputSet(out, "x", resume=True) as work:
        assert (work / "s1" / "s2" / "c.txt").read_bytes() == b"deep"
        assert (work / "a.txt").read_bytes() == b"top"
    assert results(out) == deep


# ------------------------------------------------------------------------ the digests
def test_file_digest_is_the_sha256_of_the_bytes_across_read_blocks(tmp_path):
    data = bytes(range(256)) * (5 * 4096 + 3)            # 5 MiB and a bit: several blocks
    (tmp_path / "f").write_bytes(data)
    assert o.file_digest(tmp_path / "f") == hashlib.sha256(data).hexdigest()
    assert o.data_digest(tmp_path / "f") == hashlib.sha256(data).hexdigest()


def test_data_digest_of_no_source_and_of_frames(tmp_path):
    assert o.data_digest(None) == "none"
    df = pd.DataFrame({"a": [1.0, 2.0], "b": [3, 4]})
    d = o.data_digest(df)
    assert len(d) == 64 and d == o.data_digest(df.copy())
    changed = [df.assign(a=[1.0, 2.5]), df.rename(columns={"b": "c"}),
               df.set_axis([5, 6], axis=0), df.iloc[:1]]
    assert len({d, *(o.data_digest(x) for x in changed)}) == 1 + len(changed)
    # an empty frame hashes its column names alone (json of the list), nothing else
    empty = pd.DataFrame({"a": np.array([], float)})
    assert o.frame_digest(empty) == hashlib.sha256(json.dumps(["a"]).encode()).hexdigest()
    # two frames hash in sequence: the same as their columns and rows fed one after another
    assert o.frame_digest(df, df) != o.frame_digest(df)


def test_a_first_run_journal_without_old_files_is_finished(tmp_path, monkeypatch):
    out = tmp_path / "o"
    crash_at(monkeypatch, out, "journal", overwrite=False)
    rec = journal(out)
    for key in ("old", "old_manifest"):
        del rec["commit"][key]
    o._finish(out, rec["commit"], "x")
    assert results(out) == NEW and folder_state(out)["kind"] == "finished"


@pytest.mark.parametrize("what", ["name", "path"])
def test_an_out_path_too_long_for_the_file_system_is_refused(tmp_path, what):
    out = tmp_path / ("n" * 256) if what == "name" else tmp_path.joinpath(*["d" * 200] * 21)
    with pytest.raises(OutputError) as err:
        o.check_out_path(out)
    assert str(err.value) == f"--out is too long a path ({len(str(out))} characters)"
    o.check_out_path(tmp_path / ("n" * 255))          # the longest name allowed


def test_a_foreign_folder_names_three_of_its_files(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    for name in ("a.txt", "b.txt", "c.txt", "d.txt"):
        (out / name).write_text("user")
    with pytest.raises(OutputError) as err:
        OutputSet(out, "x")
    assert str(err.value) == (f"--out {out} holds files this command did not write (a.txt, "
                              f"b.txt, c.txt ...); choose a new or empty folder")
    (out / "d.txt").unlink()
    with pytest.raises(OutputError) as err:
        OutputSet(out, "x")
    assert "(a.txt, b.txt, c.txt);" in str(err.value)


def test_a_pre_manifest_result_is_not_replaced_without_overwrite(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "metadata.json").write_text(json.dumps({"package": "casadi-wake",
                                                   "command": "calibrate"}))
    for f in ("scenarios.csv", "bins.csv", "conditions.csv"):
        (out / f).write_text("x")
    with pytest.raises(OutputError) as err:
        OutputSet(out, "calibrate", resumable=False)
    assert str(err.value) == (f"--out {out} already holds a finished casadi-wake calibrate "
                              f"result; pass --overwrite to replace it (only the files it "
                              f"wrote are removed), or choose another --out")


def test_an_out_path_of_exactly_the_longest_length_is_accepted(tmp_path):
    """4,000 bytes is the longest absolute --out accepted (the file system's own limit is
    4,096): one byte more is refused."""
    base = str(tmp_path.absolute())
    need = 4000 - len(base) - 1                   # the bytes after "base/"
    parts = []
    while need > 0:
        n = min(200, need)
        if need - n == 1:                         # leave room for the next separator
            n -= 2
        parts.append("p" * n)
        need -= n + (1 if need - n > 0 else 0)
    out = tmp_path.joinpath(*parts)
    assert len(str(out.absolute()).encode()) == 4000
    assert o.check_out_path(out) == out
    with pytest.raises(OutputError) as err:
        o.check_out_path(Path(str(out) + "q"))
    assert str(err.value) == f"--out is too long a path ({len(str(out)) + 1} characters)"
