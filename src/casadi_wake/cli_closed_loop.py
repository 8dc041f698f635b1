"""The ``closed-loop`` command: its flags and its handler (split from :mod:`casadi_wake.cli`
to keep each file readable)."""

from __future__ import annotations

import logging
import re
from pathlib import Path

log = logging.getLogger("casadi_wake.cli")


def _say(args, text: str) -> None:
    from .cli import _say as say

    say(args, text)


def run_closed_loop(args) -> int:
    from .closedloop.study import run_study
    from .config import load_config

    cfg = load_config(args.config) if args.config else load_config({})
    flags = {k: v for k, v in dict(hours=args.hours, seeds=args.seeds, first_seed=args.seed,
                                   plant=args.plant, floris=args.floris,
                                   turbulence_intensity=args.turbulence_intensity,
                                   periods_min=args.periods,
                                   controllers=args.controllers).items()
             if v is not None}
    try:
        cfg = cfg.replace(closed_loop=flags)  # flags override the file; validated again
    except ValueError as exc:                # name the flag the user typed
        msg = str(exc)
        for key, flag in (("first_seed", "--seed"), ("seeds", "--seeds"), ("hours", "--hours"),
                          ("plant", "--plant"), ("floris", "--floris"),
                          ("turbulence_intensity", "--turbulence-intensity"),
                          ("periods_min", "--periods"), ("controllers", "--controllers")):
            if key in flags:
                msg = re.sub(rf"closed_loop\.{key}(\.\d+)? =", f"{flag} =", msg)
        raise ValueError(msg.replace("config: ", "", 1)) from None
    cl = cfg.closed_loop
    res = run_study(Path(args.out), hours=cl.hours, seeds=cl.seed_list,
                    periods_min=cl.periods_min, controllers=cl.controllers, plant=cl.plant,
                    turbulence_intensity=cl.turbulence_intensity,
                    progress=not args.no_progress, floris_config=cl.floris,
                    overwrite=args.overwrite, restart=args.restart, resume=args.resume,
                    inputs={"--config": args.config, "--floris": cl.floris},
                    workers=args.workers, peer_cache=args.peer_cache)
    _say(args, res["summary"])
    log.info("wrote %s (summary.md, runs.csv)", args.out)
    return 0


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
                    help="simulated hours per seed (default: the config's, else 9)")
    cl.add_argument("--seeds", type=int, default=None,
                    help="number of inflow seeds (default: the config's, else 1)")
    cl.add_argument("--seed", type=int, default=None,
                    help="first seed (default: the config's, else 0)")
    cl.add_argument("--plant", default=None, nargs="+",
                    choices=("floris", "floris-cc", "model"),
                    help="one or more plants: FLORIS 4.x with its input's wake model (FLORIS's "
                    "defaults: GCH), FLORIS with the cumulative-curl velocity model (the plant "
                    "no controller uses), or the own model (perfect-model case); default: the "
                    "config's, else floris")
    cl.add_argument("--floris", default=None,
                    help="the FLORIS plants' input YAML (default: FLORIS's defaults, GCH wake "
                    "model and NREL 5 MW); floris-cc replaces its velocity model by cc")
    cl.add_argument("--turbulence-intensity", type=float, nargs="+", default=None,
                    metavar="TI", help="the inflow's and the plant's turbulence intensity "
                    "(fraction, e.g. 0.06 0.10 0.15 for a sweep; overrides a FLORIS YAML's); "
                    "default: the config's, else 0.15")
    cl.add_argument("--periods", type=float, nargs="+", default=None, metavar="MIN",
                    help="update periods in minutes (default: the config's, else 12.5 18.75 25)")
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
