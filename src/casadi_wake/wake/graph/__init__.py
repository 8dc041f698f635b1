"""The CasADi part of casadi_wake: the yaw-dependent wake graph, its scenario expectation and
the NLPs built on it. No other subpackage imports casadi."""

from .wake import WakeGraph, build_farm_function

__all__ = ["WakeGraph", "build_farm_function"]
