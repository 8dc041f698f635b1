"""Wind-farm layout (numpy only)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._util import validate as v


@dataclass(frozen=True)
class WindFarm:
    """Turbine positions and rotor diameter.

    Parameters
    ----------
    x_m, y_m : array-like, shape (N,), metres
        Easting and northing of each turbine hub.
    diameter_m : float, metres
        Rotor diameter of every turbine of an abstract farm; with turbines of several rotor
        diameters, the reference length of the geometry (e.g. the first turbine's), each pair
        of turbines then being normalised by its own rotors (``diameter_n``).
    names : sequence of str, optional
        Turbine labels (default ``T0 ... T{N-1}``).
    turbines : Turbine, or sequence of N Turbines, optional
        Power and thrust curves (``Turbine``). Without them the farm
        is abstract: constant ``Ct`` and powers normalised by a free-stream turbine (the
        paper's mode). Types may be mixed, with different rotor diameters too (each wake is
        its own rotor's, in its diameters, and is averaged over the rotor it meets:
        ``mixed_diameter_pairs``); when they share one diameter it
        must equal ``diameter_m``.
    """

    x_m: np.ndarray
    y_m: np.ndarray
    diameter_m: float
    names: tuple[str, ...] = field(default=())
    turbines: tuple = field(default=())

    def __repr__(self) -> str:
        """One line: the size, rotor, extent and turbine types (not every curve point)."""
        kinds = ", ".join(sorted({t.name for t in self.turbines})) or "abstract (constant Ct)"
        return (f"WindFarm({self.n_turbines} turbines, D = {self.diameter_m:g} m, "
                f"x {self.x_m.min():g}..{self.x_m.max():g} m, y {self.y_m.min():g}.."
                f"{self.y_m.max():g} m, turbines: {kinds})")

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
        turbines = _turbines(self.turbines, x.size, float(d), names)
        object.__setattr__(self, "turbines", turbines)
        types: list = []
        for t in turbines:
            if t not in types:
                types.append(t)
        # derived once: graphs and solver caches look them up on every evaluation
        object.__setattr__(self, "_types", tuple(types))
        object.__setattr__(self, "_type_index", tuple(types.index(t) for t in turbines))
        x.flags.writeable = False
        y.flags.writeable = False
        object.__setattr__(self, "x_m", x)
        object.__setattr__(self, "y_m", y)
        object.__setattr__(self, "diameter_m", float(d))
        object.__setattr__(self, "names", names)

    @property
    def n_turbines(self) -> int:
        return int(self.x_m.size)

    @property
    def has_turbines(self) -> bool:
        """Whether the farm carries power/thrust curves (else: the abstract, normalised mode)."""
        return bool(self.turbines)

    @property
    def turbine_types(self) -> tuple:
        """The distinct turbine types, in order of first appearance (empty if abstract)."""
        return self._types

    @property
    def type_index(self) -> np.ndarray:
        """(N,) index into ``turbine_types`` of each turbine (empty if abstract)."""
        return np.array(self._type_index, int)

    @property
    def power_scale_kw(self) -> float:
        """The graph's power unit in kW: the largest rated power (1.0 for an abstract farm,
        whose powers are normalised by a free-stream turbine)."""
        return max((t.rated_power_kw for t in self.turbine_types), default=1.0)

    @property
    def diameter_n(self) -> np.ndarray:
        """(N,) m: each turbine's rotor diameter (``diameter_m`` for an abstract farm)."""
        if not self.turbines:
            return np.full(self.n_turbines, self.diameter_m)
        return np.array([t.rotor_diameter_m for t in self.turbines], float)

    @property
    def mixed_diameters(self) -> bool:
        """Whether the turbines' rotor diameters differ."""
        return bool(self.turbines) and len({t.rotor_diameter_m for t in self.turbines}) > 1

    @property
    def reference_height_m(self) -> float | None:
        """Height (m) at which the free-stream speed ``U`` is given: the turbines' common hub
        height, or the mean of their hub heights when they differ (``
        floris_model_for`` sets FLORIS's ``reference_wind_height`` to the same); None for an
        abstract farm."""
        if not self.turbines:
            return None
        h = np.unique([t.hub_height_m for t in self.turbines])
        return float(h[0]) if h.size == 1 else float(np.mean([t.hub_height_m
                                                              for t in self.turbines]))

    @property
    def turbine_key(self) -> tuple:
        """What a graph built for this farm depends on beyond its size."""
        return (tuple(t.key for t in self._types), self._type_index)

    def with_turbines(self, turbines) -> "WindFarm":
        """The same layout with ``turbines`` (one Turbine, or N of them)."""
        return WindFarm(self.x_m, self.y_m, self.diameter_m, self.names, turbines)

    @classmethod
    def grid(cls, n_rows: int, n_cols: int, spacing_d: float, diameter_m: float = 126.0,
             spacing_cross_d: float | None = None, turbine=None) -> "WindFarm":
        """A rectangular grid: ``n_cols`` turbines along easting, ``n_rows`` along northing.

        ``spacing_d`` (rotor diameters) is the easting spacing, ``spacing_cross_d`` the northing
        spacing (default: the same).
        """
        if n_rows < 1 or n_cols < 1:
            raise ValueError(f"n_rows and n_cols must be >= 1, got {n_rows}, {n_cols}")
        sy = spacing_d if spacing_cross_d is None else spacing_cross_d
        if turbine is not None:
            diameter_m = turbine.rotor_diameter_m
        ex, ny = np.meshgrid(np.arange(n_cols) * spacing_d, np.arange(n_rows) * sy)
        return cls(ex.ravel() * diameter_m, ny.ravel() * diameter_m, diameter_m,
                   turbines=() if turbine is None else turbine)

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


def _turbines(turbines, n: int, diameter_m: float, names) -> tuple:
    from .turbine import Turbine

    if turbines is None or (isinstance(turbines, (tuple, list)) and len(turbines) == 0):
        return ()
    if isinstance(turbines, Turbine):
        turbines = (turbines,) * n
    turbines = tuple(turbines)
    if len(turbines) != n:
        raise ValueError(f"turbines has {len(turbines)} entries but the farm has {n} turbines")
    for name, t in zip(names, turbines):
        if not isinstance(t, Turbine):
            raise ValueError(f"turbines: entry for {name} is {type(t).__name__}, not a Turbine")
    sizes = {t.rotor_diameter_m for t in turbines}
    if len(sizes) == 1 and abs(turbines[0].rotor_diameter_m - diameter_m) > 1e-9 * diameter_m:
        raise ValueError(
            f"the turbines have rotor diameter {turbines[0].rotor_diameter_m:g} m but the "
            f"farm's diameter_m is {diameter_m:g} m (give the turbines' diameter)")
    return turbines
