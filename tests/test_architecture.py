"""Imports flow one way: only casadi_wake.graph imports casadi; graph imports no layer above."""

import ast
from pathlib import Path

import casadi_wake

PKG = Path(casadi_wake.__file__).parent


def imports(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            yield ("." * node.level) + (node.module or "")


def test_only_graph_imports_casadi():
    offenders = [str(p.relative_to(PKG)) for p in PKG.rglob("*.py")
                 if p.parent.name != "graph" and any(m.split(".")[0] == "casadi"
                                                     for m in imports(p))]
    assert offenders == []


def test_graph_depends_only_on_numpy_layers():
    allowed = {"..geometry", "..scenarios", ".wake", ".expectation", ".nlp", "..", "."}
    for p in (PKG / "graph").glob("*.py"):
        for m in imports(p):
            if m.startswith("."):
                assert m in allowed, f"{p.name} imports {m}"


def test_modules_stay_readable():
    long = {str(p.relative_to(PKG)): n for p in PKG.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 500}
    assert long == {}
