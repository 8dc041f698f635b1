"""Mutation testing with mutmut 3, a module at a time with the tests that exercise it, in a
scratch copy of the project (the working tree is never touched), and a committed report.

    python tools/mutation.py                       # every module of MODULES
    python tools/mutation.py --only pairing tracking
    python tools/mutation.py --report-only         # rewrite the report from earlier runs

For each module a scratch folder ``--work/<name>/`` gets ``src/``, ``tests/``, ``examples/``
and a ``pyproject.toml`` whose ``[tool.mutmut]`` mutates that module only and selects its
test files; ``mutmut run`` (its fork isolation, its per-mutant test selection from a stats
run, its CPU-time timeouts) writes the verdicts, read back from mutmut's own ``.meta`` files.
A mutant whose change cannot alter any output is listed in :data:`EQUIVALENT` with the
reason, never given a test. Writes ``results/mutation/summary.md`` (per module: tried,
killed, timed out, survived, equivalent, the score) and ``results/mutation/<name>.md`` (each
survivor's diff and, for an equivalent one, why).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: name -> (module under src/, the test files that exercise it)
MODULES = {
    "pairing": ("casadi_wake/closedloop/pairing.py", ["tests/test_closed_loop_parts.py"]),
    "tracking": ("casadi_wake/estimation/tracking.py", ["tests/test_filter_equations.py"]),
    "predictive": ("casadi_wake/skill/predictive.py", ["tests/test_scores_by_hand.py",
                                                       "tests/test_predictive.py"]),
    "pooling": ("casadi_wake/estimation/pooling.py", ["tests/test_scores_by_hand.py",
                                                     "tests/test_pooling_by_hand.py"]),
    "turbine": ("casadi_wake/wake/turbine.py", ["tests/test_turbine.py"]),
    "windrose": ("casadi_wake/energy/windrose.py", ["tests/test_energy.py"]),
    "aep": ("casadi_wake/energy/aep.py", ["tests/test_energy.py",
                                          "tests/test_independent_checks.py"]),
    # test_posterior.py's coverage study (a minute of MCMC) is left out: run per mutant it
    # would take hours; the intervals' tests check the sampler's bookkeeping by hand
    "posterior": ("casadi_wake/estimation/posterior.py", ["tests/test_intervals_by_hand.py"]),
}

#: mutant name -> why its change cannot alter any output (reviewed by hand)
_NONE_IS_MISSING = ("the default of a missing turbulence-intensity column becomes None instead "
                    "of NaN: pandas treats both as missing, in the groupby (dropna=False) and "
                    "in the output column, so every row and value is the same")
_FALSY = ("pandas' groupby reads None as False for this flag (it tests the flag's truth), so "
          "the groups and their order are the same")
EQUIVALENT: dict[str, str] = {
    "casadi_wake.closedloop.pairing.x_paired_table__mutmut_16": _NONE_IS_MISSING,
    "casadi_wake.closedloop.pairing.x_paired_table__mutmut_18": _NONE_IS_MISSING,
    "casadi_wake.closedloop.pairing.x_paired_table__mutmut_34": _FALSY + " (sort=None)",
    "casadi_wake.closedloop.pairing.x_paired_table__mutmut_35": _FALSY + " (dropna=None)",
}
_T = "casadi_wake.estimation.tracking.xǁ"
_DTYPE = ("np.asarray(x, float) made np.asarray(x): every input here is numeric and every "
          "use promotes it to float (a log, a sum with float draws), so the numbers are the "
          "same")
_CENTRED = ("the members' predictions are centred (ha sums to zero over the members), so "
            "shifting xa by any constant leaves the cross-covariance xa^T ha unchanged")
_SYMMETRIC = ("the Gauss-Hermite nodes and weights are symmetric about zero, so flipping "
              "their sign (or transposing the 2-D grid, whose weights are an outer product) "
              "gives the same set of scenarios in another order; every use is a weighted sum")
EQUIVALENT.update({
    **{f"{_T}ParameterFilterǁ__post_init____mutmut_{i}": _DTYPE for i in (8, 10, 15, 17)},
    **{f"{_T}ParameterFilterǁforecast__mutmut_{i}": _DTYPE for i in (4, 6)},
    **{f"{_T}ParameterFilterǁanalyse__mutmut_{i}": _DTYPE
       for i in (3, 5, 9, 11, 28, 30, 102, 104)},
    **{f"{_T}TrackingSettingsǁ__post_init____mutmut_{i}": _DTYPE for i in (14, 16, 38, 40)},
    **{f"{_T}ParameterFilterǁanalyse__mutmut_{i}": _CENTRED for i in (51, 52)},
    **{f"{_T}ParameterFilterǁscenarios__mutmut_{i}": _SYMMETRIC for i in (36, 60, 72)},
    f"{_T}ParameterFilterǁscenarios__mutmut_43": (
        "the 1e-12 ridge added to a covariance of order 1e-2 only keeps eigh stable; its "
        "sign moves the scenarios by 1e-10 relative"),
    f"{_T}ParameterFilterǁscenarios__mutmut_65": (
        "reshape(2, -2) is numpy's reshape(2, -1): any negative size is the one inferred"),
})
_P = "casadi_wake.skill.predictive.x_"
_BRACKET = ("the upper end of the bounded search for the discrepancy's sd: the CRPS minimum "
            "lies well inside either bracket (the fit is tested on a known spread), so the "
            "same sd is found")
_SCIPY = ("scipy's minimize_scalar takes a bounded search for this call either way (bounds "
          "given; the method name is read case-insensitively; an unknown option is only warned "
          "about and the default xatol is 1e-5 too)")
EQUIVALENT.update({
    **{f"{_P}discrepancy_var__mutmut_{i}": _DTYPE for i in (9, 11)},
    **{f"{_P}gaussian_scores__mutmut_{i}": _DTYPE for i in (3, 5)},
    **{f"{_P}pit__mutmut_{i}": _DTYPE for i in (5, 7, 9, 11)},
    **{f"{_P}discrepancy_var__mutmut_{i}": _BRACKET for i in (59, 60, 68, 70, 71, 72, 73)},
    **{f"{_P}discrepancy_var__mutmut_{i}": _SCIPY for i in (77, 78, 81, 82, 85, 86)},
    f"{_P}discrepancy_var__mutmut_19": ("a cell of zero weight adds nothing to any weighted "
                                         "sum, so letting it through changes no estimate"),
    f"{_P}gaussian_scores__mutmut_21": ("a cell of zero weight adds nothing to any weighted "
                                         "sum, so letting it through changes no score"),
    f"{_P}discrepancy_var__mutmut_24": 'float("NAN") is float("nan")',
    f"{_P}discrepancy_var__mutmut_93": ("the bounded search never evaluates its end point 0 "
                                         "exactly, so the CRPS at 0 never ties the minimum found"),
    f"{_P}gaussian_scores__mutmut_44": ("the Gaussian CRPS is even in z (z (2 Phi(z) - 1) and "
                                         "phi(z) both are), so the sign of z changes nothing"),
    **{f"{_P}gaussian_scores__mutmut_{i}": ("int(101 q) is int(100 q) for q = 0.5, 0.8 and 0.9 "
                                            "(50, 80, 90): the same keys")
       for i in (10, 35)},
})

_Q = "casadi_wake.estimation.pooling.x_"
EQUIVALENT.update({
    **{f"{_Q}at_bounds__mutmut_{i}": _DTYPE for i in (16, 18)},
    **{f"{_Q}fit_pooled__mutmut_{i}": _DTYPE for i in (9, 11, 18, 20)},
    **{f"{_Q}reference_ratios__mutmut_{i}": _DTYPE for i in (5, 7, 29, 31)},
    **{f"{_Q}shrink_power_table__mutmut_{i}": _DTYPE for i in (25, 29, 37, 38, 40, 60, 87)},
    **{f"{_Q}shrink_weights__mutmut_{i}": _DTYPE for i in (7, 9)},
    f"{_Q}fit_pooled__mutmut_28": ("a missing observation's residual is multiplied by a "
                                   "weight of 0, so the value filled in (0 or 1) never counts"),
    f"{_Q}fit_pooled__mutmut_59": "np.nan_to_num's default nan is 0.0: the same call",
    f"{_Q}reference_ratios__mutmut_56": _SYMMETRIC,
    f"{_Q}reference_ratios__mutmut_96": ("numpy's einsum reads upper-case labels as it reads "
                                         "lower-case ones: the same contraction"),
    **{f"{_Q}shrink_power_table__mutmut_{i}": (
        "pivot_table(values=None) pivots every numeric column; the two selected below are "
        "the same") for i in (14, 17)},
    f"{_Q}shrink_power_table__mutmut_11": (
        "the pivot's index is sorted like the conditions' (both by speed, then direction) and "
        "holds the same bins (the calibration bins both from the same samples), so the "
        "reindex changes nothing"),
    **{f"{_Q}shrink_power_table__mutmut_{i}": (
        "a target is NaN only where the bin's own observation is NaN (the pooled prior is "
        "finite), so falling back to the observation or to NaN gives the same NaN")
       for i in (113, 115)},
})

#: mutant name -> why a surviving (not equivalent) mutant is accepted without a test
ACCEPTED: dict[str, str] = {
    **{f"{_Q}at_bounds__mutmut_{i}": (
        "> for >= at the bound minus its tolerance: differs only for a fitted value exactly "
        "on the tolerance edge, a set of measure zero for a least-squares result")
       for i in (20, 23)},
    f"{_Q}at_bounds__mutmut_19": ("rounding the fitted values to 7 digits instead of 6 "
                                  "before naming them: two values within 1e-6 of each other "
                                  "are named twice instead of once; no decision changes"),
    **{f"{_Q}fit_pooled__mutmut_{i}": (
        "a setting of scipy's least_squares path (finite-difference step, variable scale): "
        "the fit converges to the same optimum, checked to 1e-4 on exact data")
       for i in (98, 99, 103, 104, 105, 106)},
    f"{_Q}fit_pooled__mutmut_60": ("a NaN prediction needs a reference turbine making no "
                                   "power; the calibration keeps no such bin"),
}

KILLED = {1, 3}
TIMEOUT = {36, -24, 24, 152, 255}


def _pyproject(module: str, tests: list[str]) -> str:
    text = (ROOT / "pyproject.toml").read_text()
    return text + "\n\n[tool.mutmut]\n" + "\n".join([
        'source_paths = ["src/"]',
        f'only_mutate = ["src/{module}"]',
        "pytest_add_cli_args_test_selection = " + json.dumps(tests),
        'pytest_add_cli_args = ["-p", "no:cacheprovider", "-q", "-x", "-p", "no:randomly"]',
        'also_copy = ["examples/"]',
        "timeout_multiplier = 20.0",
        "timeout_constant = 10.0",
    ]) + "\n"


def run_module(name: str, work: Path, timeout_s: float) -> dict:
    module, tests = MODULES[name]
    folder = work / name
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    for part in ("src", "tests", "examples"):
        shutil.copytree(ROOT / part, folder / part,
                        ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    (folder / "pyproject.toml").write_text(_pyproject(module, tests))
    env = {**os.environ, "MPLBACKEND": "Agg", "CI": "true"}
    env.pop("PYTHONPATH", None)
    t0 = time.time()
    proc = subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", "2"],
                          cwd=folder, env=env, capture_output=True, text=True,
                          timeout=timeout_s)
    wall = time.time() - t0
    meta = folder / "mutants" / "src" / (module + ".meta")
    codes = json.loads(meta.read_text())["exit_code_by_key"] if meta.exists() else {}
    survivors = sorted(k for k, v in codes.items() if v == 0)
    diffs = {}
    for k in survivors:
        shown = subprocess.run([sys.executable, "-m", "mutmut", "show", k], cwd=folder,
                               env=env, capture_output=True, text=True)
        diffs[k] = shown.stdout.strip()
    out = dict(name=name, module=module, tests=tests, wall_s=round(wall, 1),
               returncode=proc.returncode, codes=codes, diffs=diffs,
               stderr=proc.stderr[-2000:])
    (work / f"{name}.json").write_text(json.dumps(out, indent=1))
    return out


def summarise(rec: dict) -> dict:
    codes = rec["codes"]
    equivalent = {k for k in codes if k in EQUIVALENT}
    counted = {k: v for k, v in codes.items() if k not in equivalent and v is not None}
    killed = sum(v in KILLED for v in counted.values())
    timeout = sum(v in TIMEOUT for v in counted.values())
    survived = sum(v == 0 for v in counted.values())
    accepted = sum(v == 0 and k in ACCEPTED for k, v in counted.items())
    other = len(counted) - killed - timeout - survived
    score = (killed + timeout) / len(counted) if counted else float("nan")
    return dict(tried=len(codes), checked=len(counted) + len(equivalent), killed=killed,
                timeout=timeout, survived=survived, accepted=accepted, other=other,
                equivalent=len(equivalent), score=score)


def report(work: Path, out: Path) -> str:
    out.mkdir(parents=True, exist_ok=True)
    rows, total = [], dict(tried=0, killed=0, timeout=0, survived=0, accepted=0, equivalent=0,
                           other=0)
    for name in MODULES:
        path = work / f"{name}.json"
        if not path.exists():
            continue
        rec = json.loads(path.read_text())
        s = summarise(rec)
        for k in total:
            total[k] += s[k]
        rows.append(f"| `{rec['module']}` | {', '.join(f'`{t}`' for t in rec['tests'])} | "
                    f"{s['tried']} | {s['killed']} | {s['timeout']} | {s['survived']} "
                    f"({s['accepted']} accepted) | "
                    f"{s['equivalent']} | {s['other']} | {100 * s['score']:.0f} % | "
                    f"{rec['wall_s']:.0f} s |")
        lines = [f"# Mutants of `{rec['module']}`", "",
                 f"Tests: {', '.join(rec['tests'])}. {s['tried']} mutants; killed "
                 f"{s['killed']}, timed out {s['timeout']}, survived {s['survived']}, "
                 f"equivalent {s['equivalent']}.", ""]
        for k, diff in rec["diffs"].items():
            why = EQUIVALENT.get(k)
            accepted = ACCEPTED.get(k)
            lines += [f"## `{k}`" + (" (equivalent)" if why else " (survived, accepted)"
                                     if accepted else " (survived)"), "",
                      why or (f"Accepted: {accepted}" if accepted
                              else "No test tells this mutant from the code."), "", "```diff",
                      diff, "```", ""]
        (out / f"{name}.md").write_text("\n".join(lines) + "\n")
    not_run = [f"`{MODULES[n][0]}`" for n in MODULES if not (work / f"{n}.json").exists()]
    counted = total["killed"] + total["timeout"] + total["survived"] + total["other"]
    score = (total["killed"] + total["timeout"]) / counted if counted else float("nan")
    text = "\n".join([
        "# Mutation testing (mutmut 3)", "",
        "`python tools/mutation.py`: each module mutated alone by mutmut 3 in a scratch copy, "
        "with the tests that exercise it (mutmut runs, per mutant, the tests its stats run "
        "saw reach the mutated function). A timed-out mutant counts as killed (the mutation "
        "made the tests run far longer than the unmutated code did); an equivalent one is "
        "left out of the score with the reason in its module's page; a mutant no selected "
        "test reaches counts as not killed.", "",
        "| module | tests | mutants | killed | timed out | survived | equivalent | "
        "no test reached | killed share | wall |", "|---|---|---|---|---|---|---|---|---|---|", *rows, "",
        f"All modules: {counted} non-equivalent mutants checked, "
        f"{total['killed'] + total['timeout']} killed ({100 * score:.0f} %), "
        f"{total['survived']} survived ({total['accepted']} of them accepted, each with its "
        f"reason in its module's page), {total['equivalent']} equivalent.", "",
        *([f"Configured but not run into this report: {', '.join(not_run)} "
           f"(`python tools/mutation.py --only NAME` adds one).", ""] if not_run else [])])
    (out / "summary.md").write_text(text)
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", default=None, choices=sorted(MODULES))
    ap.add_argument("--work", type=Path, default=Path("/tmp/casadi-wake-mutation"))
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "mutation")
    ap.add_argument("--timeout", type=float, default=5400.0, help="per module (s)")
    ap.add_argument("--report-only", action="store_true")
    args = ap.parse_args(argv)
    args.work.mkdir(parents=True, exist_ok=True)
    if not args.report_only:
        for name in args.only or MODULES:
            rec = run_module(name, args.work, args.timeout)
            s = summarise(rec)
            print(f"{name}: {s['tried']} mutants, killed {s['killed']}, timeout "
                  f"{s['timeout']}, survived {s['survived']} ({rec['wall_s']:.0f} s)",
                  flush=True)
    print(report(args.work, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
