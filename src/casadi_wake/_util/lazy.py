"""Exports resolved on first use (PEP 562): a package's ``__init__`` names what it offers
without importing every module behind it at start-up."""

from __future__ import annotations

import importlib


def lazy_exports(package: str, exports: dict):
    """``(__getattr__, __dir__)`` for a package whose names ``exports`` (``{name: module}``,
    a module relative to ``package``) are imported when first asked for."""

    def __getattr__(name):
        if name in exports:
            value = getattr(importlib.import_module(exports[name], package), name)
            globals_ = importlib.import_module(package).__dict__
            globals_[name] = value
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return sorted(set(exports) | set(importlib.import_module(package).__dict__))

    return __getattr__, __dir__
