"""The API reference's pages: one per public package, one entry per name of its ``__all__``."""

from __future__ import annotations

import importlib

REFERENCE_PAGES = {
    "casadi_wake": "casadi_wake",
    "control": "casadi_wake.control",
    "graph": "casadi_wake.graph",
    "estimation": "casadi_wake.estimation",
    "skill": "casadi_wake.skill",
    "tables": "casadi_wake.tables",
    "energy": "casadi_wake.energy",
    "closedloop": "casadi_wake.closedloop",
}


def reference_markdown(module: str) -> str:
    """The Markdown of one package's reference page: its docstring, then every public name."""
    mod = importlib.import_module(module)
    doc = (mod.__doc__ or "").strip()
    lines = [f"# `{module}`", "", doc, ""]
    for name in mod.__all__:
        if name.startswith("__"):
            continue
        lines += [f"::: {module}.{name}", ""]
    return "\n".join(lines)
