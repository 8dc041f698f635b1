# %% [markdown]
# # Tutorial 3: lookup tables and AEP for La Haute Borne
#
# Robust yaw lookup tables for the four MM82 turbines of La Haute Borne, calibrated on the
# shipped January–August 2014 SCADA, and the annual energy they gain with the empirical
# power curve and the SCADA wind rose. This is what `casadi-wake table --config FILE --out
# DIR` does; here the same configuration is written as a Python dict.
#
# Quick mode (the site's build): two speed bins and the directions within 15° of a wake;
# `CASADI_WAKE_DOCS_FULL=1` solves 5–15 m/s over the whole compass.

# %%
import os
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from casadi_wake.config.schema import load_config
from casadi_wake.tables import LookupTable, synthesize_table

FULL = os.environ.get("CASADI_WAKE_DOCS_FULL") == "1"

# %% [markdown]
# ## The configuration
#
# `farm.turbine = "empirical"` builds the MM82's power curve from the SCADA by the method of
# bins (IEC 61400-12-1), with a stated thrust assumption (SCADA has none). The parameter
# scenarios come from the calibration on `data.time_range`. `energy.wind_rose = "scada"`
# turns the same period into a wind rose for the AEP. Every key is checked before any work
# (see the configuration reference); a typo is a one-line error naming it.

# %%
bins = {"speeds_ms": [5.0, 7.0, 9.0, 11.0, 13.0, 15.0] if FULL else [7.0, 9.0],
        "speed_half_width_ms": 1.0, "direction_step_deg": 5.0}
if not FULL:
    bins["directions_deg"] = [float(d) for d in (*range(140, 180, 5), *range(320, 360, 5))]
config = {
    "seed": 0,
    "farm": {"layout": "la_haute_borne", "turbine": "empirical"},
    "model": {"power_exponent": 2.0, "negative_kw": "allow"},
    "data": {"source": "calibration", "time_range": ["2014-01-01", "2014-09-01"],
             "n_scenarios": 9},
    "bins": bins,
    "table": {"strategies": ["a0_det", "a0_param", "a5_param"],
              "yaw_bounds_deg": [-25.0, 25.0]},
    "energy": {"wind_rose": "scada", "bootstrap": 100},
}
cfg = load_config(config)
try:
    load_config({**config, "table": {"strategies": ["a0_det"], "yaw_bound_deg": [-25, 25]}})
except Exception as err:       # a ConfigError: one line, the key path, before any work
    print(err)

# %% [markdown]
# ## Solve the table
#
# Every bin and strategy is one IPOPT solve of the expected power over the bin's scenarios
# (direction nodes × parameter scenarios × yaw-error nodes), each bin warm-started from its
# direction neighbour. `scheduler="inprocess"` runs here; the default is a Dask
# `LocalCluster`. The folder is the command's own: it writes `table.csv`, `table.parquet`,
# `aep.csv`, `aep.md`, the figure and `metadata.json`.

# %%
out = Path(tempfile.mkdtemp()) / "lhb_table"
table = synthesize_table(cfg, out, scheduler="inprocess", progress=False)
sorted(p.name for p in out.iterdir())

# %%
table.head()

# %% [markdown]
# ## The set-points
#
# Set-points against direction at 7 m/s for each turbine: the deterministic table
# (`a0_det`), over the EnKF parameter scenarios (`a0_param`), and over ±5° of direction
# uncertainty as well (`a5_param`). Wider uncertainty flattens the sign flip where the wind
# crosses a wake.

# %%
seven = table[table.wind_speed_ms == 7.0]
turbines = list(seven.turbine.unique())
fig, axes = plt.subplots(1, len(turbines), figsize=(3 * len(turbines), 2.8), sharey=True)
for ax, t in zip(axes, turbines):
    for strategy, g in seven[seven.turbine == t].groupby("strategy"):
        ax.plot(g.wind_direction_deg, g.yaw_deg, marker=".", label=strategy)
    ax.set_title(t)
    ax.set_xlabel("direction (deg)")
axes[0].set_ylabel("set-point γ (deg)")
axes[0].legend(fontsize=8)
fig.tight_layout()

# %% [markdown]
# ## AEP
#
# `aep.csv` holds the AEP and its gain per strategy in MWh/yr (8,766 h), with a day-block
# bootstrap interval over the wind rose. Rose frequency outside the table's bins counts at
# zero power (in quick mode that is most of the rose: the gains are of the waked sectors).

# %%
pd.read_csv(out / "aep.csv")[["strategy", "aep_mwh", "aep_gain_mwh", "aep_gain_low_mwh",
                              "aep_gain_high_mwh", "aep_gain_pct", "freq_without_setpoint"]]

# %% [markdown]
# ## The table as a controller
#
# `LookupTable` interpolates a strategy's set-points, circular in direction and linear in
# speed; this is what a supervisory controller would call every few minutes.

# %%
lut = LookupTable(table, "a0_param", turbines)
wd_s = np.array([150.0, 152.5, 340.0])
ws_s = np.array([7.0, 8.0, 9.0])
pd.DataFrame(lut.setpoints(wd_s, ws_s), columns=turbines, index=wd_s).round(2)
