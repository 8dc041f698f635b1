"""The package's layers, lowest first, and its file import graph.

Each subpackage of ``casadi_wake`` is one layer; a module imports only from its own layer and
the layers below it (``tests/test_architecture.py`` keeps it so, imports inside functions
included). The folders are the pipeline: SCADA -> bins -> scenarios -> expected-power graph
-> IPOPT -> table / closed loop, with the plumbing below and the command line on top.
"""

from __future__ import annotations

import ast
from pathlib import Path

#: ``(layer, what it holds)``, lowest first. A module of one layer may import from its own
#: layer and from the layers listed before it, never from one listed after it.
LAYERS = (
    ("_util", "angles, argument checks, Markdown tables, statistics, bounded YAML, the "
              "version, this layer list: no package imports"),
    ("runs", "the run plumbing: output folders and their manifests, locks, metadata, the "
             "solver cache, interrupts, progress, messages, the Dask client and TLS"),
    ("wake", "the wake core: farm, turbine, geometry, deflection, pair terms, scenarios, the "
             "lifting-line model, the flow field; graph/, the only CasADi in the package"),
    ("data", "SCADA: reading, quality control, northing, misalignment, bins, power curves, "
             "synthetic SCADA"),
    ("estimation", "parameter scenarios: the EnKF, pooling, the MCMC posterior, the steering "
                   "response, the filter over time, the calibration command's pipeline"),
    ("control", "IPOPT set-points under bounds and rate limits, gradient ascent, campaign "
                "set-points"),
    ("energy", "wind roses and AEP"),
    ("bridges", "all FLORIS I/O: models, turbines, wind roses, tables for FLORIS and hycon"),
    ("config", "the typed configuration, its errors, its files and its reference"),
    ("plots", "the figures of every command"),
    ("skill", "out-of-sample skill of a calibration (the validate command)"),
    ("tables", "lookup tables, their engine (bins on Dask), AEP, the open-loop case study"),
    ("closedloop", "the closed loop: inflow, plants, controllers, the study"),
    ("cli", "the command line and the demo"),
)
NAMES = tuple(name for name, _ in LAYERS)
#: modules allowed at the top of the package (everything else lives in a layer)
TOP = ("__init__", "__main__")


def package_dir() -> Path:
    return Path(__file__).resolve().parents[1]


def module_name(path: Path, root: Path | None = None) -> str:
    """``casadi_wake.a.b`` of a file under the package folder ``root``."""
    root = package_dir() if root is None else root
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(["casadi_wake", *parts])


def layer_of(module: str) -> str | None:
    """The layer of a module (its first subpackage), None for the top-level modules."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in NAMES else None


_GRAPHS: dict = {}


def import_graph(root: str | None = None) -> dict:
    """``{module: {(imported module, imported name or None, inside a function), ...}}`` of
    every module of the package (``root``: its folder), from the source: module-level imports
    and those inside functions, relative ones resolved; an imported name that is itself a
    module counts as that module. Kept per process while no file changes."""
    root_p = package_dir() if root is None else Path(root)
    files = {module_name(p, root_p): p for p in sorted(root_p.rglob("*.py"))}
    stamp = tuple((m, p.stat().st_mtime_ns, p.stat().st_size) for m, p in files.items())
    key = (str(root_p), stamp)
    if key not in _GRAPHS:
        _GRAPHS.clear()
        _GRAPHS[key] = _graph(files)
    return _GRAPHS[key]


def _graph(files: dict) -> dict:
    graph = {}
    for mod, path in files.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        package = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
        edges = set()
        for node, in_function in _imports(tree):
            if isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.split(".")[0] == "casadi_wake":
                        edges.add((a.name, None, in_function))
                continue
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "casadi_wake":
                continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                edges.add((sub, None, in_function) if sub in files else
                          (target, a.name, in_function))
        graph[mod] = frozenset(edges)
    return graph


def _imports(tree):
    """``(import node, inside a function or class body)`` of a module's tree."""
    out = []

    def walk(node, inside):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                out.append((child, inside))
            walk(child, inside or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                      ast.Lambda)))
    walk(tree, False)
    return out


def closure(roots, graph: dict | None = None, stop=()) -> set:
    """Every module reached from the modules ``roots`` by following their imports (at module
    level and inside functions), not entering the modules in ``stop``. A package's
    ``__init__`` counts only where it is imported itself."""
    graph = import_graph() if graph is None else graph
    seen, todo = set(), list(roots)
    while todo:
        m = todo.pop()
        if m in seen or m in stop or m not in graph:
            continue
        seen.add(m)
        todo += [t for t, _, _ in graph[m]]
    return seen


def module_path(module: str, root: Path | None = None) -> Path:
    root = package_dir() if root is None else root
    parts = module.split(".")[1:]
    p = root.joinpath(*parts)
    return p / "__init__.py" if p.is_dir() else p.with_suffix(".py")
