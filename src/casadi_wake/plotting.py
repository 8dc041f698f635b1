"""Figures (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .flowfield import hub_height_field  # noqa: E402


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
        ax.annotate(f"{farm.names[i]}\nP={out['power'][0, i]:.3f}", (xe, yn),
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
