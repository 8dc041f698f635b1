"""Closed-loop wake steering: inflow, plants, controllers, the loop and its metrics."""

from .controllers import CONTROLLERS, Controller
from .inflow import InflowSpec, generate_inflow, steady_inflow
from .plant import FlorisPlant, ModelPlant
from .simulate import LoopResult, setpoint_robustness, simulate, yaw_drive

__all__ = ["CONTROLLERS", "Controller", "InflowSpec", "generate_inflow", "steady_inflow",
           "FlorisPlant", "ModelPlant", "LoopResult", "setpoint_robustness", "simulate",
           "yaw_drive"]
