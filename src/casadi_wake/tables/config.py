"""Lookup-table view of the package's one typed configuration (:mod:`casadi_wake.config`)."""

from __future__ import annotations

from ..config import ConfigError, RunConfig, load_config
from .strategies import Strategy

__all__ = ["ConfigError", "RunConfig", "load_config", "strategy_list"]


def strategy_list(cfg: RunConfig) -> list[Strategy]:
    """The configured strategies as :class:`Strategy` objects, in the configured order."""
    return [Strategy(name, hw, par, nd) for name, hw, par, nd in cfg.table.strategy_specs()]
