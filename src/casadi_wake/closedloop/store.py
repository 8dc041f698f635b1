"""The finished tasks of a closed-loop study, stored as they finish, so that an interrupted
study continues with ``--resume`` and computes only the (plant, turbulence, seed) tasks it
had not finished.

Each task is two files in the study's staging folder, ``tasks/<name>.npz`` (the per-second
arrays of every run, no pickles) and ``tasks/<name>.json`` (the rest of each
:class:`~casadi_wake.closedloop.simulate.LoopResult` and the study's fingerprint), written
to temporary names and renamed, the json last: a task without its json was interrupted
while being stored and is computed again. A task stored under another fingerprint is never
reused. The store is removed before the study's result is committed (it holds about
2 MB per run-hour of every controller).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path

import numpy as np

from .simulate import LoopResult

TASKS = "tasks"
ARRAYS = ("power_tn", "nacelle_deg_tn", "gamma_deg_tn", "setpoints_kn", "update_time_s")


def study_fingerprint(**settings) -> str:
    """sha256 of everything that determines a study's tasks (their settings and the package
    versions), as text. A FLORIS input file counts by its content; a ``FlorisModel`` object
    by its identity (such a study resumes only in the process that started it)."""
    from ..metadata import versions
    from ..outputs import file_digest

    fc = settings.get("floris_config")
    if isinstance(fc, (str, os.PathLike)) and Path(fc).is_file():
        settings["floris_config"] = file_digest(Path(fc))
    elif fc is not None and not isinstance(fc, str):
        settings["floris_config"] = id(fc)

    text = json.dumps({**{k: repr(v) for k, v in settings.items()}, "versions": versions()},
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def task_name(plant: str, ti: float, seed: int) -> str:
    return f"{plant}_ti{ti:g}_seed{int(seed)}"


def _plain(x):
    """A json value (NaN and infinities are json's own ``NaN`` / ``Infinity``, read back)."""
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


def _history_json(history: list) -> list:
    return [{k: _plain(v) for k, v in h.items()} for h in history]


def _history_back(history: list) -> list:
    return [{**h, "gamma": np.asarray(h["gamma"], float)} if "gamma" in h else h
            for h in history]


def save_task(work: Path, name: str, runs: dict, fingerprint: str) -> None:
    """Store one task's runs ``{(period_min, kind): LoopResult}``."""
    save_runs(Path(work) / TASKS, name, runs, fingerprint)


def load_task(work: Path, name: str, fingerprint: str) -> dict | None:
    """A stored task's runs, or None when it is missing, incomplete or stored under another
    fingerprint."""
    return load_runs(Path(work) / TASKS, name, fingerprint)


def save_runs(folder: Path, name: str, runs: dict, fingerprint: str) -> None:
    """Store runs ``{(period_min, kind): LoopResult}`` as ``folder/name.npz`` and
    ``folder/name.json`` (temporary names renamed, the json last)."""
    folder = Path(folder)
    folder.mkdir(exist_ok=True)
    arrays, meta = {}, []
    for j, ((period, kind), res) in enumerate(runs.items()):
        for a in ARRAYS:
            arrays[f"{j}_{a}"] = np.asarray(getattr(res, a))
        meta.append(dict(period_min=period, kind=kind, controller=res.controller,
                         reference=int(res.reference), wall_time_s=float(res.wall_time_s),
                         history=_history_json(res.history)))
    tmp = folder / f".{name}.npz.tmp"
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
    os.replace(tmp, folder / f"{name}.npz")
    tmp = folder / f".{name}.json.tmp"
    tmp.write_text(json.dumps(dict(fingerprint=fingerprint, runs=meta)))
    os.replace(tmp, folder / f"{name}.json")


def load_runs(folder: Path, name: str, fingerprint: str) -> dict | None:
    """Runs stored by :func:`save_runs`, or None when missing, incomplete or stored under
    another fingerprint."""
    folder = Path(folder)
    js, npz = folder / f"{name}.json", folder / f"{name}.npz"
    if not (js.is_file() and npz.is_file()):
        return None
    meta = json.loads(js.read_text())
    if meta.get("fingerprint") != fingerprint:
        return None
    with np.load(npz, allow_pickle=False) as z:
        runs = {}
        for j, m in enumerate(meta["runs"]):
            arr = {a: z[f"{j}_{a}"] for a in ARRAYS}
            runs[(m["period_min"], m["kind"])] = LoopResult(
                m["controller"], m["period_min"], arr["power_tn"], arr["nacelle_deg_tn"],
                arr["gamma_deg_tn"], arr["setpoints_kn"], arr["update_time_s"],
                m["reference"], m["wall_time_s"], _history_back(m["history"]))
    return runs


def drop_store(work: Path) -> None:
    """Remove the task store (before the result is committed)."""
    shutil.rmtree(Path(work) / TASKS, ignore_errors=True)
