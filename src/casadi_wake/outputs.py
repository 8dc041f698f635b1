"""Output folders a command owns, and the fingerprints that key stored results.

A command writes only what it owns:

- ``--out`` that does not exist (or is empty) is created and becomes the command's own;
- an existing folder is used only if it carries this command's own :data:`MANIFEST` (the
  files it wrote, with their sha256, written last: the manifest is the commit marker), an
  unfinished run of this command (:data:`STAGE`), or, for folders written before manifests
  existed, the signature files of this command (:data:`LEGACY_SIGNATURES`) with a
  ``metadata.json`` that names the package; any other folder is refused in one line before
  any work, and so is a finished result of *another* command;
- work goes into ``OUT/.casadi-wake-partial/`` (same file system: mount points, ``.`` and
  ``..`` work); at the end each file is moved into place atomically (``os.replace``) and the
  new manifest is written last, so an interrupted run is never mistaken for a result;
- files it did not write are never deleted or overwritten: before anything moves, a file in
  the way that this command did not write stops the commit with its name;
- ``--resume`` continues an unfinished run of the same command and fingerprint (or reuses a
  finished result's stored work); ``--restart`` discards only that unfinished work;
  ``--overwrite`` replaces a finished result, removing only the files its manifest lists;
- a lock per folder (``OUT/.casadi-wake.lock``, ``fcntl``/``msvcrt``): a second run on the
  same folder is told the PID of the live one and never touches its work;
- an input inside ``--out`` (SCADA, layout, config, ...) is refused;
- a run that fails before it stored anything leaves no trace: the staging folder goes, and
  so does ``OUT`` if this run created it.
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

from .locks import FolderLock

MANIFEST = "manifest.json"
STAGE = ".casadi-wake-partial"
from .locks import LOCK  # noqa: E402
RUN = ".casadi-wake-run.json"   # inside STAGE: command, fingerprint, pid, files being committed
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


class OutputError(ValueError):
    """The output folder cannot be used (one line naming it and saying what to do)."""


def stage_path(out) -> Path:
    """Where a command's unfinished work lives: ``OUT/.casadi-wake-partial``."""
    return Path(out) / STAGE


