# %% [markdown]
# # Tutorial 5: the closed loop
#
# Does planning for uncertainty earn energy when the set-points drive an independent plant?
# The loop reads like its block diagram:
#
# inflow (1-s, turbulent) → plant (FLORIS) → window statistics → controller (filter +
# IPOPT) → rate-limited yaw drive → plant.
#
# The site runs one hour and one seed (quick mode); the study of
# `results/closed_loop/summary.md` is 10 seeds × 3 h × 3 turbulence intensities × 2 plants
# (`casadi-wake closed-loop`, about 80 minutes on 2 cores). `CASADI_WAKE_DOCS_FULL=1` runs 3 h
# and 3 seeds here.

# %%
import os
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.closedloop import (Controller, FlorisPlant, InflowSpec, generate_inflow,
                                    simulate)

FULL = os.environ.get("CASADI_WAKE_DOCS_FULL") == "1"
HOURS = 3.0 if FULL else 1.0

# %% [markdown]
# ## Farm, inflow and plant
#
# The paper's LES layout (a reference turbine R and the farm behind it) with FLORIS's NREL
# 5 MW rotor. The inflow: seeded 1-s direction and speed per turbine (OU processes, spatial
# coherence `exp(-d / 800 m)`, a slow drift of the mean direction) at 6 % turbulence. The
# plant is FLORIS with its GCH defaults at the same turbulence intensity: a plant no
# controller's model is.

# %%
farm = WindFarm.les_layout(125.88)
spec = InflowSpec(duration_s=int(HOURS * 3600), turbulence_intensity=0.06)
inflow = generate_inflow(farm, spec, seed=0)
plant = FlorisPlant(farm, turbulence_intensity=spec.turbulence_intensity)
ref = farm.names.index("R")
print(farm.names, "reference:", farm.names[ref])

fig, ax = plt.subplots(figsize=(7, 2.6))
ax.plot(inflow.time_s / 3600, inflow.farm_direction_deg, lw=0.5)
ax.set_xlabel("time (h)")
ax.set_ylabel("farm-mean direction (deg)")
fig.tight_layout()

# %% [markdown]
# ## Two controllers in the same inflow
#
# `aligned` keeps every turbine at zero misalignment (the nacelle follows the window-mean
# wind); `stochastic_parameters` is the package's robust controller: an ensemble Kalman
# filter over time tracks `kw` and the steering response from the turbines' window powers,
# and every T = 12.5 min IPOPT plans over the next window's direction scenarios × the
# filter's parameter scenarios under the 0.5 °/s yaw-rate limit. The controllers' model
# takes the plant turbine's yaw loss (`cos^1.88`).

# %%
model = LiftingLineModel(negative_kw="allow", power_exponent=plant.yaw_loss_exponent)
runs = {}
for kind in ("aligned", "stochastic_parameters"):
    ctl = Controller(kind, farm, model, ref, seed=0)
    runs[kind] = simulate(inflow, plant, ctl, period_min=12.5)
    print(f"{kind}: {runs[kind].wall_time_s:.1f} s of wall time")

gain = 100 * (runs["stochastic_parameters"].energy() / runs["aligned"].energy() - 1)
print(f"energy of the non-reference turbines, robust vs aligned: {gain:+.2f} %")

# %%
res = runs["stochastic_parameters"]
fig, ax = plt.subplots(figsize=(7, 3))
for j, name in enumerate(farm.names):
    if j != ref:
        ax.step(res.update_time_s / 3600, res.setpoints_kn[:, j], where="post", label=name)
ax.set_xlabel("time (h)")
ax.set_ylabel("set-point γ (deg)")
ax.legend(ncol=4, fontsize=7)
fig.tight_layout()

# %% [markdown]
# ## The paired study
#
# One run proves nothing: the gain of one hour of one inflow is mostly the inflow's luck.
# `run_study` pairs every controller against aligned **on the same inflow seeds** and
# reports the mean difference with its 95 % interval over seeds, beside FLORIS's own table
# controller (`floris_table`: `UncertainFlorisModel` + serial refine, read with hysteresis)
# and a clairvoyant `oracle` optimised in the plant itself (the upper bound). With fewer than
# 5 seeds it claims no significance.

# %%
from casadi_wake.closedloop.study import run_study

out = Path(tempfile.mkdtemp()) / "closed_loop"
study = run_study(out, dict(hours=HOURS, seeds=3 if FULL else 2, periods_min=[12.5],
                            controllers=["aligned", "stochastic_parameters", "floris_table"],
                            plant="floris", turbulence_intensity=0.06), progress=False)
paired = pd.read_csv(out / "paired.csv")
paired[(paired.metric == "energy") & (paired.versus == "aligned")][
    ["plant", "turbulence_intensity", "controller", "versus", "n_seeds", "diff_pct_mean",
     "diff_pct_ci_low", "diff_pct_ci_high"]]

# %% [markdown]
# `summary.md` states the judgement in words; `updates.csv` sets every update's predicted
# gain beside the gain it realised in the plant, the check that the filter eats signal, not
# noise:

# %%
updates = pd.read_csv(out / "updates.csv")
updates[["controller", "seed", "step", "predicted_gain_pct", "realised_gain_pct", "kw",
         "deflection_gain"]].head(8)
