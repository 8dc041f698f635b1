"""The finished tasks of a closed-loop study, stored as they finish, so that an interrupted
study continues with ``--resume`` and computes only the (plant, turbulence, seed) tasks it
had not finished.

Each task is two files in the study's staging folder, ``tasks/<name>.npz`` (the per-second
arrays of every run, no pickles) and ``tasks/<name>.json`` (the rest of each
``LoopResult`` and the study's fingerprint), written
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
import zipfile
from pathlib import Path

import numpy as np

from .simulate import LoopResult

TASKS = "tasks"
ARRAYS = ("power_tn", "nacelle_deg_tn", "gamma_deg_tn", "setpoints_kn", "update_time_s")


def study_fingerprint(**settings) -> str:
    """sha256 of everything that determines a study's tasks (their settings and the package
    versions), as text. A FLORIS input file counts by its content; a ``FlorisModel`` object
    by its identity (such a study resumes only in the process that started it)."""
    from ..runs.metadata import versions
    from ..runs.outputs import file_digest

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
    from ..runs.outputs import file_digest

    tmp = folder / f".{name}.npz.tmp"
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
    digest = file_digest(tmp)
    os.replace(tmp, folder / f"{name}.npz")
    tmp = folder / f".{name}.json.tmp"
    tmp.write_text(json.dumps(dict(fingerprint=fingerprint, arrays_sha256=digest, runs=meta)))
    os.replace(tmp, folder / f"{name}.json")


def _damaged(path: Path, why: str) -> None:
    from ..runs.progress import log

    log.warning("closed-loop: %s %s; it is computed again (the file is left as it is)", path,
                why)


def _check_arrays(arr: dict) -> str | None:
    """What is wrong with one run's arrays (None if their shapes and values are those of a
    run): per-second (seconds, turbines) powers, nacelle and misalignment angles, per-update
    (updates, turbines) set-points and (updates,) times."""
    p = arr["power_tn"]
    if p.ndim != 2 or p.shape[0] < 1 or p.shape[1] < 1:
        return "holds no (seconds, turbines) powers"
    for a in ("nacelle_deg_tn", "gamma_deg_tn"):
        if arr[a].shape != p.shape:
            return f"holds {a} of another shape than its powers"
    k = arr["update_time_s"]
    if k.ndim != 1 or arr["setpoints_kn"].shape != (k.size, p.shape[1]):
        return "holds set-points that do not match its update times or turbines"
    if not all(np.isfinite(arr[a]).all() for a in ARRAYS):
        return "holds values that are not finite numbers"
    return None


def load_runs(folder: Path, name: str, fingerprint: str) -> dict | None:
    """Runs stored by ``save_runs``, or None when missing, incomplete or stored under
    another fingerprint."""
    folder = Path(folder)
    js, npz = folder / f"{name}.json", folder / f"{name}.npz"
    if not (js.is_file() and npz.is_file()):
        return None
    try:
        meta = json.loads(js.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        _damaged(js, "is not readable json")
        return None
    if not isinstance(meta, dict) or meta.get("fingerprint") != fingerprint:
        return None
    from ..runs.outputs import file_digest

    if meta.get("arrays_sha256") != file_digest(npz):
        _damaged(npz, "does not match the sha256 its json recorded (changed or damaged)")
        return None
    try:
        with np.load(npz, allow_pickle=False) as z:
            runs = {}
            for j, m in enumerate(meta["runs"]):
                arr = {a: np.asarray(z[f"{j}_{a}"]) for a in ARRAYS}
                why = _check_arrays(arr)
                if why is not None:
                    _damaged(npz, why)
                    return None
                runs[(m["period_min"], m["kind"])] = LoopResult(
                    m["controller"], m["period_min"], arr["power_tn"], arr["nacelle_deg_tn"],
                    arr["gamma_deg_tn"], arr["setpoints_kn"], arr["update_time_s"],
                    m["reference"], m["wall_time_s"], _history_back(m["history"]))
    except (OSError, ValueError, KeyError, TypeError, IndexError, EOFError,
            zipfile.BadZipFile) as exc:
        _damaged(npz, f"cannot be read ({' '.join(str(exc).split()) or type(exc).__name__})")
        return None
    return runs


def drop_store(work: Path) -> None:
    """Remove the task store (before the result is committed)."""
    shutil.rmtree(Path(work) / TASKS, ignore_errors=True)
