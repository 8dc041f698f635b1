"""Set-point solvers and controllers (above the graph and the numpy layers)."""

from .campaign import block_setpoints
from .gradient_ascent import gradient_ascent
from .result import SetpointResult
from .setpoints import SetpointOptimizer, build_problem, solve_setpoints

__all__ = ["SetpointResult", "SetpointOptimizer", "build_problem", "solve_setpoints",
           "gradient_ascent", "block_setpoints"]
