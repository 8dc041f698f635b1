"""Run metadata written beside every result: config, package versions, seeds, git revision."""

from __future__ import annotations

import datetime as _dt
import json
import platform
import subprocess
from importlib import metadata as _md
from pathlib import Path

_PACKAGES = ("casadi-wake", "casadi", "numpy", "scipy", "pandas", "matplotlib", "floris",
             "dask", "distributed", "py_wake", "pydantic")


def git_revision(path: Path | None = None) -> str:
    """The git revision of the code (with ``-dirty`` if a tracked file outside ``results/``
    is modified: a study rewrites its own results before this is asked), or ``unknown``."""
    cwd = Path(path or Path(__file__).resolve().parent)
    try:
        rev = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=cwd,
                             capture_output=True, text=True, timeout=10).stdout.strip()
        if not rev:
            return "unknown"
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=cwd,
                             capture_output=True, text=True, timeout=10).stdout.strip()
        changed = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                                  ".", ":(exclude)results"], cwd=top or cwd,
                                 capture_output=True, text=True, timeout=10).stdout.strip()
        return rev + ("-dirty" if changed else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def versions() -> dict:
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = _md.version(name)
        except _md.PackageNotFoundError:
            continue
    return out


def run_metadata(config: dict | None = None, seeds: dict | None = None,
                 command: str | None = None) -> dict:
    """What a result records of the run that made it: the ``config``, the ``seeds``, the
    ``command``, the time, the git revision of a clean tree (``-dirty`` otherwise), the
    machine and the versions of the package and its dependencies."""
    return {
        "package": "casadi-wake",
        "command": command,
        "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "git_revision": git_revision(),
        "machine": {"platform": platform.platform(), "processor": platform.machine()},
        "versions": versions(),
        "config": config or {},
        "seeds": seeds or {},
    }


def write_metadata(folder: Path, config: dict | None = None, seeds: dict | None = None,
                   name: str = "metadata.json", command: str | None = None) -> Path:
    """``run_metadata`` (of ``config``, ``seeds``, ``command``) written to
    ``folder/name``; returns the path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(json.dumps(run_metadata(config, seeds, command), indent=2, default=str) + "\n")
    return path
