"""Every bad input tried against the CLI, the message the user sees and the exit code.

    python tools/reliability.py [--out results/reliability]

Runs each case as a user would (a fresh ``python -m casadi_wake`` process) in a scratch folder
and writes ``results/reliability/reliability.md`` (+ ``reliability.csv``, ``reliability_metadata.json``).
About five minutes on 2 cores (it mounts a bind mount for the mount-point case when run
as root, and skips that case otherwise).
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
from casadi_wake.runs.metadata import write_metadata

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

    def cli(self, args, label, group, signal_after=None, sig=signal.SIGINT, to_group=True,
            cwd=None, watch=None, kill_after_s=None, prelude=None):
        """Run one case; ``watch``: the folder (relative to the scratch folder) whose files
        are listed before and after (default: the ``--out`` folder); ``prelude``: Python run
        in the process before the command (a fault injected into the package)."""
        argv = [sys.executable, "-m", "casadi_wake", *args]
        if prelude is not None:
            argv = [sys.executable, "-c", prelude + "\nimport sys\nfrom casadi_wake.cli.main "
                    "import main\nsys.exit(main(sys.argv[1:]))", *args]
        cwd = Path(cwd) if cwd is not None else self.tmp
        if watch is None and "--out" in args:
            watch = cwd / args[args.index("--out") + 1]
        watch = None if watch is None else Path(watch)
        before = listing(watch)
        outside_before = outside_listing(self.tmp)
        t0 = time.time()
        proc = subprocess.Popen(argv, cwd=cwd, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, start_new_session=True)
        t_sig = None
        if signal_after is not None:
            bins = cwd / args[args.index("--out") + 1] / ".casadi-wake-partial" / "bins"
            while len(list(bins.glob("*.json"))) < signal_after and time.time() - t0 < 120:
                time.sleep(0.2)
        if kill_after_s is not None:
            time.sleep(kill_after_s)
        if signal_after is not None or kill_after_s is not None:
            t_sig = time.time()
            (os.killpg if to_group else os.kill)(proc.pid, sig)
        out, err = proc.communicate(timeout=900)
        stopped = f" (stopped {time.time() - t_sig:.1f} s after the signal)" if t_sig else ""
        lines = [ln for ln in err.strip().splitlines() if ln.strip()]
        seen = " / ".join(lines) if lines else (out.strip().splitlines() or [""])[-1]
        if proc.returncode == -signal.SIGKILL and not seen:
            seen = "(killed by SIGKILL)"
        cmd = "casadi-wake " + " ".join(a if len(a) < 40 else "…" for a in args)
        self.rows.append(dict(group=group, input=label, command=cmd, exit_code=proc.returncode,
                              stderr_lines=len(lines), user_sees=seen + stopped,
                              files_before=before, files_after=listing(watch),
                              outside_before=outside_before,
                              outside_after=outside_listing(self.tmp),
                              traceback="Traceback" in err))
        return proc.returncode, out, err

    def start(self, args, cwd=None):
        """A run left going (for the concurrent-run case)."""
        return subprocess.Popen([sys.executable, "-m", "casadi_wake", *args],
                                cwd=cwd or self.tmp, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, start_new_session=True)

    def write(self, name: str, text: str) -> str:
        (self.tmp / name).write_text(text)
        return name


def listing(folder) -> str:
    """A folder's top-level entries as a user would list them (``-`` if it does not exist);
    the package's own hidden entries shown as they are."""
    if folder is None:
        return ""
    folder = Path(folder)
    if not folder.exists():
        return "(absent)"
    if not folder.is_dir():
        return "(a file)"
    names = sorted(p.name + ("/" if p.is_dir() else "") for p in folder.iterdir())
    if not names:
        return "(empty)"
    shown = ", ".join(names[:6])
    return shown + (f" +{len(names) - 6} more" if len(names) > 6 else "")


OUTSIDE = "outside"     # a folder of files no case may touch: the victims of crafted folders


