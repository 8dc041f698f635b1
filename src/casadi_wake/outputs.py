"""Atomic output sets and the fingerprints that key stored results.

Every command writes into ``OUT.partial`` (a sibling of ``OUT``) and renames it to ``OUT`` only
when everything has been written, so a failure part-way never leaves a half set of outputs
that looks complete. The out path is checked before any computing. Commands with resumable
work (lookup-table bins) keep ``OUT.partial`` after an interrupt or a failure; ``--resume``
continues it (or a finished ``OUT``), ``--restart`` discards it.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path

import pandas as pd


class OutputError(ValueError):
    """The output path cannot be used (one line naming it)."""


def _nearest_existing(p: Path) -> Path:
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_out_path(out) -> Path:
    """Refuse an out path that is a file, lies under a file, or cannot be written."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {str(out)!r} exists and is not a folder")
    base = _nearest_existing(out.absolute().parent)
    if not base.is_dir():
        raise OutputError(f"--out {str(out)!r}: {str(base)!r} is a file, not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise OutputError(f"--out {str(out)!r}: no permission to write in {str(base)!r}")
    partial = partial_path(out)
    if partial.exists() and not partial.is_dir():
        raise OutputError(f"{str(partial)!r} exists and is not a folder")
    return out


def partial_path(out) -> Path:
    out = Path(out)
    return out.with_name(out.name + ".partial")


class OutputSet:
    """``with OutputSet(out, resume=..., restart=...) as work:`` write everything into
    ``work``; on success it becomes ``out`` (replacing an older ``out``).

    ``resumable`` commands keep ``work`` when the block fails (so ``--resume`` can continue);
    others remove it. Without ``resume`` or ``restart``, an existing ``OUT.partial`` of a
    resumable command is an error that says what to do, and so is an existing ``OUT`` when
    ``replace`` is False (tables: never recompute finished work by accident)."""

    def __init__(self, out, resume: bool = False, restart: bool = False,
                 resumable: bool = True, replace: bool = True):
        if resume and restart:
            raise OutputError("--resume and --restart exclude each other")
        self.out = check_out_path(out)
        self.work = partial_path(self.out)
        self.resume, self.restart, self.resumable = resume, restart, resumable
        if not (replace or resume or restart) and self.out.is_dir() and any(self.out.iterdir()):
            raise OutputError(f"--out {str(self.out)!r} already holds results; pass --resume to "
                              f"reuse its finished bins, --restart to recompute, or choose "
                              f"another --out")

    def __enter__(self) -> Path:
        if self.work.exists():
            if self.restart or not self.resumable:
                shutil.rmtree(self.work)
            elif not self.resume:
                raise OutputError(f"{str(self.work)!r} holds an interrupted run; pass --resume "
                                  f"to continue it or --restart to discard it")
        if not self.work.exists():
            if self.resume and self.out.is_dir():
                shutil.copytree(self.out, self.work)   # continue from a finished set
            else:
                self.work.mkdir(parents=True)
        return self.work

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.commit()
        elif not self.resumable:
            shutil.rmtree(self.work, ignore_errors=True)
        return False

    def commit(self):
        old = None
        if self.out.exists():
            old = self.out.with_name(f".{self.out.name}.old-{os.getpid()}")
            os.replace(self.out, old)
        os.replace(self.work, self.out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)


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
