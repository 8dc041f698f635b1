"""Output folders a command owns, and the fingerprints that key stored results.

A command writes only what it owns:

- ``--out`` that does not exist (or is empty) is created and becomes the command's own;
- an existing folder is used only if it carries this command's own ``MANIFEST`` (the
  files it wrote, with their sha256, written last: the manifest is the commit marker), an
  unfinished run of this command (``STAGE``), or, for folders written before manifests
  existed, the complete signature files of this command (``LEGACY_SIGNATURES``) with a
  ``metadata.json`` that names the package and no staging leftovers; any other folder is
  refused in one line before any work, and so is a finished result of *another* command;
- work goes into ``OUT/.casadi-wake-partial/`` (same file system: mount points, ``.`` and
  ``..`` work); at the end each file is moved into place atomically (``os.replace``) and the
  new manifest is written last, so an interrupted run is never mistaken for a result;
- files it did not write are never deleted or overwritten: before anything moves, a file in
  the way that this command did not write, or a listed file the user changed since, stops the
  commit with its name;
- ``--resume`` continues an unfinished run of the same command and fingerprint (or reuses a
  finished result's stored work, each file checked against its sha256); ``--restart``
  discards only that unfinished work; ``--overwrite`` replaces a finished result, removing
  and replacing only the files its manifest lists, and only while they are unchanged;
- a lock per folder (``OUT/.casadi-wake.lock``, ``fcntl``/``msvcrt``): a second run on the
  same folder is told the PID of the live one and never touches its work;
- an input inside ``--out`` (SCADA, layout, config, ...) is refused;
- a run that fails before it stored anything leaves no trace: the staging folder goes, and
  so does ``OUT`` if this run created it.

**A path read from a file is data, never a command.** Every path this layer takes from a
file it reads (a manifest's entries, a run record's commit journal) is checked by
``contained`` before anything is done with it: a relative path of plain names (no
``..``, no ``.``, no absolute or drive part, no empty part), with no symbolic link on the way
from ``--out`` to it (the file itself included), whose resolved location lies inside
``--out``; and it is deleted, replaced or reused only after its sha256 matches the one the
package recorded for it. A manifest or journal with an entry that fails either check makes
the whole folder refused, in one line, before any work. The staging folder and every folder
a commit writes through must be real folders, not links.

**The commit is journalled** (``OutputSet.commit``), so that a crash at any step (even
SIGKILL) leaves a folder that the next run of the same command can finish (``--resume``,
``--overwrite``) or undo (``--restart``), and never a mixture taken for a result:

1. every check (containment, links, files in the way, changed files) before anything moves;
2. the journal is written into the staging folder's run record: the new files with their
   sha256 and the old files (the finished result being replaced) with theirs;
3. the old manifest and the old files are moved into the staging folder's backup;
4. the new files are moved into place;
5. the new manifest is written; 6. the staging folder (and the backup) is removed.

From step 2 until step 6 the folder reads as an unfinished run (its run record is there):
*finishing* moves what is left of steps 3-4 and writes the manifest; *undoing* moves the new
files back and the backup back, so the old result (or an empty folder) is exactly as it was.
"""

from __future__ import annotations

import datetime as _dt
import errno
import hashlib
import json
import os
import shutil
from pathlib import Path

import pandas as pd

from .errors import OutputError
from .locks import LOCK, FolderLock

MANIFEST = "manifest.json"
STAGE = ".casadi-wake-partial"
RUN = ".casadi-wake-run.json"   # inside STAGE: command, fingerprint, pid, the commit journal
BACKUP = ".casadi-wake-old"     # inside STAGE: the replaced result, during a commit
PACKAGE = "casadi-wake"
OURS = {STAGE, LOCK}           # and MANIFEST, when it is this package's

