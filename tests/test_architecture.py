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
    allowed = {"..geometry", "..scenarios", "..angles", ".wake", ".expectation", ".nlp", "..",
               "."}
    for p in (PKG / "graph").glob("*.py"):
        for m in imports(p):
            if m.startswith("."):
                assert m in allowed, f"{p.name} imports {m}"


def test_modules_stay_readable():
    long = {str(p.relative_to(PKG)): n for p in PKG.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 500}
    assert long == {}


NUMPY_ONLY = ("farm.py", "geometry.py", "scenarios.py", "angles.py", "_validate.py", "data",
              "cache.py", "config.py", "outputs.py", "interrupts.py", "deflection.py",
              "estimation", "flowfield.py", "pairs.py", "mdtable.py", "turbine.py", "energy",
              "progress.py", "config_errors.py")


def test_numpy_layers_do_not_import_solvers_or_controllers():
    """data/, estimation/ and the other numpy modules never import control/, tables/,
    closedloop/ or the CLI (imports flow one way: numpy layers -> graph -> control -> top)."""
    upper = ("control", "tables", "closedloop", "cli", "demo", "calibration")
    for name in NUMPY_ONLY:
        paths = [PKG / name] if name.endswith(".py") else list((PKG / name).glob("*.py"))
        for p in paths:
            for m in imports(p):
                parts = m.lstrip(".").split(".")
                assert parts[0] not in upper, f"{p.relative_to(PKG)} imports {m}"
