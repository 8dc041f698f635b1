"""Command-line interface: ``casadi-wake <command>``.

Every command parses and checks its whole input (configuration, out folder) before any work
and reports errors as one line on stderr with exit code 2; Ctrl-C or SIGTERM stop it with one
line and exit code 130 (finished lookup-table bins are kept for ``--resume``); no traceback
reaches the user. A command writes only into an ``--out`` it owns (new, empty, or its own
earlier result), never deletes or overwrites a file it did not write, and commits its files
atomically with a manifest written last (``casadi_wake.runs.outputs``).
"""

from __future__ import annotations

import argparse
import logging
import re
import sys
from pathlib import Path

from .._util.version import __version__
from .common import say

log = logging.getLogger("casadi_wake.cli")




def _demo(args) -> int:
    from .demo import run_demo

    headline = run_demo(Path(args.out), quick=args.quick, scheduler=_scheduler(args),
                        resume=args.resume, restart=args.restart, overwrite=args.overwrite)
    say(args, headline)
    log.info("results written to %s (summary.md, figures, la_haute_borne/)",
             Path(args.out).resolve())
    return 0


def _calibrate(args) -> int:
    from ..estimation.calibration import alignment_rmse, calibrate, write_calibration
    from ..runs.outputs import OutputSet
    from ..plots.figures import plot_pair_fits

    _set_timezone(args)
    if args.scenarios < 1:
        raise ValueError(f"--scenarios must be >= 1, got {args.scenarios}")
    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    from ..runs.progress import counter

    with OutputSet(args.out, "calibrate", restart=args.restart, overwrite=args.overwrite,
                   resumable=False, inputs={"--scada": args.scada, "--layout": args.layout}) \
            as work:
        update, close = counter(0, "EnKF bins", "bin")
        cal = calibrate(args.scada, args.layout, n_scenarios=args.scenarios, seed=args.seed,
                        northing=not args.no_northing,
                        shrinkage_samples=_shrinkage(args.shrinkage_samples),
                        static_misalignment=args.static_misalignment, progress=update)
        close()
        write_calibration(cal, work)
        rmse = alignment_rmse(cal)
        rmse.to_csv(work / "alignment_rmse.csv", index=False)
        if not args.no_figures:
            plot_pair_fits(cal, work)
    n_fit = int((cal.conditions.fit_status == "fitted").sum())
    say(args, f"{len(cal.conditions)} bins ({n_fit} fitted, {len(cal.skipped)} skipped), "
               f"{int(cal.qc.n_removed.sum())} rows removed by QC"
               + (f"; pooled RMSE (power ratio, dimensionless) within 15 deg of alignment at "
                  f"6-8 m/s: {rmse.rmse.iloc[-1]:.4f}" if len(rmse) else ""))
    log.info("wrote %s in %.1f s", args.out, cal.timings["total_s"])
    return 0


def _validate(args) -> int:
    from ..runs.outputs import OutputSet
    from ..skill import validate, write_validation

    _set_timezone(args)
    if args.folds < 2:
        raise ValueError(f"--folds must be >= 2, got {args.folds}")
    with OutputSet(args.out, "validate", restart=args.restart, overwrite=args.overwrite,
                   resumable=False, inputs={"--scada": args.scada, "--layout": args.layout}) \
            as work:
        val = validate(args.scada, args.layout, train=tuple(args.train), test=tuple(args.test),
                       methods=[m.strip() for m in args.methods.split(",")] if args.methods
                       else None,
                       floris=not args.no_floris, folds=args.folds, seed=args.seed,
                       northing=not args.no_northing,
                       progress=log.info)
        write_validation(val, work)
    sc = val.scores[val.scores.up == "all"].set_index("method")
    lines = [f"chosen by {args.folds}-fold cross-validation: {val.chosen}"]
    for m in [val.chosen, "persistence", *[m for m in sc.index if m.startswith("floris")]]:
        lines.append(f"  {m:42s} test RMSE of P_down/P_ref weighted "
                     f"{sc.loc[m, 'rmse_weighted']:.4f}, unweighted {sc.loc[m, 'rmse']:.4f}")
    say(args, "\n".join(lines))
    log.info("noise floor %.4f; wrote %s (summary.md, validation.csv) in %.0f s",
             val.noise_floor["weighted"], args.out, val.timings["total_s"])
    return 0


def _validate_methods():
    from ..skill.methods import METHODS

    return METHODS


