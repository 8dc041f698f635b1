"""Energy: wind roses (numpy only) and the AEP of set-point strategies."""

from .aep import (HOURS_PER_YEAR, aep_table, bin_mean_power, bin_nodes, free_stream_power,
                  setpoints_from_table)
from .windrose import WindRose

__all__ = ["WindRose", "aep_table", "bin_mean_power", "bin_nodes", "free_stream_power",
           "setpoints_from_table", "HOURS_PER_YEAR"]
