"""Command-line interface: ``casadi-wake <command>``.

Every command validates its input and reports errors as one line on stderr with exit code 2;
no traceback reaches the user.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__


def _demo(args) -> int:
    from .demo import run_demo

    summary = run_demo(Path(args.out))
    print(summary)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="casadi-wake", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"casadi-wake {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="evaluate and plot an example farm (the main job)",
                          description="Evaluate the lifting-line model on the paper's LES "
                          "layout with and without wake steering; print per-turbine powers and "
                          "write flow-field figures and a summary under --out.")
    demo.add_argument("--out", default="results/demo", help="output folder (default %(default)s)")
    demo.set_defaults(func=_demo)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, OSError, KeyError) as exc:
        print(f"casadi-wake {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"casadi-wake {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