def _shrinkage(text: str):
    if text == "none":
        return None
    try:
        k = float(text)
    except ValueError:
        k = float("nan")
    if not k >= 0 or k == float("inf"):
        raise ValueError(f"--shrinkage-samples must be a number >= 0 or 'none', got {text!r}")
    return k


def _table(args) -> int:
    from ..tables import load_config, synthesize_table
    from ..tables.run import table_summary

    cfg = _with_timezone(load_config(args.config), args)   # strict: fails before any work
    if args.floris is not None:
        try:
            cfg = cfg.replace(farm={"floris": str(Path(args.floris).absolute())})
        except ValueError as exc:
            raise ValueError(str(exc).replace("config: ", "", 1).replace(
                "farm.floris gives", "--floris gives")) from None
    table = synthesize_table(cfg, Path(args.out), scheduler=_scheduler(args), resume=args.resume,
                             restart=args.restart, progress=not args.no_progress,
                             overwrite=args.overwrite, config_path=args.config)
    text = table_summary(table).to_string()
    model_md = Path(args.out) / "model.md"
    if model_md.exists():
        text += "\n\n" + model_md.read_text()
    aep = Path(args.out) / "aep.md"
    if aep.exists():
        text += "\n\n" + aep.read_text()
    say(args, text)
    log.info("wrote %s and table.parquet (%d rows)%s", Path(args.out) / "table.csv", len(table),
             ", aep.csv, aep.md" if aep.exists() else "")
    return 0


def _fit(args) -> int:
    from ..bridges.fit import FitDesign, fit_floris, write_fit
    from ..bridges.floris import floris_model
    from ..config.schema import load_config
    from ..runs.outputs import OutputSet
    from ..tables.synthesis import farm_from_config, floris_turbulence_intensity
    from ..wake.model import LiftingLineModel

    if not 0.5 <= args.direction_step <= 90.0:
        raise ValueError(f"--direction-step must lie in [0.5, 90] deg, got "
                         f"{args.direction_step:g}")
    if not 0.0 < args.yaw <= 35.0:
        raise ValueError(f"--yaw must lie in (0, 35] deg, got {args.yaw:g}")
    tis = args.ti
    for ti in tis or ():
        if not 0.0 < ti < 1.0:
            raise ValueError(f"--ti must be turbulence intensities in (0, 1), got {ti:g}")
    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    floris = str(Path(args.floris).absolute())
    raw = {"farm": {"floris": floris}, "data": {"source": "prescribed"},
           "table": {"strategies": ["a0_det"]}, "model": {"fit": "floris"}}
    if args.config is not None:          # its model section only
        model = load_config(args.config).model
        raw["model"] = {**model.model_dump(exclude_unset=True), "fit": "floris"}
    try:
        cfg = load_config(raw)
    except ValueError as exc:
        raise ValueError(str(exc).replace("config: farm.floris", "--floris")) from None
    if not tis:
        tis = [floris_turbulence_intensity(cfg)[0]]
    farm = farm_from_config(cfg)
    model = LiftingLineModel(**cfg.model.options())
    design = FitDesign(direction_step_deg=args.direction_step, yaw_deg=args.yaw,
                       seed=args.seed)
    from ..runs.metadata import write_metadata

    with OutputSet(args.out, "fit", resumable=False, restart=args.restart,
                   overwrite=args.overwrite,
                   inputs={"--floris": floris, "--config": args.config}) as work:
        fit = fit_floris(floris_model(floris), model, farm, tis, design)
        write_fit(fit, work, source=f"FLORIS input {Path(args.floris).name}")
        write_metadata(work, config={"model": cfg.model.model_dump(mode="json"),
                                     "design": design.__dict__, "turbulence_intensities":
                                     list(map(float, tis))},
                       seeds={"yaw_draws": args.seed}, name="metadata.json", command="fit")
    lines = []
    for r in fit.table.itertuples():
        lines.append(f"TI {r.turbulence_intensity:g}: kw {r.kw:.4f}, sigma0 {r.sigma0:.4f} D, "
                     f"steering gain {r.deflection_gain:.3f}; held-out rms "
                     f"{100 * r.rms_held_out:.2f} % of rated (default "
                     f"{100 * r.rms_held_out_default:.2f} %), wake loss {r.wake_loss_model_pct:.2f} "
                     f"% (FLORIS {r.wake_loss_floris_pct:.2f} %)")
    say(args, "\n".join(lines))
    log.info("wrote %s (fit.md, fit.json, fit.csv, steering_check.csv)", args.out)
    return 0


