"""The seven set-point strategies of the paper's Table 1, as named presets."""

from __future__ import annotations

from dataclasses import dataclass

from ..config import PRESETS


@dataclass(frozen=True)
class Strategy:
    """Direction uncertainty ``+-half_width_deg`` (uniform, ``n_direction`` nodes) crossed with
    deterministic (``parameters=False``, sigma_p = 0) or EnKF parameter scenarios."""

    name: str
    half_width_deg: float
    parameters: bool
    n_direction: int = 9

    @property
    def label(self) -> str:
        sp = "sigma_p != 0" if self.parameters else "sigma_p = 0"
        return f"alpha +-{self.half_width_deg:g} deg, {sp}"


STRATEGIES = {name: Strategy(name, hw, par, nd) for name, (hw, par, nd) in PRESETS.items()}
DETERMINISTIC = "a0_det"


def get_strategy(name: str) -> Strategy:
    if name not in STRATEGIES:
        raise ValueError(f"unknown strategy {name!r}; presets are {list(STRATEGIES)}")
    return STRATEGIES[name]
