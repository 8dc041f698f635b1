"""Mutation check: apply plausible one-line bugs, one at a time, to a copy of ``src/`` and run
tests against the copy; every mutation must make at least one test fail.

    python tools/mutation_check.py                 # the tests issue's seven blind spots
    python tools/mutation_check.py --tests tests   # against the whole suite (slow)

Writes ``results/mutation/mutation_check.md`` (mutation, file, the tests run, outcome, the failing
tests). The working tree is never modified: each mutant lives in a temporary folder put first
on ``PYTHONPATH``.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# (name, file under src/casadi_wake, exact text, replacement)
MUTATIONS = [
    ("rate limit with the previous step's duration", "control/setpoints.py",
     "allowed = np.repeat((rate * dt)[:, None], n, 1)",
     "allowed = np.repeat((rate * np.roll(dt, 1))[:, None], n, 1)"),
    ("speed factor U_s/U instead of (U_s/U)^3", "wake/scenarios.py",
     "speed_weight=(ws / u0) ** 3", "speed_weight=(ws / u0)"),
    ("AEP gain interval unpaired", "energy/aep.py",
     "g = ((boots * (p_dv - base_dv)).sum((1, 2))) * to_mwh",
     "g = ((boots * p_dv).sum((1, 2)) - (boots[::-1] * base_dv).sum((1, 2))) * to_mwh"),
    ("EnKF without perturbed observations", "estimation/enkf.py",
     "xi = targets[:, None, :] + eps", "xi = targets[:, None, :] + 0.0 * eps"),
    ("FLORIS export in alphabetical order", "bridges/floris.py",
     "yaw = grid.reindex(full)[names].to_numpy(float)",
     "yaw = grid.reindex(full)[sorted(names)].to_numpy(float)"),
    ("day/night parts mixed unweighted", "skill/methods.py",
     "n = t.align(part, part.n[:, None])", "n = t.align(part, np.ones_like(part.n)[:, None])"),
    ("graph curves not clamped to the table", "wake/graph/wake.py",
     "uc = ca.fmin(ca.fmax(u, k[0]), k[-1])", "uc = ca.fmax(u, k[0])"),
]


def run_mutant(name, rel, old, new, tests, timeout):
    tmp = Path(tempfile.mkdtemp(prefix="mutant-"))
    try:
        shutil.copytree(ROOT / "src", tmp / "src")
        path = tmp / "src" / "casadi_wake" / rel
        text = path.read_text()
        if text.count(old) != 1:
            return dict(outcome="not applied (text not found once)", failed="")
        path.write_text(text.replace(old, new))
        env = {**os.environ, "PYTHONPATH": str(tmp / "src")}
        proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p",
                               "no:cacheprovider", *tests], cwd=ROOT, env=env,
                              capture_output=True, text=True, timeout=timeout)
        failed = sorted(set(re.findall(r"^FAILED (\S+)", proc.stdout, re.M)))
        caught = proc.returncode != 0
        return dict(outcome="caught" if caught else "NOT CAUGHT",
                    failed=", ".join(f.split("::")[-1] for f in failed))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tests", nargs="+", default=["tests/test_independent_checks.py"],
                    help="test files or node ids run against each mutant")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per mutant")
    ap.add_argument("--out", default=str(ROOT / "results" / "mutation" / "mutation_check.md"))
    args = ap.parse_args(argv)
    rows = []
    for name, rel, old, new in MUTATIONS:
        r = run_mutant(name, rel, old, new, args.tests, args.timeout)
        rows.append((name, rel, r["outcome"], r["failed"]))
        print(f"{r['outcome']:>12}  {name}  {r['failed']}", flush=True)
    lines = ["# Mutation check", "",
             f"`python tools/mutation_check.py --tests {' '.join(args.tests)}`: each "
             "mutation applied alone to a copy of `src/`.", "",
             "| mutation | file | outcome | failing tests |", "|---|---|---|---|"]
    lines += [f"| {n} | `{f}` | {o} | {t} |" for n, f, o, t in rows]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    return 0 if all(o == "caught" for _, _, o, _ in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
