"""Open-loop lookup tables: configuration, tasks, distributed execution, interpolation."""

from .config import load_config
from .lookup import LookupTable
from .run import synthesize_table
from .strategies import DETERMINISTIC, STRATEGIES, Strategy, get_strategy

__all__ = ["load_config", "LookupTable", "STRATEGIES", "DETERMINISTIC", "Strategy",
           "get_strategy", "synthesize_table"]

