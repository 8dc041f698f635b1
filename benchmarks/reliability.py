"""Every bad input tried against the CLI, the message the user sees and the exit code.

    python benchmarks/reliability.py [--out results]

Runs each case as a user would (a fresh ``python -m casadi_wake`` process) in a scratch folder
and writes ``results/reliability.md`` (+ ``reliability.csv``, ``reliability_metadata.json``).
About two minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from casadi_wake.data.scada import shipped_path
from casadi_wake.metadata import write_metadata

TINY = """[farm]
grid = { rows = 1, cols = 2, spacing_d = 5.0, diameter_m = 100.0 }
[data]
source = "prescribed"
[bins]
speeds_ms = [8.0]
directions_deg = [265.0, 270.0, 275.0]
[table]
strategies = ["a0_det"]
"""
BIG = """[farm]
grid = { rows = 3, cols = 3, spacing_d = 5.0, diameter_m = 100.0 }
[data]
source = "prescribed"
[bins]
speeds_ms = [8.0]
direction_step_deg = 0.5
[table]
strategies = [{ name = "wide", half_width_deg = 10.0, n_direction = 41 }]
"""


def edit(text: str, section: str, line: str) -> str:
    """Put ``line`` into ``[section]`` (replacing a line with the same key)."""
    key = line.split("=")[0].strip()
    out, in_sec, done = [], False, False
    for ln in text.splitlines():
        if ln.startswith("["):
            if in_sec and not done:
                out.append(line)
                done = True
            in_sec = ln.strip() == f"[{section}]"
        if in_sec and ln.split("=")[0].strip() == key:
            out.append(line)
            done = True
            continue
        out.append(ln)
    if not done:
        out += ([] if in_sec else [f"[{section}]"]) + [line]
    return "\n".join(out) + "\n"


class Runner:
    def __init__(self, tmp: Path):
        self.tmp = tmp
        self.rows = []

    def cli(self, args, label, group, signal_after=None, sig=signal.SIGINT, to_group=True):
        argv = [sys.executable, "-m", "casadi_wake", *args]
        t0 = time.time()
        proc = subprocess.Popen(argv, cwd=self.tmp, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, start_new_session=True)
        t_sig = None
        if signal_after is not None:
            bins = self.tmp / args[args.index("--out") + 1] / ".casadi-wake-partial" / "bins"
            while len(list(bins.glob("*.json"))) < signal_after and time.time() - t0 < 120:
                time.sleep(0.2)
            t_sig = time.time()
            (os.killpg if to_group else os.kill)(proc.pid, sig)
        out, err = proc.communicate(timeout=900)
        stopped = f" (stopped {time.time() - t_sig:.1f} s after the signal)" if t_sig else ""
        lines = [ln for ln in err.strip().splitlines() if ln.strip()]
        seen = " / ".join(lines) if lines else (out.strip().splitlines() or [""])[-1]
        cmd = "casadi-wake " + " ".join(a if len(a) < 40 else "…" for a in args)
        self.rows.append(dict(group=group, input=label, command=cmd, exit_code=proc.returncode,
                              stderr_lines=len(lines), user_sees=seen + stopped,
                              traceback="Traceback" in err))
        return proc.returncode, out, err

    def write(self, name: str, text: str) -> str:
        (self.tmp / name).write_text(text)
        return name


def scada_variant(tmp: Path, name: str, mutate) -> str:
    df = pd.read_csv(shipped_path(), nrows=4 * 144 * 12)
    mutate(df)
    df.to_csv(tmp / name, index=False)
    return name


def run_all(tmp: Path, quick: bool = False) -> pd.DataFrame:
    r = Runner(tmp)
    base = r.write("tiny.toml", TINY)
    if quick:   # the smoke test: one case of each kind
        r.cli(["table", "--config", r.write("q.toml", edit(TINY, "data", 'kw = "0.05"')),
               "--out", "q"], '`kw = "0.05"`', "configuration")
        (tmp / "empty.csv").write_text("")
        r.cli(["calibrate", "--scada", "empty.csv", "--out", "c_empty"], "an empty file",
              "SCADA")
        return pd.DataFrame(r.rows)
    # ---------------------------------------------------------------- integrity
    r.cli(["table", "--config", base, "--out", "t", "--scheduler", "inprocess",
           "--no-progress"], "a finished table (reference run)", "integrity")
    changed = r.write("kw.toml", edit(TINY, "data", "kw = 0.08"))
    r.cli(["table", "--config", changed, "--out", "t", "--resume", "--no-progress"],
          "`--resume` after changing `kw` 0.05 -> 0.08", "integrity")
    r.cli(["table", "--config", base, "--out", "t", "--no-progress"],
          "the same `--out` again without `--resume`", "integrity")
    big = r.write("big.toml", BIG)
    r.cli(["table", "--config", big, "--out", "b1", "--scheduler", "inprocess",
           "--no-progress"], "Ctrl-C (SIGINT to the process group) during an in-process run",
          "integrity", signal_after=20)
    stored = [json.loads(p.read_text()) for p in (tmp / "b1" / ".casadi-wake-partial" / "bins").glob("*.json")
              if p.name != "manifest.json"]
    bad = sum(row["status"] == "NonIpopt_Exception_Thrown" for b in stored for row in b["rows"])
    r.rows[-1]["user_sees"] += f"; {len(stored)} finished bins kept, {bad} interrupted stored"
    r.cli(["table", "--config", big, "--out", "b1", "--no-progress"],
          "rerun after the interrupt without `--resume`", "integrity")
    r.cli(["table", "--config", big, "--out", "b2", "--no-progress"],
          "Ctrl-C during a local-cluster run", "integrity", signal_after=20)
    r.cli(["table", "--config", big, "--out", "b3", "--no-progress"],
          "SIGTERM to the main process alone (local cluster)", "integrity", signal_after=20,
          sig=signal.SIGTERM, to_group=False)
    even = r.write("even.toml", edit(TINY, "bins", "speeds_ms = [6.0, 8.0]"))
    r.cli(["table", "--config", even, "--out", "even", "--scheduler", "inprocess",
           "--no-progress"], "an even number of speeds `[6, 8]`", "integrity")
    r.rows[-1]["user_sees"] += ("; figure written" if (tmp / "even" /
                                "setpoints_vs_direction.png").exists() else "; NO FIGURE")
    (tmp / "afile").write_text("x")
    r.cli(["table", "--config", base, "--out", "afile"], "`--out` is an existing file",
          "integrity")
    r.cli(["table", "--config", base, "--out", "afile/sub"], "`--out` lies under a file",
          "integrity")
    r.cli(["table", "--config", base, "--out", "s1", "--scheduler", "nonsense"],
          "`--scheduler nonsense`", "integrity")
    r.cli(["table", "--config", base, "--out", "s2", "--scheduler-file", "missing.json"],
          "`--scheduler-file` that does not exist", "integrity")
    # ---------------------------------------------------------------- configuration
    cases = [
        ("bins", 'speeds_ms = "eight"', '`speeds_ms = "eight"`'),
        ("farm", "grid = { rows = 1.5, cols = 2, spacing_d = 5.0 }", "`rows = 1.5`"),
        ("data", 'kw = "0.05"', '`kw = "0.05"`'),
        ("farm", "grid = { rows = 1, cols = 2, spacing_d = 5.0, spacng = 1 }",
         "unknown key inside an inline table"),
        ("table", "strategies = []", "`strategies = []`"),
        ("data", "kw = -0.05", "prescribed `kw = -0.05`"),
        ("bins", "directions_deg = [270.0, nan]", "a NaN direction"),
        ("model", "ct = 1.5", "`ct = 1.5`"),
        ("bins", 'direction_step_deg = "5"', '`direction_step_deg = "5"`'),
        ("case_study", 'train = ["2014-01-01"]', '`train = ["2014-01-01"]`'),
        ("table", "yaw_error = null", "`yaw_error = null` (not TOML)"),
        ("table", 'strategies = ["a0_param"]', "parameter scenarios without calibration"),
        ("tabel", "x = 1", "misspelt section `[tabel]`"),
    ]
    for i, (sec, line, label) in enumerate(cases):
        f = r.write(f"bad{i}.toml", edit(TINY, sec, line))
        r.cli(["table", "--config", f, "--out", f"o{i}", "--scheduler", "inprocess"], label,
              "configuration")
        r.rows[-1]["user_sees"] += "" if not (tmp / f"o{i}").exists() else "; OUT CREATED"
    r.cli(["table", "--config", r.write("as.yaml", TINY), "--out", "oy"],
          "a TOML file saved as `.yaml`", "configuration")
    r.cli(["table", "--config", r.write("scalar.yaml", "hello\n"), "--out", "oy"],
          "a YAML scalar", "configuration")
    r.cli(["table", "--config", r.write("empty.toml", ""), "--out", "oy"],
          "an empty config", "configuration")
    r.cli(["table", "--config", "missing.toml", "--out", "oy"], "a config that does not exist",
          "configuration")
    r.cli(["case-study", "--config", r.write("cs.toml", edit(
        "[data]\nsource = \"calibration\"\n", "case_study", 'test = ["2014-09-01", "2014-01-01"]')),
        "--out", "oc"], "case-study test period that ends before it starts", "configuration")
    # ---------------------------------------------------------------- SCADA
    def all_nan(d):
        d["power_kw"] = np.nan

    def infs(d):
        d.loc[3:12, "wind_direction_deg"] = np.inf
        d.loc[20:24, "wind_speed_ms"] = -3.0

    for name, mut, label in (("nan.csv", all_nan, "power column all NaN"),
                             ("inf.csv", infs, "inf directions and negative speeds")):
        f = scada_variant(tmp, name, mut)
        r.cli(["calibrate", "--scada", f, "--out", f"c_{name}", "--no-figures"], label, "SCADA")
        if (tmp / f"c_{name}" / "qc.csv").exists():
            qc = pd.read_csv(tmp / f"c_{name}" / "qc.csv").groupby("reason").n_removed.sum()
            r.rows[-1]["user_sees"] += ("; QC counted " + ", ".join(
                f"{k}: {v}" for k, v in qc.items() if k in ("inf", "negative wind speed")))
    raw = shipped_path().read_bytes()
    (tmp / "cut.csv.gz").write_bytes(raw[: len(raw) // 50])
    r.cli(["calibrate", "--scada", "cut.csv.gz", "--out", "c_cut"], "a truncated `.gz`", "SCADA")
    (tmp / "empty.csv").write_text("")
    r.cli(["calibrate", "--scada", "empty.csv", "--out", "c_empty"], "an empty file", "SCADA")
    r.cli(["calibrate", "--scada", scada_variant(tmp, "nocol.csv", lambda d: d.pop("pitch_deg")),
           "--out", "c_nocol"], "a missing column", "SCADA")
    r.cli(["calibrate", "--scenarios", "0", "--out", "c_s0"], "`--scenarios 0`", "SCADA")
    # ---------------------------------------------------------------- closed loop
    r.cli(["closed-loop", "--seeds", "0", "--out", "cl0"], "`--seeds 0`", "closed loop")
    rc, out, _ = r.cli(["closed-loop", "--plant", "model", "--hours", "0.2", "--out", "cl1",
                        "--no-progress"], "`--plant model` on a short run", "closed loop")
    text = (tmp / "cl1" / "summary.md").read_text() if (tmp / "cl1").exists() else ""
    r.rows[-1]["user_sees"] = (
        "summary names the plant as the own model: "
        + ("yes" if "own lifting-line model" in text and "FLORIS" not in text else "NO")
        + "; robustness: " + ("not applicable" if "not applicable" in text else "TABLE"))
    return pd.DataFrame(r.rows)


def markdown(df: pd.DataFrame, wall: float) -> str:
    lines = ["# Reliability: every bad input tried, what the user sees, the exit code", "",
             "Generated by `python benchmarks/reliability.py` (each case a fresh "
             "`python -m casadi_wake` process in a scratch folder; exit 2 = refused input, 130 = "
             f"interrupted, 0 = done). {len(df)} cases, {int(df.traceback.sum())} tracebacks, "
             f"wall time {wall:.0f} s.", ""]
    for group, g in df.groupby("group", sort=False):
        lines += [f"## {group}", "", "| input | exit | lines on stderr | what the user sees |",
                  "|---|---|---|---|"]
        for row in g.itertuples():
            seen = str(row.user_sees).replace("|", "\\|")
            lines.append(f"| {row.input} | {row.exit_code} | {row.stderr_lines} | {seen} |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results")
    ap.add_argument("--quick", action="store_true", help="two cases (the CI smoke test)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="cw-reliability-"))
    t0 = time.time()
    try:
        df = run_all(tmp, args.quick)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    text = markdown(df, time.time() - t0)
    df.to_csv(out / "reliability.csv", index=False)
    (out / "reliability.md").write_text(text + "\n")
    write_metadata(out, config={"script": "benchmarks/reliability.py"}, seeds={},
                   name="reliability_metadata.json")
    print(text)
    return df


if __name__ == "__main__":
    main()
