"""Turbines with power and thrust curves (numpy/scipy only; FLORIS not required).

A ``Turbine`` holds a rotor diameter, a hub height and tabulated curves over wind speed:
power ``P(U)`` (kW) and thrust coefficient ``Ct(U)``. Inside the CasADi graph both are
evaluated at each turbine's rotor-effective speed through a monotone piecewise-cubic Hermite
interpolant (PCHIP, Fritsch-Carlson): it passes through every tabulated point, never overshoots
the table (so power stays within [0, rated]), and is C1, so gradients are exact and continuous.
Outside the table the end values hold.

Loaders: ``Turbine.from_floris_yaml`` (a FLORIS v4 turbine-library YAML, read with pyyaml),
``Turbine.from_csv`` (columns ``wind_speed_ms, power_kw, thrust_coefficient``) and
``casadi_wake.data.power_curve.empirical_turbine`` (SCADA, method of bins).

The lifting-line induction ``a = (1 - sqrt(1 - Ct cos^2 gamma)) / 2`` needs ``Ct < 1``: inside
the model (``Turbine.thrust_curve``, ``Turbine.ct``) tabulated values above
``CT_MAX`` (e.g. the NREL 5 MW's 1.13 at 3 m/s) are capped there, and the cap is reported in
``Turbine.notes``. The table itself (``Turbine.thrust_coefficient``) is kept as given,
so a turbine exported to FLORIS is the turbine that was read. The FLORIS fields the model does
not use (yaw- and tilt-loss exponents, reference air density and tilt, operation model, TSR)
are carried too, so a FLORIS turbine round-trips whole.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from .._util import validate as v

CT_MAX = 0.96
INTERPOLATIONS = ("pchip", "linear")


@dataclass(frozen=True)
class Curve:
    """A PCHIP interpolant as plain tuples (hashable; what the graph is built from).

    ``knots`` (K,) m/s; ``coefficients`` (K-1, 4): on ``[k_i, k_{i+1}]`` the value is
    ``c0 + c1 t + c2 t^2 + c3 t^3`` with ``t = U - k_i``.
    """

    knots: tuple
    coefficients: tuple

    @classmethod
    def pchip(cls, x, y) -> "Curve":
        from scipy.interpolate import PchipInterpolator

        x, y = np.asarray(x, float), np.asarray(y, float)
        if x.size == 1:  # a constant
            x, y = np.array([x[0], x[0] + 1.0]), np.array([y[0], y[0]])
        c = PchipInterpolator(x, y).c          # (4, K-1), highest power first
        return cls(tuple(x.tolist()), tuple(map(tuple, c[::-1].T.tolist())))

    @classmethod
    def linear(cls, x, y, corner_ms: float = 0.05) -> "Curve":
        """The piecewise-linear interpolant of a table (FLORIS's reading of a turbine table) as
        a C1 PCHIP: PCHIP reproduces straight runs exactly, so knots are added ``corner_ms``
        either side of every interior corner (at most a quarter of its intervals) and the
        curve differs from the linear one only within them."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        if x.size < 3:
            return cls.pchip(x, y)
        slope = np.diff(y) / np.diff(x)
        pts = [x]
        for i in range(1, x.size - 1):
            if abs(slope[i] - slope[i - 1]) <= 1e-12 * max(1.0, abs(slope[i]), abs(slope[i - 1])):
                continue
            h = min(corner_ms, 0.25 * (x[i] - x[i - 1]), 0.25 * (x[i + 1] - x[i]))
            pts.append(np.array([x[i] - h, x[i] + h]))
        xs = np.unique(np.concatenate(pts))
        return cls.pchip(xs, np.interp(xs, x, y))

    def __call__(self, u) -> np.ndarray:
        """Numeric value at speeds ``u`` (m/s, any shape), end values outside the table."""
        k = np.asarray(self.knots)
        c = np.asarray(self.coefficients)
        u = np.clip(np.asarray(u, float), k[0], k[-1])
        i = np.clip(np.searchsorted(k, u, side="right") - 1, 0, k.size - 2)
        t = u - k[i]
        return c[i, 0] + t * (c[i, 1] + t * (c[i, 2] + t * c[i, 3]))

    def of_scaled_speed(self, factor: float) -> "Curve":
        """The curve ``u -> self(factor * u)``, exactly (knots divided by ``factor``, the
        coefficient of ``t^m`` multiplied by ``factor^m``); ``factor = 1`` returns ``self``."""
        c = float(factor)
        if c == 1.0:
            return self
        if not c > 0:
            raise ValueError(f"a speed factor must be > 0, got {c!r}")
        knots = tuple(k / c for k in self.knots)
        coefficients = tuple(tuple(a * c ** m for m, a in enumerate(row))
                             for row in self.coefficients)
        return Curve(knots, coefficients)


def rotor_speed_factor(rotor_diameter_m: float, hub_height_m: float, shear_exponent: float,
                       rotor_points: int, reference_height_m: float) -> float:
    """A rotor's effective speed per unit speed at ``reference_height_m`` (m) in a power-law
    shear profile ``U(z) = U_ref (z / z_ref)^alpha``, averaged as FLORIS 4 averages a rotor:
    the cubic mean over its ``rotor_points`` x ``rotor_points`` grid of points, which spans
    +-D/4 about the hub (FLORIS's ``TurbineGrid``, radius ratio 0.5; one point: the hub).
    Across the rotor the profile is uniform, so only the heights count. NREL 5 MW at
    ``alpha = 0.12``, 3 x 3 points, ``z_ref`` = hub height: 0.99670.
    """
    n = int(rotor_points)
    if n < 1:
        raise ValueError(f"rotor_points must be >= 1, got {rotor_points!r}")
    dz = (np.linspace(-0.25, 0.25, n) if n > 1 else np.zeros(1)) * float(rotor_diameter_m)
    z = float(hub_height_m) + dz
    if np.any(z <= 0):
        raise ValueError(f"rotor points of a {rotor_diameter_m:g} m rotor at hub height "
                         f"{hub_height_m:g} m reach below the ground")
    u = (z / float(reference_height_m)) ** float(shear_exponent)
    return float(np.cbrt(np.mean(u ** 3)))


@dataclass(frozen=True)
class Turbine:
    """A turbine type.

    Parameters
    ----------
    name : str
    rotor_diameter_m, hub_height_m : float, metres (the hub height is carried for FLORIS and
        reports; the lifting-line model is two-dimensional and does not use it)
    wind_speed_ms : array (K,), m/s, strictly increasing
    power_kw : array (K,), kW, >= 0: electrical power at zero yaw
    thrust_coefficient : array (K,), >= 0
    notes : tuple of str, provenance and assumptions (shown in reports)
    cosine_loss_exponent_yaw, cosine_loss_exponent_tilt : float, FLORIS's ``cos^p`` power
        loss exponents (carried for FLORIS; the model's own yaw loss is its
        ``power_exponent``)
    ref_air_density : float, kg/m^3, the density the power table is for (FLORIS scales power
        by the flow's density against it)
    ref_tilt : float, deg; operation_model : str (FLORIS's, e.g. ``"cosine-loss"``); tsr : float
    interpolation : {"pchip", "linear"}, how the tables are read between their speeds:
        ``"pchip"`` (smooth through the points; default) or ``"linear"`` (FLORIS's reading,
        the default of turbines loaded from FLORIS: ``Curve.linear``)
    """

    name: str
    rotor_diameter_m: float
    hub_height_m: float
    wind_speed_ms: tuple
    power_kw: tuple
    thrust_coefficient: tuple
    notes: tuple = field(default=())
    cosine_loss_exponent_yaw: float = 1.88
    cosine_loss_exponent_tilt: float = 1.88
    ref_air_density: float = 1.225
    ref_tilt: float = 0.0
    operation_model: str = "cosine-loss"
    tsr: float = 8.0
    interpolation: str = "pchip"

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        d = float(v.positive("rotor_diameter_m", v.finite_array("rotor_diameter_m",
                                                                 self.rotor_diameter_m, ndim=(0,))))
        h = float(v.positive("hub_height_m", v.finite_array("hub_height_m", self.hub_height_m,
                                                             ndim=(0,))))
        u = v.finite_array("wind_speed_ms", self.wind_speed_ms, ndim=(1,))
        p = v.finite_array("power_kw", self.power_kw, ndim=(1,))
        ct = v.finite_array("thrust_coefficient", self.thrust_coefficient, ndim=(1,))
        if u.size < 2:
            raise ValueError(f"wind_speed_ms needs at least 2 speeds, got {u.tolist()}")
        if p.shape != u.shape or ct.shape != u.shape:
            raise ValueError(f"power_kw ({p.size}) and thrust_coefficient ({ct.size}) need one "
                             f"value per wind_speed_ms ({u.size})")
        if np.any(np.diff(u) <= 0):
            i = int(np.argmax(np.diff(u) <= 0))
            raise ValueError(f"wind_speed_ms must increase strictly, got {u[i]:g} then "
                             f"{u[i + 1]:g}")
        if np.any(u < 0):
            raise ValueError(f"wind_speed_ms must be >= 0, got {u[u < 0][0]:g}")
        if np.any(p < 0):
            raise ValueError(f"power_kw must be >= 0, got {p[p < 0][0]:g}")
        if np.any(ct < 0):
            raise ValueError(f"thrust_coefficient must be >= 0, got {ct[ct < 0][0]:g}")
        if not np.any(p > 0):
            raise ValueError(f"power_kw of turbine {self.name!r} is zero at every speed")
        notes = tuple(self.notes)
        cap = (f"thrust coefficients above {CT_MAX} (max {ct.max():.3g}, at "
               f"{u[ct > CT_MAX].min():g}-{u[ct > CT_MAX].max():g} m/s) capped at {CT_MAX} "
               f"inside the model (the lifting-line induction needs Ct < 1); the table is "
               f"kept as given") if np.any(ct > CT_MAX) else None
        if cap and cap not in notes:
            notes += (cap,)
        for name in ("cosine_loss_exponent_yaw", "cosine_loss_exponent_tilt",
                     "ref_air_density", "tsr"):
            val = getattr(self, name)
            if not (isinstance(val, (int, float, np.number)) and np.isfinite(val) and val > 0):
                raise ValueError(f"{name} of turbine {self.name} must be a positive number, "
                                 f"got {val}")
            object.__setattr__(self, name, float(val))
        if not (isinstance(self.ref_tilt, (int, float, np.number)) and np.isfinite(self.ref_tilt)):
            raise ValueError(f"ref_tilt of turbine {self.name} must be a number, got "
                             f"{self.ref_tilt}")
        object.__setattr__(self, "ref_tilt", float(self.ref_tilt))
        object.__setattr__(self, "operation_model", str(self.operation_model))
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"interpolation of turbine {self.name} must be one of "
                             f"{', '.join(INTERPOLATIONS)}, got {self.interpolation}")
        for name, val in (("rotor_diameter_m", d), ("hub_height_m", h),
                          ("wind_speed_ms", tuple(u.tolist())), ("power_kw", tuple(p.tolist())),
                          ("thrust_coefficient", tuple(ct.tolist())), ("notes", notes)):
            object.__setattr__(self, name, val)

    # ------------------------------------------------------------------ derived
    @property
    def rated_power_kw(self) -> float:
        return float(max(self.power_kw))

    @property
    def cut_in_ms(self) -> float:
        """The lowest tabulated speed with positive power."""
        u, p = np.asarray(self.wind_speed_ms), np.asarray(self.power_kw)
        return float(u[np.argmax(p > 0)])

    @property
    def cut_out_ms(self) -> float:
        """The highest tabulated speed with positive power."""
        u, p = np.asarray(self.wind_speed_ms), np.asarray(self.power_kw)
        return float(u[p > 0][-1])

    @property
    def rated_speed_ms(self) -> float:
        """The lowest tabulated speed at which power reaches 99.5 % of rated."""
        u, p = np.asarray(self.wind_speed_ms), np.asarray(self.power_kw)
        return float(u[np.argmax(p >= 0.995 * p.max())])

    def _curve(self, values) -> Curve:
        read = Curve.linear if self.interpolation == "linear" else Curve.pchip
        return read(self.wind_speed_ms, values)

    @cached_property
    def power_curve(self) -> Curve:
        return self._curve(self.power_kw)

    @cached_property
    def thrust_curve(self) -> Curve:
        """The model's Ct(U): the table capped at ``CT_MAX``."""
        return self._curve(np.minimum(self.thrust_coefficient, CT_MAX))

    def power(self, wind_speed_ms) -> np.ndarray:
        """Zero-yaw power (kW) at rotor speeds ``wind_speed_ms`` (m/s, any shape): the
        interpolant the graph uses."""
        return self.power_curve(wind_speed_ms)

    def ct(self, wind_speed_ms) -> np.ndarray:
        """The model's thrust coefficient (capped at ``CT_MAX``) at rotor speeds
        ``wind_speed_ms`` (m/s, any shape)."""
        return self.thrust_curve(wind_speed_ms)

    @property
    def key(self) -> tuple:
        """What the graph depends on (the curves; not the name, hub height or notes)."""
        return (self.rotor_diameter_m, self.wind_speed_ms, self.power_kw,
                self.thrust_coefficient, self.interpolation)

    _FLORIS_FIELDS = ("cosine_loss_exponent_yaw", "cosine_loss_exponent_tilt",
                      "ref_air_density", "ref_tilt", "operation_model", "tsr", "interpolation")

    def to_dict(self) -> dict:
        return dict(name=self.name, rotor_diameter_m=self.rotor_diameter_m,
                    hub_height_m=self.hub_height_m, wind_speed_ms=list(self.wind_speed_ms),
                    power_kw=list(self.power_kw),
                    thrust_coefficient=list(self.thrust_coefficient), notes=list(self.notes),
                    **{k: getattr(self, k) for k in self._FLORIS_FIELDS})

    @classmethod
    def from_dict(cls, d: dict) -> "Turbine":
        return cls(d["name"], d["rotor_diameter_m"], d["hub_height_m"],
                   tuple(d["wind_speed_ms"]), tuple(d["power_kw"]),
                   tuple(d["thrust_coefficient"]), tuple(d.get("notes", ())),
                   **{k: d[k] for k in cls._FLORIS_FIELDS if k in d})

    # ------------------------------------------------------------------ loaders
    @classmethod
    def from_floris_dict(cls, d: dict, where: str = "FLORIS turbine") -> "Turbine":
        """A turbine from a FLORIS v4 turbine definition (``turbine_type``, ``hub_height``,
        ``rotor_diameter``, ``power_thrust_table`` with ``wind_speed``, ``power`` (kW) and
        ``thrust_coefficient``)."""
        if not isinstance(d, dict):
            raise ValueError(f"{where}: expected a mapping, got {type(d).__name__}")
        missing = [k for k in ("turbine_type", "hub_height", "rotor_diameter",
                               "power_thrust_table") if k not in d]
        if missing:
            raise ValueError(f"{where}: missing key(s) {missing}")
        t = d["power_thrust_table"]
        missing = [k for k in ("wind_speed", "power", "thrust_coefficient") if k not in t]
        if missing:
            raise ValueError(f"{where}: power_thrust_table is missing {missing} (multi-"
                             f"dimensional Cp/Ct tables are not supported)")
        extra = {k: t[k] for k in ("cosine_loss_exponent_yaw", "cosine_loss_exponent_tilt",
                                   "ref_air_density", "ref_tilt") if t.get(k) is not None}
        if d.get("operation_model") is not None:
            extra["operation_model"] = d["operation_model"]
        if d.get("TSR") is not None:
            extra["tsr"] = d["TSR"]
        return cls(str(d["turbine_type"]), d["rotor_diameter"], d["hub_height"],
                   tuple(t["wind_speed"]), tuple(t["power"]), tuple(t["thrust_coefficient"]),
                   (f"from {where}; tables read linearly between their speeds, as FLORIS "
                    f"reads them",), interpolation="linear", **extra)

    @classmethod
    def from_floris_yaml(cls, path) -> "Turbine":
        """A turbine from a FLORIS v4 turbine YAML (e.g. FLORIS's ``turbine_library/
        nrel_5MW.yaml``); FLORIS itself is not needed."""
        import yaml

        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"turbine YAML not found: {str(path)!r}")
        from .._util.safe_yaml import load_yaml

        try:
            d = load_yaml(path, "turbine YAML")
        except yaml.YAMLError as exc:
            raise ValueError(f"turbine YAML {path}: not valid YAML ({' '.join(str(exc).split())[:100]})") \
                from None
        return cls.from_floris_dict(d, where=f"turbine YAML {path.name}")

    def to_floris_dict(self, cosine_loss_exponent_yaw: float | None = None) -> dict:
        """A FLORIS v4 turbine definition: the tables as given (Ct uncapped) and the
        turbine's own operation model, loss exponents, reference density and tilt
        (``cosine_loss_exponent_yaw`` overrides the turbine's)."""
        p_yaw = self.cosine_loss_exponent_yaw if cosine_loss_exponent_yaw is None \
            else float(cosine_loss_exponent_yaw)
        return {"turbine_type": self.name, "hub_height": self.hub_height_m,
                "rotor_diameter": self.rotor_diameter_m, "TSR": self.tsr,
                "operation_model": self.operation_model,
                "power_thrust_table": {
                    "ref_air_density": self.ref_air_density, "ref_tilt": self.ref_tilt,
                    "cosine_loss_exponent_yaw": p_yaw,
                    "cosine_loss_exponent_tilt": self.cosine_loss_exponent_tilt,
                    "wind_speed": list(self.wind_speed_ms), "power": list(self.power_kw),
                    "thrust_coefficient": list(self.thrust_coefficient)}}

    def to_floris_yaml(self, path, cosine_loss_exponent_yaw: float | None = None) -> Path:
        import yaml

        path = Path(path)
        path.write_text(yaml.safe_dump(self.to_floris_dict(cosine_loss_exponent_yaw),
                                       sort_keys=False))
        return path

    @classmethod
    def from_csv(cls, path, name: str | None = None, rotor_diameter_m: float | None = None,
                 hub_height_m: float | None = None) -> "Turbine":
        """A turbine from a csv with columns ``wind_speed_ms, power_kw, thrust_coefficient``;
        the diameter and hub height are given, or read from constant columns
        ``rotor_diameter_m`` / ``hub_height_m``; an optional constant column
        ``interpolation`` (``pchip`` or ``linear``, default ``pchip``) says how to read the
        table between its speeds."""
        path = Path(path)
        df = v.csv_table(path, ["wind_speed_ms", "power_kw", "thrust_coefficient"],
                         "turbine csv")
        d = rotor_diameter_m if rotor_diameter_m is not None else _constant(df, "rotor_diameter_m", path)
        h = hub_height_m if hub_height_m is not None else _constant(df, "hub_height_m", path)
        interp = "pchip"
        if "interpolation" in df.columns:
            vals = df["interpolation"].dropna().astype(str).str.strip().unique()
            if vals.size != 1 or vals[0] not in INTERPOLATIONS:
                raise ValueError(f"turbine csv {path.name}: interpolation must be one of "
                                 f"{', '.join(INTERPOLATIONS)} on every row, got "
                                 f"{', '.join(vals.tolist()[:4])}")
            interp = str(vals[0])
        df = df.sort_values("wind_speed_ms")
        return cls(name or path.stem, d, h, tuple(df.wind_speed_ms), tuple(df.power_kw),
                   tuple(df.thrust_coefficient), (f"from {path.name}",), interpolation=interp)

    def to_csv(self, path) -> Path:
        import pandas as pd

        path = Path(path)
        pd.DataFrame({"wind_speed_ms": self.wind_speed_ms, "power_kw": self.power_kw,
                      "thrust_coefficient": self.thrust_coefficient,
                      "rotor_diameter_m": self.rotor_diameter_m,
                      "hub_height_m": self.hub_height_m,
                      "interpolation": self.interpolation}).to_csv(path, index=False)
        return path


def _constant(df, column: str, path) -> float:
    if column not in df.columns:
        raise ValueError(f"turbine csv {Path(path).name}: give {column} or add a {column} column")
    vals = df[column].dropna().unique()
    if vals.size != 1:
        raise ValueError(f"turbine csv {Path(path).name}: {column} must be one value, got "
                         f"{vals.tolist()[:4]}")
    return float(vals[0])


def floris_library_yaml(name: str = "nrel_5MW") -> Path:
    """Path of a turbine YAML in an installed FLORIS's ``turbine_library`` (needs FLORIS)."""
    try:
        import floris
    except ImportError:
        raise ImportError("FLORIS is not installed: pip install 'casadi_wake[floris]'") from None
    path = Path(floris.__file__).parent / "turbine_library" / f"{name}.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"FLORIS has no turbine {name!r} in {path.parent}")
    return path


__all__ = ["Turbine", "Curve", "CT_MAX", "floris_library_yaml"]
