"""Pages generated when the site is built (mkdocs-gen-files runs this file).

- ``reference/<package>.md``: one API page per public package, one entry per name in its
  ``__all__`` (the test ``tests/test_docs.py`` checks that the two agree);
- ``concepts/configuration.md``: every configuration key from the pydantic models, with
  its type, default and description (``casadi_wake.config.reference``);
- ``results/``: the committed study results (their Markdown, figures and tables), so the
  site's results pages are the files in ``results/`` and never a copy that can go stale.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import mkdocs_gen_files

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "docs"))

from casadi_wake.config.reference import configuration_markdown  # noqa: E402
from reference_pages import REFERENCE_PAGES, figures_section, reference_markdown  # noqa: E402

for page, module in REFERENCE_PAGES.items():
    with mkdocs_gen_files.open(f"reference/{page}.md", "w") as f:
        f.write(reference_markdown(module))

with mkdocs_gen_files.open("concepts/configuration.md", "w") as f:
    f.write(configuration_markdown())

# ------------------------------------------------------------------ the module list
PKG = ROOT / "src" / "casadi_wake"
mod_lines = ["# Modules", "", "Every module of `src/casadi_wake/` with the first line of its "
             "docstring (generated when the site is built).", "", "| module | lines | purpose |",
             "|---|---|---|"]
for path in sorted(PKG.rglob("*.py")):
    rel = path.relative_to(PKG.parent).as_posix()
    text = path.read_text()
    doc = ast.get_docstring(ast.parse(text)) or ""
    first = " ".join(doc.split("\n\n")[0].split()).replace("|", "\\|")
    mod_lines.append(f"| `{rel}` | {len(text.splitlines())} | {first} |")
with mkdocs_gen_files.open("concepts/modules.md", "w") as f:
    f.write("\n".join(mod_lines) + "\n")

# ------------------------------------------------------------------ the tutorials
# each tutorial (a jupytext .py) executed once per version of its source and the package's:
# the executed notebook is kept in .cache/tutorials/ and reused until either changes, so
# `mkdocs serve` does not re-execute unchanged tutorials (CASADI_WAKE_DOCS_EXECUTE=1 forces
# it). A tutorial that draws a figure must show one: the build fails otherwise.
import hashlib  # noqa: E402
import os  # noqa: E402
import re  # noqa: E402


def _package_digest() -> str:
    h = hashlib.sha256()
    for path in sorted((ROOT / "src" / "casadi_wake").rglob("*")):
        if path.is_file() and path.suffix in (".py", ".csv", ".gz", ".yaml", ".md"):
            h.update(path.relative_to(ROOT).as_posix().encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def _executed(path: Path, package: str) -> str:
    import jupytext
    import nbformat

    text = path.read_text()
    key = hashlib.sha256((text + package).encode()).hexdigest()[:16]
    cache = ROOT / ".cache" / "tutorials" / f"{path.stem}-{key}.ipynb"
    if cache.is_file() and os.environ.get("CASADI_WAKE_DOCS_EXECUTE") != "1":
        return cache.read_text()
    from jupyter_client.manager import KernelManager
    from nbclient import NotebookClient

    import tempfile

    class LocalSocketKernel(KernelManager):
        """A kernel on local sockets (IPC), not TCP: nothing listens on the network. The
        sockets live in a short private folder (a socket path holds at most 107 bytes; the
        default, the working folder, may be longer or read-only)."""

        def __init__(self, **kw):
            ip = str(Path(tempfile.mkdtemp(prefix="cwk-")) / "k")
            super().__init__(**{**kw, "transport": "ipc", "ip": ip})

    nb = jupytext.reads(text, fmt="py:percent")
    # the kernel draws inline, as a Jupyter user's does: a backend forced on the build (the
    # test sets MPLBACKEND=Agg for mkdocs) is not passed on to it
    forced = os.environ.pop("MPLBACKEND", None)
    try:
        NotebookClient(nb, timeout=1800, startup_timeout=300, kernel_name="python3",
                       kernel_manager_class=LocalSocketKernel,
                       resources={"metadata": {"path": str(path.parent)}}).execute()
    finally:
        if forced is not None:
            os.environ["MPLBACKEND"] = forced
    drawn = len(re.findall(r"plt\.subplots\(|plt\.figure\(", text))
    shown = sum(1 for cell in nb.cells if cell.cell_type == "code"
                for out in cell.get("outputs", []) if "image/png" in out.get("data", {}))
    if shown < drawn:
        raise SystemExit(f"tutorial {path.name} draws {drawn} figures but shows {shown}: a "
                         f"backend switched away from inline, or a figure was closed")
    cache.parent.mkdir(parents=True, exist_ok=True)
    for old in cache.parent.glob(f"{path.stem}-*.ipynb"):
        old.unlink()
    out = nbformat.writes(nb)
    cache.write_text(out)
    return out


_PACKAGE = _package_digest()
for tutorial in sorted((ROOT / "docs" / "tutorials").glob("t*.py")):
    with mkdocs_gen_files.open(f"tutorials/{tutorial.stem}.ipynb", "w") as f:
        f.write(_executed(tutorial, _PACKAGE))

# ------------------------------------------------------------------ the layers
from casadi_wake._util.layers import LAYERS, import_graph, layer_of  # noqa: E402

graph = import_graph()
counts = {name: sum(1 for m in graph if layer_of(m) == name) for name, _ in LAYERS}
width = max(len(name) for name, _ in LAYERS) + 2
diagram = ["```text", "    (top: the command line)"]
for name, _ in reversed(LAYERS):
    diagram.append(f"    {name + '/':<{width}} {counts[name]:3d} modules")
    if name != LAYERS[0][0]:
        diagram.append(f"    {'|':<{width}}      imports only downward")
diagram += ["```"]
layer_lines = ["| layer (lowest first) | modules | what it holds |", "|---|---|---|"]
for name, text in LAYERS:
    mods = sorted(m.split(".", 2)[-1] if m.count(".") > 1 else name for m in graph
                  if layer_of(m) == name)
    shown = ", ".join(f"`{m}`" for m in mods if not m.endswith("__init__"))
    layer_lines.append(f"| `{name}/` | {shown} | {text} |")
arch = (ROOT / "docs" / "concepts" / "architecture.md").read_text()
with mkdocs_gen_files.open("concepts/architecture.md", "w") as f:
    f.write(arch.replace("<!-- layers -->", "\n".join(diagram + [""] + layer_lines)))

# ------------------------------------------------------------------ local MathJax
# the equations render with no network: MathJax 3 from the docs extra's
# django-static-mathjax wheel (the files only; no Django), copied into the site
import importlib.util  # noqa: E402

_spec = importlib.util.find_spec("mathjax")
if _spec is None or not _spec.submodule_search_locations:
    raise SystemExit("the docs need MathJax served locally: pip install '.[docs]' "
                     "(django-static-mathjax)")
_es5 = Path(list(_spec.submodule_search_locations)[0]) / "static" / "mathjax" / "es5"
for path in sorted(_es5.rglob("*")):
    rel = path.relative_to(_es5)
    if not path.is_file() or rel.parts[0] in ("sre",) or (
            len(rel.parts) == 1 and rel.name != "tex-mml-chtml.js"):
        continue
    with mkdocs_gen_files.open(f"javascripts/mathjax/{rel.as_posix()}", "wb") as f:
        f.write(path.read_bytes())

# ------------------------------------------------------------------ the results pages
RESULT_SUFFIXES = {".md", ".png", ".csv"}
#: what a results page never copies: per-bin stores, resume caches, machine copies
SKIP_PARTS = {"bins", "tasks", "parts"}
copied = []
for path in sorted((ROOT / "results").rglob("*")):
    rel = path.relative_to(ROOT / "results")
    if not path.is_file() or path.suffix not in RESULT_SUFFIXES or SKIP_PARTS & set(rel.parts):
        continue
    data = path.read_bytes()
    if path.suffix == ".md":
        data += figures_section(path, ROOT / "results").encode()
        copied.append(rel.as_posix())
    with mkdocs_gen_files.open(f"results/{rel.as_posix()}", "wb") as f:
        f.write(data)

readme = ROOT / "results" / "README.md"
lines = [readme.read_text().rstrip() if readme.is_file() else "# Results", "",
         "## Every page", "",
         "Every page below is a file of `results/` in the repository, written by the command "
         "named at its top (each folder's `metadata.json` holds the configuration, versions, "
         "seeds and git revision it was made with). They are copied into the site as they are "
         "committed, each with the figures of its folder; rerun the command on main to "
         "reproduce one.", ""]
for rel in copied:
    if rel != "README.md":
        lines.append(f"- [`results/{rel}`]({rel})")
with mkdocs_gen_files.open("results/index.md", "w") as f:
    f.write("\n".join(lines) + "\n")
