"""The documentation site: it builds in strict mode with every tutorial executed, its API
reference holds every public name, and its configuration reference every key the parser
accepts.

The public names are found by walking the installed package (``pkgutil``), not from the
site's own list of pages; the configuration keys from pydantic's JSON schema of
``RunConfig``, not from the reference's own walk of the models."""

from __future__ import annotations

import importlib
import inspect
import os
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

import casadi_wake
from casadi_wake.config.schema import RunConfig
from casadi_wake.config.reference import configuration_markdown, reference_rows

ROOT = Path(__file__).resolve().parents[1]


def public_packages() -> dict:
    """``{module name: __all__}`` of casadi_wake and every subpackage that declares one."""
    found = {"casadi_wake": list(casadi_wake.__all__)}
    for info in pkgutil.iter_modules(casadi_wake.__path__, "casadi_wake."):
        if info.ispkg:
            mod = importlib.import_module(info.name)
            if hasattr(mod, "__all__"):
                found[info.name] = list(mod.__all__)
    return found


def schema_keys() -> set[str]:
    """Every key path of pydantic's JSON schema of RunConfig (lists of tables as ``[]``)."""
    schema = RunConfig.model_json_schema()
    defs = schema.get("$defs", {})
    keys = set()

    def resolve(node):
        while "$ref" in node:
            node = defs[node["$ref"].split("/")[-1]]
        return node

    def tables(node):
        node = resolve(node)
        for alt in node.get("anyOf", []) + node.get("oneOf", []):
            yield from tables(alt)
        if node.get("type") == "object" and "properties" in node:
            yield node, ""
        if node.get("type") == "array" and "items" in node:
            for sub, _ in tables(node["items"]):
                yield sub, "[]"

    def walk(node, prefix):
        for name, prop in node.get("properties", {}).items():
            keys.add(prefix + name)
            for sub, sep in tables(prop):
                walk(sub, prefix + name + sep + ".")

    walk(schema, "")
    return keys


def test_configuration_reference_lists_every_key_the_parser_accepts():
    rows = reference_rows()
    assert {r["key"] for r in rows} == schema_keys()
    undocumented = [r["key"] for r in rows if len(r["description"]) < 10]
    assert undocumented == []
    page = configuration_markdown()
    for r in rows:
        assert f"| `{r['key']}` |" in page


def test_configuration_reference_types_and_defaults_are_the_parsers():
    rows = {r["key"]: r for r in reference_rows()}
    assert rows["model.ct"]["type"] == "number > 0.0, < 1.0"
    assert rows["model.ct"]["default"] == "`0.75`"
    assert rows["farm.grid.rows"]["default"] == "required"
    assert rows["table.warm_start"]["default"] == "`true`"
    assert rows["bins.speeds_ms"]["default"] == "`[5.0, 7.0, 9.0]`"
    assert RunConfig().bins.speeds_ms == (5.0, 7.0, 9.0)


def test_every_public_callable_documents_every_argument():
    """Each parameter of a public function or class is named in its docstring (numpy
    style: with its type, unit and shape), so the API reference never shows a bare
    signature."""
    missing = []
    for module, names in public_packages().items():
        mod = importlib.import_module(module)
        for name in names:
            obj = getattr(mod, name)
            if not callable(obj) or name.startswith("__"):
                continue
            doc = inspect.getdoc(obj) or ""
            if not doc:
                missing.append(f"{module}.{name}: no docstring")
                continue
            try:
                params = inspect.signature(obj).parameters
            except (TypeError, ValueError):
                continue
            for p in params:
                if p in ("self", "args", "kwargs") or p.startswith("_"):
                    continue
                if not re.search(rf"\b{re.escape(p)}\b", doc):
                    missing.append(f"{module}.{name}({p})")
    assert missing == []


