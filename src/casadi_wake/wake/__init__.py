"""The wake core: the farm and its turbines, the yaw-independent pair geometry (numpy), the
scenario sets, the lifting-line model and the hub-height flow field; ``graph/`` holds the
yaw-dependent CasADi graph (the only CasADi in the package). Lengths in rotor diameters and
angles in radians inside; metres and degrees at every public boundary."""

from .._util.lazy import lazy_exports

_EXPORTS = {"WindFarm": ".farm", "Turbine": ".turbine", "LiftingLineModel": ".model", "ScenarioSet": ".scenarios",
            "hub_height_field": ".flowfield"}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
