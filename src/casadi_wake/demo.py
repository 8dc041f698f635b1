"""The demo job: evaluate and plot the paper's LES layout (the README's first command)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .farm import WindFarm
from .metadata import write_metadata
from .model import LiftingLineModel
from .plotting import plot_flow_field

DEMO_CONFIG = dict(wind_direction_deg=270.0, wind_speed_ms=8.0, kw=0.07, sigma0=0.25,
                   steering_yaw_deg=[25.0, 20.0, 15.0, 0.0, 25.0, 20.0, 15.0, 0.0, 0.0])


def run_demo(out: Path) -> str:
    """Evaluate yaw-aligned and steered operation; write figures, a CSV and ``summary.md``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    farm = WindFarm.les_layout()
    model = LiftingLineModel()
    cfg = DEMO_CONFIG
    cases = {"aligned": np.zeros(farm.n_turbines), "steered": np.array(cfg["steering_yaw_deg"])}
    rows = []
    for case, yaw in cases.items():
        power = model.turbine_powers(farm, cfg["wind_direction_deg"], cfg["wind_speed_ms"], yaw,
                                     kw=cfg["kw"], sigma0=cfg["sigma0"])
        plot_flow_field(model, farm, cfg["wind_direction_deg"], yaw, out / f"flow_{case}.png",
                        kw=cfg["kw"], sigma0=cfg["sigma0"],
                        title=f"LES layout, {case}: farm power {power.sum():.3f}")
        rows += [dict(case=case, turbine=name, yaw_deg=g, power=p)
                 for name, g, p in zip(farm.names, yaw, power)]
    table = pd.DataFrame(rows)
    table.to_csv(out / "turbine_powers.csv", index=False)
    wide = table.pivot(index="turbine", columns="case", values="power").loc[list(farm.names)]
    total = wide.sum()
    lines = [
        "# casadi-wake demo",
        "",
        f"Paper LES layout ({farm.n_turbines} turbines, D = {farm.diameter_m:g} m), wind from "
        f"{cfg['wind_direction_deg']:g} deg at {cfg['wind_speed_ms']:g} m/s, kw = {cfg['kw']}, "
        f"sigma0 = {cfg['sigma0']}; powers normalised by a free-stream turbine's aligned power.",
        "",
        "| turbine | yaw steered (deg) | P aligned | P steered |",
        "|---|---|---|---|",
    ]
    for name, yaw in zip(farm.names, cases["steered"]):
        lines.append(f"| {name} | {yaw:g} | {wide.loc[name, 'aligned']:.4f} | "
                     f"{wide.loc[name, 'steered']:.4f} |")
    gain = 100.0 * (total["steered"] / total["aligned"] - 1.0)
    lines += [f"| **farm** | | **{total['aligned']:.4f}** | **{total['steered']:.4f}** "
              f"({gain:+.2f} %) |", "",
              "Figures: `flow_aligned.png`, `flow_steered.png`."]
    summary = "\n".join(lines) + "\n"
    (out / "summary.md").write_text(summary)
    write_metadata(out, config={"model": model.options(), **cfg})
    return summary
