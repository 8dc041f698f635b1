"""The seven set-point strategies of the paper's Table 1, as named presets."""

from __future__ import annotations

from dataclasses import dataclass

from ..config.schema import PRESETS


@dataclass(frozen=True)
class Strategy:
    """A lookup-table strategy: direction uncertainty crossed with parameter scenarios.

    Parameters
    ----------
    name : str
        Its name in the table (the presets: ``a0_det``, ``a0_param``, ..., ``a10_param``).
    half_width_deg : float
        Uniform direction uncertainty ``±half_width_deg`` (deg).
    parameters : bool
        Plan over the parameter scenarios (EnKF or posterior; ``sigma_p != 0``), or their
        deterministic fit (``sigma_p = 0``).
    n_direction : int
        Equal-weight direction nodes over the half width.
    """

    name: str
    half_width_deg: float
    parameters: bool
    n_direction: int = 9

    @property
    def label(self) -> str:
        sp = "sigma_p != 0" if self.parameters else "sigma_p = 0"
        return f"alpha +-{self.half_width_deg:g} deg, {sp}"


STRATEGIES = {name: Strategy(name, hw, par, nd) for name, (hw, par, nd) in PRESETS.items()}
"""The paper's Table 1 rows by name: direction half width x parameter scenarios."""
DETERMINISTIC = "a0_det"
"""The strategy the others are compared with."""


def get_strategy(name: str) -> Strategy:
    """A preset strategy by name (a key of ``STRATEGIES``).

    Parameters
    ----------
    name : str
        ``a0_det``, ``a0_param``, ``a2.5_det``, ``a2.5_param``, ``a5_det``, ``a5_param`` or
        ``a10_param``.
    """
    if name not in STRATEGIES:
        raise ValueError(f"unknown strategy {name!r}; presets are {list(STRATEGIES)}")
    return STRATEGIES[name]