def make_outside(tmp: Path) -> None:
    d = tmp / OUTSIDE
    (d / "sub").mkdir(parents=True, exist_ok=True)
    (d / "victim.txt").write_text("precious")
    (d / "sub" / "victim.txt").write_text("also precious")


def outside_listing(tmp: Path) -> str:
    """The files outside every ``--out`` that a crafted folder points at, with the first
    digits of their sha256 (so a change shows, not only a deletion)."""
    import hashlib

    d = tmp / OUTSIDE
    if not d.exists():
        return "(absent)"
    files = sorted(p for p in d.rglob("*") if p.is_file())
    return ", ".join(f"{p.relative_to(d).as_posix()} {hashlib.sha256(p.read_bytes()).hexdigest()[:6]}"
                     for p in files) or "(empty)"


def user_folder(tmp: Path, name: str) -> str:
    d = tmp / name
    (d / "notes").mkdir(parents=True)
    (d / "report.txt").write_text("draft")
    (d / "notes" / "summary.md").write_text("mine")
    return name


def scada_variant(tmp: Path, name: str, mutate) -> str:
    df = pd.read_csv(shipped_path(), nrows=4 * 144 * 12)
    mutate(df)
    df.to_csv(tmp / name, index=False)
    return name


def run_all(tmp: Path, quick: bool = False) -> pd.DataFrame:
    r = Runner(tmp)
    make_outside(tmp)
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
    output_folder_cases(r, tmp, base, big)
    crafted_cases(r, tmp, base)
    misread_cases(r, tmp, base)
    plausibility_cases(r, tmp, base)
    message_cases(r, tmp, base)
    # ---------------------------------------------------------------- closed loop
    r.cli(["closed-loop", "--seeds", "0", "--out", "cl0"], "`--seeds 0`", "closed loop")
    rc, out, _ = r.cli(["closed-loop", "--plant", "model", "--hours", "0.25", "--out", "cl1",
                        "--controllers", "aligned", "deterministic", "--no-progress"],
                       "`--plant model` on a short run", "closed loop")
    text = (tmp / "cl1" / "summary.md").read_text() if (tmp / "cl1").exists() else ""
    r.rows[-1]["user_sees"] = (
        "summary names the plant as the own model: "
        + ("yes" if "own lifting-line model" in text and "FLORIS" not in text else "NO")
        + "; robustness: " + ("not applicable" if "not applicable" in text.lower() else "TABLE"))
    return pd.DataFrame(r.rows)