@pytest.mark.slow
def test_site_builds_strict_with_every_tutorial_and_public_name(tmp_path):
    site = tmp_path / "site"
    env = {**os.environ, "DISABLE_MKDOCS_2_WARNING": "true", "NO_MKDOCS_2_WARNING": "1",
           "MPLBACKEND": "Agg"}
    run = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(site)],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=1200)
    assert run.returncode == 0, run.stderr[-3000:]
    # every public name has its entry in the API reference
    html = "\n".join(p.read_text() for p in (site / "reference").rglob("index.html"))
    absent = []
    for m, names in public_packages().items():
        for n in names:
            obj = getattr(importlib.import_module(m), n)
            if n.startswith("__"):
                continue
            # a function or class under the module that defines it, a constant where exported
            where = (f"{obj.__module__}.{obj.__qualname__}" if callable(obj) else f"{m}.{n}")
            if f'id="{where}"' not in html:
                absent.append(where)
    assert absent == []
    # every tutorial ran: its page holds the outputs of its last cell
    for page, pattern in {"t1_model": r"per step \(deg\): \[",
                          "t2_scada_to_scenarios": r"chosen by cross-validation: shrunk",
                          "t3_tables_aep": r"<th>aep_gain_low_mwh</th>",
                          "t4_floris_yaml": r"\(equal weights\): [+-]\d",
                          "t5_closed_loop": r"<th>predicted_gain_pct</th>",
                          "t6_dask": r"\d+ turbines: table in \d"}.items():
        body = (site / "tutorials" / page / "index.html").read_text()
        assert re.search(pattern, body), page
    assert (site / "concepts" / "configuration" / "index.html").is_file()
    assert (site / "results" / "closed_loop" / "summary" / "index.html").is_file()
    check_site_pages(site)


ROLE = re.compile(r":(?:py:)?(?:class|func|mod|meth|data|attr|exc|obj):`")


def check_site_pages(site: Path) -> None:
    """What a reader sees (issue 35): every results page with a PNG in its folder shows it,
    every tutorial that draws a figure shows one, no page holds a raw Sphinx role, and the
    equations need no network (MathJax served from the site, no script from another host)."""
    results = ROOT / "results"
    blind = []
    for md in results.rglob("*.md"):
        rel = md.relative_to(results)
        if {"bins", "tasks", "parts"} & set(rel.parts):
            continue
        pngs = [p for p in md.parent.glob("*.png")]
        if not pngs:
            continue
        page = site / "results" / rel.with_suffix("") / "index.html"
        if md.name == "README.md":
            continue
        html = page.read_text()
        shown = [p.name for p in pngs if re.search(rf'<img[^>]+src="[^"]*{re.escape(p.name)}"',
                                                    html)]
        if len(shown) < len(pngs):
            blind.append(f"{rel}: shows {len(shown)} of {len(pngs)} figures")
    assert blind == []
    for tut in (ROOT / "docs" / "tutorials").glob("t*.py"):
        draws = len(re.findall(r"plt\.subplots\(|plt\.figure\(", tut.read_text()))
        html = (site / "tutorials" / tut.stem / "index.html").read_text()
        images = len(re.findall(r'<img[^>]+src="data:image/png', html))
        assert images >= draws, f"{tut.name} draws {draws} figures, its page shows {images}"
    raw, remote = [], []
    for page in site.rglob("*.html"):
        text = page.read_text(errors="replace")
        if ROLE.search(re.sub(r"<(pre|code)[^>]*>.*?</\1>", "", text, flags=re.S)):
            raw.append(str(page.relative_to(site)))
        remote += [f"{page.relative_to(site)}: {m}" for m in
                   re.findall(r'<script[^>]+src="(https?://[^"]+)"', text)]
    assert raw == [] and remote == []
    assert (site / "javascripts" / "mathjax" / "tex-mml-chtml.js").stat().st_size > 100_000
    eq = (site / "concepts" / "equations" / "index.html").read_text()
    assert 'javascripts/mathjax/tex-mml-chtml.js' in eq and 'class="arithmatex"' in eq


def test_the_speed_claims_are_the_numbers_of_the_files_they_cite():
    """Each speed number the README and the performance page state is in the benchmark file
    they cite (written by its benchmark), so a rerun that moves it shows here."""
    model = (ROOT / "results" / "benchmarks" / "model.md").read_text()
    setpoints = (ROOT / "results" / "benchmarks" / "setpoints.md").read_text()
    readme = (ROOT / "README.md").read_text()
    perf = (ROOT / "docs" / "guide" / "performance.md").read_text()
    claims = [(readme, "12.8× faster than PyWake", model, "| 12.8x |"),
              (readme, "and 62× on a 10×10", model, "| 62.0x |"),
              (readme, "re-solved in 0.06 s, 58×", setpoints, "| 0.061 s (11 it, 9 pairs)"),
              (perf, "path 6.92 ms", model, "| 6.92 ms |"),
              (perf, "(5.06 ms with `jit=True`)", model, "| 5.06 ms |"),
              (perf, "re-solved in 0.061 s, 58×", setpoints, "| 58x |"),
              (perf, "0.023 s with the JIT", setpoints, "| 0.023 s (compile"),
              (perf, "10×10 deterministic solve 0.040 s", setpoints, "| 0.040 s (13 it")]
    for text, claim, source, number in claims:
        assert claim in text, claim
        assert number in source, (claim, number)
