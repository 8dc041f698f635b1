"""Closed-loop wake-steering controllers (paper section 4), updated every ``T`` minutes, by
name (``REGISTRY``).

Every controller sees only the statistics of the last window (per-turbine mean directions,
speeds, applied misalignments, 1-min mean powers,
``WindowStats``) and returns the nacelle targets
``phi_i = alpha_T,i - gamma_i`` (compass deg). The reference turbine R stays aligned under
every controller. Each is an object with ``update`` and ``setpoints``
(``LoopController``); the loop runs any such object.

The package's controllers (``planning``):

- ``aligned``: ``gamma = 0`` (nacelle to the window-mean direction of each turbine);
- ``deterministic``: mean conditions, the filter's median parameters;
- ``stochastic_conditions``: the next window's direction and speed distributions with the
  median parameters;
- ``stochastic_parameters``: those distributions crossed with the filter's parameter
  scenarios (the paper's full framework; the headline controller).

Peers (``peers``): ``floris_table`` (a FLORIS user's table with
hysteresis) and ``oracle`` (clairvoyant, in the plant itself).
"""

from __future__ import annotations

from .base import RATE_DEG_S, BaseController
from .peers import Aligned, FlorisTableController, Oracle
from .planning import (PARAMETER_MODES, Deterministic, ModelController, StochasticConditions,
                       StochasticParameters)
from .window import WindowStats, window_stats

#: Every controller by the name a study, a config or the command line gives it.
REGISTRY: dict[str, type[BaseController]] = {
    cls.name: cls for cls in (Aligned, Deterministic, StochasticConditions,
                              StochasticParameters, FlorisTableController, Oracle)}

PACKAGE_CONTROLLERS = ("aligned", "deterministic", "stochastic_conditions",
                       "stochastic_parameters")
"""The package's controllers: zero misalignment, mean conditions, the next window's
condition scenarios, and those crossed with the filter's parameter scenarios."""
PEERS = ("floris_table", "oracle")
"""The peers run in the same loop: a FLORIS user's table and the clairvoyant oracle."""
CONTROLLERS = PACKAGE_CONTROLLERS + PEERS
"""Every controller name the registry holds."""

__all__ = ["REGISTRY", "CONTROLLERS", "PACKAGE_CONTROLLERS", "PEERS", "PARAMETER_MODES",
           "RATE_DEG_S", "BaseController", "ModelController", "Controller", "WindowStats",
           "window_stats"]


def Controller(kind: str, farm, model, reference: int, **options) -> BaseController:
    """The controller named ``kind`` (``REGISTRY``) for ``farm`` with the controller's
    ``model`` and the reference turbine's index ``reference``; ``options`` are that
    controller's own settings (e.g. ``rate_deg_s``, ``seed``, ``parameters``, ``kw``,
    ``tracking`` for the package's; ``table`` for ``floris_table``; ``plant`` for
    ``oracle``). An unknown name, or a setting the controller does not take, is refused."""
    cls = REGISTRY.get(kind)
    if cls is None:
        raise ValueError(f"unknown controller {kind!r}; choose from {', '.join(REGISTRY)}")
    import dataclasses

    allowed = {f.name for f in dataclasses.fields(cls) if not f.name.startswith("_")}
    extra = sorted(set(options) - allowed)
    if extra:
        raise ValueError(f"controller {kind} takes no {', '.join(extra)} (it takes "
                         f"{', '.join(sorted(allowed - {'farm', 'model', 'reference'}))})")
    return cls(farm, model, reference, **options)
