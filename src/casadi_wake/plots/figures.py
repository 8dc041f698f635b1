"""Figures (matplotlib). Every figure is written to a file and closed; the backend is left to
the caller (a notebook keeps its inline figures; the command line sets Agg)."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy as np

from ..wake.flowfield import hub_height_field


def plot_flow_field(model, farm, wind_direction_deg, yaw_deg, path, kw=0.1, sigma0=0.25,
                    title=None) -> Path:
    """Write a hub-height ``u/U`` map with rotors drawn at their yaw angles; returns the path."""
    east, north, speed, out = hub_height_field(model, farm, wind_direction_deg, yaw_deg, kw,
                                               sigma0)
    d = farm.diameter_m
    fig, ax = plt.subplots(figsize=(9, 4.5), constrained_layout=True)
    mesh = ax.pcolormesh(east / d, north / d, speed, shading="auto", cmap="viridis",
                         vmin=min(0.3, float(speed.min())), vmax=1.0)
    fig.colorbar(mesh, ax=ax, label="u / U (hub height)")
    a = np.deg2rad(wind_direction_deg)
    yaw = np.deg2rad(np.asarray(yaw_deg, float))
    for i in range(farm.n_turbines):
        # positive yaw turns the rotor counter-clockwise seen from above, so the compass
        # heading the rotor faces is alpha - gamma; the rotor line is perpendicular to it
        heading = a - yaw[i]
        de, dn = np.cos(heading), -np.sin(heading)
        xe, yn = farm.x_m[i] / d, farm.y_m[i] / d
        ax.plot([xe - 0.5 * de, xe + 0.5 * de], [yn - 0.5 * dn, yn + 0.5 * dn], "w-", lw=2.5)
        unit = " kW" if farm.has_turbines else " P/P_free"
        ax.annotate(f"{farm.names[i]}\n{out['power'][0, i]:.3f}{unit}", (xe, yn),
                    textcoords="offset points", xytext=(4, 6), color="w", fontsize=7)
    ax.set_aspect("equal")
    ax.set_xlabel("easting / D")
    ax.set_ylabel("northing / D")
    ax.set_title(title or f"wind from {wind_direction_deg:g} deg")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_pair_fits(cal, out_dir, speed_ms: float = 7.0, window_deg: float = 30.0,
                   max_spacing_d: float = 10.5) -> list[Path]:
    """Paper Fig. 5 analogue per aligned pair: binned SCADA ``P_down / P_ref`` (mean +- std)
    against direction, the deterministic EnKF fit, and the band of the parameter scenarios."""
    from .._util.angles import wrap180
    from ..data.northing import aligned_pairs

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    b = cal.bins[cal.bins.wind_speed_ms == speed_ms]
    sc = cal.scenarios[cal.scenarios.wind_speed_ms == speed_ms] if len(cal.scenarios) else None
    for pr in aligned_pairs(cal.farm, max_spacing_d).itertuples():
        sel = b[(b.turbine == pr.down)
                & (np.abs(wrap180(b.wind_direction_deg - pr.bearing_deg)) <= window_deg)]
        if sel.empty:
            continue
        x = pr.bearing_deg + wrap180(sel.wind_direction_deg.to_numpy() - pr.bearing_deg)
        order = np.argsort(x)
        fig, ax = plt.subplots(figsize=(6, 3.6), constrained_layout=True)
        observed = sel.get("power_ratio_observed", sel.power_ratio_mean).to_numpy()
        ax.errorbar(x[order], observed[order],
                    yerr=sel.power_ratio_std.to_numpy()[order], fmt="ko", ms=4, capsize=2,
                    label="SCADA mean ± std")
        if not np.allclose(observed, sel.power_ratio_mean.to_numpy(), equal_nan=True):
            ax.plot(x[order], sel.power_ratio_mean.to_numpy()[order], "s", mfc="none",
                    color="C3", ms=5, label="target shrunk toward the pooled fit")
        ax.plot(x[order], sel.model_power_ratio.to_numpy()[order], "C0-", lw=2,
                label="EnKF deterministic fit")
        if sc is not None and len(sc):
            s = sc[sc.turbine == pr.down]
            band = s.groupby("wind_direction_deg").predicted.agg(["min", "max"]).reset_index()
            band = band[np.abs(wrap180(band.wind_direction_deg - pr.bearing_deg)) <= window_deg]
            bx = pr.bearing_deg + wrap180(band.wind_direction_deg.to_numpy() - pr.bearing_deg)
            o = np.argsort(bx)
            ax.fill_between(bx[o], band["min"].to_numpy()[o], band["max"].to_numpy()[o],
                            color="C0", alpha=0.25, label="9 parameter scenarios")
        ax.axvline(pr.bearing_deg, color="0.6", ls=":", lw=1)
        # the axis runs continuously through north; its labels are compass directions
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(
            lambda v, _: f"{v % 360:g}"))
        ax.set_xlabel("wind direction, northing-corrected (deg)")
        ax.set_ylabel(f"P({pr.down}) / P(ref)")
        ax.set_title(f"{pr.up} → {pr.down}, {pr.spacing_d:.2f} D, {speed_ms:g} ± 1 m/s",
                     fontsize=9)
        ax.legend(fontsize=7, loc="lower left")
        path = out_dir / f"pair_{pr.up}_{pr.down}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        paths.append(path)
    return paths


MAX_TABLE_TURBINES = 6   # turbines drawn per panel of the set-point figure


def plot_table(table, path, turbine=None, speed_ms=None) -> Path:
    """Paper Figs. 6-7 analogue as small multiples: one panel per strategy (in natural order:
    ``a0_det, a0_param, a2.5_det, ..., a10_param``) with the set-points of the steering
    turbines (those with the largest set-points, at most ``MAX_TABLE_TURBINES``, one
    colour each in every panel; or only ``turbine``) against direction at one speed (default:
    the middle table speed)."""
    from ..runs.messages import strategy_order

    t = table[table.status != "empty bin"]
    if t.empty:
        return Path(path)
    speeds = np.sort(t.wind_speed_ms.unique())
    if speed_ms is None:   # the middle speed (the lower middle one of an even count)
        speed_ms = float(speeds[(len(speeds) - 1) // 2])
    elif speed_ms not in speeds:
        raise ValueError(f"speed_ms {speed_ms:g} is not a table speed; speeds "
                         f"{', '.join(f'{x:g}' for x in speeds)}")
    t = t[t.wind_speed_ms == speed_ms]
    size = t.groupby("turbine").yaw_deg.apply(lambda y: np.nanmax(np.abs(y)))
    if turbine is not None:
        turbines = [turbine]
    else:
        steering = size[size > 0.5].sort_values(ascending=False)
        turbines = list(steering.index[:MAX_TABLE_TURBINES]) or [size.idxmax()]
    names = strategy_order(t.strategy)
    n = len(names)
    cols = min(n, 4)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols, 2.4 * rows), sharex=True,
                             sharey=True, constrained_layout=True, squeeze=False)
    for k, name in enumerate(names):
        ax = axes[k // cols, k % cols]
        g = t[t.strategy == name]
        for c, tb in enumerate(turbines):
            gt = g[g.turbine == tb].sort_values("wind_direction_deg")
            ax.plot(gt.wind_direction_deg, gt.yaw_deg, "-o" if name.endswith("_rate") else "-",
                    ms=2, lw=1.2, color=f"C{c % 10}", label=str(tb))
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_title(name, fontsize=8)
    axes[0, 0].legend(fontsize=6, loc="upper right", frameon=False,
                      title="turbine", title_fontsize=6)
    for k in range(n, rows * cols):
        axes[k // cols, k % cols].axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("wind direction (deg)", fontsize=8)
    for ax in axes[:, 0]:
        ax.set_ylabel("yaw set-point (deg)", fontsize=8)
    left = size.size - len(turbines)
    fig.suptitle(f"lookup tables at {speed_ms:g} m/s: set-points of "
                 + ", ".join(map(str, turbines))
                 + (f" (the {left} other turbines steer less)" if left and turbine is None
                    else ""), fontsize=9)
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_case_powers(res, path) -> Path:
    """Paper Fig. 9 analogue with paired intervals: each strategy's change of the farm power
    against yaw-aligned operation on the same test samples (%), with the 95 % interval of a
    block bootstrap over calendar days (10-min samples are correlated in time)."""
    import pandas as pd

    from .._util.statistics import block_bootstrap

    cols = [c for c in res.samples.columns if c.startswith("P_") and c != "P_aligned"]
    base = res.samples["P_aligned"].to_numpy(float)
    if "time" in res.samples:
        day = pd.to_datetime(res.samples["time"], utc=True).dt.floor("D").astype("int64")
    else:
        day = np.arange(base.size)
    stats = [block_bootstrap(res.samples[c].to_numpy(float) - base, np.asarray(day),
                             n_boot=1000, seed=0, scale=100.0 / base.mean()) for c in cols]
    means = np.array([s["mean"] for s in stats])
    lo = means - np.array([s["ci_low"] for s in stats])
    hi = np.array([s["ci_high"] for s in stats]) - means
    fig, ax = plt.subplots(figsize=(7, 3.6), constrained_layout=True)
    ax.errorbar(range(len(cols)), means, yerr=[lo, hi], fmt="o", color="C0", capsize=4)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xticks(range(len(cols)), [c[2:] for c in cols], rotation=30, fontsize=7)
    ax.set_ylabel("farm power change vs aligned (%)")
    ax.set_title(f"{res.name}: paired change on the same {res.n_samples} test samples, "
                 f"95 % day-block bootstrap", fontsize=9)
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_inflow(inflow, farm, path, hours: float = 3.0) -> Path:
    """Direction and speed at the first and last turbine over the first hours."""
    n = min(inflow.time_s.size, int(hours * 3600))
    t = inflow.time_s[:n] / 3600.0
    fig, ax = plt.subplots(2, 1, figsize=(8, 4.5), sharex=True, constrained_layout=True)
    for i in (0, farm.n_turbines - 1):
        ax[0].plot(t, (inflow.direction_deg_tn[:n, i] + 180) % 360 - 180, lw=0.6,
                   label=farm.names[i])
        ax[1].plot(t, inflow.speed_ms_tn[:n, i], lw=0.6, label=farm.names[i])
    ax[0].set_ylabel("direction (deg, ±180)")
    ax[1].set_ylabel("speed (m/s)")
    ax[1].set_xlabel("time (h)")
    ax[0].legend(fontsize=7)
    ax[0].set_title(f"inflow seed {inflow.seed}: direction sd {inflow.direction_deg_tn.std():.1f} "
                    f"deg, TI {inflow.speed_ms_tn.std() / inflow.speed_ms_tn.mean():.2f}",
                    fontsize=9)
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_setpoint_steps(results: dict, farm, path, kind: str) -> Path:
    """Paper Figs. 12-14 analogue: set-points of the front-row turbines vs update time."""
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.2), sharey=True, constrained_layout=True)
    drawn = []
    for ax, idx in zip(axes, range(3)):
        for j, (period, res) in enumerate(sorted(results.items())):
            if len(res.update_time_s) == 0:
                continue                  # no update in this run: nothing to draw or label
            ax.step(res.update_time_s / 3600.0, res.setpoints_kn[:, idx], where="post",
                    label=f"T = {period:g} min", color=f"C{j}")
            drawn.append(period)
        ax.set_title(f"{kind}: {farm.names[idx]}", fontsize=9)
        ax.set_xlabel("time (h)")
    axes[0].set_ylabel("yaw set-point (deg)")
    if drawn:
        axes[0].legend(fontsize=7)
    missing = sorted(set(results) - set(drawn))
    if missing:
        fig.suptitle("no update within the run for T = " + ", ".join(f"{p:g}" for p in missing)
                     + " min", fontsize=8)
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
