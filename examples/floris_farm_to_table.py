"""From a FLORIS farm YAML to a yaw lookup table, its AEP in both models, and the df_opt file
a FLORIS or hycon user loads -- the path of ``examples/configs/table_floris_farm.toml`` from
Python.

    python examples/floris_farm_to_table.py [--out floris_table] [--quick]

1. ``load_config`` reads the TOML (its paths are relative to the TOML's folder); its
   ``[farm] floris = "floris_farm.yaml"`` gives the layout, turbines, TI, shear and rotor grid.
2. ``synthesize_table`` solves every bin and writes ``table.csv``, ``table_floris.csv`` (one
   complete df_opt per strategy) and ``aep.md`` / ``aep.csv`` (AEP in this model and in
   FLORIS at the same quadrature, the free stream and the wake loss of each).
3. The df_opt is loaded back as a FLORIS user would (``json.loads`` of each row's angles), run
   in a ``FlorisModel`` built from the same YAML by FLORIS alone, and its power gain printed:
   the file is what FLORIS needs, in FLORIS's turbine order.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
CONFIG = HERE / "configs" / "table_floris_farm.toml"


def load_df_opt(path: Path, strategy: str) -> pd.DataFrame:
    """One strategy's df_opt from ``table_floris.csv``, the angles as arrays."""
    df = pd.read_csv(path)
    df = df[df.strategy == strategy].reset_index(drop=True)
    df["yaw_angles_opt"] = [np.array(json.loads(s)) for s in df.yaw_angles_opt]
    return df


def floris_power_gain(yaml_path: Path, df_opt: pd.DataFrame) -> float:
    """Farm power gain (%) in FLORIS of the df_opt's set-points over its rows (equal weights),
    FLORIS built from the YAML by FLORIS alone."""
    import floris

    fm = floris.FlorisModel(str(yaml_path))
    fm.set(wind_directions=df_opt.wind_direction.to_numpy(float),
           wind_speeds=df_opt.wind_speed.to_numpy(float),
           turbulence_intensities=df_opt.turbulence_intensity.to_numpy(float))
    fm.run()
    base = fm.get_farm_power().sum()
    fm.set(yaw_angles=np.vstack(df_opt.yaw_angles_opt.to_numpy()))
    fm.run()
    return 100.0 * (fm.get_farm_power().sum() / base - 1.0)


def main(argv=None) -> int:
    from casadi_wake.config.schema import load_config
    from casadi_wake.tables.run import synthesize_table

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="floris_table", help="output folder (this command's own)")
    ap.add_argument("--quick", action="store_true", help="one speed, few directions (smoke test)")
    ap.add_argument("--scheduler", default="inprocess", help="'inprocess', 'local' or an address")
    args = ap.parse_args(argv)
    cfg = load_config(CONFIG)
    if args.quick:
        cfg = cfg.replace(bins={"speeds_ms": [8.0], "directions_deg": [260.0, 270.0, 280.0]})
    out = Path(args.out)
    table = synthesize_table(cfg, out, scheduler=args.scheduler, progress=False,
                             resume=(out / "manifest.json").is_file())
    print(f"table: {len(table)} rows, strategies {', '.join(table.strategy.unique())}")
    print((out / "aep.md").read_text())
    for strategy in table.strategy.unique():
        df_opt = load_df_opt(out / "table_floris.csv", strategy)
        gain = floris_power_gain(HERE / "configs" / "floris_farm.yaml", df_opt)
        print(f"{strategy}: df_opt of {len(df_opt)} rows loaded in FLORIS; its set-points "
              f"gain {gain:+.2f} % of farm power over those rows (equal weights)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
