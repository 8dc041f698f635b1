"""Scenario sets: discretised wind-condition and wake-parameter uncertainty (numpy only).

A ``ScenarioSet`` holds S nodes with weights summing to one. Each node may set any of

``direction_offset_deg``  (S,)      added to the nominal wind direction (deg)
``wind_speed_ms``         (S,)      absolute free-stream speed (m/s)
``yaw_error_deg``         (S, 1) common to all turbines, or (S, N) per turbine (deg), added to
                                    the set-points
``kw``, ``sigma0``        (S, 1) or (S, N)  wake parameters (replace the nominal ones)
``deflection_gain``       (S,)      steering response: the yawed wake's deflection scaled by
                                    it (dimensionless, >= 0; replaces the model's own)

A field left ``None`` takes the nominal value given to the solver. Builders make one-factor
sets; ``a * b`` (or ``ScenarioSet.product``) forms the tensor product of sets that set
different fields. A one-node set with nothing set is the deterministic problem.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._util import validate as v

WEIGHT_TOL = 1e-9
_FIELDS = ("direction_offset_deg", "wind_speed_ms", "yaw_error_deg", "kw", "sigma0",
           "deflection_gain")


@dataclass(frozen=True)
class ScenarioSet:
    weights: np.ndarray
    direction_offset_deg: np.ndarray | None = None
    wind_speed_ms: np.ndarray | None = None
    yaw_error_deg: np.ndarray | None = None
    kw: np.ndarray | None = None
    sigma0: np.ndarray | None = None
    deflection_gain: np.ndarray | None = None

    def __post_init__(self):
        w = v.finite_array("weights", self.weights, ndim=(1,))
        if w.size == 0:
            raise ValueError("weights must hold at least one scenario, got an empty array")
        if np.any(w < 0):
            raise ValueError(f"weights must be non-negative, got {w[w < 0][0]:g}")
        if abs(w.sum() - 1.0) > WEIGHT_TOL:
            raise ValueError(f"weights must sum to one, got sum {w.sum():.12g}")
        object.__setattr__(self, "weights", w)
        s = w.size
        for name in ("direction_offset_deg", "wind_speed_ms", "deflection_gain"):
            val = getattr(self, name)
            if val is not None:
                arr = v.finite_array(name, val, ndim=(1,))
                if arr.shape != (s,):
                    raise ValueError(f"{name} has shape {arr.shape}, expected ({s},) to match "
                                     f"the {s} weights")
                object.__setattr__(self, name, arr)
        if self.wind_speed_ms is not None:
            v.positive("wind_speed_ms", self.wind_speed_ms)
        if self.deflection_gain is not None and np.any(self.deflection_gain < 0):
            bad = self.deflection_gain[self.deflection_gain < 0][0]
            raise ValueError(f"deflection_gain must be >= 0, got {bad:g}")
        for name in ("yaw_error_deg", "kw", "sigma0"):
            val = getattr(self, name)
            if val is not None:
                arr = v.finite_array(name, val, ndim=(1, 2))
                if arr.ndim == 1:
                    arr = arr[:, None]
                if arr.shape[0] != s:
                    raise ValueError(f"{name} has {arr.shape[0]} rows, expected {s} to match "
                                     f"the weights")
                object.__setattr__(self, name, arr)
        if self.sigma0 is not None:
            v.positive("sigma0", self.sigma0)

    # ------------------------------------------------------------------ basics
    @property
    def n(self) -> int:
        """Number of scenarios S."""
        return int(self.weights.size)

    def __len__(self) -> int:
        return self.n

    def set_fields(self) -> tuple[str, ...]:
        return tuple(f for f in _FIELDS if getattr(self, f) is not None)

    def __repr__(self) -> str:
        return f"ScenarioSet(n={self.n}, fields={self.set_fields()})"

    def __mul__(self, other: "ScenarioSet") -> "ScenarioSet":
        return ScenarioSet.product(self, other)

    @property
    def shape_key(self) -> tuple:
        """What a solver built for this set depends on (its size and per-turbine widths; the
        steering response enters the numbers only)."""
        return (self.n,) + tuple(None if getattr(self, f) is None else getattr(self, f).shape
                                 for f in _FIELDS if f != "deflection_gain")

    # ------------------------------------------------------------------ builders
    @classmethod
    def deterministic(cls) -> "ScenarioSet":
        """One node, nothing changed: the deterministic problem."""
        return cls(np.ones(1))

    @classmethod
    def uniform_direction(cls, half_width_deg: float, n: int, rule: str = "equal") -> "ScenarioSet":
        """Direction uniform over ``+-half_width_deg``.

        ``rule="equal"``: nodes ``linspace(-h, h, n)`` with equal weights (the paper's
        discretisation); ``"gauss-legendre"``: Gauss-Legendre nodes and weights on ``[-h, h]``.
        """
        h = float(v.finite_array("half_width_deg", half_width_deg, ndim=(0,)))
        if h < 0:
            raise ValueError(f"half_width_deg must be >= 0, got {h!r}")
        n = _count("n", n)
        v.choice("rule", rule, ("equal", "gauss-legendre"))
        if n == 1 or h == 0.0:
            return cls(np.ones(1), direction_offset_deg=np.zeros(1))
        if rule == "equal":
            return cls(np.full(n, 1.0 / n), direction_offset_deg=np.linspace(-h, h, n))
        x, w = np.polynomial.legendre.leggauss(n)
        return cls(w / w.sum(), direction_offset_deg=h * x)

    @classmethod
    def weibull_speed(cls, shape: float, scale_ms: float, low_ms: float, high_ms: float,
                      n: int) -> "ScenarioSet":
        """Wind speed from a Weibull(shape, scale) truncated to ``[low_ms, high_ms]``:
        Gauss-Legendre nodes on the bin with the pdf as weights (renormalised)."""
        k = float(v.positive("shape", v.finite_array("shape", shape, ndim=(0,))))
        c = float(v.positive("scale_ms", v.finite_array("scale_ms", scale_ms, ndim=(0,))))
        lo = float(v.finite_array("low_ms", low_ms, ndim=(0,)))
        hi = float(v.finite_array("high_ms", high_ms, ndim=(0,)))
        if not 0 < lo < hi:
            raise ValueError(f"need 0 < low_ms < high_ms, got low_ms={lo!r}, high_ms={hi!r}")
        n = _count("n", n)
        if n == 1:
            return cls(np.ones(1), wind_speed_ms=np.array([0.5 * (lo + hi)]))
        x, w = np.polynomial.legendre.leggauss(n)
        u = 0.5 * (lo + hi) + 0.5 * (hi - lo) * x
        from scipy import stats      # (kept out of the package's start-up)

        pw = w * stats.weibull_min.pdf(u, k, scale=c)
        if pw.sum() <= 0:
            raise ValueError(f"the Weibull pdf (shape {k}, scale {c}) vanishes on "
                             f"[{lo}, {hi}] m/s")
        return cls(pw / pw.sum(), wind_speed_ms=u)

    @classmethod
    def gaussian_yaw_error(cls, mean_deg: float, sd_deg: float, n: int,
                           independent: bool = False, n_turbines: int | None = None,
                           seed: int = 0) -> "ScenarioSet":
        """Gaussian yaw error added to every set-point.

        Common to all turbines (default): Gauss-Hermite nodes and weights, exact for
        polynomials of degree ``2n - 1``. ``independent=True``: each turbine draws its own
        error; a tensor product over turbines would have ``n**N`` nodes, so ``n`` seeded
        scrambled-Halton quasi-Monte-Carlo points in ``N`` dimensions with equal weights are
        used instead (``n_turbines`` required).
        """
        mu = float(v.finite_array("mean_deg", mean_deg, ndim=(0,)))
        sd = float(v.finite_array("sd_deg", sd_deg, ndim=(0,)))
        if sd < 0:
            raise ValueError(f"sd_deg must be >= 0, got {sd!r}")
        n = _count("n", n)
        if not independent:
            if n == 1 or sd == 0:
                return cls(np.ones(1), yaw_error_deg=np.full((1, 1), mu))
            x, w = np.polynomial.hermite_e.hermegauss(n)
            return cls(w / w.sum(), yaw_error_deg=(mu + sd * x)[:, None])
        if n_turbines is None or int(n_turbines) < 1:
            raise ValueError(f"independent yaw errors need n_turbines >= 1, got {n_turbines!r}")
        from scipy import stats

        u = stats.qmc.Halton(d=int(n_turbines), scramble=True, seed=seed).random(n)
        return cls(np.full(n, 1.0 / n), yaw_error_deg=mu + sd * stats.norm.ppf(u))

    @classmethod
    def steering_response(cls, mean: float, sd: float, n: int = 3) -> "ScenarioSet":
        """An uncertain steering response (dimensionless deflection gain): ``n`` Gauss-Hermite
        nodes of N(``mean``, ``sd``^2), exact for polynomials of degree ``2n - 1``; nodes below
        zero (no deflection) are moved to zero, keeping their masses. ``sd = 0`` or ``n = 1``:
        one node at ``mean``."""
        mu = float(v.finite_array("deflection gain mean", mean, ndim=(0,)))
        sd = float(v.finite_array("deflection gain sd", sd, ndim=(0,)))
        if mu < 0 or sd < 0:
            raise ValueError(f"a steering response needs mean >= 0 and sd >= 0, got mean "
                             f"{mu:g}, sd {sd:g}")
        n = _count("n", n)
        if n == 1 or sd == 0:
            return cls(np.ones(1), deflection_gain=np.full(1, mu))
        x, w = np.polynomial.hermite_e.hermegauss(n)
        return cls(w / w.sum(), deflection_gain=np.maximum(mu + sd * x, 0.0))

    @classmethod
    def parameters(cls, kw, sigma0, weights=None, deflection_gain=None) -> "ScenarioSet":
        """Wake-parameter scenarios: ``kw``, ``sigma0`` of shape (P,) (one value for every
        turbine) or (P, N), with masses ``weights`` (P,) (default equal) and optionally each
        scenario's steering response ``deflection_gain`` (P,)."""
        kw = v.finite_array("kw", kw, ndim=(1, 2))
        sigma0 = v.finite_array("sigma0", sigma0, ndim=(1, 2))
        if kw.shape[0] != sigma0.shape[0]:
            raise ValueError(f"kw and sigma0 need the same number of scenarios, got "
                             f"{kw.shape[0]} and {sigma0.shape[0]}")
        p = kw.shape[0]
        w = np.full(p, 1.0 / p) if weights is None else weights
        return cls(w, kw=kw, sigma0=sigma0, deflection_gain=deflection_gain)

    @classmethod
    def held_nacelle(cls, direction_offset_deg, weights=None) -> "ScenarioSet":
        """Direction deviations with the nacelle held: each offset (deg, shape (S,)) shifts the
        wind direction and, as the yaw drive does not follow it, adds the same amount to every
        turbine's misalignment. Equal weights by default."""
        d = v.finite_array("direction_offset_deg", direction_offset_deg, ndim=(1,))
        return cls.from_samples(weights, direction_offset_deg=d, yaw_error_deg=d[:, None])

    @classmethod
    def from_samples(cls, weights=None, **samples) -> "ScenarioSet":
        """Scenarios from joint samples (any of the fields), equal weights by default."""
        unknown = set(samples) - set(_FIELDS)
        if unknown:
            raise ValueError(f"unknown scenario fields {sorted(unknown)}; allowed {_FIELDS}")
        sizes = {k: np.shape(val)[0] for k, val in samples.items() if val is not None}
        if not sizes:
            raise ValueError("from_samples needs at least one field of samples")
        if len(set(sizes.values())) > 1:
            raise ValueError(f"sample fields have different lengths: {sizes}")
        s = sizes.popitem()[1]
        return cls(np.full(s, 1.0 / s) if weights is None else weights, **samples)

    @staticmethod
    def product(*sets: "ScenarioSet") -> "ScenarioSet":
        """Tensor product: every combination of nodes, weights multiplied."""
        if not sets:
            return ScenarioSet.deterministic()
        out = sets[0]
        for b in sets[1:]:
            clash = set(out.set_fields()) & set(b.set_fields())
            if clash:
                raise ValueError(f"cannot take the product of sets that both set {sorted(clash)}")
            ia, ib = np.meshgrid(np.arange(out.n), np.arange(b.n), indexing="ij")
            ia, ib = ia.ravel(), ib.ravel()
            kwargs = {}
            for f in _FIELDS:
                src, idx = (out, ia) if getattr(out, f) is not None else (b, ib)
                val = getattr(src, f)
                kwargs[f] = None if val is None else val[idx]
            w = out.weights[ia] * b.weights[ib]
            out = ScenarioSet(w / w.sum(), **kwargs)
        return out

    # ------------------------------------------------------------------ resolution
    def resolve(self, n_turbines: int, wind_direction_deg: float, wind_speed_ms: float, kw,
                sigma0) -> dict:
        """Concrete per-scenario inputs for a farm of ``n_turbines``.

        Returns ``wind_direction_deg`` (S,), ``wind_speed_ms`` (S,), ``yaw_error_deg`` (S, N),
        ``kw`` (S, N), ``sigma0`` (S, N), ``weights`` (S,), ``speed_weight`` (S,) =
        ``(U_s / U)^3``, which converts a scenario's normalised power into units of the nominal
        free-stream power, and ``deflection_gain`` (S,) or None (the model's own).
        """
        s, n = self.n, n_turbines
        for f in ("yaw_error_deg", "kw", "sigma0"):
            val = getattr(self, f)
            if val is not None and val.shape[1] not in (1, n):
                raise ValueError(f"scenario field {f} has {val.shape[1]} columns but the farm "
                                 f"has {n} turbines")
        u0 = float(v.positive("wind_speed_ms", v.finite_array("wind_speed_ms", wind_speed_ms,
                                                               ndim=(0,))))
        wd0 = float(v.finite_array("wind_direction_deg", wind_direction_deg, ndim=(0,)))
        wd = wd0 + (self.direction_offset_deg if self.direction_offset_deg is not None else 0.0)
        ws = self.wind_speed_ms if self.wind_speed_ms is not None else np.full(s, u0)

        def per(f, nominal):
            val = getattr(self, f)
            if val is None:
                return v.per_turbine(f, nominal, s, n)
            return np.broadcast_to(val, (s, n)).copy()

        return dict(wind_direction_deg=np.broadcast_to(wd, (s,)).copy(), wind_speed_ms=ws.copy(),
                    yaw_error_deg=per("yaw_error_deg", 0.0), kw=per("kw", kw),
                    sigma0=per("sigma0", sigma0), weights=self.weights.copy(),
                    speed_weight=(ws / u0) ** 3,
                    deflection_gain=None if self.deflection_gain is None
                    else self.deflection_gain.copy())


def _count(name: str, n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"{name} must be a positive integer, got {n!r}")
    return int(n)


__all__ = ["ScenarioSet"]
