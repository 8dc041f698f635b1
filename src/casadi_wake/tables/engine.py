"""Run table tasks on Dask (local cluster, any scheduler address) or in-process, storing every
finished bin as it completes so that an interrupted run resumes without redoing or losing work.

Store layout: ``OUT/bins/<hash>.json``, one file per finished bin (written to a temporary file
and renamed, so a kill never leaves a half-written bin). Resuming lists the stored bins and
submits only the missing ones. Each Dask task is submitted with retries, so a worker that dies
costs only the bins it held, which the scheduler reruns elsewhere. Results do not depend on
the scheduler: each bin is solved independently from the same numbers.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from .synthesis import solve_task


def _name(key: str) -> str:
    return hashlib.sha1(key.encode()).hexdigest()[:16] + ".json"


class BinStore:
    """Finished bins on disk."""

    def __init__(self, out: Path):
        self.dir = Path(out) / "bins"
        self.dir.mkdir(parents=True, exist_ok=True)

    def done(self) -> set[str]:
        keys = set()
        for p in self.dir.glob("*.json"):
            try:
                keys.add(json.loads(p.read_text())["key"])
            except (json.JSONDecodeError, KeyError, OSError):
                p.unlink(missing_ok=True)  # unreadable leftovers are recomputed
        return keys

    def put(self, key: str, rows: list[dict]):
        tmp = self.dir / (_name(key) + ".tmp")
        tmp.write_text(json.dumps({"key": key, "rows": rows}, default=float))
        os.replace(tmp, self.dir / _name(key))

    def rows(self) -> list[dict]:
        out = []
        for p in sorted(self.dir.glob("*.json")):
            out.extend(json.loads(p.read_text())["rows"])
        return out


def _progress(total, initial, enabled):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, unit="bin", desc="lookup table", leave=False)


def run_tasks(tasks: list[dict], out: Path, scheduler: str = "local", resume: bool = False,
              n_workers: int | None = None, progress: bool = True, retries: int = 2,
              on_done=None, solve=solve_task) -> dict:
    """Solve every task not yet stored. ``scheduler``: ``"local"`` (a
    ``dask.distributed.LocalCluster`` with one single-threaded worker process per core),
    ``"inprocess"`` (a plain loop here, for debugging) or a scheduler address. Without
    ``resume`` an existing store is an error (never silently mixed). ``solve`` is the per-bin
    function (an importable, picklable callable; default :func:`solve_task`). Returns counts."""
    store = BinStore(out)
    done = store.done()
    if done and not resume:
        raise ValueError(f"{store.dir} already holds {len(done)} finished bins; pass "
                         f"resume=True (--resume) to continue, or choose another --out")
    todo = [t for t in tasks if t["key"] not in done]
    bar = _progress(len(tasks), len(tasks) - len(todo), progress)
    computed = 0
    try:
        if scheduler == "inprocess" or not todo:
            for t in todo:
                store.put(t["key"], solve(t))
                computed += 1
                if bar:
                    bar.update()
                if on_done:
                    on_done(computed)
        else:
            from dask.distributed import Client, LocalCluster, as_completed

            if scheduler == "local":
                cluster = LocalCluster(n_workers=n_workers or os.cpu_count() or 1,
                                       threads_per_worker=1, processes=True,
                                       dashboard_address=None)
                client = Client(cluster)
            else:
                cluster, client = None, Client(scheduler)
            try:
                futures = [client.submit(solve, t, key=f"bin-{_name(t['key'])[:-5]}",
                                         retries=retries, pure=False) for t in todo]
                keys = {f.key: t["key"] for f, t in zip(futures, todo)}
                for fut in as_completed(futures):
                    store.put(keys[fut.key], fut.result())
                    computed += 1
                    if bar:
                        bar.update()
                    if on_done:
                        on_done(computed)
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
    finally:
        if bar:
            bar.close()
    return {"total": len(tasks), "reused": len(tasks) - len(todo), "computed": computed}
