"""What a controller could reach: two bounds beside the clairvoyant ``oracle``.

``oracle_aligned``
    Nacelle at the coming window's per-turbine mean direction, no offsets: the part of the
    oracle's gain that is knowledge of the future mean, which no steering can earn.
``causal_plant``
    The oracle's search in the plant itself (a perfect model) over what the package's
    stochastic controllers know when they plan: the last window's per-turbine mean
    directions, its 1-s farm-direction deviations widened by the persistence error of the
    window-mean direction, and its speeds (the same quantile nodes), nacelle at the last
    window's mean. What a controller without model error reaches with causal information.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .._util.angles import circular_mean_deg
from .base import BaseController
from .peers import oracle_offsets
from .planning import StochasticConditions


@dataclass
class OracleAligned(BaseController):
    """Nacelle at the coming window's per-turbine mean direction, zero offsets."""

    name: ClassVar[str] = "oracle_aligned"
    needs_future: ClassVar[bool] = True

    def plan(self, st, nacelle_deg, period_s, step, future):
        if future is None:
            raise ValueError("oracle_aligned needs the coming window (future=)")
        heading = circular_mean_deg(future["direction_deg_tn"], 0)
        return np.zeros(self.farm.n_turbines), heading, dict(status="oracle_aligned",
                                                              kw=np.nan)


@dataclass
class CausalPlant(StochasticConditions):
    """The oracle's search in the plant over the package's planning nodes of the last window.

    Parameters
    ----------
    plant : Plant
        The plant it searches in (the perfect model).
    """

    name: ClassVar[str] = "causal_plant"
    plant: object = None

    def __post_init__(self):
        super().__post_init__()
        if self.plant is None:
            raise ValueError("causal_plant needs the plant it searches in (plant=)")

    def plan(self, st, nacelle_deg, period_s, step, future):
        cond = self.conditions(st)          # the package's own planning nodes
        d_c, u_c = cond.direction_offset_deg, cond.wind_speed_ms
        n = self.farm.n_turbines
        wd_cn = st.direction_deg[None, :] + d_c[:, None]
        ws_cn = np.repeat(u_c[:, None], n, 1)
        gamma = oracle_offsets(self.plant, self.farm, self.reference, np.arange(d_c.size),
                               wd_cn, ws_cn, self.bounds_deg, stride_s=1)
        return gamma, st.direction_deg, dict(status="causal_plant", kw=np.nan)
