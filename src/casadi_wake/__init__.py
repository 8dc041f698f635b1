"""casadi_wake: robust, constrained wind-farm yaw set-points.

A lifting-line yawed-wake model built as a symbolic CasADi graph (exact gradients, IPOPT),
expected power over wind-condition and wake-parameter uncertainty, and the set-point studies of
Howland (2021).
"""

from ._util.version import __version__
from .wake.farm import WindFarm
from .wake.model import LiftingLineModel
from .wake.scenarios import ScenarioSet

from ._util.lazy import lazy_exports

# what a first script needs, imported when first used (the command line starts without them)
_EXPORTS = {"estimate_parameters": ".estimation.enkf", "SetpointOptimizer": ".control.setpoints",
            "SetpointResult": ".control.result", "gradient_ascent": ".control.gradient_ascent",
            "solve_setpoints": ".control.setpoints", "Turbine": ".wake.turbine", "WindRose": ".energy.windrose",
            "calibrate": ".estimation.calibration", "load_config": ".config.schema",
            "synthesize_table": ".tables.run", "simulate": ".closedloop.simulate",
            "Controller": ".closedloop.controllers", "InflowSpec": ".closedloop.inflow",
            "generate_inflow": ".closedloop.inflow", "FlorisPlant": ".closedloop.plant",
            "run_study": ".closedloop.study", "validate": ".skill.study"}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = ["WindFarm", "Turbine", "LiftingLineModel", "ScenarioSet", "solve_setpoints",
           "gradient_ascent", "SetpointOptimizer", "SetpointResult", "estimate_parameters",
           "WindRose", "calibrate", "load_config", "synthesize_table", "simulate",
           "Controller", "InflowSpec", "generate_inflow", "FlorisPlant", "run_study",
           "validate", "__version__"]
