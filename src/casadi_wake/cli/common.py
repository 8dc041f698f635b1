"""What every command of the command line shares."""

from __future__ import annotations


def say(args, text: str) -> None:
    """A command's result text on stdout (silent with ``-q``)."""
    if getattr(args, "verbosity", 0) >= 0:
        print(text)
