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


def _calibrate(args) -> int:
    from .calibration import alignment_rmse, calibrate, write_calibration
    from .plotting import plot_pair_fits

    cal = calibrate(args.scada, args.layout, n_scenarios=args.scenarios, seed=args.seed,
                    northing=not args.no_northing)
    paths = write_calibration(cal, Path(args.out))
    rmse = alignment_rmse(cal)
    rmse.to_csv(Path(args.out) / "alignment_rmse.csv", index=False)
    if not args.no_figures:
        plot_pair_fits(cal, Path(args.out))
    n_fit = int((cal.conditions.fit_status == "fitted").sum())
    print(f"{len(cal.conditions)} bins ({n_fit} fitted, {len(cal.skipped)} skipped), "
          f"{int(cal.qc.n_removed.sum())} rows removed by QC; pooled RMSE within 15 deg of "
          f"alignment at 6-8 m/s: {rmse.rmse.iloc[-1]:.4f}" if len(rmse) else "")
    print(f"wrote {', '.join(str(p) for p in paths.values())} in {cal.timings['total_s']:.1f} s")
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
    cal = sub.add_parser("calibrate", help="SCADA -> QC -> northing -> bins -> EnKF scenarios",
                         description="Calibrate the wake model on SCADA: quality control, "
                         "northing calibration, binning and EnKF parameter scenarios per bin. "
                         "Writes bins.csv, scenarios.csv, conditions.csv, northing.csv, qc.csv, "
                         "skipped.csv, alignment_rmse.csv, figures and metadata.json.")
    cal.add_argument("--scada", default=None,
                     help="SCADA csv (La Haute Borne column names; default: the shipped 2014 file)")
    cal.add_argument("--layout", default=None,
                     help="turbine table csv with turbine, x_m, y_m, rotor_diameter_m, "
                     "rated_power_kw (default: shipped La Haute Borne)")
    cal.add_argument("--out", required=True, help="output folder")
    cal.add_argument("--scenarios", type=int, default=9, help="parameter scenarios per bin")
    cal.add_argument("--seed", type=int, default=0, help="EnKF seed")
    cal.add_argument("--no-northing", action="store_true", help="skip northing calibration")
    cal.add_argument("--no-figures", action="store_true", help="do not write figures")
    cal.set_defaults(func=_calibrate)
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
    except Exception as exc:  # noqa: BLE001 - the CLI reports, it never shows a traceback
        print(f"casadi-wake {args.command}: unexpected error ({type(exc).__name__}): {exc}",
              file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
