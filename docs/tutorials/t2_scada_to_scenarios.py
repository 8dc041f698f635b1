# %% [markdown]
# # Tutorial 2: from SCADA to parameter scenarios
#
# The data path of the paper on real SCADA: the shipped La Haute Borne 2014 10-min data
# (ENGIE's open data, Open Licence 2.0; see the data README) → quality control → northing
# calibration → bins → EnKF parameter scenarios (and an MCMC posterior) → an out-of-sample
# check of the calibration with `validate`.
#
# The site builds this page in a quick mode (one speed bin); set `CASADI_WAKE_DOCS_FULL=1`
# for the three speed bins of the command-line defaults.

# %%
import os

import matplotlib.pyplot as plt
import numpy as np

from casadi_wake.estimation.calibration import calibrate, utility_model
from casadi_wake.data.binning import BinSpec, bin_scada
from casadi_wake.data.prepare import prepare_scada
from casadi_wake.data.scada import read_layout

FULL = os.environ.get("CASADI_WAKE_DOCS_FULL") == "1"
SPEEDS_MS = (5.0, 7.0, 9.0) if FULL else (7.0,)
TRAIN = ("2014-01-01", "2014-09-01")
TEST = ("2014-09-01", "2015-01-01")

# %% [markdown]
# ## The farm and the raw data
#
# `read_layout()` with no argument reads the shipped layout: four Senvion MM82 turbines
# (82 m rotors), positions in metres (easting, northing).

# %%
layout_table, farm = read_layout()
layout_table

# %% [markdown]
# ## Quality control and northing
#
# `prepare_scada` reads the period, removes NaN, non-positive power, pitched or stopped
# samples and stuck sensors (every removed row counted under its first reason), and
# calibrates each turbine's nacelle direction per month: relative offsets to a reference
# turbine, and the absolute offset of the frame from the wake dips of the aligned pairs.

# %%
prep = prepare_scada(None, farm, layout_table, time_range=TRAIN)
print(f"{len(prep.clean)} clean rows; removed by reason:")
prep.report.counts()

# %%
prep.offsets.head(8)

# %% [markdown]
# ## Bins
#
# Speed ±1 m/s × direction ±2.5°; in every bin the power ratio `P_j / P_ref` to the most
# upstream turbine, with its standard deviation and the bin's condition distributions.

# %%
binned = bin_scada(prep.clean, farm, BinSpec(speed_centres_ms=SPEEDS_MS),
                   direction_column=prep.direction_column)
binned.power.head()

# %% [markdown]
# ## EnKF parameter scenarios
#
# `calibrate` runs the whole chain; each bin gets `n_scenarios` parameter scenarios
# `(kw, sigma0)` per turbine with masses, from the EnKF run against the bin's mean ratios
# shifted by `z σ_P`, `z ∈ linspace(−1, 1, 9)`. Bin targets are first shrunk toward a
# per-turbine pooled fit (k = 30 samples), and the vane means of turbines with a significant
# static misalignment are corrected: the choices `validate` made by cross-validation.

# %%
cal = calibrate(time_range=TRAIN, spec=BinSpec(speed_centres_ms=SPEEDS_MS), n_scenarios=9,
                seed=0)
print(cal.timings)
cal.misalignment

# %% [markdown]
# The measured and the fitted wake dips of one pair: R80721 behind R80711 (about 10 D to
# the north-north-west). The band is the 10-90 % range of the parameter scenarios'
# predictions, weighted by their masses.

# %%
down = "R80721"
b = cal.bins[(cal.bins.turbine == down) & (cal.bins.wind_speed_ms == 7.0)]
b = b.sort_values("wind_direction_deg")
s = cal.scenarios[(cal.scenarios.turbine == down) & (cal.scenarios.wind_speed_ms == 7.0)]


def weighted_quantile(g, q):
    order = np.argsort(g.predicted.to_numpy())
    cum = np.cumsum(g.weight.to_numpy()[order])
    return g.predicted.to_numpy()[order][np.searchsorted(cum, q * cum[-1])]