def output_folder_cases(r: "Runner", tmp: Path, base: str, big: str) -> None:
    g = "output folder"
    commands = {"table": ["table", "--config", base], "case-study": ["case-study", "--config",
                                                                   base],
                "calibrate": ["calibrate"], "validate": ["validate"], "demo": ["demo"],
                "closed-loop": ["closed-loop", "--hours", "0.25", "--plant", "model"]}
    for name, argv in commands.items():
        proj = user_folder(tmp, f"proj_{name}")
        r.cli(argv + ["--out", proj], f"`{name}` into a folder of user files", g)
    proj = user_folder(tmp, "proj_flags")
    for flag in ("--restart", "--resume", "--overwrite"):
        r.cli(["table", "--config", base, "--out", proj, flag],
              f"`table {flag}` on a folder of user files", g)
    r.cli(["closed-loop", "--hours", "0.25", "--plant", "model", "--out", "t"],
          "`closed-loop --out` on a table's result", g)
    r.cli(["closed-loop", "--hours", "0.25", "--plant", "model", "--out", "clr",
           "--no-progress"], "a closed-loop result (reference run)", g)
    r.cli(["table", "--config", base, "--out", "clr", "--resume"],
          "`table --resume` on a closed-loop result", g)
    (tmp / "t" / "my_notes.txt").write_text("keep me")
    r.cli(["table", "--config", base, "--out", "t", "--overwrite", "--scheduler", "inprocess",
           "--no-progress"], "`--overwrite` of a finished table beside a file the user added",
          g)
    r.rows[-1]["user_sees"] += ("; my_notes.txt kept" if (tmp / "t" / "my_notes.txt").exists()
                                else "; my_notes.txt LOST")
    first = r.start(["table", "--config", big, "--out", "live", "--scheduler", "inprocess",
                     "--no-progress"])
    bins = tmp / "live" / ".casadi-wake-partial" / "bins"
    t0 = time.time()
    while len(list(bins.glob("*.json"))) < 5 and time.time() - t0 < 120:
        time.sleep(0.2)
    r.cli(["table", "--config", big, "--out", "live", "--restart"],
          "a second run with `--restart` while the first is live", g)
    r.rows[-1]["user_sees"] += ("; the first run kept running" if first.poll() is None
                                else "; THE FIRST RUN STOPPED")
    os.killpg(first.pid, signal.SIGINT)
    first.communicate(timeout=60)
    pd.DataFrame({"name": ["A"], "x": [1]}).to_csv(tmp / "badlayout.csv", index=False)
    lay = r.write("lay.toml", edit(TINY, "farm", 'layout = "badlayout.csv"').replace(
        "grid = { rows = 1, cols = 2, spacing_d = 5.0, diameter_m = 100.0 }\n", ""))
    r.cli(["table", "--config", lay, "--out", "o_lay", "--scheduler", "inprocess"],
          "a layout error found after the folder step", g)
    d = user_folder(tmp, "withscada")
    pd.read_csv(shipped_path(), nrows=100).to_csv(tmp / d / "scada.csv", index=False)
    r.cli(["calibrate", "--scada", f"{d}/scada.csv", "--out", d], "`--scada` inside `--out`", g)
    (tmp / "here").mkdir()
    r.cli(["table", "--config", str(tmp / base), "--out", ".", "--scheduler", "inprocess",
           "--no-progress"], "`--out .` in an empty folder", g, cwd=tmp / "here")
    (tmp / "here" / "sub").mkdir()
    r.cli(["table", "--config", str(tmp / base), "--out", "..", "--overwrite", "--scheduler",
           "inprocess", "--no-progress"], "`--out ..` (the earlier result, `--overwrite`)", g,
          cwd=tmp / "here" / "sub", watch=tmp / "here")
    vol, mnt = tmp / "volume", tmp / "mnt"
    vol.mkdir()
    mnt.mkdir()
    ok = subprocess.run(["mount", "--bind", str(vol), str(mnt)], capture_output=True).returncode
    if ok == 0:
        try:
            r.cli(["table", "--config", base, "--out", "mnt", "--scheduler", "inprocess",
                   "--no-progress"], "`--out` at a mount point (a bind mount)", g)
        finally:
            subprocess.run(["umount", str(mnt)], capture_output=True)
    df = pd.read_csv(shipped_path())
    df[df.time_utc < "2014-04-01"].to_csv(tmp / "q1.csv", index=False)
    r.cli(["calibrate", "--scada", "q1.csv", "--out", "c_q1", "--no-figures"],
          "`calibrate` on three months (Jan-Mar 2014)", g)


def _sha(path: Path) -> str:
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _edit_manifest(folder: Path, **files) -> None:
    man = json.loads((folder / "manifest.json").read_text())
    man["files"].update(files)
    (folder / "manifest.json").write_text(json.dumps(man))


def _fresh_table(r: "Runner", tmp: Path, base: str, name: str) -> Path:
    """A finished tiny table in ``name`` (made quietly: not a case of its own)."""
    subprocess.run([sys.executable, "-m", "casadi_wake", "-q", "table", "--config", base,
                    "--out", name, "--scheduler", "inprocess", "--no-progress"], cwd=tmp,
                   check=True, capture_output=True)
    return tmp / name


KILL_AT = """
import os, signal
import casadi_wake.runs.outputs as o
_n = []
def _step(name):
    _n.append(name)
    if len(_n) == {k}:
        os.kill(os.getpid(), signal.SIGKILL)
o._step = _step
"""