def _case_study(args) -> int:
    from ..tables import load_config
    from ..tables.case_study import case_study, table1_markdown

    cfg = _with_timezone(load_config(args.config), args)
    res = case_study(cfg, Path(args.out), scheduler=_scheduler(args), resume=args.resume,
                     restart=args.restart, progress=True, overwrite=args.overwrite,
                     config_path=args.config)
    say(args, table1_markdown([res]))
    log.info("wrote %s", Path(args.out) / cfg.case_study.name)
    return 0


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text}")
    return value


class _Help(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults shown after every help text, except ``None`` (the help then says what the
    option falls back to) and flags."""

    def _get_help_string(self, action):
        if action.default is None or action.default is False or \
                action.default is argparse.SUPPRESS:
            return action.help
        return super()._get_help_string(action)


def _scheduler(args) -> str:
    """The scheduler a command runs on, checked before any work."""
    from ..runs.dask import check_scheduler, set_security

    tls = [f for f, a in (("--tls-ca-file", "tls_ca_file"), ("--tls-cert", "tls_cert"),
                          ("--tls-key", "tls_key")) if getattr(args, a, None)]
    if tls and not getattr(args, "scheduler_file", None) and \
            not str(args.scheduler).startswith("tls://"):
        raise ValueError(f"{' '.join(tls)} given, but --scheduler {args.scheduler} does not "
                         f"speak TLS: give a tls:// address (or leave out the certificates)")
    set_security(getattr(args, "tls_ca_file", None), getattr(args, "tls_cert", None),
                 getattr(args, "tls_key", None))

    if getattr(args, "scheduler_file", None):
        if args.scheduler not in ("local", None):
            raise ValueError("give --scheduler or --scheduler-file, not both")
        return check_scheduler(f"file:{args.scheduler_file}")
    return check_scheduler(args.scheduler)


def _scheduler_flags(p):
    p.add_argument("--scheduler", default="local",
                   help="local (Dask local cluster), inprocess, or a Dask scheduler address")
    p.add_argument("--scheduler-file", default=None,
                   help="a Dask scheduler file (the SLURM/dask-mpi convention) instead of "
                   "--scheduler; workers must run this casadi-wake version")
    p.add_argument("--tls-ca-file", default=None,
                   help="CA certificate (PEM) of a tls:// scheduler; with --tls-cert and "
                   "--tls-key (default: Dask's configuration distributed.comm.tls.*). A plain "
                   "tcp:// scheduler runs the tasks of anyone who can reach it: use it only on "
                   "a network you trust")
    p.add_argument("--tls-cert", default=None, help="this client's certificate (PEM)")
    p.add_argument("--tls-key", default=None,
                   help="this client's private key (PEM; omit if --tls-cert holds it)")


def _resume_flags(p, resumable: bool = True):
    if resumable:
        p.add_argument("--resume", action="store_true",
                       help="continue this command's unfinished run in OUT (or reuse the "
                       "stored work of its finished result); refused when the configuration "
                       "or data changed")
    p.add_argument("--restart", action="store_true",
                   help="discard this command's unfinished run in OUT (only its own files) "
                   "and start over")
    p.add_argument("--overwrite", action="store_true",
                   help="replace this command's finished result in OUT, removing only the "
                   "files its manifest lists (other files in OUT are never touched)")


def _timezone_flag(p, config: bool = False):
    p.add_argument("--timezone", default=None,
                   help="the time zone of SCADA time stamps without an offset (an IANA name "
                   "such as Europe/Paris, daylight saving included); stamps with offsets are "
                   "converted to UTC exactly" + (" (overrides data.timezone)" if config
                                                 else " (default UTC)"))
    p.add_argument("--time-format", default=None,
                   help="the format of SCADA time stamps that are not ISO 8601, in strftime "
                   "codes (e.g. '%%d/%%m/%%Y %%H:%%M'); without it only ISO 8601 is read, as "
                   "day/month order cannot be told from other text"
                   + (" (overrides data.time_format)" if config else ""))


def _set_timezone(args) -> None:
    from ..data.scada import set_naive_timezone, set_time_format

    if getattr(args, "timezone", None) is not None:
        try:
            set_naive_timezone(args.timezone)
        except ValueError as exc:
            raise ValueError(f"--timezone {exc}") from None
    else:
        set_naive_timezone("UTC")
    try:
        set_time_format(getattr(args, "time_format", None))
    except ValueError as exc:
        raise ValueError(f"--time-format {exc}") from None


def _with_timezone(cfg, args):
    """The config with ``--timezone`` and ``--time-format`` (if given) in ``data``."""
    given = {k: getattr(args, a, None) for k, a in (("timezone", "timezone"),
                                                    ("time_format", "time_format"))}
    given = {k: v for k, v in given.items() if v is not None}
    if not given:
        return cfg
    try:
        return cfg.replace(data=given)
    except ValueError as exc:
        raise ValueError(str(exc).replace("config: data.timezone =", "--timezone =").replace(
            "config: data.time_format =", "--time-format =")) from None


def _verbosity_parent() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_mutually_exclusive_group()
    g.add_argument("-v", "--verbose", dest="verbosity", action="store_const", const=1,
                   default=argparse.SUPPRESS, help="debug messages (timings, every stage)")
    g.add_argument("-q", "--quiet", dest="verbosity", action="store_const", const=-1,
                   default=argparse.SUPPRESS,
                   help="only warnings and errors: no progress bars, no result text")
    return p


LAYOUT_HELP = ("turbine table csv: turbine, x_m, y_m, rotor_diameter_m, rated_power_kw, and "
               "latitude, longitude for the day/night method (default: the shipped La Haute "
               "Borne table)")


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``casadi-wake`` and its commands (one-line errors, defaults shown)."""
    common = _verbosity_parent()
    parser = _Parser(prog="casadi-wake", description=__doc__, formatter_class=_Help,
                     parents=[common])
    parser.add_argument("--version", action="version", version=f"casadi-wake {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    _add = sub.add_parser

    def add_parser(*a, **k):
        return _add(*a, parents=[common], **k)

    sub.add_parser = add_parser
    demo = sub.add_parser("demo", help="the main job on the embedded La Haute Borne data",
                          formatter_class=_Help,
                          description="QC -> northing -> bins -> EnKF scenarios (Jan-Aug 2014) "
                          "-> robust lookup tables for the paper's 7 strategies -> open-loop "
                          "case study (Sep-Dec) -> summary.md with figures under --out.")
    demo.add_argument("--out", default="casadi-wake-demo",
                      help="output folder (the committed showcase: --out results/demo)")
    demo.add_argument("--quick", action="store_true",
                      help="3 strategies, directions near alignments, 300 test samples")
    _scheduler_flags(demo)
    _resume_flags(demo)
    demo.set_defaults(func=_demo)
    cal = sub.add_parser("calibrate", help="SCADA -> QC -> northing -> bins -> EnKF scenarios",
                         formatter_class=_Help,
                         description="Calibrate the wake model on SCADA: quality control, "
                         "northing calibration, binning and EnKF parameter scenarios per bin. "
                         "Writes summary.md, bins.csv, scenarios.csv, conditions.csv, "
                         "northing.csv, spells.csv, misalignment.csv, qc.csv, skipped.csv, "
                         "alignment_rmse.csv, pair_*.png figures, metadata.json and "
                         "manifest.json.")
    cal.add_argument("--scada", default=None,
                     help="SCADA csv (La Haute Borne column names; default: the shipped 2014 file)")
    cal.add_argument("--layout", default=None, help=LAYOUT_HELP)
    cal.add_argument("--out", required=True, help="output folder")
    cal.add_argument("--scenarios", type=int, default=9, help="parameter scenarios per bin")
    cal.add_argument("--seed", type=int, default=0, help="EnKF seed")
    cal.add_argument("--no-northing", action="store_true", help="skip northing calibration")
    cal.add_argument("--shrinkage-samples", default="30",
                     help="prior weight k (samples) of the per-turbine pooled fit each bin's "
                     "targets are shrunk toward, or 'none' (chosen by `validate`)")
    cal.add_argument("--static-misalignment", default="significant",
                     choices=("significant", "none"),
                     help="shift the vane means of turbines with a significant static "
                     "misalignment by it before fitting")
    cal.add_argument("--no-figures", action="store_true", help="do not write figures")
    _timezone_flag(cal)
    _resume_flags(cal, resumable=False)
    cal.set_defaults(func=_calibrate)
    val = sub.add_parser("validate", help="out-of-sample skill of the calibration",
                         formatter_class=_Help,
                         description="Calibrate on a training period and predict a test "
                         "period's binned power ratios: candidate calibrations chosen by "
                         "cross-validation over training months, scored against persistence, "
                         "'no wake' and FLORIS defaults (with the floris extra). Writes "
                         "summary.md, validation.csv, scores.csv, cross_validation.csv, "
                         "misalignment.csv, predicted_vs_observed.png, metadata.json and "
                         "manifest.json.")
    val.add_argument("--scada", default=None, help="SCADA csv (default: the shipped 2014 file)")
    val.add_argument("--layout", default=None, help=LAYOUT_HELP)
    val.add_argument("--train", nargs=2, metavar=("START", "END"),
                     default=["2014-01-01", "2014-09-01"], help="training period [START, END) UTC")
    val.add_argument("--test", nargs=2, metavar=("START", "END"),
                     default=["2014-09-01", "2015-01-01"], help="test period [START, END) UTC")
    val.add_argument("--folds", type=int, default=4,
                     help="cross-validation blocks of whole training months")
    val.add_argument("--seed", type=int, default=0, help="EnKF and bootstrap seed")
    val.add_argument("--methods", default=None,
                     help="comma-separated methods (default: all the data and installation "
                     "support): " + ", ".join(_validate_methods()).replace("%", "%%"))
    val.add_argument("--no-floris", action="store_true", help="skip the FLORIS baselines")
    val.add_argument("--no-northing", action="store_true", help="skip northing calibration")
    _timezone_flag(val)
    val.add_argument("--out", default="results/validation", help="output folder")
    _resume_flags(val, resumable=False)
    val.set_defaults(func=_validate)
    tab = sub.add_parser("table", help="synthesise robust yaw lookup tables",
                         formatter_class=_Help,
                         description="Synthesise lookup tables (one robust IPOPT solve per "
                         "bin and strategy) from a TOML/YAML config; unknown keys are errors. "
                         "Writes table.csv, table.parquet, table_floris.csv (FLORIS's and "
                         "hycon's df_opt per strategy), setpoints_vs_direction.png, "
                         "metadata.json, bins/ (the store --resume continues) and, with "
                         "[energy] wind_rose and a farm.turbine, aep.csv, aep.md and "
                         "wind_rose.csv (AEP per strategy in MWh/yr).")
    tab.add_argument("--config", required=True, help="TOML or YAML file")
    tab.add_argument("--floris", default=None,
                     help="a FLORIS v4 input YAML: the farm's layout, turbines and turbulence "
                     "intensity come from it (sets farm.floris; the config then gives no "
                     "farm.layout, grid or turbine)")
    tab.add_argument("--out", required=True, help="output folder")
    _scheduler_flags(tab)
    _resume_flags(tab)
    tab.add_argument("--no-progress", action="store_true", help="no progress bar")
    _timezone_flag(tab, config=True)
    tab.set_defaults(func=_table)
    ft = sub.add_parser("fit", help="fit the wake model to a FLORIS farm",
                        formatter_class=_Help,
                        description="Fit kw, sigma0 and the steering response (deflection "
                        "gain) to a FLORIS farm by least squares on FLORIS's own turbine "
                        "powers, aligned and yawed, at each turbulence intensity; report the "
                        "errors on held-out conditions. Writes fit.md, fit.json, fit.csv, "
                        "steering_check.csv and metadata.json. A table with farm.floris runs "
                        "the same fit by default (model.fit = 'floris').")
    ft.add_argument("--floris", required=True, help="a FLORIS v4 input YAML (the farm)")
    ft.add_argument("--config", default=None,
                    help="a TOML/YAML config whose [model] section sets the model's options "
                    "(default: the defaults, with the YAML's shear, rotor grid and yaw loss)")
    ft.add_argument("--ti", type=float, nargs="+", default=None,
                    help="turbulence intensities (fractions) to fit at (default: the YAML's)")
    ft.add_argument("--direction-step", type=float, default=6.0,
                    help="step of the fit's directions (deg); held-out ones halfway between")
    ft.add_argument("--yaw", type=float, default=20.0,
                    help="yaw angle of the single-turbine cases, bound of the multi-turbine "
                    "draws (deg)")
    ft.add_argument("--seed", type=int, default=0, help="seed of the multi-turbine yaw draws")
    ft.add_argument("--out", required=True, help="output folder")
    _resume_flags(ft, resumable=False)
    ft.set_defaults(func=_fit)
    cs = sub.add_parser("case-study", help="open-loop case study (the paper's Table 1)",
                        formatter_class=_Help,
                        description="Train tables on one period, test every strategy on "
                        "another: per-sample parameter fits, power change vs aligned, KS test "
                        "and paired bootstrap against the deterministic strategy. Writes "
                        "NAME/calibration/, NAME/table/, NAME/summary.csv, NAME/table1.md, "
                        "NAME/per_sample_powers.csv and a figure.")
    cs.add_argument("--config", required=True, help="TOML or YAML file ([case_study] section)")
    cs.add_argument("--out", required=True, help="output folder")
    _scheduler_flags(cs)
    _resume_flags(cs)
    _timezone_flag(cs, config=True)
    cs.set_defaults(func=_case_study)
    from .closed_loop import add_closed_loop

    add_closed_loop(sub, _Help, _positive_int, _resume_flags)
    return parser


def _interrupt_line(args) -> str:
    from ..runs.outputs import stage_path

    out = getattr(args, "out", None)
    keep = ""
    if out and args.command in ("table", "case-study", "demo"):
        n = sum(1 for p in stage_path(out).glob("**/bins/*.json") if p.name != "manifest.json")
        keep = (f"; {n} finished bins kept in {out} (--resume continues)" if n else
                "; no bin had finished, nothing kept")
    elif out and args.command == "closed-loop":
        n = len(list(stage_path(out).glob("tasks/*.json")))
        keep = (f"; {n} finished tasks kept in {out} (--resume continues)" if n else "")
    return f"casadi-wake {args.command}: interrupted{keep}"


MAX_MESSAGE = 700      # characters of an error line (a pasted 6 kB path stays readable)


def _error_text(exc: BaseException, out=None) -> str:
    """One line in the user's words: an OS error as "what: which file" (no errno, no repr;
    one that names no file says the ``--out`` folder it happened in), anything longer than
    ``MAX_MESSAGE`` shortened in its middle, names that are not UTF-8 escaped."""
    if isinstance(exc, OSError) and exc.strerror and exc.filename is not None \
            and not str(exc).startswith("--"):
        msg = f"{exc.strerror.lower()}: {exc.filename}"
        if exc.filename2 is not None:
            msg += f" -> {exc.filename2}"
    elif isinstance(exc, OSError) and not str(exc).startswith("--"):
        what = (exc.strerror or " ".join(str(a) for a in exc.args if isinstance(a, str))
                or type(exc).__name__).lower()
        msg = what + (f" (while writing in --out {out})" if out else "")
    elif isinstance(exc, KeyError) and exc.args:
        msg = f"missing {exc.args[0]}"
    else:
        msg = str(exc)
    msg = " ".join(msg.split()) or type(exc).__name__
    # a safety net for messages built from raw values: numbers and paths as a user writes them
    msg = re.sub(r"np\.(?:float|int|uint|bool_?)\d*\(([^()]*)\)", r"\1", msg)
    msg = re.sub(r"(?:Posix|Windows)?Path\('([^']*)'\)", r"\1", msg)
    if len(msg) > MAX_MESSAGE:
        half = MAX_MESSAGE // 2 - 2
        msg = msg[:half] + " ... " + msg[-half:]
    return msg.encode("utf-8", "backslashreplace").decode("utf-8")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: what is wrong and where the options are listed (not
    argparse's usage block)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def main(argv=None) -> int:
    """Run ``casadi-wake`` with the arguments ``argv`` (default: the command line); returns
    the exit code (0 done, 2 refused input, 130 interrupted, 1 unexpected)."""
    import os

    from ..runs.interrupts import interruptible

    os.environ.setdefault("MPLBACKEND", "Agg")      # a command only writes figures to files

    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "verbosity"):
        args.verbosity = 0
    from ..runs.progress import configure

    configure(args.verbosity)
    out = getattr(args, "out", None)
    if out is not None and str(out).strip() == "":
        print(f"casadi-wake {args.command}: error: --out is empty: name a folder",
              file=sys.stderr)
        return 2
    try:
        with interruptible():
            return args.func(args)
    except KeyboardInterrupt:
        print(_interrupt_line(args), file=sys.stderr)
        return 130
    except (ValueError, OSError, KeyError) as exc:
        print(f"casadi-wake {args.command}: error: {_error_text(exc, out)}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - the CLI reports, it never shows a traceback
        print(f"casadi-wake {args.command}: unexpected error ({type(exc).__name__}): "
              f"{_error_text(exc, out)}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
