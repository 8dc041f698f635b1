"""The folders are the pipeline (issue 35): every module lives in a layer
(:data:`casadi_wake._util.layers.LAYERS`), imports flow one way (own layer or lower, imports
inside functions included), the file import graph has no cycle, no private name crosses a
subpackage, CasADi lives only in ``wake/graph/``."""

from pathlib import Path

import casadi_wake
from casadi_wake._util.layers import LAYERS, NAMES, TOP, import_graph, layer_of

PKG = Path(casadi_wake.__file__).parent
GRAPH = import_graph()


def test_no_module_is_loose_at_the_top_of_the_package():
    loose = sorted(p.name for p in PKG.glob("*.py") if p.stem not in TOP)
    assert loose == []
    folders = sorted(p.name for p in PKG.iterdir() if p.is_dir() and
                     (p / "__init__.py").exists())
    assert folders == sorted(NAMES), "every subpackage is a declared layer"


def test_every_import_goes_to_its_own_layer_or_a_lower_one():
    rank = {name: i for i, name in enumerate(NAMES)}
    bad = []
    for mod, edges in GRAPH.items():
        mine = layer_of(mod)
        for target, _, inside in edges:
            theirs = layer_of(target)
            if target == "casadi_wake" and mod not in ("casadi_wake.__main__",):
                bad.append(f"{mod} imports the top-level package")
            elif mine is not None and theirs is not None and rank[theirs] > rank[mine]:
                bad.append(f"{mod} ({mine}) imports {target} ({theirs})"
                           + (" inside a function" if inside else ""))
    assert bad == []


def test_the_file_import_graph_has_no_cycle():
    deps = {m: {t for t, _, _ in e if t in GRAPH and t != m} for m, e in GRAPH.items()}
    # a package's __init__ re-exports its modules; a module importing its own package's
    # __init__ is a cycle like any other
    state, stack, cycles = {}, [], []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in sorted(deps[m]):
            if state.get(d) == 1:
                cycles.append(" -> ".join(stack[stack.index(d):] + [d]))
            elif d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(deps):
        if m not in state:
            visit(m)
    assert cycles == []


def test_no_private_name_is_imported_across_subpackages():
    def sub(m):
        parts = m.split(".")
        return parts[1] if len(parts) > 1 else ""

    bad = [f"{mod} imports {name} from {target}" for mod, edges in GRAPH.items()
           for target, name, _ in edges
           if name and name.startswith("_") and not name.startswith("__")
           and sub(target) != sub(mod)]
    bad += [f"{mod} imports the private module {target}" for mod, edges in GRAPH.items()
            for target, name, _ in edges
            if name is None and target.split(".")[-1].startswith("_")
            and target.split(".")[-1] not in ("__init__", "__main__")
            and not target.startswith("casadi_wake._util") and sub(target) != sub(mod)]
    assert bad == []


def test_only_wake_graph_imports_casadi():
    import ast

    offenders = []
    for p in PKG.rglob("*.py"):
        if p.parent == PKG / "wake" / "graph":
            continue
        for node in ast.walk(ast.parse(p.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level
                     else [])
            if any(n.split(".")[0] == "casadi" for n in names):
                offenders.append(str(p.relative_to(PKG)))
    assert offenders == []


def test_the_layer_list_describes_every_layer():
    assert len(set(NAMES)) == len(NAMES) and all(text for _, text in LAYERS)