def _nearest_existing(p: Path) -> Path:
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_out_path(out) -> Path:
    """Refuse an out path that is a file, lies under a file, or cannot be written."""
    if str(out).strip() == "":
        raise OutputError("--out is empty: name a folder")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out} exists and is not a folder")
    if len(out.name.encode()) > 255 or len(str(out.absolute()).encode()) > 4000:
        raise OutputError(f"--out is too long a path ({len(str(out))} characters)")
    base = _nearest_existing(out.absolute())
    if not base.is_dir():
        raise OutputError(f"--out {out}: {base} is a file, not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise OutputError(f"--out {out}: no permission to write in {base}")
    return out


# --------------------------------------------------------------------------- what is there
def read_manifest(out) -> dict | None:
    path = Path(out) / MANIFEST
    if not path.is_file():
        return None
    try:
        man = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(man, dict) or man.get("package") != PACKAGE or "files" not in man:
        return None
    return man


def _read_run(out) -> dict | None:
    path = stage_path(out) / RUN
    try:
        rec = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return rec if isinstance(rec, dict) and rec.get("package") == PACKAGE else None


def legacy_command(out) -> str | None:
    """The command that wrote a pre-manifest folder of this package, or None: its
    ``metadata.json`` names the package (its ``versions``) and the folder holds that
    command's signature files."""
    out = Path(out)
    try:
        meta = json.loads((out / "metadata.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(meta, dict):
        return None
    if meta.get("package") == PACKAGE and meta.get("command") in LEGACY_SIGNATURES:
        return meta["command"]
    if PACKAGE not in (meta.get("versions") or {}):
        return None
    for command, files in LEGACY_SIGNATURES.items():
        if all(any(out.glob(f)) for f in files):
            return command
    return None


def folder_state(out) -> dict:
    """What ``out`` holds: ``kind`` one of ``absent``, ``empty``, ``finished``, ``unfinished``,
    ``legacy``, ``foreign``; with ``command`` (whose result or run), ``manifest``, ``run``."""
    out = Path(out)
    if not out.exists():
        return {"kind": "absent"}
    entries = [p.name for p in out.iterdir()]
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
def _files(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _write_json(path: Path, obj) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=1, default=str) + "\n")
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
        if kind in ("finished", "legacy") and not (self.overwrite or self.resume):
            raise OutputError(f"--out {out} already holds a finished {mine} result; pass "
                              f"--overwrite to replace it (only the files it wrote are "
                              f"removed)" + (", --resume to reuse its stored work"
                                             if self.resumable else "")
                              + ", or choose another --out")
        return st

    # ----------------------------------------------------------------------------- running
    def __enter__(self) -> Path:
        if not self.out.exists():
            self.out.mkdir(parents=True)
            self._created = True
        self._lock = FolderLock(self.out).acquire()
        try:
            self.state = self._check_state(folder_state(self.out))   # again, under the lock
            self._prepare()
        except BaseException:
            self._cleanup(keep=False)
            raise
        return self.work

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
            for rel in man["files"]:
                src = self.out / rel
                if src.is_file():
                    (self.work / rel).parent.mkdir(parents=True, exist_ok=True)
                    shutil.copy2(src, self.work / rel)
            # copies of a finished result are no unfinished work: a refused or failed resume
            # that added nothing leaves the folder as it was
            self._copied = {rel: file_digest(self.work / rel) for rel in _files(self.work)}
        _write_json(self.work / RUN, dict(package=PACKAGE, command=self.command,
                                          fingerprint=self.fingerprint, pid=os.getpid(),
                                          started_utc=_now(), committing=[]))

    def _discard(self):
        """Remove this command's unfinished work: the staging folder and any file an
        interrupted commit had already moved (listed in its run record)."""
        run = self.state.get("run") or {}
        for rel in run.get("committing", []):
            p = self.out / rel
            if p.is_file() and rel not in (self.state.get("manifest") or {}).get("files", {}):
                p.unlink()
        shutil.rmtree(self.work, ignore_errors=True)
        self.state = folder_state(self.out) if (self.out / MANIFEST).exists() else \
            {"kind": "empty"}

    def __exit__(self, exc_type, exc, tb):
        try:
            if exc_type is None:
                self.commit()
                self._cleanup(keep=True)
            else:
                self._cleanup(keep=self.resumable and self._holds_work())
        except BaseException:
            self._cleanup(keep=self.resumable and self._holds_work())
            raise
        return False

    def _holds_work(self) -> bool:
        """Whether the staging folder holds anything worth resuming: beyond its records and
        beyond unchanged copies of a finished result this run resumed from."""
        if not self.work.is_dir():
            return False
        copied = getattr(self, "_copied", {})
        return any(Path(rel).name not in (RUN, MANIFEST) and
                   (rel not in copied or file_digest(self.work / rel) != copied[rel])
                   for rel in _files(self.work))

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
        """Move every staged file into ``out`` (each atomically), remove the old manifest's
        files the new set does not hold, and write the new manifest last."""
        old = self.state.get("manifest") if self.state["kind"] in ("finished",
                                                                   "unfinished") else None
        old_files = set((old or {}).get("files", {}))
        legacy = self.state["kind"] == "legacy"
        staged = [rel for rel in _files(self.work) if rel != RUN]
        run = _read_run(self.out) or {}
        replaceable = old_files | set(run.get("committing", []))
        in_the_way = [rel for rel in staged if (self.out / rel).exists()
                      and rel not in replaceable and not legacy]
        if (self.out / MANIFEST).exists() and old is None:
            in_the_way.append(MANIFEST)
        if in_the_way:
            raise OutputError(f"--out {self.out}: {in_the_way[0]} is in the way and was not "
                              f"written by casadi-wake {self.command}; move it, or choose "
                              f"another --out" + (" (the finished work is kept for --resume)"
                                                  if self.resumable else ""))
        digests = {rel: file_digest(self.work / rel) for rel in staged}
        run["committing"] = sorted(set(run.get("committing", [])) | set(staged))
        _write_json(self.work / RUN, run)
        if old is not None:
            (self.out / MANIFEST).unlink(missing_ok=True)   # from here on: unfinished
        for rel in staged:
            dst = self.out / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            _move(self.work / rel, dst)
        for rel in sorted(old_files - set(staged)):
            p = self.out / rel
            if p.is_file() and (old["files"].get(rel) in (None, file_digest(p))):
                p.unlink()                      # ours, unchanged since we wrote it
        _prune_empty_dirs(self.out, {str(Path(r).parent) for r in old_files - set(staged)})
        _write_json(self.out / MANIFEST, dict(
            package=PACKAGE, version=_version(), command=self.command,
            fingerprint=self.fingerprint, created_utc=_now(), files=digests))
        shutil.rmtree(self.work, ignore_errors=True)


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
    from . import __version__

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
