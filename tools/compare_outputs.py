"""Outputs bit-identical across a refactor (issue 35): run the quick variant of every command
and study at one tree, again at another, and compare every CSV (numbers to 1e-12) and the
numbers of every summary.

    python tools/compare_outputs.py run --tree /path/to/checkout --out /tmp/base
    python tools/compare_outputs.py run --tree . --out /tmp/end
    python tools/compare_outputs.py compare /tmp/base /tmp/end --report results/refactor/

``run`` executes each case in a fresh process with ``PYTHONPATH=TREE/src`` (the tree's own
package, whatever is installed) from ``TREE`` (so its configs and scripts are used); a study
script is looked up where the tree keeps it (``studies/``, ``examples/`` or
``benchmarks/``). ``compare`` reads both folders: CSV cells must agree to 1e-12 (relative to
the larger magnitude, absolute below 1), text cells exactly; the numbers of each Markdown
summary must agree the same way, line by line. Columns and lines that time the run (wall
time, solve time, revisions, dates) are left out and listed in the report.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

#: (name, command: "cli" or a study script's stem, arguments); the output folder is appended
CASES = [
    ("demo", "cli", ["demo", "--quick", "--scheduler", "inprocess"]),
    ("calibrate", "cli", ["calibrate", "--no-figures"]),
    ("validate", "cli", ["validate", "--no-floris", "--folds", "2",
                         "--methods", "persistence,no wake,shrunk k=30"]),
    ("table_grid", "cli", ["table", "--config", "examples/configs/table_grid_prescribed.toml",
                           "--scheduler", "inprocess", "--no-progress"]),
    ("table_floris", "cli", ["table", "--config", "examples/configs/table_floris_farm.toml",
                             "--scheduler", "inprocess", "--no-progress"]),
    ("closed_loop_model", "cli", ["closed-loop", "--plant", "model", "--hours", "0.25",
                                  "--seeds", "2", "--no-progress"]),
    ("closed_loop_floris", "cli", ["closed-loop", "--plant", "floris", "--hours", "0.25",
                                   "--periods", "12.5", "--no-progress"]),
    ("open_loop_case_studies", "open_loop_case_studies", ["--quick"]),
    ("steering_calibration", "steering_calibration", ["--quick"]),
    ("aep_study", "aep_study", ["--quick", "--scheduler", "inprocess"]),
    ("closed_loop_study", "closed_loop", ["--quick", "--periods-out", "{out}/periods"]),
    ("compare_optimizers", "compare_optimizers", ["--quick"]),
    ("floris_farm_to_table", "floris_farm_to_table", ["--quick"]),
]
#: columns and Markdown lines that time the run or name its revision, not its result
VOLATILE_COLUMNS = re.compile(r"(wall|solve_time|elapsed|seconds|_s_|time_s$|duration|"
                              r"build_s|total_s|per_solve|per_bin|speedup|ratio_time|git|"
                              r"created|started|utc|date)", re.I)
VOLATILE_LINES = re.compile(r"(wall time|took|in \d+(\.\d+)? s\b|s per |git |revision|"
                            r"20\d\d-\d\d-\d\dT|timing|seconds|minutes on|min on|"
                            r"\bms\b|CPU|time: \d|run time|\(\d+(\.\d+)? s\))", re.I)
#: Markdown table columns that time the run (their cells are left out of a row's numbers)
VOLATILE_HEADERS = re.compile(r"(wall|time|seconds|\(s\)|_s$|per solve|speed-?up)", re.I)


def _script(tree: Path, stem: str) -> Path:
    for folder in ("studies", "examples", "benchmarks"):
        p = tree / folder / f"{stem}.py"
        if p.is_file():
            return p
    raise FileNotFoundError(f"no study script {stem}.py in {tree}")


def run(tree: Path, out: Path, only=None) -> None:
    tree, out = tree.resolve(), out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(tree / "src"), "MPLBACKEND": "Agg"}
    log = json.loads((out / "cases.json").read_text()) if (out / "cases.json").exists() else {}
    for name, command, args in CASES:
        if only and name not in only:
            continue
        dest = out / name
        if dest.exists():
            raise SystemExit(f"{dest} exists: remove it to run the case again")
        args = [a.replace("{out}", str(dest)) for a in args]
        if command == "cli":
            argv = [sys.executable, "-m", "casadi_wake", *args, "--out", str(dest)]
        else:
            argv = [sys.executable, str(_script(tree, command)), *args, "--out", str(dest)]
        t0 = time.time()
        r = subprocess.run(argv, cwd=tree, env=env, capture_output=True, text=True)
        log[name] = dict(rc=r.returncode, seconds=round(time.time() - t0, 1),
                         stderr=r.stderr[-2000:])
        print(f"{name}: rc {r.returncode} in {time.time() - t0:.0f} s", flush=True)
    (out / "cases.json").write_text(json.dumps(log, indent=1))


def _close(a: float, b: float, tol: float = 1e-12) -> bool:
    if math.isnan(a) and math.isnan(b):
        return True
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


def _numbers(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?", text)]


def compare_csv(a: Path, b: Path) -> tuple[list[str], list[str]]:
    import pandas as pd

    da, db = pd.read_csv(a), pd.read_csv(b)
    skipped = sorted(c for c in set(da.columns) | set(db.columns) if VOLATILE_COLUMNS.search(c))
    problems = []
    if list(da.columns) != list(db.columns):
        problems.append(f"columns differ: {list(da.columns)} vs {list(db.columns)}")
        return problems, skipped
    if len(da) != len(db):
        return [f"{len(da)} rows vs {len(db)}"], skipped
    for c in da.columns:
        if c in skipped:
            continue
        x, y = da[c], db[c]
        if pd.api.types.is_numeric_dtype(x) and pd.api.types.is_numeric_dtype(y):
            bad = [i for i, (u, v) in enumerate(zip(x.astype(float), y.astype(float)))
                   if not _close(u, v)]
        else:
            def text(col):
                return ["<missing>" if pd.isna(u) else str(u) for u in col]

            bad = [i for i, (u, v) in enumerate(zip(text(x), text(y))) if u != v]
        if bad:
            i = bad[0]
            problems.append(f"column {c}: {len(bad)} cells differ (row {i}: {x.iloc[i]} vs "
                            f"{y.iloc[i]})")
    return problems, skipped


def _drop_timing_cells(lines: list[str]) -> list[str]:
    """Markdown table rows without the cells of columns whose header times the run."""
    out, drop = [], set()
    for i, ln in enumerate(lines):
        if ln.startswith("|") and i + 1 < len(lines) and lines[i + 1].startswith("|---"):
            cells = [c.strip() for c in ln.strip().strip("|").split("|")]
            drop = {j for j, c in enumerate(cells) if VOLATILE_HEADERS.search(c)}
        elif not ln.startswith("|"):
            drop = set()
        if ln.startswith("|") and drop:
            cells = ln.strip().strip("|").split("|")
            ln = "|" + "|".join(c for j, c in enumerate(cells) if j not in drop) + "|"
        out.append(ln)
    return out


def compare_md(a: Path, b: Path) -> tuple[list[str], int]:
    la = _drop_timing_cells(a.read_text().splitlines())
    lb = _drop_timing_cells(b.read_text().splitlines())
    keep_a = [ln for ln in la if not VOLATILE_LINES.search(ln)]
    keep_b = [ln for ln in lb if not VOLATILE_LINES.search(ln)]
    if len(keep_a) != len(keep_b):
        return [f"{len(keep_a)} result lines vs {len(keep_b)}"], len(la) - len(keep_a)
    problems = []
    for i, (x, y) in enumerate(zip(keep_a, keep_b)):
        nx, ny = _numbers(x), _numbers(y)
        if len(nx) != len(ny) or not all(_close(u, v) for u, v in zip(nx, ny)):
            problems.append(f"line {i}: {x[:120]!r} vs {y[:120]!r}")
    return problems, len(la) - len(keep_a)


def compare(a: Path, b: Path, report: Path | None = None, names=("first", "second")) -> int:
    rows, n_files, n_bad = [], 0, 0
    for pa in sorted(a.rglob("*")):
        if pa.suffix not in (".csv", ".md") or "bins" in pa.parts or pa.name == "cases.json":
            continue
        rel = pa.relative_to(a)
        pb = b / rel
        n_files += 1
        if not pb.is_file():
            rows.append((str(rel), "missing in the second run", ""))
            n_bad += 1
            continue
        if pa.suffix == ".csv":
            problems, skipped = compare_csv(pa, pb)
            note = ("timing columns left out: " + ", ".join(skipped)) if skipped else ""
        else:
            problems, n_skip = compare_md(pa, pb)
            note = f"{n_skip} timing/revision lines left out" if n_skip else ""
        n_bad += bool(problems)
        rows.append((str(rel), "; ".join(problems) or "identical", note))
    extra = sorted(str(p.relative_to(b)) for p in b.rglob("*") if p.suffix in (".csv", ".md")
                   and "bins" not in p.parts and not (a / p.relative_to(b)).exists())
    lines = ["# Outputs before and after the layout change", "",
             f"The quick variant of every command and study (`tools/compare_outputs.py`, "
             f"{len(CASES)} cases) run at {names[0]} into `{a}` and at {names[1]} into `{b}`, "
             f"then compared: `python tools/compare_outputs.py compare {a} {b}`: {n_files} "
             f"files compared "
             f"(every CSV cell to 1e-12, every summary's numbers line by line), "
             f"{n_bad} differ; {len(extra)} new files in the second run.", "",
             "| file | result | left out |", "|---|---|---|"]
    lines += [f"| {f} | {r} | {n} |" for f, r, n in rows]
    if extra:
        lines += ["", "New in the second run: " + ", ".join(extra)]
    text = "\n".join(lines) + "\n"
    if report is not None:
        report.mkdir(parents=True, exist_ok=True)
        (report / "outputs_unchanged.md").write_text(text)
    print(text)
    return 1 if n_bad else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--tree", required=True, type=Path)
    r.add_argument("--out", required=True, type=Path)
    r.add_argument("--only", nargs="*", default=None)
    c = sub.add_parser("compare")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    c.add_argument("--report", type=Path, default=None)
    c.add_argument("--names", nargs=2, default=("the first tree", "the second tree"),
                   help="how the report names the two runs (e.g. their git revisions)")
    args = ap.parse_args(argv)
    if args.cmd == "run":
        run(args.tree, args.out, args.only)
        return 0
    return compare(args.a, args.b, args.report, tuple(args.names))


if __name__ == "__main__":
    sys.exit(main())