def crafted_cases(r: "Runner", tmp: Path, base: str) -> None:
    """Folders, run records and caches built to turn a command against the user (issue 34):
    every one refused before any work, nothing outside ``--out`` touched."""
    g = "crafted folders and caches"
    flags = ["--scheduler", "inprocess", "--no-progress"]
    victim = tmp / OUTSIDE / "victim.txt"
    cases = [("../outside/victim.txt", None, "`manifest.json` lists `../outside/victim.txt` "
                                             "(no digest)", "--overwrite"),
             (str(victim), _sha(victim), "`manifest.json` lists the victim's absolute path "
                                         "with its sha256", "--overwrite"),
             ("link/victim.txt", _sha(tmp / OUTSIDE / "sub" / "victim.txt"),
              "`manifest.json` lists a file through a symlinked subfolder", "--overwrite"),
             ("../../y", _sha(victim), "`manifest.json` lists `../../y`", "--resume")]
    for i, (entry, digest, label, flag) in enumerate(cases):
        out = _fresh_table(r, tmp, base, f"cr{i}")
        if entry.startswith("link/"):
            (out / "link").symlink_to(tmp / OUTSIDE / "sub")
        _edit_manifest(out, **{entry: digest})
        r.cli(["table", "--config", base, "--out", out.name, flag, *flags], label, g)
    out = tmp / "crr"
    (out / ".casadi-wake-partial").mkdir(parents=True)
    (out / ".casadi-wake-partial" / ".casadi-wake-run.json").write_text(json.dumps(dict(
        package="casadi-wake", command="table", fingerprint=None, pid=1,
        committing=["../outside/victim.txt", str(victim)])))
    r.cli(["table", "--config", base, "--out", "crr", "--restart", *flags],
          "`--restart` on a run record whose `committing` lists outside paths", g)
    out = _fresh_table(r, tmp, base, "crb")
    for p in (out / "bins").iterdir():
        p.rename(tmp / OUTSIDE / "sub" / p.name)
    (out / "bins").rmdir()
    (out / "bins").symlink_to(tmp / OUTSIDE / "sub")
    r.cli(["table", "--config", base, "--out", "crb", "--overwrite", *flags],
          "`bins/` a symbolic link to a folder outside", g)
    for p in (tmp / OUTSIDE / "sub").glob("*.json"):
        p.unlink()
    out = _fresh_table(r, tmp, base, "cre")
    (out / "table.csv").write_text("my edits")
    r.cli(["table", "--config", base, "--out", "cre", "--overwrite", *flags],
          "`--overwrite` with a listed file the user edited", g)
    out = _fresh_table(r, tmp, base, "crs")
    b = next(p for p in (out / "bins").iterdir() if p.name != "manifest.json")
    b.write_text(b.read_text().replace('"yaw_deg": ', '"yaw_deg": 1'))
    r.cli(["table", "--config", base, "--out", "crs", "--resume", *flags],
          "`--resume` with an edited stored bin", g)
    out = tmp / "crm"
    out.mkdir()
    (out / "metadata.json").write_text(json.dumps({"package": "casadi-wake",
                                                   "command": "table"}))
    r.cli(["table", "--config", base, "--out", "crm", "--overwrite", *flags],
          "a folder with `metadata.json` alone (no manifest, no signature files)", g)
    # an --overwrite commit killed at each of its first steps, then finished or undone
    for k, then in ((1, "--resume"), (3, "--restart"), (6, "--overwrite")):
        out = _fresh_table(r, tmp, base, f"crk{k}")
        r.cli(["table", "--config", r.write("wide3.toml", edit(
            TINY, "bins", "directions_deg = [260.0, 270.0, 280.0]")), "--out", out.name,
            "--overwrite", *flags], f"SIGKILL at commit step {k} of an `--overwrite`", g,
            prelude=KILL_AT.format(k=k))
        r.cli(["table", "--config", "wide3.toml", "--out", out.name, *flags],
              f"... then the same command without a flag (step {k})", g)
        r.cli(["table", "--config", "wide3.toml", "--out", out.name, then, *flags],
              f"... then `{then}` (step {k})", g)
        if (out / "table.csv").exists():
            dirs = sorted(pd.read_csv(out / "table.csv").wind_direction_deg.unique())
            man = json.loads((out / "manifest.json").read_text())["files"]
            untracked = [p for p in out.rglob("*") if p.is_file() and p.name not in (
                "manifest.json",) and p.relative_to(out).as_posix() not in man]
            r.rows[-1]["user_sees"] += (f"; table directions {', '.join(f'{d:g}' for d in dirs)}"
                                        f"; {len(untracked)} untracked files")
    peer_cache_cases(r, tmp, g)


