# %% [markdown]
# # Tutorial 1: the model
#
# Evaluate a farm with the lifting-line yawed-wake model, check it against the reference
# numbers of the authors' code, look at the flow, take exact gradients, and solve robust
# set-points under yaw bounds and a yaw-rate limit with IPOPT.
#
# Units at every public boundary: metres, degrees, m/s. Powers of a farm without turbine
# curves are normalised by a free-stream turbine's zero-yaw power.

# %%
import numpy as np
import matplotlib.pyplot as plt

from casadi_wake import LiftingLineModel, ScenarioSet, WindFarm, solve_setpoints

# %% [markdown]
# ## Two turbines 7 D apart
#
# Positions are eastings and northings (m); the wind comes from 270° (a westerly), so the
# second turbine is 7 D straight downstream. Positive yaw is counter-clockwise seen from
# above and deflects the wake to the right, looking downstream.

# %%
D = 126.0
pair = WindFarm(x_m=[0.0, 7 * D], y_m=[0.0, 0.0], diameter_m=D)
model = LiftingLineModel(ct=0.75, power_exponent=2.5)
for yaw in ([0.0, 0.0], [20.0, 0.0]):
    p = model.turbine_powers(pair, wind_direction_deg=270.0, wind_speed_ms=8.0,
                             yaw_deg=yaw, kw=0.1, sigma0=0.25)
    print(f"yaw {yaw}: P = {np.round(p, 8)}")

# %% [markdown]
# The spec's reference values (from the authors' code, with an accurate quadrature of the
# deflection integral): at zero yaw `P2 = 0.54863005`; with the first turbine at 20°,
# `P1 = 0.85598182` (= cos^2.5 20°) and `P2 = 0.62499778`.

# %%
p20 = model.turbine_powers(pair, 270.0, 8.0, [20.0, 0.0], 0.1, 0.25)
assert abs(p20[0] - np.cos(np.deg2rad(20.0)) ** 2.5) < 1e-12
assert abs(p20[1] - 0.62499778) < 1e-7

# %% [markdown]
# ## Many conditions in one call
#
# Arrays of conditions evaluate S scenarios at once: direction and speed of shape `(S,)`, yaw
# of shape `(S, N)`; the result is `(S, N)`. Here the second turbine's power over a sweep of
# directions, aligned and with the first turbine yawed.

# %%
wd_s = np.linspace(255.0, 285.0, 121)
aligned_sn = model.turbine_powers(pair, wd_s, 8.0, np.zeros((wd_s.size, 2)), 0.05, 0.25)
yawed_sn = model.turbine_powers(pair, wd_s, 8.0, np.tile([20.0, 0.0], (wd_s.size, 1)), 0.05, 0.25)
fig, ax = plt.subplots(figsize=(6, 3.2))
ax.plot(wd_s, aligned_sn[:, 1], label="aligned")
ax.plot(wd_s, yawed_sn[:, 1], label="front turbine at +20°")
ax.set_xlabel("wind direction (deg)")
ax.set_ylabel("P2 / P free stream")
ax.legend()
fig.tight_layout()

# %% [markdown]
# ## The flow
#
# `hub_height_field` gives `u/U` on a grid (eastings and northings in metres) for a figure.

# %%
from casadi_wake.wake.flowfield import hub_height_field

row = WindFarm.grid(1, 3, 7.0, diameter_m=D)
fig, axes = plt.subplots(2, 1, figsize=(7, 4.5), sharex=True)
for ax, yaw in zip(axes, ([0.0, 0.0, 0.0], [25.0, 15.0, 0.0])):
    e_m, n_m, speed, _ = hub_height_field(model, row, 270.0, yaw, kw=0.05, sigma0=0.25)
    im = ax.pcolormesh(e_m, n_m, speed, shading="auto", cmap="Blues_r", vmin=0.5, vmax=1.0)
    ax.set_aspect("equal")
    ax.set_title(f"yaw {yaw} deg")
axes[-1].set_xlabel("easting (m)")
fig.colorbar(im, ax=axes, label="u / U")

# %% [markdown]
# ## Exact gradients
#
# The model is a CasADi graph, so the gradient of the farm power with respect to the yaw
# angles is exact (algorithmic differentiation), per degree. Check it against central
# differences.

# %%
yaw0 = np.array([15.0, 5.0, 0.0])
total, grad_n = model.farm_power_gradient(row, 270.0, 8.0, yaw0, 0.05, 0.25)
h = 1e-4
fd_n = np.array([(model.turbine_powers(row, 270.0, 8.0, yaw0 + h * e, 0.05, 0.25).sum()
                  - model.turbine_powers(row, 270.0, 8.0, yaw0 - h * e, 0.05, 0.25).sum())
                 / (2 * h) for e in np.eye(3)])
print("AD gradient (1/deg):", grad_n)
print("central differences:", fd_n)
assert np.allclose(grad_n, fd_n, rtol=1e-5, atol=1e-8)

# %% [markdown]
# ## Robust set-points with IPOPT
#
# Plan over ±5° of direction uncertainty (9 equal-weight nodes) under ±25° yaw bounds: the
# expected power is one CasADi expression over the scenarios, maximised by IPOPT.

# %%
scen = ScenarioSet.uniform_direction(half_width_deg=5.0, n=9)
det = solve_setpoints(model, row, 270.0, 8.0, kw=0.05, sigma0=0.25, yaw_bounds_deg=(-25, 25))
rob = solve_setpoints(model, row, 270.0, 8.0, kw=0.05, sigma0=0.25, scenarios=scen,
                      yaw_bounds_deg=(-25, 25))
print("deterministic:", np.round(det.yaw_deg, 2), det.status)
print("robust (±5°): ", np.round(rob.yaw_deg, 2), rob.status)

# %% [markdown]
# ## A horizon under a yaw-rate limit
#
# The wind veers from 260° to 280° over four 60-s steps. The nacelle position
# `φ = α − γ` may move by at most 0.3 °/s × 60 s = 18° per step, starting from nacelles at
# 260° (aligned with the first direction). IPOPT solves the whole horizon as one NLP; the
# rate constraint is active where the wind turns faster than the drive.

# %%
wd_k = np.array([260.0, 266.0, 273.0, 280.0])
hor = solve_setpoints(model, row, wd_k, 8.0, kw=0.05, sigma0=0.25,
                      scenarios=[scen] * wd_k.size, yaw_bounds_deg=(-25, 25),
                      dt_s=60.0, rate_limit_deg_s=0.3, nacelle_deg=260.0)
frame = hor.to_frame()
frame.head(12)

# %%
steps = np.abs(np.diff(np.vstack([np.full(3, 260.0), hor.nacelle_deg]), axis=0))
print(f"largest nacelle move per step (deg): {steps.max(1).round(3)} limit 18")
assert steps.max() <= 18.0 + 1e-6

fig, ax = plt.subplots(figsize=(6, 3))
for j in range(3):
    ax.plot(range(wd_k.size), hor.yaw_deg[:, j], marker="o", label=f"turbine {j}")
ax.set_xlabel("step (60 s)")
ax.set_ylabel("set-point γ (deg)")
ax.legend()
fig.tight_layout()
