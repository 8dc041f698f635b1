"""casadi_wake: robust, constrained wind-farm yaw set-points.

A lifting-line yawed-wake model built as a symbolic CasADi graph (exact gradients, IPOPT),
expected power over wind-condition and wake-parameter uncertainty, and the set-point studies of
Howland (2021).
"""

from .estimation import estimate_parameters
from .control import SetpointOptimizer, SetpointResult, gradient_ascent, solve_setpoints
from .farm import WindFarm
from .model import LiftingLineModel
from .scenarios import ScenarioSet

__version__ = "0.1.0"
__all__ = ["WindFarm", "LiftingLineModel", "ScenarioSet", "solve_setpoints", "gradient_ascent",
           "SetpointOptimizer", "SetpointResult", "estimate_parameters", "__version__"]