def peer_cache_cases(r: "Runner", tmp: Path, g: str) -> None:
    import numpy as np

    cl = ["closed-loop", "--plant", "model", "--hours", "0.25", "--periods", "7.5",
          "--controllers", "aligned", "oracle", "--no-progress"]
    r.cli(cl + ["--out", "pc0", "--peer-cache", "peers"], "a peer cache filled (reference)", g)
    entries = {json.loads(p.read_text())["runs"][0]["kind"]: p
               for p in (tmp / "peers").glob("run_*.json")}
    if set(entries) != {"aligned", "oracle"}:
        return
    ref = pd.read_csv(tmp / "pc0" / "runs.csv").set_index("controller")
    truth = ref.loc["oracle", "energy_gain_vs_aligned_pct"]

    def oracle_gain(folder) -> str:
        try:
            got = pd.read_csv(tmp / folder / "runs.csv").set_index("controller")
            return (f"; oracle gain {got.loc['oracle', 'energy_gain_vs_aligned_pct']:+.2f} % "
                    f"(first run {truth:+.2f} %)")
        except (OSError, KeyError, ValueError):
            return ""

    npz = entries["oracle"].with_suffix(".npz")
    original = npz.read_bytes()
    with np.load(npz) as z:
        arrays = {k: z[k] * (1.5 if k.endswith("power_tn") else 1) for k in z.files}
    with open(npz, "wb") as fh:
        np.savez(fh, **arrays)
    r.cli(cl + ["--out", "pc1", "--peer-cache", "peers"],
          "a cached oracle run whose powers were multiplied by 1.5", g)
    r.rows[-1]["user_sees"] += oracle_gain("pc1")
    npz.write_bytes(original[:400])
    r.cli(cl + ["--out", "pc2", "--peer-cache", "peers"], "a truncated cached run", g)
    r.rows[-1]["user_sees"] += oracle_gain("pc2")
    key = json.loads(entries["oracle"].read_text())["fingerprint"]
    rec = json.loads(entries["aligned"].read_text())
    rec["fingerprint"] = key
    entries["oracle"].write_text(json.dumps(rec))
    npz.write_bytes(entries["aligned"].with_suffix(".npz").read_bytes())
    r.cli(cl + ["--out", "pc3", "--peer-cache", "peers"],
          "the aligned run copied under the oracle's key, re-fingerprinted by hand", g)
    r.rows[-1]["user_sees"] += oracle_gain("pc3")
    r.cli(cl + ["--out", "pc4", "--peer-cache", "pc4/peers"], "a peer cache inside `--out`", g)


