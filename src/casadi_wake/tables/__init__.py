"""Open-loop lookup tables: configuration, tasks, distributed execution, interpolation."""

from .config import load_config
from .lookup import LookupTable
from .strategies import DETERMINISTIC, STRATEGIES, Strategy, get_strategy

__all__ = ["load_config", "LookupTable", "STRATEGIES", "DETERMINISTIC", "Strategy",
           "get_strategy", "synthesize_table"]


def synthesize_table(cfg, out, calibration=None, scheduler="local", resume=False,
                     progress=True, n_workers=None):
    """Build, run and write a lookup table; see :mod:`casadi_wake.tables.run`."""
    from .run import synthesize_table as _run

    return _run(cfg, out, calibration, scheduler, resume, progress, n_workers)
