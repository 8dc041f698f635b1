"""Lookup-table view of the package's one typed configuration (``casadi_wake.config.schema``)."""

from __future__ import annotations

from ..config.schema import ConfigError, RunConfig, load_config
from .strategies import Strategy

__all__ = ["ConfigError", "RunConfig", "load_config", "strategy_list"]


def strategy_list(cfg: RunConfig) -> list[Strategy]:
    """The configured strategies as ``Strategy`` objects, in the configured order."""
    return [Strategy(name, hw, par, nd) for name, hw, par, nd in cfg.table.strategy_specs()]
