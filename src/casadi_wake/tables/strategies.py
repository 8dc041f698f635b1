"""The seven set-point strategies of the paper's Table 1, as named presets."""

from __future__ import annotations

from dataclasses import dataclass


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


STRATEGIES = {s.name: s for s in (
    Strategy("a0_det", 0.0, False, 1),
    Strategy("a0_param", 0.0, True, 1),
    Strategy("a2.5_det", 2.5, False),
    Strategy("a2.5_param", 2.5, True),
    Strategy("a5_det", 5.0, False),
    Strategy("a5_param", 5.0, True),
    Strategy("a10_param", 10.0, True),
)}
DETERMINISTIC = "a0_det"


def get_strategy(name: str) -> Strategy:
    if name not in STRATEGIES:
        raise ValueError(f"unknown strategy {name!r}; presets are {list(STRATEGIES)}")
    return STRATEGIES[name]
