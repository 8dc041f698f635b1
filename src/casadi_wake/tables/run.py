"""``casadi-wake table``: configuration -> (calibration) -> tasks -> solves -> table files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from ..config.schema import RunConfig, load_config
from ..runs.metadata import versions, write_metadata
from ..runs.outputs import OutputSet, data_digest
from .engine import BinStore, fingerprint_of, run_tasks
from .synthesis import build_tasks, chain_tasks, rate_aware_rows, to_frame

#: The configuration sections that determine a table's bins.
TABLE_SECTIONS = ("farm", "model", "data", "bins", "table", "seed")
#: ... and those that determine its energy report
ENERGY_SECTIONS = TABLE_SECTIONS + ("energy",)


def bin_spec(cfg: RunConfig):
    from ..data.binning import BinSpec

    from .synthesis import speed_centres

    b = cfg.bins
    return BinSpec(speed_centres_ms=tuple(speed_centres(cfg)),
                   speed_half_width_ms=b.speed_half_width_ms,
                   direction_step_deg=b.direction_step_deg,
                   direction_half_width_deg=b.direction_half_width_deg)


def layout_source(cfg: RunConfig):
    lay = cfg.farm.layout
    return None if lay == "la_haute_borne" else lay


def calibration_for(cfg: RunConfig, out: Path | None = None, scada=None, time_range=None,
                    progress=None):
    """Run the SCADA calibration a configuration asks for (its bins and time range).
    ``scada`` (path or DataFrame) and ``time_range`` override the configuration's."""
    from ..estimation.calibration import calibrate, write_calibration
    from ..wake.model import LiftingLineModel

    if cfg.farm.grid is not None or not isinstance(cfg.farm.layout, str):
        raise ValueError("data.source = 'calibration' needs farm.layout to name a turbine csv "
                         "(or 'la_haute_borne') whose turbines appear in the SCADA")
    cal = calibrate(scada if scada is not None else cfg.data.scada, layout_source(cfg),
                    model=LiftingLineModel(**cfg.model.options()), spec=bin_spec(cfg),
                    n_scenarios=cfg.data.n_scenarios, seed=cfg.seed,
                    northing=cfg.data.northing,
                    time_range=time_range if time_range is not None else cfg.data.time_range,
                    progress=progress,
                    shrinkage_samples=None if cfg.data.shrinkage_samples == "none"
                    else float(cfg.data.shrinkage_samples),
                    static_misalignment=cfg.data.static_misalignment)
    if out is not None:
        write_calibration_outputs(cal, Path(out))
    return cal


def write_calibration_outputs(cal, out: Path) -> None:
    """The calibration's tables, ``alignment_rmse.csv`` and its pair figures in ``out``."""
    from ..estimation.calibration import alignment_rmse, write_calibration
    from ..plots.figures import plot_pair_fits

    write_calibration(cal, Path(out))
    alignment_rmse(cal).to_csv(Path(out) / "alignment_rmse.csv", index=False)
    plot_pair_fits(cal, Path(out))


#: Revision of the per-bin solve (starts tried, kept optimum): stored bins of another
#: revision are not reused. 2: a warm-started bin is also solved from the default start.
BIN_SOLVER = 2


def store_description(cfg: RunConfig, scada=None, time_range=None, calibration=None) -> dict:
    """Everything that determines a table's bins: the resolved configuration sections, the
    digest of the input SCADA (calibrated tables only), the calibration period, the settings
    of a calibration passed in (which may bin other speeds than the table's) and the
    versions of this package and of the numerical libraries."""
    v = versions()
    from .synthesis import farm_from_config

    desc = {"config": cfg.section_dump(TABLE_SECTIONS),
            "turbines": [t.to_dict() for t in farm_from_config(cfg).turbine_types],
            "versions": {k: v.get(k) for k in ("casadi-wake", "casadi", "numpy", "scipy")},
            "bin_solver": BIN_SOLVER}
    if cfg.farm.floris is not None:     # the YAML's layout is not in the config's text
        from ..runs.outputs import file_digest

        desc["farm_floris_sha256"] = file_digest(cfg.farm.floris)
    if cfg.data.source == "calibration":
        from ..data.scada import shipped_path

        src = scada if scada is not None else (cfg.data.scada or shipped_path())
        desc["data"] = {"scada_sha256": data_digest(src),
                        "time_range": list(time_range or cfg.data.time_range or ["all"])}
        if calibration is not None:
            c = calibration.config
            desc["calibration"] = json.loads(json.dumps(
                {k: c.get(k) for k in ("spec", "time_range", "shrinkage_samples",
                                       "static_misalignment", "n_scenarios", "seed",
                                       "northing")}, default=str))
    return desc


