"""Helpers shared by the tests."""

import json

import numpy as np


def toml_text(cfg: dict) -> str:
    """A small TOML writer for the test configs (top-level keys first)."""
    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {val(x)}" for k, x in v.items()) + " }"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(val(x) for x in v) + "]"
        if isinstance(v, float) and np.isnan(v):
            return "nan"
        return repr(v)

    lines = [f"{k} = {val(v)}" for k, v in cfg.items() if not isinstance(v, dict)]
    for k, v in cfg.items():
        if isinstance(v, dict):
            lines += [f"[{k}]"] + [f"{a} = {val(b)}" for a, b in v.items()]
    return "\n".join(lines) + "\n"


def start_table_run(cfg_path, out, n_bins: int, scheduler: str = "inprocess",
                    quiet: bool = False, new_session: bool = True):
    """A ``casadi-wake table`` process left running until ``n_bins`` bins are stored in its
    staging folder (at most 120 s); returns the process (still running: the caller checks)."""
    import subprocess
    import sys
    import time

    from casadi_wake.runs.outputs import stage_path

    cmd = [sys.executable, "-m", "casadi_wake", *(["-q"] if quiet else []), "table",
           "--config", str(cfg_path), "--out", str(out), "--scheduler", scheduler,
           "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=new_session)
    bins = stage_path(out) / "bins"
    t0 = time.time()
    while len(list(bins.glob("*.json"))) < n_bins and time.time() - t0 < 120:
        time.sleep(0.1)
    return proc


def load_example(name: str):
    """The module of ``studies/<name>.py`` or ``examples/<name>.py`` (its ``main`` runs it as
    the command line would)."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    path = next(p for p in (root / "studies" / f"{name}.py", root / "examples" / f"{name}.py")
                if p.exists())
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
