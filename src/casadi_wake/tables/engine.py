"""Run table tasks on Dask (local cluster, any scheduler address) or in-process, storing every
finished bin as it completes so that an interrupted run resumes without redoing or losing work.

Store layout: ``OUT/bins/manifest.json`` (the fingerprint of everything that determines the
bins: the resolved configuration sections, the input data digest and the package version) and
``OUT/bins/<hash>.json``, one file per finished bin carrying the same fingerprint (written to a
temporary file and renamed, so a kill never leaves a half-written bin). Resuming under another
fingerprint is refused with the list of what changed. A bin whose solve was interrupted
(IPOPT's ``NonIpopt_Exception_Thrown``, or a signal seen during the solve) is never stored.
Each Dask task is submitted with retries, so a worker that dies costs only the bins it held.
Results do not depend on the scheduler: each bin is solved independently from the same numbers.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from pathlib import Path

from ..runs import interrupts
from ..config.schema import describe_changes
from ..runs.dask import check_scheduler, client as _dask_client
from .synthesis import solve_task


class StaleStoreError(ValueError):
    """Stored bins were computed under another fingerprint."""


def _name(key: str) -> str:
    return hashlib.sha1(key.encode()).hexdigest()[:16] + ".json"


def fingerprint_of(description: dict) -> str:
    return hashlib.sha256(json.dumps(description, sort_keys=True, default=str)
                          .encode()).hexdigest()


class BinStore:
    """Finished bins on disk, keyed by ``description`` (a JSON-able dict of everything that
    determined them)."""

    def __init__(self, out: Path, description: dict | None = None):
        self.dir = Path(out) / "bins"
        self.description = description or {}
        self.fingerprint = fingerprint_of(self.description)
        self.manifest = self.dir / "manifest.json"

    def _bin_files(self):
        return [p for p in self.dir.glob("*.json") if p.name != "manifest.json"]

    def open(self, resume: bool, restart: bool = False) -> int:
        """Prepare the store; returns the number of stored bins that will be reused."""
        files = self._bin_files() if self.dir.exists() else []
        if restart and self.dir.exists():
            shutil.rmtree(self.dir)
            files = []
        if files and not resume:
            raise StaleStoreError(f"{_where(self.dir)} already holds {len(files)} finished bins; "
                                  f"pass "
                                  f"--resume to continue, --restart to start over, or choose "
                                  f"another --out")
        if files or self.manifest.exists():
            old = (json.loads(self.manifest.read_text()) if self.manifest.exists()
                   else {"fingerprint": "(none)", "description": {}})
            if old.get("fingerprint") != self.fingerprint:
                changes = describe_changes(old.get("description", {}), self.description)
                raise StaleStoreError(
                    f"--resume refused: the {len(files)} stored bins in {_where(self.dir)} were "
                    f"computed under another configuration or data ("
                    + ("; ".join(changes[:6]) + ("; ..." if len(changes) > 6 else "")
                       if changes else "fingerprint differs")
                    + "); pass --overwrite (a finished result) or --restart (an unfinished "
                      "run) to start over")
        self.dir.mkdir(parents=True, exist_ok=True)
        tmp = self.manifest.with_suffix(".tmp")
        tmp.write_text(json.dumps({"fingerprint": self.fingerprint,
                                   "description": self.description}, indent=1, default=str))
        os.replace(tmp, self.manifest)
        return len(files)

    def done(self) -> set[str]:
        keys = set()
        for p in self._bin_files():
            try:
                rec = json.loads(p.read_text())
                if rec.get("fingerprint") == self.fingerprint:
                    keys.add(rec["key"])
                else:
                    p.unlink()
            except (json.JSONDecodeError, KeyError, OSError):
                p.unlink(missing_ok=True)  # unreadable leftovers are recomputed
        return keys

    def put(self, key: str, rows: list[dict]):
        tmp = self.dir / (_name(key) + ".tmp")
        tmp.write_text(json.dumps({"key": key, "fingerprint": self.fingerprint, "rows": rows},
                                  default=float))
        os.replace(tmp, self.dir / _name(key))

    def get(self, key: str) -> list[dict] | None:
        """The stored rows of one bin (None if it is not stored under this fingerprint)."""
        path = self.dir / _name(key)
        try:
            rec = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            return None
        return rec["rows"] if rec.get("fingerprint") == self.fingerprint else None

    def rows(self) -> list[dict]:
        out = []
        for p in sorted(self._bin_files()):
            out.extend(json.loads(p.read_text())["rows"])
        return out


def _interrupted_rows(rows: list[dict]) -> bool:
    return any(r.get("status") in interrupts.INTERRUPT_STATUSES for r in rows)


def _store(store: BinStore, key: str, rows: list[dict]):
    """Store one finished bin, unless its solve was interrupted (then stop the run)."""
    if _interrupted_rows(rows) or interrupts.was_interrupted():
        raise interrupts.Interrupted(interrupts.signal_name())
    store.put(key, rows)


def _progress(total, initial, enabled):
    from ..runs.progress import bar

    return bar(total, "lookup table", "bin", initial, enabled)


def _where(store_dir: Path) -> str:
    """A bin store as the user names it: ``--out OUT`` (not the staging folder inside)."""
    from ..runs.outputs import STAGE

    d = Path(store_dir)
    for parent in d.parents:
        if parent.name == STAGE:
            return f"--out {parent.parent}"
    return str(d)


def _chain_order(todo: list[dict]) -> list[dict]:
    """Tasks with every warm-start predecessor (``after``) before its successor; others keep
    their order."""
    keys = {t["key"] for t in todo}
    placed: set = set()
    out: list = []
    pending = list(todo)
    while pending:
        rest = []
        for t in pending:
            if t.get("after") in keys and t["after"] not in placed:
                rest.append(t)
            else:
                out.append(t)
                placed.add(t["key"])
        if len(rest) == len(pending):      # a cycle cannot happen (chains are sorted lines)
            raise ValueError("warm-start chains form a cycle")
        pending = rest
    return out


def run_tasks(tasks: list[dict], out: Path, scheduler: str = "local", resume: bool = False,
              n_workers: int | None = None, progress: bool = True, retries: int = 2,
              on_done=None, solve=solve_task, description: dict | None = None,
              restart: bool = False) -> dict:
    """Solve every task not yet stored. ``scheduler``: ``"local"`` (a
    ``dask.distributed.LocalCluster`` with one single-threaded worker process per core),
    ``"inprocess"`` (a plain loop here, for debugging), a scheduler address, or
    ``"file:PATH"`` (a Dask scheduler file; workers must run this casadi-wake). ``description``
    keys the store (see ``BinStore``); without ``resume`` an existing store is an error
    (never silently mixed), and under ``resume`` a store with another fingerprint is refused.
    ``solve`` is the per-bin function (an importable, picklable callable; default
    ``solve_task``). Returns counts. SIGINT/SIGTERM raise ``interrupts.Interrupted``
    with every finished bin kept and no interrupted bin stored.

    Warm starts: a task with ``after`` (the key of the bin it starts from:
    ``chain_tasks``) is solved after that bin, with its rows
    (``solve(t, previous_rows)``): in-process in chain order, on Dask as a task that depends
    on the other's future, or from the store when that bin was finished earlier. The chains
    are fixed by the configuration, so a resumed or distributed run gives the same bins."""
    check_scheduler(scheduler)
    store = BinStore(out, description)
    store.open(resume, restart)
    done = store.done()
    todo = _chain_order([t for t in tasks if t["key"] not in done])
    computed = 0
    finished: dict = {}          # rows of the bins finished in this run (warm starts)

    def previous(t):
        k = t.get("after")
        if k is None:
            return None
        return finished[k] if k in finished else store.get(k)
    with interrupts.interruptible():
        bar = _progress(len(tasks), len(tasks) - len(todo), progress)
        try:
            if scheduler == "inprocess" or not todo:
                for t in todo:
                    with interrupts.deferred():
                        rows = solve(t, previous(t)) if "after" in t else solve(t)
                    _store(store, t["key"], rows)
                    if "after" in t:
                        finished[t["key"]] = rows
                    computed += 1
                    if bar:
                        bar.update()
                    if on_done:
                        on_done(computed)
            else:
                from dask.distributed import as_completed

                cluster, client = _dask_client(scheduler, n_workers)
                # poll instead of blocking inside Dask: a signal then only sets the flag and
                # the loop stops at its next check, never half-way through a Dask call
                futures = []
                with interrupts.deferred():
                    try:
                        by_key: dict = {}
                        for t in todo:
                            args = (t,)
                            if "after" in t:   # the neighbour's future, or its stored rows
                                prev = by_key.get(t["after"])
                                args = (t, prev if prev is not None else previous(t))
                            by_key[t["key"]] = client.submit(
                                solve, *args, key=f"bin-{_name(t['key'])[:-5]}",
                                retries=retries, pure=False)
                        futures = list(by_key.values())
                        keys = {f.key: t["key"] for f, t in zip(futures, todo)}
                        ready = as_completed(futures)
                        while not ready.is_empty():
                            interrupts.check()
                            if not ready.has_ready():
                                time.sleep(0.05)
                                continue
                            for fut in ready.next_batch(block=False):
                                _store(store, keys[fut.key], fut.result())
                                computed += 1
                                if bar:
                                    bar.update()
                                if on_done:
                                    on_done(computed)
                    finally:
                        if interrupts.was_interrupted():
                            client.cancel(futures)
                        client.close()
                        if cluster is not None:
                            cluster.close()
        finally:
            if bar:
                bar.close()
        interrupts.check()
    return {"total": len(tasks), "reused": len(tasks) - len(todo), "computed": computed}
