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

    summary = run_demo(Path(args.out), quick=args.quick, scheduler=args.scheduler)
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


def _table(args) -> int:
    from .tables import load_config, synthesize_table
    from .tables.run import table_summary

    cfg = load_config(args.config)           # strict: fails before any work
    table = synthesize_table(cfg, Path(args.out), scheduler=args.scheduler, resume=args.resume,
                             progress=not args.no_progress)
    print(table_summary(table).to_string())
    print(f"wrote {Path(args.out) / 'table.csv'} and table.parquet ({len(table)} rows)")
    return 0


def _case_study(args) -> int:
    import pandas as pd

    from .data.scada import shipped_path
    from .tables import load_config
    from .tables.case_study import run_case, table1_markdown

    cfg = load_config(args.config)
    cs = cfg["case_study"]
    src = cfg["data"]["scada"] or shipped_path()
    scada = pd.read_csv(src)
    t = pd.to_datetime(scada.iloc[:, 0], utc=True)

    def period(p):
        a, b = (pd.Timestamp(x, tz="UTC") for x in p)
        return scada[(t >= a) & (t < b)]

    res = run_case(cs["name"], cfg, period(cs["train"]), period(cs["test"]), Path(args.out),
                   scheduler=args.scheduler, sector_deg=cs["sector_deg"],
                   max_test_samples=cs["max_test_samples"])
    text = table1_markdown([res])
    (Path(args.out) / cs["name"] / "table1.md").write_text(text + "\n")
    print(text)
    return 0


def _closed_loop(args) -> int:
    from .closedloop.study import run_study

    seeds = tuple(range(args.seed, args.seed + args.seeds))
    res = run_study(Path(args.out), hours=args.hours, seeds=seeds, plant=args.plant,
                    progress=not args.no_progress)
    print(res["summary"])
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="casadi-wake", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"casadi-wake {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="the main job on the embedded La Haute Borne data",
                          description="QC -> northing -> bins -> EnKF scenarios (Jan-Aug 2014) "
                          "-> robust lookup tables for the paper's 7 strategies -> open-loop "
                          "case study (Sep-Dec) -> summary.md with figures under --out.")
    demo.add_argument("--out", default="results/demo", help="output folder (default %(default)s)")
    demo.add_argument("--quick", action="store_true",
                      help="3 strategies, directions near alignments, 300 test samples")
    demo.add_argument("--scheduler", default="local", help="local, inprocess or an address")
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
    tab = sub.add_parser("table", help="synthesise robust yaw lookup tables",
                         description="Synthesise lookup tables (one robust IPOPT solve per "
                         "bin and strategy) from a TOML/YAML config; unknown keys are errors. "
                         "Finished bins are stored as they complete; --resume continues an "
                         "interrupted run.")
    tab.add_argument("--config", required=True, help="TOML or YAML file")
    tab.add_argument("--out", required=True, help="output folder")
    tab.add_argument("--scheduler", default="local",
                     help="local (Dask local cluster), inprocess, or a Dask scheduler address")
    tab.add_argument("--resume", action="store_true", help="continue a run in --out")
    tab.add_argument("--no-progress", action="store_true", help="no progress bar")
    tab.set_defaults(func=_table)
    cs = sub.add_parser("case-study", help="open-loop case study (the paper's Table 1)",
                        description="Train tables on one period, test every strategy on "
                        "another: per-sample parameter fits, power change vs aligned, KS test "
                        "and paired bootstrap against the deterministic strategy.")
    cs.add_argument("--config", required=True, help="TOML or YAML file ([case_study] section)")
    cs.add_argument("--out", required=True, help="output folder")
    cs.add_argument("--scheduler", default="local", help="local, inprocess or an address")
    cs.set_defaults(func=_case_study)
    cl = sub.add_parser("closed-loop", help="closed-loop wake steering (the paper's Tables 2-3)",
                        description="Simulate the four controllers (aligned, deterministic, "
                        "stochastic conditions, stochastic conditions and parameters) for update "
                        "periods 12.5, 18.75 and 25 min on the paper's LES layout against an "
                        "independent plant driven by a turbulent 1-s inflow.")
    cl.add_argument("--out", default="results/closed_loop", help="output folder")
    cl.add_argument("--hours", type=float, default=9.0, help="simulated hours per seed")
    cl.add_argument("--seeds", type=int, default=1, help="number of inflow seeds")
    cl.add_argument("--seed", type=int, default=0, help="first seed")
    cl.add_argument("--plant", default="floris", choices=("floris", "model"),
                    help="FLORIS 4.x (independent, needs the floris extra) or the own model")
    cl.add_argument("--no-progress", action="store_true")
    cl.set_defaults(func=_closed_loop)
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
