"""Closed-loop wake steering: inflow, plants, controllers, the loop and its metrics."""

from .controllers import CONTROLLERS, PACKAGE_CONTROLLERS, PEERS, Controller
from .inflow import InflowSpec, generate_inflow, steady_inflow
from .peers import FlorisTable, floris_table, hysteresis_zones, oracle_offsets
from .plant import FlorisPlant, ModelPlant
from .simulate import LoopResult, setpoint_robustness, simulate, yaw_drive

__all__ = ["CONTROLLERS", "PACKAGE_CONTROLLERS", "PEERS", "Controller", "InflowSpec",
           "generate_inflow", "steady_inflow", "FlorisPlant", "ModelPlant", "FlorisTable",
           "floris_table", "hysteresis_zones", "oracle_offsets", "LoopResult",
           "setpoint_robustness", "simulate", "yaw_drive"]
