"""The command line, ``casadi-wake <command>`` (``main``)."""

from .main import build_parser, main

__all__ = ["main", "build_parser"]
