"""Progress bars and status messages for long commands (tqdm and ``logging``).

Bars are drawn on a terminal only (tqdm's ``disable=None``: off when stderr is not a TTY, so
logs and CI output stay clean) and never with ``-q``; status messages go to the
``casadi_wake`` logger (the CLI shows INFO by default, DEBUG with ``-v``, warnings only with
``-q``).
"""

from __future__ import annotations

import logging

log = logging.getLogger("casadi_wake")
_STATE = {"bars": True}


def configure(verbosity: int = 0) -> None:
    """Logging for the CLI: ``verbosity`` -1 (``-q``: warnings, no bars), 0 (info), 1 (``-v``:
    debug, with the time since start). Messages go to stderr as ``casadi-wake: message``."""
    level = {-1: logging.WARNING, 0: logging.INFO}.get(verbosity, logging.DEBUG)
    root = logging.getLogger("casadi_wake")
    for h in list(root.handlers):
        if getattr(h, "_casadi_wake", False):
            root.removeHandler(h)
    handler = logging.StreamHandler()
    fmt = ("casadi-wake [%(relativeCreated)7.0f ms]: %(message)s" if verbosity > 0 else
           "casadi-wake: %(message)s")
    handler.setFormatter(logging.Formatter(fmt))
    handler._casadi_wake = True
    root.addHandler(handler)
    root.setLevel(level)
    root.propagate = False
    _STATE["bars"] = verbosity >= 0


class _Null:
    def update(self, n=1):
        pass

    def close(self):
        pass

    def set_postfix_str(self, s):
        pass

    n = 0
    total = 0


def bar(total: int, desc: str, unit: str = "it", initial: int = 0, enabled: bool = True,
        position: int | None = None):
    """A tqdm bar (or a no-op with the same methods)."""
    if not (enabled and _STATE["bars"]):
        return _Null()
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit=unit, leave=False, disable=None,
                position=position, dynamic_ncols=True)


def counter(total: int, desc: str, unit: str = "it", enabled: bool = True):
    """``(callback(k, total), close())``: a bar driven by a ``progress(k, total)`` callback."""
    b = bar(total, desc, unit, enabled=enabled)

    def update(k, n=None):
        if n is not None and getattr(b, "total", None) != n:
            b.total = n
        b.update(max(0, k - b.n))

    return update, b.close