def write_table_floris(cfg, table: pd.DataFrame, path: Path) -> Path:
    """``table_floris.csv``: every strategy's df_opt (FLORIS's and hycon's lookup-table
    format; ``casadi_wake.bridges.floris.table_to_floris``) stacked with a leading ``strategy``
    column, each complete, ordered by direction then speed, in the farm's turbine order, with
    zero yaw and ``setpoints_solved = False`` where a bin has no set-point."""
    from ..bridges.floris import df_opt_for_csv, table_to_floris
    from .synthesis import farm_from_config, floris_turbulence_intensity

    names = list(farm_from_config(cfg).names)
    ti, _ = floris_turbulence_intensity(cfg)
    parts = []
    for strategy in table.strategy.unique():
        df = df_opt_for_csv(table_to_floris(table, strategy, names=names,
                                            turbulence_intensity=ti))
        df.insert(0, "strategy", strategy)
        parts.append(df)
    pd.concat(parts, ignore_index=True).to_csv(path, index=False)
    return path


def synthesize_into(cfg: RunConfig, work: Path, calibration=None, scada=None, time_range=None,
                    scheduler="local", resume=False, restart=False, progress=True,
                    n_workers=None) -> pd.DataFrame:
    """Write a table's files into the folder ``work`` (no atomic rename: the caller owns
    the output set). The bin store is checked against the fingerprint before any work."""
    import logging
    import time

    log = logging.getLogger("casadi_wake.table")
    clock = [time.perf_counter()]

    def stage(what: str) -> None:
        now = time.perf_counter()
        log.debug("%s: %.2f s", what, now - clock[0])
        clock[0] = now

    work = Path(work)
    desc = store_description(cfg, scada, time_range, calibration)
    BinStore(work, desc).open(resume, restart)        # refuses a stale store up front
    stage("configuration and store checked")
    # the FLORIS fit (model.fit = "floris") is determined by the store's description (the
    # configuration, the FLORIS YAML's digest, the versions): its values enter the tasks
    from .fitted import resolve_fit

    fitting = cfg.model.fit == "floris"
    cfg, _, write_model_report = resolve_fit(cfg)
    if fitting:
        stage("the model fitted to farm.floris")
    if cfg.data.source == "calibration" and calibration is None:
        calibration = calibration_for(cfg, work / "calibration", scada, time_range)
        stage("calibration")
    tasks = build_tasks(cfg, calibration)
    if cfg.table.warm_start:
        tasks = chain_tasks(tasks)
    stage(f"{len(tasks)} bins set up")
    counts = run_tasks(tasks, work, scheduler=scheduler, resume=True, progress=progress,
                       n_workers=n_workers, description=desc)
    keys = {t["key"] for t in tasks}
    rows = [r for r in BinStore(work, desc).rows() if r["key"] in keys]
    solved = [r for r in rows if r.get("turbine") == rows[0].get("turbine")] if rows else []
    stage(f"{counts.get('computed', 0)} bins solved, {counts.get('reused', 0)} reused "
          f"(IPOPT iterations {sum(int(r.get('iterations') or 0) for r in solved)} in all)")
    limit = cfg.table.rate_aware_step_limit_deg
    if limit:
        rows += _rate_aware(cfg, tasks, work, fingerprint_of(desc), float(limit))
        stage("rate-aware table")
    table = to_frame(rows)
    table.to_csv(work / "table.csv", index=False)
    write_model_report(work)                # model.md (and the fit's report)
    write_table_floris(cfg, table, work / "table_floris.csv")
    table.to_parquet(work / "table.parquet", index=False)
    write_metadata(work, config={**cfg.section_dump(ENERGY_SECTIONS), "store": desc},
                   seeds={"enkf": cfg.seed}, name="metadata.json", command="table")
    (work / "run.json").write_text(json.dumps(counts) + "\n")
    from ..plots.figures import plot_table

    plot_table(table, work / "setpoints_vs_direction.png")
    stage("tables, metadata and figure written")
    if cfg.energy.wind_rose != "none":
        from .energy import write_energy_report

        write_energy_report(cfg, table, tasks, work, seed=cfg.seed)
        stage("energy report (AEP in this model" + (" and in FLORIS)" if cfg.farm.floris
                                                     is not None else ")"))
    return table


