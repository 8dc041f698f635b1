"""Pages generated when the site is built (mkdocs-gen-files runs this file).

- ``reference/<package>.md``: one API page per public package, one entry per name in its
  ``__all__`` (the test ``tests/test_docs.py`` checks that the two agree);
- ``concepts/configuration.md``: every configuration key from the pydantic models, with
  its type, default and description (``casadi_wake.config_reference``);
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

from casadi_wake.config_reference import configuration_markdown  # noqa: E402
from reference_pages import REFERENCE_PAGES, reference_markdown  # noqa: E402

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

# ------------------------------------------------------------------ the results pages
RESULT_SUFFIXES = {".md", ".png", ".csv"}
SKIP_PARTS = {"bins"}          # the tables' per-bin stores: thousands of json files
copied = []
for path in sorted((ROOT / "results").rglob("*")):
    rel = path.relative_to(ROOT / "results")
    if not path.is_file() or path.suffix not in RESULT_SUFFIXES or SKIP_PARTS & set(rel.parts):
        continue
    with mkdocs_gen_files.open(f"results/{rel.as_posix()}", "wb") as f:
        f.write(path.read_bytes())
    if path.suffix == ".md":
        copied.append(rel.as_posix())

lines = ["# Results", "",
         "Every page below is a file of `results/` in the repository, written by the command "
         "named at its top (each folder's `metadata.json` holds the configuration, versions, "
         "seeds and git revision it was made with). They are copied into the site as they are "
         "committed; rerun the command on main to reproduce one.", ""]
for rel in copied:
    lines.append(f"- [`results/{rel}`]({rel})")
with mkdocs_gen_files.open("results/index.md", "w") as f:
    f.write("\n".join(lines) + "\n")
