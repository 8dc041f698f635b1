"""A cache of the closed-loop runs that do not depend on the package's controllers
(``aligned``, ``floris_table``, ``oracle``), reused across studies (issue 24).

The clairvoyant oracle is the costliest run of a study (it optimises in the plant itself) and,
like the aligned baseline and the FLORIS table peer, it computes the same thing in every study
that shares its set-up: a study rerun after a change to the package's own controllers needs
only the package controllers' runs. With ``peer_cache=DIR`` each such run is stored in ``DIR``
as it finishes and reused when a later study asks for the same run.

A run is keyed by **everything that determines it**: the plant, its turbulence intensity, the
inflow seed and length, the update period, the controller, the wake-transport option, the
controllers' yaw-loss exponent, the FLORIS input (by content), the package versions and the
**source** of every module such a run executes (``peer_sources``, from the import
graph). A changed file there makes a new key; entries of other keys are
left alone. The package controllers' planning lives in ``planning``,
outside the key: a change to how they estimate or solve keeps the cached peers (the cache
never deletes or overwrites an entry: a key is written once, its file
names are the key's digest). An interrupted run is never stored (an entry is stored only
after its run returned, the json last, as in ``store``).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from .store import load_runs, save_runs

#: The controllers whose runs are cached: they never call the package's estimation or
#: optimisation.
CACHED = ("aligned", "floris_table", "oracle")

#: The modules that compute a cached run: the loop, the plants, the inflow, the peers (aligned,
#: the FLORIS user's table, the oracle) and the set-up that builds them. The key hashes the
#: source of every module these import, found from the import graph
#: (``peer_sources``); the package controllers' planning is not among them, so a change
#: there keeps the cached peers.
PEER_ROOTS = ("casadi_wake.closedloop.simulate", "casadi_wake.closedloop.plant",
              "casadi_wake.closedloop.inflow", "casadi_wake.closedloop.peers",
              "casadi_wake.closedloop.setup", "casadi_wake.closedloop.window",
              "casadi_wake.closedloop.base", "casadi_wake.closedloop.protocols")


def _package_dir() -> Path:
    return Path(__file__).resolve().parents[1]


def peer_sources(root: Path | None = None) -> tuple[str, ...]:
    """The files (relative to the package folder ``root``) of every module a cached run
    executes: the import closure of ``PEER_ROOTS``."""
    from .._util.layers import closure, import_graph, module_path

    root = _package_dir() if root is None else Path(root)
    mods = closure(PEER_ROOTS, import_graph(str(root)))
    return tuple(sorted(module_path(m, root).relative_to(root).as_posix() for m in mods))


def source_digest(plant: str = "") -> str:
    """sha256 over the source of the modules a cached run executes (``peer_sources``;
    ``plant`` is in the key already)."""
    h = hashlib.sha256()
    root = _package_dir()
    for rel in peer_sources(root):
        h.update(rel.encode())
        h.update((root / rel).read_bytes())
    return h.hexdigest()


def peer_key(plant: str, ti: float, seed: int, period_min: float, kind: str, hours: float,
             advection_delay: bool, power_exponent, floris_config) -> str | None:
    """The digest that names one cached run (see the module docstring); None for a FLORIS
    input given as an in-memory ``FlorisModel`` (no content to key it by: not cached)."""
    import os

    from .store import study_fingerprint

    if not isinstance(floris_config, (str, os.PathLike)):
        return None

    return study_fingerprint(plant=plant, ti=float(ti), seed=int(seed),
                             period_min=float(period_min), kind=kind, hours=float(hours),
                             advection_delay=bool(advection_delay),
                             power_exponent=power_exponent, floris_config=floris_config,
                             source=source_digest(plant))


class PeerCache:
    """Cached peer runs in ``folder`` (created on first store).

    Parameters
    ----------
    folder : str or Path
        The cache's folder; only files it wrote there are ever read as entries.
    """

    def __init__(self, folder):
        self.folder = Path(folder)
        if self.folder.exists() and not self.folder.is_dir():
            raise ValueError(f"--peer-cache {self.folder}: is a file, not a folder")

    def _name(self, key: str) -> str:
        return f"run_{key[:40]}"

    def load(self, key: str, kind: str | None = None, period_min: float | None = None,
             n_seconds: int | None = None, n_turbines: int | None = None):
        """The cached ``LoopResult`` of ``key``, or None
        (also, with a warning naming the file, for an entry whose arrays do not match the
        sha256 its json recorded, cannot be read, or is not the run asked for: another
        controller ``kind`` or update period ``period_min`` (minutes), or another length
        ``n_seconds`` (s) or number of turbines ``n_turbines``)."""
        from .store import _damaged

        name = self._name(key)
        runs = load_runs(self.folder, name, key)
        if runs is None:
            return None
        if len(runs) != 1:
            _damaged(self.folder / f"{name}.json", "holds more than one run")
            return None
        (period, stored_kind), res = next(iter(runs.items()))
        wrong = []
        if kind is not None and (stored_kind != kind or res.controller != kind):
            wrong.append(f"the run of {res.controller}, not of {kind}")
        if period_min is not None and float(period) != float(period_min):
            wrong.append(f"an update period of {period:g} min, not {period_min:g}")
        if n_seconds is not None and res.power_tn.shape[0] != int(n_seconds):
            wrong.append(f"{res.power_tn.shape[0]} s, not {int(n_seconds)}")
        if n_turbines is not None and res.power_tn.shape[1] != int(n_turbines):
            wrong.append(f"{res.power_tn.shape[1]} turbines, not {int(n_turbines)}")
        if wrong:
            _damaged(self.folder / f"{name}.json", "holds " + ", ".join(wrong))
            return None
        return res

    def store(self, key: str, result) -> None:
        """Store one finished run under ``key`` (never replacing an entry)."""
        name = self._name(key)
        if (self.folder / f"{name}.json").exists():
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        save_runs(self.folder, name, {(result.period_min, result.controller): result}, key)
