# %% [markdown]
# # Tutorial 4: from a FLORIS farm YAML to a table, its AEP and a df_opt for hycon
#
# A FLORIS user's path: a FLORIS v4 input file (here FLORIS's own GCH defaults with a 2 × 3
# layout of NREL 5 MW turbines, `examples/configs/floris_farm.yaml` in the repository) goes
# in; a robust yaw lookup table, its AEP in this model **and in FLORIS** at the same
# quadrature, and the `df_opt` file of FLORIS's yaw optimisers and of NREL hycon's
# `LookupBasedWakeSteeringController` come out. The last step loads that file in a
# `FlorisModel` built by FLORIS alone.
#
# Needs FLORIS (`pip install "casadi-wake[floris]"`; the `docs` and `test` extras include it).

# %%
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd


def repository_root(start: Path = Path.cwd()) -> Path:
    """The clone of casadi_wake this notebook runs in (it holds examples/configs/)."""
    for p in (start, *start.parents):
        if (p / "examples" / "configs" / "floris_farm.yaml").is_file():
            return p
    raise FileNotFoundError("run this tutorial inside a clone of the casadi_wake repository")


CONFIGS = repository_root() / "examples" / "configs"

# %% [markdown]
# ## The inputs
#
# Copy the FLORIS YAML and a wind rose (csv: `wind_direction_deg, wind_speed_ms, frequency`)
# into a working folder and write the table's configuration beside them. Paths in a config
# are relative to the config file. `[farm] floris = ...` takes the layout, the turbines, the
# turbulence intensity, the shear and the rotor grid from FLORIS, so the free stream is
# FLORIS's.

# %%
work = Path(tempfile.mkdtemp())
for name in ("floris_farm.yaml", "floris_rose.csv"):
    shutil.copy(CONFIGS / name, work / name)
(work / "table.toml").write_text("""seed = 0

[farm]
floris = "floris_farm.yaml"

[model]
power_exponent = 1.88        # the NREL 5 MW's yaw loss in FLORIS (cos^1.88)

[data]
source = "prescribed"        # wake parameters given; "calibration" fits them to SCADA
kw = 0.05
sigma0 = 0.25

[bins]
speeds_ms = [6.0, 8.0, 10.0]
speed_half_width_ms = 1.0
direction_step_deg = 10.0
direction_half_width_deg = 5.0

[table]
strategies = ["a0_det", "a5_det"]
yaw_bounds_deg = [-25.0, 25.0]

[energy]
wind_rose = "floris_rose.csv"
bootstrap = 0
""")
print((work / "table.toml").read_text())

# %% [markdown]
# ## The command
#
# `casadi-wake table` (here through `python -m casadi_wake`, the same program). It writes
# into `--out` only: a new folder becomes the command's own, and it refuses one holding
# files it did not write.

# %%
out = work / "floris_table"
cmd = [sys.executable, "-m", "casadi_wake", "-q", "table", "--config",
       str(work / "table.toml"), "--out", str(out), "--scheduler", "inprocess"]
run = subprocess.run(cmd, capture_output=True, text=True)
print(run.stdout[-2000:], run.stderr[-2000:])
assert run.returncode == 0
sorted(p.name for p in out.iterdir())

# %% [markdown]
# ## AEP in both models
#
# `aep.md` sets this model's AEP beside FLORIS's for the same set-points, at the same 5 × 3
# Gauss nodes per bin, with the free stream and the wake loss of each: a difference in the
# gain can be read as a difference in the wake loss, not in the free stream.

# %%
from IPython.display import Markdown  # noqa: E402  (a notebook renders it as a page)

Markdown((out / "aep.md").read_text())

# %% [markdown]
# ## The df_opt file
#
# `table_floris.csv` holds one complete `df_opt` per strategy: one row per direction and
# speed, ordered by direction then speed, `yaw_angles_opt` a JSON list in the farm's turbine
# order (FLORIS's), zero yaw and `setpoints_solved = False` where a bin had no set-point.
# A FLORIS or hycon user loads it like this:

# %%
df = pd.read_csv(out / "table_floris.csv")
df_opt = df[df.strategy == "a0_det"].reset_index(drop=True)
df_opt["yaw_angles_opt"] = [np.array(json.loads(s)) for s in df_opt.yaw_angles_opt]
df_opt[["wind_direction", "wind_speed", "turbulence_intensity", "yaw_angles_opt"]].head()

# %% [markdown]
# ## Run it in FLORIS
#
# A `FlorisModel` built from the same YAML by FLORIS alone, every row of the df_opt as one
# condition: the set-points' farm-power gain in FLORIS.

# %%
import floris

fm = floris.FlorisModel(str(work / "floris_farm.yaml"))
fm.set(wind_directions=df_opt.wind_direction.to_numpy(float),
       wind_speeds=df_opt.wind_speed.to_numpy(float),
       turbulence_intensities=df_opt.turbulence_intensity.to_numpy(float))
fm.run()
aligned_w = fm.get_farm_power()
fm.set(yaw_angles=np.vstack(df_opt.yaw_angles_opt.to_numpy()))
fm.run()
steered_w = fm.get_farm_power()
print(f"gain in FLORIS over the df_opt's rows (equal weights): "
      f"{100 * (steered_w.sum() / aligned_w.sum() - 1):+.2f} %")
pd.DataFrame({"wind_direction": df_opt.wind_direction, "wind_speed": df_opt.wind_speed,
              "gain_pct": 100 * (steered_w / aligned_w - 1)}).round(3)

# %% [markdown]
# hycon's `LookupBasedWakeSteeringController(interface, input_dict, df_yaw=df_opt)` takes the
# same frame (its ordering checks are `casadi_wake.bridges.floris.check_df_opt`).
