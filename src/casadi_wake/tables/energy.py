"""The energy report of a table: its wind rose on the table's bins and each strategy's AEP
(``aep.csv``, ``aep.md``), written beside the table when ``energy.wind_rose`` is set."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..energy import WindRose, aep_table, setpoints_from_table
from .._util.mdtable import md_table
from .synthesis import directions, speed_centres


def energy_speeds(cfg, farm) -> list[float]:
    """Speed-bin centres of the energy estimate: the table's, extended on the same grid (step
    ``2 h``) to cover the turbines' cut-in to cut-out; bins beyond the table's run at zero
    yaw (above rated the tables carry zero set-points anyway)."""
    speeds = speed_centres(cfg, farm)
    step = 2.0 * cfg.bins.speed_half_width_ms
    lo = min(t.cut_in_ms for t in farm.turbine_types)
    hi = max(t.cut_out_ms for t in farm.turbine_types)
    below = np.arange(speeds[0] - step, lo - cfg.bins.speed_half_width_ms - 1e-9, -step)
    above = np.arange(speeds[-1] + step, hi + cfg.bins.speed_half_width_ms - 1e-9, step)
    grid = sorted(set(np.round(np.concatenate([below[below > 0], speeds, above]), 9)))
    return [float(x) for x in grid]


def table_rose(cfg, farm) -> WindRose:
    """The configured wind rose on the table's direction bins and ``energy_speeds``."""
    b = cfg.bins
    dirs, speeds = directions(cfg), energy_speeds(cfg, farm)
    src = cfg.energy.wind_rose
    if src == "scada":
        from ..data.prepare import prepare_scada
        from ..data.scada import read_layout

        layout = None if cfg.farm.layout == "la_haute_borne" else cfg.farm.layout
        table, lay_farm = read_layout(layout)
        period = cfg.energy.time_range or cfg.data.time_range
        prep = prepare_scada(cfg.data.scada, lay_farm, table, period, northing=cfg.data.northing)
        return WindRose.from_scada(prep, lay_farm, dirs, speeds, b.direction_half_width_deg,
                                   b.speed_half_width_ms)
    return WindRose.from_csv(src).regrid(dirs, speeds, b.direction_half_width_deg,
                                         b.speed_half_width_ms)


def bin_parameters(tasks: list[dict], rose: WindRose, n: int):
    """(D, V, N) ``kw`` and ``sigma0`` of the rose's bins from the table's tasks (their
    nominal, calibrated or prescribed values); bins without a solved task take the
    per-turbine median over the tasks."""
    ok = [t for t in tasks if t["status"] == "ok"]
    if not ok:
        raise ValueError("the table has no solved bin to take wake parameters from")
    kw_all = np.array([t["kw"] for t in ok], float)
    sg_all = np.array([t["sigma0"] for t in ok], float)
    d, u = rose.freq_dv.shape
    kw = np.broadcast_to(np.median(kw_all, 0), (d, u, n)).copy()
    sg = np.broadcast_to(np.median(sg_all, 0), (d, u, n)).copy()
    find = rose.bin_of()
    for t in ok:
        ik = find(t["wind_direction_deg"], t["wind_speed_ms"])
        if ik is not None:
            kw[ik], sg[ik] = t["kw"], t["sigma0"]
    return kw, sg