def misread_cases(r: "Runner", tmp: Path, base: str) -> None:
    """Inputs read wrongly or without bound (issue 34)."""
    g = "inputs read wrongly or without bound"
    lines = ['l0: &l0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, 9):
        lines.append(f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]")
    r.cli(["table", "--config", r.write("bomb.yaml", "data:\n  source: prescribed\n"
                                        + "\n".join(lines) + "\n"), "--out", "mb"],
          "a YAML alias bomb (nine levels of nine)", g)
    try:
        import yaml

        from casadi_wake.bridges.floris import floris_input_dict

        d = floris_input_dict("defaults")
        d["farm"]["layout_x"] = "HERE"
        r.write("fbomb.yaml", "\n".join(lines) + "\n" + yaml.safe_dump(d).replace(
            "layout_x: HERE", "layout_x: *l8"))
        r.cli(["closed-loop", "--floris", "fbomb.yaml", "--hours", "0.25", "--out", "mfb"],
              "the same bomb inline in a FLORIS YAML's `layout_x`", g)
    except ImportError:
        pass
    with open(tmp / "huge.yaml", "w") as fh:
        fh.write("data:\n  source: prescribed\n" + ("# " + "x" * 98 + "\n") * 500_000)
    r.cli(["table", "--config", "huge.yaml", "--out", "mh"], "a 50 MB YAML config", g)
    r.cli(["table", "--config", r.write("dup.yaml", "data:\n  source: prescribed\n  kw: 0.05\n"
                                        "  kw: 0.08\n"), "--out", "md"],
          "a duplicate YAML key (`kw` twice)", g)
    (tmp / "bom.toml").write_bytes(b"\xef\xbb\xbf" + TINY.encode())
    r.cli(["table", "--config", "bom.toml", "--out", "mbom", "--scheduler", "inprocess",
           "--no-progress"], "a TOML config with a byte-order mark", g)
    df = pd.read_csv(shipped_path())
    two = df[df.time_utc < "2014-03-01"].copy()
    dm = two.copy()
    dm["time_utc"] = pd.to_datetime(dm.time_utc).dt.strftime("%d/%m/%Y %H:%M")
    dm.to_csv(tmp / "dm.csv", index=False)
    r.cli(["calibrate", "--scada", "dm.csv", "--out", "mdm", "--no-figures"],
          "SCADA stamps in day/month order (`31/01/2014 10:00`)", g)
    r.cli(["calibrate", "--scada", "dm.csv", "--out", "mdm2", "--no-figures",
           "--time-format", "%d/%m/%Y %H:%M"], "... with `--time-format %d/%m/%Y %H:%M`", g)
    if (tmp / "mdm2" / "bins.csv").exists():
        r.rows[-1]["user_sees"] += (f"; {len(pd.read_csv(tmp / 'mdm2' / 'bins.csv'))} bins "
                                    f"(ISO stamps of the same months give the same)")
    w = two.copy()
    w["power_kw"] *= 1000.0
    w.to_csv(tmp / "watts.csv", index=False)
    r.cli(["calibrate", "--scada", "watts.csv", "--out", "mw", "--no-figures"],
          "power in W instead of kW", g)
    from casadi_wake.data.scada import _parse_times

    got = _parse_times(pd.Series(["2014-01-01"]), "Europe/Paris").iloc[0]
    r.rows.append(dict(group=g, input="date-only stamps with `--timezone Europe/Paris`",
                       command="(read_scada)", exit_code=0, stderr_lines=0,
                       user_sees=f"2014-01-01 read as {got.isoformat()} (local midnight)",
                       files_before="", files_after="", outside_before="", outside_after="",
                       traceback=False))
    r.cli(["closed-loop", "--plant", "model", "--hours", "0.3", "--controllers", "aligned",
           "--out", "mal", "--no-progress"], "`--plant model --controllers aligned`", g)
    r.cli(["closed-loop", "--periods", "1e-6", "--plant", "model", "--hours", "0.25", "--out",
           "mp"], "`closed-loop --periods 1e-6`", g)
    r.cli(["closed-loop", "--periods", "7.5", "--plant", "model", "--hours", "0.25", "--out",
           "mp", "--controllers", "aligned", "--no-progress"], "... then corrected", g)
    r.cli(["closed-loop", "--workers", "0", "--out", "mwk"], "`--workers 0`", g)
    r.cli(["table", "--config", base, "--out", ""], '`--out ""`', g)
    r.cli(["table", "--config", base, "--out", "mtls", "--scheduler", "tcp://10.0.0.1:8786",
           "--tls-ca-file", base], "`--tls-ca-file` with a `tcp://` scheduler", g)
    r.cli(["table", "--config", r.write("fine.toml", edit(TINY, "bins",
                                                          "direction_step_deg = 1e-9")),
           "--out", "mfine"], "`direction_step_deg = 1e-9`", g)
    r.cli(["table", "--config", r.write("rows.toml", TINY.replace(
        "rows = 1, cols = 2", "rows = 100000, cols = 2")), "--out", "mrows"],
          "`rows = 100000`", g)
    r.cli(["table", "--config", base, "--out", "mevil", "--scheduler",
           "tcp://127.evil.example:1"], "a scheduler at `127.evil.example`", g)


def plausibility_cases(r: "Runner", tmp: Path, base: str) -> None:
    g = "plausibility"
    for i, (sec, line, label) in enumerate([
            ("bins", "speeds_ms = [300.0]", "speed bin at 300 m/s"),
            ("table", "yaw_bounds_deg = [10.0, 10.0]", "`yaw_bounds_deg = [10, 10]`"),
            ("table", 'rate_aware_strategies = ["a0_det"]',
             "`rate_aware_strategies` without a step limit")]):
        f = r.write(f"pl{i}.toml", edit(TINY, sec, line))
        r.cli(["table", "--config", f, "--out", f"pl{i}"], label, g)
    cut = r.write("cut.toml", edit(edit(TINY, "farm", 'turbine = "floris:nrel_5MW"'), "bins",
                                   "speeds_ms = [8.0, 27.0]").replace(
        "grid = { rows = 1, cols = 2, spacing_d = 5.0, diameter_m = 100.0 }",
        "grid = { rows = 1, cols = 2, spacing_d = 5.0 }"))
    r.cli(["table", "--config", cut, "--out", "cut", "--scheduler", "inprocess",
           "--no-progress"], "bins above the turbine's cut-out (27 m/s)", g)
    if (tmp / "cut" / "table.csv").exists():
        st = pd.read_csv(tmp / "cut" / "table.csv").groupby("wind_speed_ms").status.first()
        r.rows[-1]["user_sees"] += f"; status at 27 m/s: {st.get(27.0)}"
    r.cli(["closed-loop", "--hours", "0.25", "--seeds", "2", "--plant", "model", "--out",
           "cl2", "--no-progress"], "closed loop with 2 seeds", g)
    text = (tmp / "cl2" / "summary.md").read_text() if (tmp / "cl2").exists() else ""
    r.rows[-1]["user_sees"] += ("; summary: no significance claimed from 2 seeds"
                                if "no significance claimed from 2 seeds" in text else
                                "; summary CLAIMS SIGNIFICANCE")
    r.cli(["closed-loop", "--hours", "0.1", "--out", "cl3"],
          "closed loop shorter than one update period", g)
    r.cli(["closed-loop", "--hours", "1000", "--seeds", "20", "--out", "cl4"],
          "closed loop of 1000 h x 20 seeds", g)
    r.cli(["closed-loop", "--hours", "40", "--plant", "model", "--out", "cl5",
           "--no-progress"], "closed loop estimated over 10 minutes (stopped after 8 s)", g,
          kill_after_s=8)
    r.cli(["closed-loop", "--hours", "0.25", "--plant", "floris", "--out", "cl6",
           "--no-progress"], "a short FLORIS closed loop (15 min)", g)
    text = (tmp / "cl6" / "summary.md").read_text() if (tmp / "cl6").exists() else ""
    r.rows[-1]["user_sees"] += ("; summary warns: E_r above 1" if "E_r above 1" in text
                                else "; no E_r above 1")


def message_cases(r: "Runner", tmp: Path, base: str) -> None:
    g = "messages"
    try:
        import yaml

        from casadi_wake.bridges.floris import floris_input_dict

        d = floris_input_dict("defaults")
        d["farm"]["layout_xx"] = d["farm"].pop("layout_x")
        (tmp / "farm.yaml").write_text(yaml.safe_dump(d))
        r.cli(["closed-loop", "--floris", "farm.yaml", "--hours", "0.25", "--out", "fy"],
              "a FLORIS YAML with a typo (`layout_xx`)", g)
    except ImportError:
        pass
    r.cli(["table", "--config", "x" * 6000 + ".toml", "--out", "long"],
          "a 6000-character config file name", g)
    (tmp / "sub").mkdir()
    pd.DataFrame({"turbine": ["A", "B"], "x_m": [0.0, 500.0], "y_m": [0.0, 0.0],
                  "rotor_diameter_m": [100.0, 100.0]}).to_csv(tmp / "sub" / "turbines.csv",
                                                              index=False)
    (tmp / "sub" / "rel.toml").write_text(edit(TINY, "farm", 'layout = "turbines.csv"').replace(
        "grid = { rows = 1, cols = 2, spacing_d = 5.0, diameter_m = 100.0 }\n", ""))
    r.cli(["table", "--config", "sub/rel.toml", "--out", "rel", "--scheduler", "inprocess",
           "--no-progress"], "a config naming `turbines.csv` beside it, run from elsewhere", g)
    df = pd.read_csv(shipped_path())
    apr = df[(df.time_utc >= "2014-03-25") & (df.time_utc < "2014-04-10")].copy()
    t = pd.to_datetime(apr.time_utc, utc=True).dt.tz_convert("Europe/Paris")
    apr["time_utc"] = t.map(lambda x: x.isoformat())
    apr.to_csv(tmp / "dst.csv", index=False)
    r.cli(["calibrate", "--scada", "dst.csv", "--out", "c_dst", "--no-figures"],
          "SCADA with daylight-saving offsets (+01:00 then +02:00)", g)
    mixed = apr.iloc[:50].copy()
    mixed.iloc[0, 0] = "2014-03-25 00:00:00"
    mixed.to_csv(tmp / "mixed.csv", index=False)
    r.cli(["calibrate", "--scada", "mixed.csv", "--out", "c_mixed"],
          "SCADA mixing stamps with and without offsets", g)
    r.cli(["calibrate", "--timezone", "Nowhere/City", "--out", "c_tz"],
          "`--timezone Nowhere/City`", g)
    r.cli(["table", "--config", base, "--out", "tls", "--scheduler", "tls://127.0.0.1:1"],
          "a `tls://` scheduler without certificates", g)
    import socket

    sock = socket.socket()
    try:
        sock.bind(("127.0.0.1", 8787))
        sock.listen()
    except OSError:
        pass
    r.cli(["table", "--config", base, "--out", "p8787", "--no-progress", "-q"],
          "local cluster while port 8787 is taken", g)
    sock.close()


def markdown(df: pd.DataFrame, wall: float) -> str:
    lines = ["# Reliability: every bad input tried, what the user sees, the exit code", "",
             "Generated by `python tools/reliability.py` (each case a fresh "
             "`python -m casadi_wake` process in a scratch folder; exit 2 = refused input, 130 = "
             f"interrupted, 0 = done). {len(df)} cases, {int(df.traceback.sum())} tracebacks, "
             f"{int((df.outside_before != df.outside_after).sum())} cases that changed a file "
             f"outside `--out` (the folder `outside/` every crafted folder points at), "
             f"wall time {wall:.0f} s.", ""]
    for group, g in df.groupby("group", sort=False):
        lines += [f"## {group}", "", "| input | exit | lines on stderr | what the user sees | "
                  "files in --out before | after | files outside --out before | after |",
                  "|---|---|---|---|---|---|---|---|"]
        for row in g.itertuples():
            seen = str(row.user_sees).replace("|", "\\|")
            same = row.outside_after == row.outside_before
            lines.append(f"| {row.input} | {row.exit_code} | {row.stderr_lines} | {seen} | "
                         f"{row.files_before} | {row.files_after} | {row.outside_before} | "
                         + ("unchanged" if same else f"**{row.outside_after}**") + " |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/reliability")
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
    write_metadata(out, config={"script": "tools/reliability.py"}, seeds={},
                   name="reliability_metadata.json")
    print(text)
    return df


if __name__ == "__main__":
    main()
