"""The ``closed-loop`` command: its flags and its handler (split from ``casadi_wake.cli.main``
to keep each file readable)."""

from __future__ import annotations

import logging
from pathlib import Path

from .common import say

log = logging.getLogger("casadi_wake.cli")




#: ``[closed_loop]`` keys set by the command's flags (the flag names an error)
FLAGS = {"hours": "--hours", "seeds": "--seeds", "first_seed": "--seed", "plant": "--plant",
         "floris": "--floris", "turbulence_intensity": "--turbulence-intensity",
         "periods_min": "--periods", "controllers": "--controllers"}


def run_closed_loop(args) -> int:
    from ..closedloop.study import run_study
    from ..config.schema import load_config

    cfg = load_config(args.config) if args.config else load_config({})
    given = {key: getattr(args, "seed" if key == "first_seed" else
                          {"periods_min": "periods"}.get(key, key))
             for key in FLAGS}
    given = {k: v for k, v in given.items() if v is not None}
    # the flags override the file: validated with it, once; an error names the flag
    cfg = cfg.replace(closed_loop=given, labels={f"closed_loop.{k}": FLAGS[k] for k in given})
    cl = cfg.closed_loop
    res = run_study(Path(args.out), cl, progress=not args.no_progress,
                    overwrite=args.overwrite, restart=args.restart, resume=args.resume,
                    inputs={"--config": args.config, "--floris": cl.floris},
                    workers=args.workers, peer_cache=args.peer_cache)
    say(args, res["summary"])
    log.info("wrote %s (summary.md, runs.csv)", args.out)
    return 0


def _default(key: str) -> str:
    """The configuration's default of a ``[closed_loop]`` key, as the help shows it."""
    from ..config.schema import ClosedLoopConfig

    v = ClosedLoopConfig.model_fields[key].default
    return " ".join(f"{x:g}" if isinstance(x, float) else str(x) for x in v) \
        if isinstance(v, (list, tuple)) else (f"{v:g}" if isinstance(v, float) else str(v))


def add_closed_loop(sub, help_class, positive_int, resume_flags) -> None:
    """Add the ``closed-loop`` sub-command to the parser's sub-parsers ``sub``."""
    cl = sub.add_parser("closed-loop", help="closed-loop wake steering (the paper's Tables 2-3)",
                        formatter_class=help_class,
                        description="Simulate the package's four controllers (aligned, "
                        "deterministic, stochastic conditions, stochastic conditions and "
                        "parameters) beside a FLORIS user's lookup table (floris_table) and a "
                        "clairvoyant oracle, for update periods 12.5, 18.75 and 25 min on the "
                        "paper's LES layout against independent plants driven by a turbulent 1-s "
                        "inflow, at one or several turbulence intensities. Writes summary.md, "
                        "paired.csv, runs.csv, updates.csv, energy_ratio.csv, robustness.csv, "
                        "figures and metadata.json. Flags override the config's [closed_loop] "
                        "section.")
    cl.add_argument("--config", default=None, help="TOML or YAML file ([closed_loop] section)")
    cl.add_argument("--out", default="results/closed_loop", help="output folder")
    cl.add_argument("--hours", type=float, default=None,
                    help=f"simulated hours per seed (default: the config's, else "
                    f"{_default('hours')})")
    cl.add_argument("--seeds", type=int, default=None,
                    help=f"number of inflow seeds (default: the config's, else "
                    f"{_default('seeds')})")
    cl.add_argument("--seed", type=int, default=None,
                    help=f"first seed (default: the config's, else "
                    f"{_default('first_seed')})")
    cl.add_argument("--plant", default=None, nargs="+", metavar="PLANT",
                    help="one or more plants (floris, floris-cc, model): FLORIS 4.x with its input's wake model (FLORIS's "
                    "defaults: GCH), FLORIS with the cumulative-curl velocity model (the plant "
                    "no controller uses), or the own model (perfect-model case); default: the "
                    "config's, else floris")
    cl.add_argument("--floris", default=None,
                    help="the FLORIS plants' input YAML (default: FLORIS's defaults, GCH wake "
                    "model and NREL 5 MW); floris-cc replaces its velocity model by cc")
    cl.add_argument("--turbulence-intensity", type=float, nargs="+", default=None,
                    metavar="TI", help="the inflow's and the plant's turbulence intensity "
                    "(fraction, e.g. 0.06 0.10 0.15 for a sweep; overrides a FLORIS YAML's); "
                    f"default: the config's, else {_default('turbulence_intensity')}")
    cl.add_argument("--periods", type=float, nargs="+", default=None, metavar="MIN",
                    help=f"update periods in minutes (default: the config's, else "
                    f"{_default('periods_min')})")
    cl.add_argument("--controllers", nargs="+", default=None, metavar="NAME",
                    help="controllers to run: aligned deterministic stochastic_conditions "
                    "stochastic_parameters floris_table oracle (default: the config's, else "
                    "all)")
    cl.add_argument("--workers", type=positive_int, default=1,
                    help="run the seeds in parallel on a Dask local cluster of this many "
                    "processes (2 uses both cores of a 2-core machine; the numbers are the "
                    "in-process ones)")
    cl.add_argument("--peer-cache", default=None, metavar="DIR",
                    help="store the runs of aligned, floris_table and oracle (which never use "
                    "the package's controllers) in DIR and reuse them in later studies of the "
                    "same set-up, keyed by everything that determines them (plant, TI, seed, "
                    "hours, period, FLORIS input, versions, source); about 2.4 MB per 3-h run")
    cl.add_argument("--no-progress", action="store_true", help="no progress bars")
    resume_flags(cl, resumable=True)
    cl.set_defaults(func=run_closed_loop)
