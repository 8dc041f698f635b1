"""``casadi-wake table``: configuration -> (calibration) -> tasks -> solves -> table files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from ..metadata import write_metadata
from .config import load_config
from .engine import BinStore, run_tasks
from .synthesis import build_tasks, rate_aware_rows, to_frame


def calibration_for(cfg, out: Path | None = None, progress=None):
    """Run the SCADA calibration a configuration asks for (its bins and time range)."""
    from ..calibration import calibrate, write_calibration
    from ..data.binning import BinSpec
    from ..model import LiftingLineModel

    b = cfg["bins"]
    spec = BinSpec(speed_centres_ms=tuple(float(x) for x in b["speeds_ms"]),
                   speed_half_width_ms=float(b["speed_half_width_ms"]),
                   direction_step_deg=float(b["direction_step_deg"]),
                   direction_half_width_deg=float(b["direction_half_width_deg"]))
    layout = None if cfg["farm"]["layout"] in (None, "la_haute_borne") else cfg["farm"]["layout"]
    cal = calibrate(cfg["data"]["scada"], layout, model=LiftingLineModel(**cfg["model"]),
                    spec=spec, n_scenarios=int(cfg["data"]["n_scenarios"]),
                    seed=int(cfg["seed"]), northing=bool(cfg["data"]["northing"]),
                    time_range=cfg["data"]["time_range"], progress=progress)
    if out is not None:
        from ..calibration import alignment_rmse
        from ..plotting import plot_pair_fits

        write_calibration(cal, Path(out))
        alignment_rmse(cal).to_csv(Path(out) / "alignment_rmse.csv", index=False)
        plot_pair_fits(cal, Path(out))
    return cal


def synthesize_table(cfg, out, calibration=None, scheduler="local", resume=False,
                     progress=True, n_workers=None) -> pd.DataFrame:
    """Write ``table.csv``, ``table.parquet``, ``metadata.json`` and the set-point figure to
    ``out``; returns the tidy table (one row per strategy, bin and turbine)."""
    cfg = load_config(cfg)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if cfg["data"]["source"] == "calibration" and calibration is None:
        calibration = calibration_for(cfg, out / "calibration")
    tasks = build_tasks(cfg, calibration)
    counts = run_tasks(tasks, out, scheduler=scheduler, resume=resume, progress=progress,
                       n_workers=n_workers)
    keys = {t["key"] for t in tasks}
    rows = [r for r in BinStore(out).rows() if r["key"] in keys]
    limit = cfg["table"]["rate_aware_step_limit_deg"]
    if limit:
        rate_file = out / "rate_aware.json"
        if resume and rate_file.exists():
            rate = json.loads(rate_file.read_text())
        else:
            only = cfg["table"]["rate_aware_strategies"]
            rate = rate_aware_rows([t for t in tasks if only is None or t["strategy"] in only],
                                   float(limit))
            rate_file.write_text(json.dumps(rate, default=float))
        rows += rate
    table = to_frame(rows)
    table.to_csv(out / "table.csv", index=False)
    table.to_parquet(out / "table.parquet", index=False)
    write_metadata(out, config=cfg, seeds={"enkf": cfg["seed"]},
                   name="metadata.json")
    (out / "run.json").write_text(json.dumps(counts) + "\n")
    from ..plotting import plot_table

    plot_table(table, out / "setpoints_vs_direction.png")
    return table


def table_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per strategy: bins solved, empty, failed, and the mean expected gain."""
    per_bin = table.drop_duplicates(["strategy", "wind_speed_ms", "wind_direction_deg"]).copy()
    per_bin["empty"] = per_bin.status == "empty bin"
    per_bin["failed"] = ~per_bin.success.astype(bool) & ~per_bin.empty
    return per_bin.groupby("strategy").agg(
        bins=("key", "size"), empty=("empty", "sum"), failed=("failed", "sum"),
        mean_expected_gain_pct=("expected_gain", lambda g: 100 * np.nanmean(g)))
