"""Clean interrupts: Ctrl-C (SIGINT) or SIGTERM stop a run within a few seconds.

CasADi checks for Python signals inside long calls and turns a ``KeyboardInterrupt`` into an
IPOPT ``NonIpopt_Exception_Thrown`` status that looks like an ordinary failed solve. So the
handler installed by ``interruptible`` also sets a flag that survives the swallowed
exception; ``check`` raises it again at the next safe point, and ``was_interrupted``
tells a caller that a result it just received must not be stored. Inside ``deferred``
(one short solve) the first signal only sets the flag, so the solve ends normally and its
result is then discarded.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

_STATE = {"interrupted": False, "signal": None, "defer": False}
#: IPOPT statuses an interrupt can produce (never stored as a result).
INTERRUPT_STATUSES = frozenset({"NonIpopt_Exception_Thrown", "User_Requested_Stop"})


class Interrupted(KeyboardInterrupt):
    """The run was interrupted by a signal (``str()`` names it)."""


def _handler(signum, frame):
    again = _STATE["interrupted"]
    _STATE["interrupted"] = True
    _STATE["signal"] = signal.Signals(signum).name
    if not _STATE["defer"] or again:     # a second signal never waits
        raise Interrupted(_STATE["signal"])


def was_interrupted() -> bool:
    return _STATE["interrupted"]


def signal_name() -> str:
    return _STATE["signal"] or "SIGINT"


def check():
    """Raise ``Interrupted`` if a signal arrived (even one a library swallowed)."""
    if _STATE["interrupted"]:
        raise Interrupted(signal_name())


@contextmanager
def interruptible():
    """Within the block, SIGINT and SIGTERM raise ``Interrupted`` in the main thread and
    set the flag ``check`` reads. Outside the main thread this is a no-op."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    _STATE.update(interrupted=False, signal=None)
    for s in old:
        signal.signal(s, _handler)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextmanager
def deferred():
    """Within the block (one short solve), a first signal only sets the flag, so CasADi/IPOPT
    finish the solve undisturbed instead of turning the interrupt into a failed status; the
    caller then calls ``check`` and the result is discarded. A second signal raises."""
    prev = _STATE["defer"]
    _STATE["defer"] = True
    try:
        yield
    finally:
        _STATE["defer"] = prev


@contextmanager
def signals_ignored():
    """Ignore SIGINT while child processes start, so they inherit 'ignore' and a terminal
    Ctrl-C (sent to the whole process group) reaches only this process, which then shuts the
    children down itself instead of every worker printing its own traceback."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