def _rate_aware(cfg, tasks, work: Path, fingerprint: str, limit: float) -> list[dict]:
    path = work / "rate_aware.json"
    if path.exists():
        rec = json.loads(path.read_text())
        if isinstance(rec, dict) and rec.get("fingerprint") == fingerprint:
            return rec["rows"]
    only = cfg.table.rate_aware_strategies
    rows = rate_aware_rows([t for t in tasks if only is None or t["strategy"] in only], limit)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps({"fingerprint": fingerprint, "rows": rows}, default=float))
    tmp.replace(path)
    return rows


def config_inputs(cfg: RunConfig, config_path=None) -> dict:
    """``{label: path}`` of the files a configuration reads (refused inside ``--out``)."""
    paths = {"--config": config_path, "data.scada": cfg.data.scada}
    if isinstance(cfg.farm.layout, str) and cfg.farm.layout != "la_haute_borne":
        paths["farm.layout"] = cfg.farm.layout
    if cfg.farm.turbine.lower().endswith((".csv", ".yaml", ".yml")):
        paths["farm.turbine"] = cfg.farm.turbine
    if cfg.farm.floris is not None:
        paths["farm.floris"] = cfg.farm.floris
    if cfg.energy.wind_rose.lower().endswith(".csv"):
        paths["energy.wind_rose"] = cfg.energy.wind_rose
    return paths


def synthesize_table(cfg, out, calibration=None, scheduler="local", resume=False,
                     restart=False, progress=True, n_workers=None, overwrite=False,
                     config_path=None) -> pd.DataFrame:
    """Solve a lookup table: what ``casadi-wake table`` runs.

    Writes ``table.csv``, ``table.parquet``, ``metadata.json`` and the set-point figure (and,
    with a wind rose and turbine curves, ``aep.csv`` / ``aep.md``; with ``farm.floris``,
    ``table_floris.csv``) to ``out``, an output folder the command owns
    (``OutputSet``: new, empty, or its own earlier result).

    Parameters
    ----------
    cfg : str, Path, dict or RunConfig
        The configuration (``load_config``).
    out : str or Path
        The output folder.
    calibration : Calibration, optional
        A calibration to reuse instead of running one (``data.source = "calibration"``).
    scheduler : str
        ``"local"`` (a Dask ``LocalCluster``), ``"inprocess"``, or a scheduler address.
    resume : bool
        Continue an unfinished run of the same configuration (stored bins are reused).
    restart : bool
        Discard an unfinished run's own files and start over.
    progress : bool
        Show a progress bar on a terminal.
    n_workers : int, optional
        Workers of the local cluster (default: the machine's cores).
    overwrite : bool
        Replace this command's finished result in ``out`` (only the files it wrote).
    config_path : str or Path, optional
        The config file the configuration came from (refused if inside ``out``).

    Returns
    -------
    pandas.DataFrame
        The tidy table: one row per strategy, bin and turbine.
    """
    cfg = load_config(cfg)
    from ..data.scada import set_naive_timezone, set_time_format

    set_naive_timezone(cfg.data.timezone)
    set_time_format(cfg.data.time_format)
    with OutputSet(out, "table", resume=resume, restart=restart, overwrite=overwrite,
                   inputs=config_inputs(cfg, config_path)) as work:
        return synthesize_into(cfg, work, calibration, scheduler=scheduler, resume=resume,
                               restart=restart, progress=progress, n_workers=n_workers)


def table_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per strategy: bins solved, empty, failed (solver failures only), and the mean
    expected gain (%)."""
    per_bin = table.drop_duplicates(["strategy", "wind_speed_ms", "wind_direction_deg"]).copy()
    is_empty = per_bin["status"] == "empty bin"
    per_bin["empty_bin"] = is_empty
    per_bin["failed_solve"] = ~per_bin["success"].astype(bool) & ~is_empty
    per_bin["not_operating"] = per_bin["status"].isin(["above cut-out", "below cut-in"])
    out = per_bin.groupby("strategy").agg(
        bins=("key", "size"), empty=("empty_bin", "sum"), failed=("failed_solve", "sum"),
        not_operating=("not_operating", "sum"),
        mean_expected_gain_pct=("expected_gain", lambda g: 100 * np.nanmean(g)))
    from ..runs.messages import strategy_order

    return out.loc[strategy_order(out.index)]
