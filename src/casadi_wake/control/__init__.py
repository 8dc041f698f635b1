"""Set-point solvers: IPOPT on the expected-power graph under yaw bounds and yaw-rate limits
(``solve_setpoints``, a problem built once and re-solved), the paper's unconstrained
gradient ascent, and the set-points of a yawed campaign's blocks. The closed loop's
controllers are in ``casadi_wake.closedloop``."""

from .campaign import block_setpoints
from .gradient_ascent import gradient_ascent
from .result import SetpointResult
from .setpoints import SetpointOptimizer, build_problem, solve_setpoints

__all__ = ["SetpointResult", "SetpointOptimizer", "build_problem", "solve_setpoints",
           "gradient_ascent", "block_setpoints"]
