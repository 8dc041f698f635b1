"""The API reference's pages: one per public package, one entry per name of its ``__all__``."""

from __future__ import annotations

import importlib
from pathlib import Path

REFERENCE_PAGES = {
    "casadi_wake": "casadi_wake",
    "control": "casadi_wake.control",
    "wake": "casadi_wake.wake",
    "graph": "casadi_wake.wake.graph",
    "data": "casadi_wake.data",
    "estimation": "casadi_wake.estimation",
    "skill": "casadi_wake.skill",
    "tables": "casadi_wake.tables",
    "energy": "casadi_wake.energy",
    "closedloop": "casadi_wake.closedloop",
    "bridges": "casadi_wake.bridges",
    "config": "casadi_wake.config",
    "runs": "casadi_wake.runs",
    "cli": "casadi_wake.cli",
}


def documented_path(module: str, name: str) -> str:
    """Where a public name is defined: a function or class by its own module (so that a
    function named like its module, ``closedloop.simulate``, is not read as the module),
    a constant by the package that exports it."""
    obj = getattr(importlib.import_module(module), name)
    if callable(obj) and getattr(obj, "__module__", None) and hasattr(obj, "__qualname__"):
        return f"{obj.__module__}.{obj.__qualname__}"
    return f"{module}.{name}"


def _elsewhere(module: str, name: str) -> str | None:
    """The page of another package that documents the same object (a name the top-level
    package re-exports from a subpackage), or None: each object has one entry, the others
    link to it."""
    obj = getattr(importlib.import_module(module), name)
    for page, other in REFERENCE_PAGES.items():
        if other == module:
            continue
        mod = importlib.import_module(other)
        if name in getattr(mod, "__all__", ()) and getattr(mod, name) is obj \
                and other.startswith(module + "."):
            return page
    return None


def _inherited_options(obj) -> list[str]:
    """mkdocstrings options listing the public methods a class takes from a base class of
    the package (e.g. ``Controller`` from its ``Planning`` part), so its page shows them."""
    if not isinstance(obj, type):
        return []
    names = [n for base in obj.__mro__[1:]
             if base.__module__.startswith("casadi_wake") and base.__module__ != obj.__module__
             for n, v in vars(base).items() if not n.startswith("_") and callable(v)]
    if not names:
        return []
    return ["    options:", f"      inherited_members: [{', '.join(sorted(set(names)))}]"]


def reference_markdown(module: str) -> str:
    """The Markdown of one package's reference page: its docstring, then every public name."""
    mod = importlib.import_module(module)
    doc = (mod.__doc__ or "").strip()
    lines = [f"# `{module}`", "", doc, ""]
    links = []
    for name in mod.__all__:
        if name.startswith("__"):
            continue
        page = _elsewhere(module, name)
        path = documented_path(module, name)
        if page is not None:
            links.append(f"- [`{name}`]({page}.md#{path}): documented in "
                         f"`{REFERENCE_PAGES[page]}`")
        else:
            lines += [f"::: {path}", *_inherited_options(getattr(mod, name)), ""]
    if links:
        lines += ["## Re-exported here", ""] + links + [""]
    return "\n".join(lines)


def figures_section(page: Path, root: Path) -> str:
    """The figures a results page shows: every PNG of its folder (and the folders below it,
    up to two levels) that the page does not embed already, as Markdown images under a
    "Figures" heading ('' when there are none)."""
    import re

    text = page.read_text()
    embedded = set(re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", text))
    folder = page.parent
    pngs = [p for p in sorted(folder.rglob("*.png"))
            if len(p.relative_to(folder).parts) <= 3
            and not {"bins", "tasks", "parts"} & set(p.relative_to(root).parts)]
    rels = [p.relative_to(folder).as_posix() for p in pngs]
    rels = [r for r in rels if r not in embedded]
    if not rels:
        return ""
    out = ["", "", "## Figures", ""]
    for r in rels:
        out += [f"![{r}]({r})", "", f"*`{r}`*", ""]
    return "\n".join(out) + "\n"