def write_energy_report(cfg, table: pd.DataFrame, tasks: list[dict], work: Path,
                        seed: int = 0) -> pd.DataFrame:
    """AEP per strategy (MWh/yr) with the paired day-block interval; writes ``aep.csv``,
    ``aep.md`` and ``wind_rose.csv`` into ``work``."""
    from .synthesis import _model_farm

    model, farm = _model_farm(tasks[0])
    rose = table_rose(cfg, farm)
    yaw, missing = setpoints_from_table(table, rose, list(farm.names))
    kw, sg = bin_parameters(tasks, rose, farm.n_turbines)
    res = aep_table(model, farm, rose, yaw, kw, sg, n_boot=cfg.energy.bootstrap, seed=seed,
                    missing=missing).assign(model="casadi-wake")
    lines = energy_markdown(res, rose, farm)
    if cfg.farm.floris is not None:
        fl = floris_energy(cfg, farm, rose, yaw, missing)
        fc = floris_energy(cfg, farm, rose, yaw, missing, nodes=(1, 1)).assign(
            model="FLORIS (bin centres)")
        c = fc.set_index("strategy")
        lines += ["", f"The same set-points in FLORIS (its wake model from "
                  f"{Path(cfg.farm.floris).name}), in two conventions. **Bin quadrature**: "
                  f"the rose's bins at the same 5 x 3 Gauss nodes as this model's AEP (like "
                  f"for like): zero-yaw AEP {fl.aep_baseline_mwh.iloc[0]:,.0f} MWh/yr, free "
                  f"stream {fl.aep_free_stream_mwh.iloc[0]:,.0f} MWh/yr (here "
                  f"{res.aep_free_stream_mwh.iloc[0]:,.0f}), wake loss "
                  f"{fl.wake_loss_pct.iloc[0]:.2f} % (here {res.wake_loss_pct.iloc[0]:.2f} %). "
                  f"**Bin centres**: FLORIS's `get_farm_AEP` with each bin's frequency at its "
                  f"centre, the number FLORIS users quote: zero-yaw AEP "
                  f"{fc.aep_baseline_mwh.iloc[0]:,.0f} MWh/yr, wake loss "
                  f"{fc.wake_loss_pct.iloc[0]:.2f} %.",
                  "", md_table(pd.DataFrame(
                      [[r.strategy, f"{r.aep_mwh:,.0f}", f"{r.aep_gain_mwh:+,.1f}",
                        f"{r.aep_gain_pct:+.2f} %", f"{c.loc[r.strategy, 'aep_mwh']:,.0f}",
                        f"{c.loc[r.strategy, 'aep_gain_pct']:+.2f} %"]
                       for r in fl.itertuples()],
                      columns=["strategy", "AEP in FLORIS, bin quadrature (MWh/yr)",
                               "gain (MWh/yr)", "gain", "AEP in FLORIS at bin centres "
                               "(MWh/yr)", "gain at bin centres"]))]
        res = pd.concat([res, fl, fc], ignore_index=True)
    res.to_csv(work / "aep.csv", index=False)
    rose.to_csv(work / "wind_rose.csv")
    (work / "aep.md").write_text("\n".join(lines) + "\n")
    return res


def floris_energy(cfg, farm, rose: WindRose, yaw: dict, missing: dict,
                  nodes: tuple[int, int] = (5, 3)) -> pd.DataFrame:
    """The AEP of the table's set-points in FLORIS (``farm.floris``'s wake model and TI, or
    the rose's TI per bin) at ``nodes`` Gauss nodes per bin (``(1, 1)``: the bin centres),
    rows marked ``model = "FLORIS"``."""
    from ..bridges.floris import evaluate_in_floris, floris_model_for, quiet
    from .synthesis import floris_turbulence_intensity

    ti, _ = floris_turbulence_intensity(cfg)
    with quiet():
        fm = floris_model_for(farm, cfg.farm.floris, ti)
    res = evaluate_in_floris(yaw, fm, rose, names=list(farm.names),
                             turbulence_intensity=None if rose.ti_dv is not None else ti,
                             nodes=nodes)
    res["freq_without_setpoint"] = [missing.get(k, 0.0) for k in res.strategy]
    return res.assign(model="FLORIS")


def energy_markdown(res: pd.DataFrame, rose: WindRose, farm) -> list[str]:
    types = ", ".join(f"{t.name} ({t.rated_power_kw:.0f} kW)" for t in farm.turbine_types)
    if "model" in res:
        res = res[res.model == "casadi-wake"]
    rows = [[r.strategy, f"{r.aep_mwh:,.0f}", f"{r.aep_gain_mwh:+,.1f}",
             f"[{r.aep_gain_low_mwh:+,.1f}, {r.aep_gain_high_mwh:+,.1f}]"
             if np.isfinite(r.aep_gain_low_mwh) else "n/a", f"{r.aep_gain_pct:+.2f} %",
             f"{100 * r.freq_without_setpoint:.1f} %"] for r in res.itertuples()]
    return [f"Farm: {farm.n_turbines} x {types}. Wind rose: {rose.source}; "
            f"{100 * rose.outside:.1f} % of the record outside the table's speed bins "
            f"(counted at zero power). Zero-yaw AEP {res.aep_baseline_mwh.iloc[0]:,.0f} MWh/yr "
            f"(8,766 h/yr).", "",
            md_table(pd.DataFrame(rows, columns=[
                "strategy", "AEP (MWh/yr)", "AEP gain (MWh/yr)",
                "gain 5-95 % (MWh/yr, day bootstrap)", "gain", "rose freq. without set-point"]))]