# files that identify a folder one of our commands wrote before manifests existed
LEGACY_SIGNATURES = {
    "table": ("table.csv", "table.parquet"),     # bins/ may be left out of a repository
    "calibrate": ("scenarios.csv", "bins.csv", "conditions.csv"),
    "validate": ("scores.csv", "cross_validation.csv"),
    "demo": ("summary.md", "flow_aligned.png"),
    "closed-loop": ("runs.csv", "energy_ratio.csv"),
    "case-study": ("*/table1.md", "*/per_sample_powers.csv"),
    "open-loop-case-studies": ("table1.md", "table1.csv"),
}


def stage_path(out) -> Path:
    """Where a command's unfinished work lives: ``OUT/.casadi-wake-partial``."""
    return Path(out) / STAGE


def _step(name: str) -> None:
    """A named step of a commit (a no-op: the crash tests stop the process here)."""


def _nearest_existing(p: Path) -> Path:
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_out_path(out) -> Path:
    """Refuse an out path that is empty, a file, lies under a file, or cannot be written."""
    if out is None or str(out).strip() == "":
        raise OutputError("--out is empty: name a folder")
    out = Path(out)
    if len(out.name.encode(errors="surrogateescape")) > 255 or \
            len(str(out.absolute()).encode(errors="surrogateescape")) > 4000:
        raise OutputError(f"--out is too long a path ({len(str(out))} characters)")
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out} exists and is not a folder")
    base = _nearest_existing(out.absolute())
    if not base.is_dir():
        raise OutputError(f"--out {out}: {base} is a file, not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise OutputError(f"--out {out}: no permission to write in {base}")
    return out


# ------------------------------------------------------------------ paths read from files
def _shown(x) -> str:
    """A value read from a file, as text for a message (cut at 80 characters)."""
    s = x if isinstance(x, str) else json.dumps(x, default=str)
    s = s.encode("utf-8", "backslashreplace").decode("utf-8")
    return s if len(s) <= 80 else s[:77] + "..."


def is_digest(d) -> bool:
    """Whether ``d`` is a sha256 as this package records it (64 lowercase hex digits)."""
    return isinstance(d, str) and len(d) == 64 and all(c in "0123456789abcdef" for c in d)


def contained(root, rel, source: str) -> Path:
    """``root / rel`` for a path ``rel`` read from a file (``source`` names that file in the
    message), checked to stay inside ``root``: a relative path of plain names (no ``..``, no
    ``.``, no empty, absolute or drive part), no symbolic link on the way from ``root`` to it
    (the path itself included), and resolving inside ``root``. Raises ``OutputError``
    (one line naming the file and the entry) otherwise; creates nothing."""
    root = Path(root)
    bad = None
    if not isinstance(rel, str) or rel == "" or "\x00" in rel or "\\" in rel:
        bad = "is not a plain relative path"
    else:
        parts = rel.split("/")
        if rel.startswith("/") or (len(parts[0]) >= 2 and parts[0][1] == ":"):
            bad = "is an absolute path"
        elif any(p in ("", ".", "..") for p in parts):
            bad = "leaves the folder or is not a plain path (it has '..', '.' or '//')"
    if bad is None:
        p = root
        for part in rel.split("/"):
            p = p / part
            if p.is_symlink():
                bad = (f"goes through the symbolic link {p.relative_to(root).as_posix()}"
                       if p != root / rel else "is a symbolic link")
                break
            if not p.exists():
                break
    if bad is None:
        real_root = root.resolve()
        target = (root / rel).resolve()
        if target != real_root and real_root not in target.parents:
            bad = "resolves outside the folder"
    if bad is not None:
        raise OutputError(f"--out {root}: {source} lists {_shown(rel)}, which {bad}; a path "
                          f"read from a file must name a file inside --out: nothing was "
                          f"changed; move the folder away or choose another --out")
    return root / rel


def _checked_files(root: Path, files, source: str) -> dict:
    """``files`` (a ``{relative path: sha256}`` read from ``source``), each entry checked by
    ``contained`` and its digest by ``is_digest``."""
    if not isinstance(files, dict):
        raise OutputError(f"--out {root}: {source} does not list its files as a table of "
                          f"paths and sha256 digests; move the folder away or choose another "
                          f"--out")
    for rel, digest in files.items():
        contained(root, rel, source)
        if not is_digest(digest):
            raise OutputError(f"--out {root}: {source} lists {_shown(rel)} without its sha256 "
                              f"(got {_shown(digest)}); this package records one for every "
                              f"file it writes: move the folder away or choose another --out")
    return files


def _unchanged(path: Path, digest: str) -> bool:
    """Whether ``path`` is a regular file (not a link) whose sha256 is ``digest``."""
    return path.is_file() and not path.is_symlink() and file_digest(path) == digest


# --------------------------------------------------------------------------- what is there
def read_manifest(out) -> dict | None:
    """This package's manifest in ``out`` (its entries checked, see ``contained``), or
    None when there is none or it is not this package's (no ``package`` key naming it).
    A manifest that names this package but lists a path outside the folder, a link, or an
    entry without its sha256 is refused (``OutputError``)."""
    out = Path(out)
    path = out / MANIFEST
    if path.is_symlink():
        raise OutputError(f"--out {out}: {MANIFEST} is a symbolic link; this package never "
                          f"writes one: move the folder away or choose another --out")
    if not path.is_file():
        return None
    try:
        man = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(man, dict) or man.get("package") != PACKAGE or "files" not in man:
        return None
    _checked_files(out, man["files"], MANIFEST)
    return man


def _read_run(out) -> dict | None:
    out = Path(out)
    path = stage_path(out) / RUN
    try:
        rec = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not (isinstance(rec, dict) and rec.get("package") == PACKAGE):
        return None
    journal = rec.get("commit")
    if journal is not None:
        where = f"{STAGE}/{RUN}"
        if not isinstance(journal, dict):
            raise OutputError(f"--out {out}: {where} holds a damaged commit journal; move the "
                              f"folder away or choose another --out")
        _checked_files(out, journal.get("files", {}), where)
        _checked_files(out, journal.get("old", {}), where)
        for rel in journal.get("files", {}):
            contained(stage_path(out), rel, where)
        _files(stage_path(out), f"--out {out}: {STAGE}")       # no links in the stage
    return rec


def legacy_command(out) -> str | None:
    """The command that wrote a pre-manifest folder of this package, or None: its
    ``metadata.json`` names the package (its ``versions``, or ``package`` and ``command``),
    the folder holds **all** of that command's signature files, no staging leftovers and no
    ``manifest.json`` (one that is not this package's makes the folder foreign)."""
    out = Path(out)
    if any((out / name).exists() or (out / name).is_symlink() for name in (STAGE, MANIFEST)):
        return None                  # staging leftovers, or a manifest that is not ours
    try:
        meta = json.loads((out / "metadata.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(meta, dict):
        return None

    def signed(command):
        return all(any(out.glob(f)) for f in LEGACY_SIGNATURES[command])

    if meta.get("package") == PACKAGE and meta.get("command") in LEGACY_SIGNATURES:
        return meta["command"] if signed(meta["command"]) else None
    if PACKAGE not in (meta.get("versions") or {}):
        return None
    for command in LEGACY_SIGNATURES:
        if signed(command):
            return command
    return None


def folder_state(out) -> dict:
    """What ``out`` holds: ``kind`` one of ``absent``, ``empty``, ``finished``, ``unfinished``,
    ``legacy``, ``foreign``; with ``command`` (whose result or run), ``manifest``, ``run``.
    Raises ``OutputError`` for a folder whose records name this package but cannot be
    trusted (see ``contained``)."""
    out = Path(out)
    if not out.exists():
        return {"kind": "absent"}
    entries = [p.name for p in out.iterdir()]
    if (out / STAGE).is_symlink() or ((out / STAGE).exists() and not (out / STAGE).is_dir()):
        raise OutputError(f"--out {out}: {STAGE} is not a folder of this package (a link or a "
                          f"file); move it away or choose another --out")
    run = _read_run(out) if STAGE in entries else None
    if run is not None:
        return {"kind": "unfinished", "command": run.get("command"), "run": run,
                "manifest": read_manifest(out)}
    man = read_manifest(out)
    if man is not None:
        return {"kind": "finished", "command": man.get("command"), "manifest": man}
    if not [e for e in entries if e not in OURS]:     # (a manifest.json not ours counts)
        return {"kind": "empty"}
    cmd = legacy_command(out)
    if cmd is not None:
        return {"kind": "legacy", "command": cmd}
    return {"kind": "foreign", "entries": sorted(e for e in entries if e not in OURS)}


# ----------------------------------------------------------------------------- output sets
def _files(root: Path, where: str | None = None) -> list[str]:
    """Every file under ``root`` (relative POSIX paths), refusing links and anything that is
    neither a file nor a folder (``where`` names the folder in the message)."""
    found = []
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            if p.is_symlink() or not (p.is_dir() or p.is_file()):
                rel = p.relative_to(root).as_posix()
                raise OutputError(f"{where or root}: {_shown(rel)} is a link or a special "
                                  f"file, which this package never writes; move it away")
        for n in dirnames + filenames:
            try:
                n.encode("utf-8")
            except UnicodeEncodeError:
                rel = (Path(dirpath) / n).relative_to(root).as_posix()
                raise OutputError(f"{where or root}: {_shown(rel)} has a name that is not "
                                  f"UTF-8 text; rename or move it") from None
        found += [(Path(dirpath) / n).relative_to(root).as_posix() for n in filenames]
    return sorted(found)


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _write_json(path: Path, obj) -> None:
    """``obj`` as json at ``path``, atomically (a temporary file, flushed, renamed)."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(json.dumps(obj, indent=1, default=str) + "\n")
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


class OutputSet:
    """``with OutputSet(out, "table", ...) as work:`` write everything into ``work``; on
    success each file moves into ``out`` and the manifest is written last (module docstring).

    Parameters
    ----------
    out : folder path
    command : the command's name (recorded in the manifest; a folder of another command's
        result is refused)
    resume, restart, overwrite : the ``--resume``/``--restart``/``--overwrite`` flags
    resumable : keep the unfinished work after a failure or an interrupt (lookup-table bins)
    fingerprint : what determined the result; ``--resume`` refuses an unfinished run that was
        started with another
    inputs : ``{label: path}`` of the command's input files, refused when inside ``out``
    """

    def __init__(self, out, command: str, resume: bool = False, restart: bool = False,
                 overwrite: bool = False, resumable: bool = True, fingerprint: str | None = None,
                 inputs: dict | None = None):
        if resume and restart:
            raise OutputError("--resume and --restart exclude each other")
        self.out = check_out_path(out)
        self.command, self.fingerprint = command, fingerprint
        self.resume, self.restart, self.overwrite = resume, restart, overwrite
        self.resumable = resumable
        self.work = stage_path(self.out)
        self._check_inputs(inputs or {})
        if self.out.is_dir():
            FolderLock(self.out).check_free()
        self.state = self._check_state(folder_state(self.out))
        self._lock = None
        self._created = False
        self._journaled = False
        self.recovered = None       # "finished" / "undone": an interrupted commit, before work

    # ------------------------------------------------------------------ checks (no writes)
    def _check_inputs(self, inputs: dict):
        root = self.out.resolve()
        for label, path in inputs.items():
            if path is None or not isinstance(path, (str, os.PathLike)):
                continue
            p = Path(path).resolve()
            if p == root or root in p.parents:
                raise OutputError(f"{label} {path} lies inside --out {self.out}: "
                                  f"a run may replace what is there; choose an --out that "
                                  f"does not contain its inputs")

    def _flags(self) -> str:
        return ("--resume or --overwrite to finish it" if self.resumable
                else "--overwrite to finish it")

    def _check_state(self, st: dict) -> dict:
        kind, cmd, out = st["kind"], st.get("command"), self.out
        mine = f"casadi-wake {self.command}"
        if kind == "foreign":
            shown = ", ".join(st["entries"][:3]) + (" ..." if len(st["entries"]) > 3 else "")
            raise OutputError(f"--out {out} holds files this command did not write ({shown}); "
                              f"choose a new or empty folder")
        if kind in ("finished", "legacy", "unfinished") and cmd != self.command:
            what = "an unfinished run" if kind == "unfinished" else "the result"
            raise OutputError(f"--out {out} holds {what} of casadi-wake {cmd}, not of {mine}; "
                              f"choose another --out")
        if kind == "unfinished" and st["run"].get("commit") is not None:
            if not (self.resume or self.restart or self.overwrite):
                raise OutputError(f"--out {out} holds a {mine} result whose commit was "
                                  f"interrupted; pass {self._flags()}, or --restart to undo "
                                  f"it (the earlier result, if any, comes back as it was)")
            return st                      # finished or undone under the lock (__enter__)
        if kind == "unfinished":
            run = st["run"]
            if not (self.resume or self.restart):
                raise OutputError(f"--out {out} holds an unfinished {mine} run (started "
                                  f"{run.get('started_utc', '?')}); pass --resume to continue "
                                  f"it or --restart to discard it (only its own files)")
            if self.resume and not self.resumable:
                raise OutputError(f"{mine} cannot resume; pass --restart to discard the "
                                  f"unfinished run in --out {out}")
            if (self.resume and self.fingerprint is not None
                    and run.get("fingerprint") not in (None, self.fingerprint)):
                raise OutputError(f"--out {out} holds an unfinished {mine} run started with "
                                  f"another configuration or data; pass --restart to discard "
                                  f"it, or --resume with the inputs it was started with")
            if self.resume:
                _files(self.work, f"--out {out}: {STAGE}")   # no links inside the stage
        if kind in ("finished", "legacy") and not (self.overwrite or self.resume):
            raise OutputError(f"--out {out} already holds a finished {mine} result; pass "
                              f"--overwrite to replace it (only the files it wrote are "
                              f"removed)" + (", --resume to reuse its stored work"
                                             if self.resumable else "")
                              + ", or choose another --out")
        if kind == "finished":
            self._check_unchanged(st["manifest"])
        return st

    def _check_unchanged(self, man: dict) -> None:
        """Every file the manifest lists that is there is as the package wrote it (before
        ``--overwrite`` replaces or ``--resume`` reuses it); a missing one is fine."""
        verb = "--resume reuses" if self.resume else "--overwrite replaces"
        for rel, digest in man["files"].items():
            p = self.out / rel
            if p.is_symlink() or (p.exists() and not p.is_file()):
                raise OutputError(f"--out {self.out}: {rel} is in the way: it is a folder or a "
                                  f"link where casadi-wake {self.command} wrote a file; move "
                                  f"it away, or choose another --out")
            if p.exists() and not _unchanged(p, digest):
                raise OutputError(f"--out {self.out}: {rel} was changed after casadi-wake "
                                  f"{self.command} wrote it (its sha256 differs from "
                                  f"{MANIFEST}); {verb} only files left as they were "
                                  f"written: move it away, or choose another --out")

    # ----------------------------------------------------------------------------- running
    def __enter__(self) -> Path:
        if not self.out.exists():
            self.out.mkdir(parents=True)
            self._created = True
        self._lock = FolderLock(self.out).acquire()
        try:
            st = folder_state(self.out)                    # again, under the lock
            if st["kind"] == "unfinished" and st["run"].get("commit") is not None \
                    and st.get("command") == self.command:
                self._journaled = True      # a refused recovery keeps journal and backup
                self._recover(st)
                self._journaled = False
                st = folder_state(self.out)
            self.state = self._check_state(st)
            self._prepare()
        except BaseException:
            self._cleanup(keep=self._journaled)
            raise
        return self.work

    def _recover(self, st: dict) -> None:
        """Finish (``--resume``, ``--overwrite``) or undo (``--restart``) an interrupted
        commit, from its journal; an undone replacement then runs as ``--overwrite``."""
        journal = st["run"]["commit"]
        if self.restart:
            _undo(self.out, journal)
            self.restart, self.overwrite = False, bool(journal.get("old"))
            self.recovered = "undone"
        else:
            _finish(self.out, journal, self.command)
            self.recovered = "finished"

    def _prepare(self):
        kind = self.state["kind"]
        if kind == "unfinished" and self.restart:
            self._discard()
        elif kind == "unfinished" and self.resume:
            run = self.state["run"]
            run.update(pid=os.getpid(), resumed_utc=_now())
            _write_json(self.work / RUN, run)
            return
        if self.work.exists():          # a staging folder without a readable run record
            shutil.rmtree(self.work)
        self.work.mkdir()
        man = self.state.get("manifest") if kind == "finished" else None
        if self.resume and man is not None:      # continue from a finished set's stored work
            for rel, digest in man["files"].items():
                src = self.out / rel
                if not src.is_file():
                    continue
                dst = self.work / rel
                dst.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, dst)
                if file_digest(dst) != digest:           # changed since the check: refuse
                    raise OutputError(f"--out {self.out}: {rel} changed while it was being "
                                      f"read; run again")
            # copies of a finished result are no unfinished work: a refused or failed resume
            # that added nothing leaves the folder as it was
            self._copied = {rel: file_digest(self.work / rel) for rel in _files(self.work)}
        _write_json(self.work / RUN, dict(package=PACKAGE, command=self.command,
                                          fingerprint=self.fingerprint, pid=os.getpid(),
                                          started_utc=_now()))

    def _discard(self):
        """Remove this command's unfinished work: the staging folder only (a path listed in
        a run record is never deleted on its word)."""
        shutil.rmtree(self.work, ignore_errors=True)
        self.state = folder_state(self.out) if (self.out / MANIFEST).exists() else \
            {"kind": "empty"}

    def __exit__(self, exc_type, exc, tb):
        try:
            if exc_type is None:
                self.commit()
                self._cleanup(keep=True)
            else:
                self._cleanup(keep=self._journaled or (self.resumable and self._holds_work()))
        except BaseException:
            self._cleanup(keep=self._journaled or (self.resumable and self._holds_work()))
            raise
        return False

    def _holds_work(self) -> bool:
        """Whether the staging folder holds anything worth resuming: beyond its records and
        beyond unchanged copies of a finished result this run resumed from."""
        if not self.work.is_dir():
            return False
        copied = getattr(self, "_copied", {})
        try:
            files = _files(self.work)
        except OutputError:
            return True
        return any(Path(rel).name not in (RUN, MANIFEST) and
                   (rel not in copied or file_digest(self.work / rel) != copied[rel])
                   for rel in files)

    def _cleanup(self, keep: bool):
        if not keep:
            shutil.rmtree(self.work, ignore_errors=True)
        if self._lock is not None:
            self._lock.release()
            self._lock = None
        if self._created and self.out.is_dir() and not any(self.out.iterdir()):
            self.out.rmdir()

    # ------------------------------------------------------------------------------ commit
    def commit(self):
        """Move every staged file into ``out`` and write the new manifest last, journalled
        (module docstring): every check first; then the journal; the old result into the
        backup; the new files into place; the manifest; the staging folder removed."""
        out, work, cmd = self.out, self.work, self.command
        kind = self.state["kind"]
        old = self.state.get("manifest") if kind in ("finished", "unfinished") else None
        old_files = dict((old or {}).get("files", {}))
        legacy = kind == "legacy"
        staged = [rel for rel in _files(work, f"--out {out}: {STAGE}")
                  if rel != RUN and not rel.startswith(BACKUP + "/")]
        keep = " (the finished work is kept for --resume)" if self.resumable else ""
        backup = {}
        for rel in staged:
            dst = contained(out, rel, f"the staging folder {STAGE}")
            there = dst.exists() or dst.is_symlink()
            if there and (dst.is_symlink() or not dst.is_file()):
                raise OutputError(f"--out {out}: {rel} is in the way: it is a folder or a link "
                                  f"where casadi-wake {cmd} writes a file; move it, or choose "
                                  f"another --out{keep}")
            if not there:
                continue
            if rel in old_files:
                if file_digest(dst) != old_files[rel]:
                    raise OutputError(f"--out {out}: {rel} was changed after casadi-wake {cmd} "
                                      f"wrote it; --overwrite replaces only files left as "
                                      f"they were written: move it away, or choose another "
                                      f"--out{keep}")
                backup[rel] = old_files[rel]
            elif legacy:
                backup[rel] = file_digest(dst)
            else:
                raise OutputError(f"--out {out}: {rel} is in the way and was not written by "
                                  f"casadi-wake {cmd}; move it, or choose another --out{keep}")
        for rel in sorted(set(old_files) - set(staged)):      # ours, unchanged: removed
            p = out / rel
            if _unchanged(p, old_files[rel]):
                backup[rel] = old_files[rel]
        if (out / MANIFEST).exists() and old is None:
            raise OutputError(f"--out {out}: {MANIFEST} is in the way and was not written by "
                              f"casadi-wake {cmd}; move it, or choose another --out{keep}")
        digests = {rel: file_digest(work / rel) for rel in staged}
        new_manifest = dict(package=PACKAGE, version=_version(), command=cmd,
                            fingerprint=self.fingerprint, created_utc=_now(), files=digests)
        run = _read_run(out) or dict(package=PACKAGE, command=cmd,
                                     fingerprint=self.fingerprint, pid=os.getpid(),
                                     started_utc=_now())
        run.pop("committing", None)
        run["commit"] = dict(files=digests, old=backup,
                             old_manifest=old, manifest=new_manifest)
        _write_json(work / RUN, run)                                 # 2. the journal
        self._journaled = True
        _step("journal")
        _finish(out, run["commit"], cmd)                              # 3.-6.


def _backup_path(out: Path, rel: str) -> Path:
    return stage_path(out) / BACKUP / rel


def _finish(out: Path, journal: dict, command: str) -> None:
    """Steps 3-6 of a commit from its journal, from wherever an interruption left them:
    the old manifest and old files into the backup, the new files into place, the new
    manifest (the journal's, or one of ``command`` listing the journal's files), the staging
    folder removed. Idempotent; refuses (naming the file) a file that matches neither its
    old nor its new sha256, leaving the journal and the backup for the next run."""
    out, work = Path(out), stage_path(out)
    files, old = journal.get("files", {}), journal.get("old", {})
    previous = journal.get("old_manifest")
    if previous is not None and (out / MANIFEST).is_file() and \
            not _backup_path(out, MANIFEST).exists() and \
            (read_manifest(out) or {}).get("files") == previous.get("files"):
        dst = _backup_path(out, MANIFEST)
        dst.parent.mkdir(parents=True, exist_ok=True)
        _move(out / MANIFEST, dst)                                    # 3. old manifest
        _step("old manifest")
    for rel, digest in old.items():
        p, b = out / rel, _backup_path(out, rel)
        if b.exists() or not p.is_file():
            continue                                  # backed up already, or never there
        if rel in files and not (work / rel).exists():
            continue                                  # the new file is in place already
        if file_digest(p) != digest:
            raise OutputError(f"--out {out}: {rel} changed during an interrupted commit; move "
                              f"it away, then run again")
        b.parent.mkdir(parents=True, exist_ok=True)
        _move(p, b)                                                    # 3. old files
        _step(f"backup {rel}")
    for rel, digest in files.items():
        src, dst = work / rel, contained(out, rel, f"{STAGE}/{RUN}")
        if src.is_file():
            if (dst.exists() or dst.is_symlink()) and not _unchanged(dst, digest):
                raise OutputError(f"--out {out}: {rel} is in the way of an interrupted "
                                  f"commit and was not written by this package; move it "
                                  f"away, then run again")
            dst.parent.mkdir(parents=True, exist_ok=True)
            _move(src, dst)                                            # 4. new files
            _step(f"move {rel}")
        elif not _unchanged(dst, digest):
            raise OutputError(f"--out {out}: the interrupted commit cannot be finished: {rel} "
                              f"is missing from the staging folder; pass --restart to undo it")
    _prune_empty_dirs(out, {str(Path(r).parent) for r in old if r not in files})
    manifest = journal.get("manifest") or dict(package=PACKAGE, version=_version(),
                                               command=command, files=files)
    _write_json(out / MANIFEST, manifest)                              # 5. new manifest
    _step("manifest")
    shutil.rmtree(work)                                                # 6. done
    _step("done")


def _undo(out: Path, journal: dict) -> None:
    """Undo an interrupted commit from its journal: the new files it moved go back into the
    staging folder, the backup back into place (the old manifest last), so the folder holds
    exactly what it held before the commit; then the staging folder is removed."""
    out, work = Path(out), stage_path(out)
    files, old = journal.get("files", {}), journal.get("old", {})
    if journal.get("old_manifest") is None and (out / MANIFEST).is_file():
        man = read_manifest(out)
        if man is not None and man.get("files") == files:       # step 5 was done: first run
            (out / MANIFEST).unlink()
    for rel, digest in files.items():
        dst = contained(out, rel, f"{STAGE}/{RUN}")
        if not (work / rel).exists() and _unchanged(dst, digest) and \
                not (rel in old and not _backup_path(out, rel).exists()):
            (work / rel).parent.mkdir(parents=True, exist_ok=True)
            _move(dst, work / rel)
    for rel in old:
        b = _backup_path(out, rel)
        if b.is_file():
            dst = contained(out, rel, f"{STAGE}/{RUN}")
            if dst.exists() or dst.is_symlink():
                raise OutputError(f"--out {out}: {rel} changed during an interrupted commit "
                                  f"and is in the way of the earlier result; move it away, "
                                  f"then run again")
            dst.parent.mkdir(parents=True, exist_ok=True)
            _move(b, dst)
    if _backup_path(out, MANIFEST).is_file():
        _move(_backup_path(out, MANIFEST), out / MANIFEST)
    elif journal.get("old_manifest") is not None and not (out / MANIFEST).exists():
        _write_json(out / MANIFEST, journal["old_manifest"])
    _prune_empty_dirs(out, {str(Path(r).parent) for r in files})
    shutil.rmtree(work)


def _move(src: Path, dst: Path):
    try:
        os.replace(src, dst)
    except OSError as exc:
        if exc.errno not in (errno.EXDEV, errno.EBUSY):
            raise
        tmp = dst.with_name(dst.name + ".casadi-wake-tmp")   # another device: copy, then swap
        shutil.copy2(src, tmp)
        os.replace(tmp, dst)
        src.unlink()


def _prune_empty_dirs(root: Path, rels):
    for rel in sorted(rels, key=lambda r: -len(Path(r).parts)):
        d = root / rel
        while d != root and d.is_dir() and not any(d.iterdir()):
            d.rmdir()
            d = d.parent


def _version() -> str:
    from .._util.version import __version__

    return __version__


# --------------------------------------------------------------------------- fingerprints
def file_digest(path) -> str:
    """sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def frame_digest(*frames: pd.DataFrame) -> str:
    """sha256 of DataFrames' contents (values, index and column names)."""
    h = hashlib.sha256()
    for df in frames:
        h.update(json.dumps(list(map(str, df.columns))).encode())
        if len(df):
            h.update(pd.util.hash_pandas_object(df, index=True).to_numpy().tobytes())
    return h.hexdigest()


def data_digest(source) -> str:
    """Digest of a SCADA source: a path (file bytes) or a DataFrame (contents)."""
    if source is None:
        return "none"
    if isinstance(source, pd.DataFrame):
        return frame_digest(source)
    return file_digest(source)
