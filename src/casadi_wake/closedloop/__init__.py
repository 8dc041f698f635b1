"""Closed-loop wake steering: inflow, plants, controllers, the loop and its metrics.

A plant (``Plant``) and a controller (``LoopController``) are interfaces; the loop
(``simulate``) runs any pair that satisfies them. The package's controllers and the peers
are named in ``REGISTRY`` (``Controller`` builds one by name).
"""

from .base import RATE_DEG_S, BaseController
from .controllers import (CONTROLLERS, PACKAGE_CONTROLLERS, PEERS, REGISTRY, Controller,
                          ModelController)
from .inflow import InflowSpec, generate_inflow, steady_inflow
from .peers import FlorisTable, floris_table, hysteresis_zones, oracle_offsets
from .plant import FlorisPlant, ModelPlant
from .protocols import LoopController, Plant
from .simulate import LoopResult, setpoint_robustness, simulate, yaw_drive
from .window import WindowStats, window_stats

__all__ = ["CONTROLLERS", "PACKAGE_CONTROLLERS", "PEERS", "REGISTRY", "Controller",
           "BaseController", "ModelController", "LoopController", "Plant", "RATE_DEG_S",
           "WindowStats", "window_stats", "InflowSpec", "generate_inflow", "steady_inflow",
           "FlorisPlant", "ModelPlant", "FlorisTable", "floris_table", "hysteresis_zones",
           "oracle_offsets", "LoopResult", "setpoint_robustness", "simulate", "yaw_drive"]