band = s.groupby("wind_direction_deg").apply(
    lambda g: (weighted_quantile(g, 0.1), weighted_quantile(g, 0.9)), include_groups=False)
fig, ax = plt.subplots(figsize=(7, 3.2))
ax.errorbar(b.wind_direction_deg, b.power_ratio_mean, yerr=b.power_ratio_std / np.sqrt(b.n),
            fmt="o", ms=3, label="SCADA mean ± SE")
ax.plot(b.wind_direction_deg, b.model_power_ratio, label="deterministic fit")
ax.fill_between(band.index, [v[0] for v in band], [v[1] for v in band], alpha=0.3,
                label="scenarios 10-90 %")
ax.set_xlabel("wind direction (deg, northing-corrected)")
ax.set_ylabel(f"P {down} / P ref")
ax.legend(fontsize=8)
fig.tight_layout()

# %% [markdown]
# One bin's scenarios as a `ScenarioSet`, the input of the optimiser: `estimate_parameters`
# is the EnKF of a single bin.

# %%
from casadi_wake import estimate_parameters

waked = b[b.fit_status != "no wake"]
row = waked.iloc[len(waked) // 2]
one = cal.bins[(cal.bins.wind_speed_ms == row.wind_speed_ms)
               & (cal.bins.wind_direction_deg == row.wind_direction_deg)]
one = one.set_index("turbine").loc[list(farm.names)]
print(f"bin {row.wind_direction_deg:g} deg, {row.wind_speed_ms:g} m/s, reference "
      f"{one.reference.iloc[0]}")
est = estimate_parameters(utility_model(), farm, wind_direction_deg=row.wind_direction_deg,
                          wind_speed_ms=row.wind_speed_ms, yaw_deg=one.yaw_mean_deg.to_numpy(),
                          power_mean=one.power_ratio_mean.to_numpy(),
                          power_std=one.power_ratio_std.to_numpy(), n_scenarios=9, seed=0)
print("scenario masses:", np.round(est.weights, 3))
print("kw of each scenario (rows) and turbine (columns):")
print(np.round(est.kw, 3))
scenario_set = est.scenario_set()          # the input of solve_setpoints
len(scenario_set.weights)

# %% [markdown]
# ## Does the calibration predict? `validate`
#
# Train on January–August, predict the September–December bins' mean ratios with their own
# conditions, and score every method's **predictive distribution**: coverage of the 50, 80
# and 90 % intervals and the CRPS, beside the RMSE. The method is chosen by cross-validated
# CRPS on the training period only. `posterior` is the MCMC posterior (emcee) of farm-wide
# `kw`, `sigma0` and a model-inadequacy term.

# %%
from casadi_wake.skill import validate

methods = ["persistence", "no wake", "shrunk k=30", "posterior"]
if FULL:
    methods += ["per-bin EnKF", "shrunk k=100"]
val = validate(train=TRAIN, test=TEST, methods=methods, folds=2, floris=False,
               speeds_ms=SPEEDS_MS, seed=0)
print(f"chosen by cross-validation: {val.chosen}")
pooled = val.scores[val.scores.up == "all"]
pooled[["method", "n_cells", "rmse", "coverage_50", "coverage_80", "coverage_90", "crps"]]

# %% [markdown]
# A calibrated 80 % interval covers about 80 % of the test cells; the CRPS rewards sharp
# distributions that are also calibrated. The PIT histogram of a calibrated method is flat.

# %%
cells = val.cells
fig, axes = plt.subplots(1, len(methods), figsize=(2.6 * len(methods), 2.6), sharey=True)
for ax, m in zip(axes, methods):
    ax.hist(cells[cells.method == m].pit.dropna(), bins=np.linspace(0, 1, 6))
    ax.set_title(m, fontsize=9)
    ax.set_xlabel("PIT")
fig.tight_layout()
