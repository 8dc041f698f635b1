"""Wind-farm layout (numpy only)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _validate as v


@dataclass(frozen=True)
class WindFarm:
    """Turbine positions and rotor diameter.

    Parameters
    ----------
    x_m, y_m : array-like, shape (N,), metres
        Easting and northing of each turbine hub.
    diameter_m : float, metres
        Rotor diameter (the same for every turbine).
    names : sequence of str, optional
        Turbine labels (default ``T0 ... T{N-1}``).
    """

    x_m: np.ndarray
    y_m: np.ndarray
    diameter_m: float
    names: tuple[str, ...] = field(default=())

    def __post_init__(self):
        x = v.finite_array("x_m", self.x_m, ndim=(0, 1)).reshape(-1)
        y = v.finite_array("y_m", self.y_m, ndim=(0, 1)).reshape(-1)
        if x.shape != y.shape:
            raise ValueError(f"x_m and y_m must have the same length, got {x.size} and {y.size}")
        if x.size == 0:
            raise ValueError("x_m must hold at least one turbine, got an empty array")
        d = v.finite_array("diameter_m", self.diameter_m, ndim=(0,))
        v.positive("diameter_m", d)
        names = tuple(self.names) if self.names else tuple(f"T{i}" for i in range(x.size))
        if len(names) != x.size:
            raise ValueError(f"names has {len(names)} entries but the farm has {x.size} turbines")
        if len(set(names)) != len(names):
            raise ValueError(f"names must be unique, got {names}")
        if x.size > 1:
            dist = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
            np.fill_diagonal(dist, np.inf)
            i, j = np.unravel_index(np.argmin(dist), dist.shape)
            if dist[i, j] < 0.5 * float(d):
                raise ValueError(
                    f"turbines {names[i]} and {names[j]} are {dist[i, j]:.3g} m apart, closer "
                    f"than half a diameter ({0.5 * float(d):.3g} m)")
        x.flags.writeable = False
        y.flags.writeable = False
        object.__setattr__(self, "x_m", x)
        object.__setattr__(self, "y_m", y)
        object.__setattr__(self, "diameter_m", float(d))
        object.__setattr__(self, "names", names)

    @property
    def n_turbines(self) -> int:
        return int(self.x_m.size)

    @classmethod
    def grid(cls, n_rows: int, n_cols: int, spacing_d: float, diameter_m: float = 126.0,
             spacing_cross_d: float | None = None) -> "WindFarm":
        """A rectangular grid: ``n_cols`` turbines along easting, ``n_rows`` along northing.

        ``spacing_d`` (rotor diameters) is the easting spacing, ``spacing_cross_d`` the northing
        spacing (default: the same).
        """
        if n_rows < 1 or n_cols < 1:
            raise ValueError(f"n_rows and n_cols must be >= 1, got {n_rows}, {n_cols}")
        sy = spacing_d if spacing_cross_d is None else spacing_cross_d
        ex, ny = np.meshgrid(np.arange(n_cols) * spacing_d, np.arange(n_rows) * sy)
        return cls(ex.ravel() * diameter_m, ny.ravel() * diameter_m, diameter_m)

    @classmethod
    def les_layout(cls, diameter_m: float = 126.0) -> "WindFarm":
        """The paper's LES layout as in the authors' source: two rows of four turbines 3 D apart
        (cross-stream), 6 D streamwise spacing, plus a yaw-aligned reference turbine ``R`` 6 D to
        the side of the first column. Wind from 270 deg runs along the rows."""
        cols = np.arange(4) * 6.0
        x = np.concatenate([cols, cols, [0.0]])
        y = np.concatenate([np.zeros(4), np.full(4, 3.0), [9.0]])
        names = tuple(f"T{i + 1}" for i in range(8)) + ("R",)
        return cls(x * diameter_m, y * diameter_m, diameter_m, names)
