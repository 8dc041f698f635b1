"""User-facing lifting-line wake model: options, validation and numpy in/out.

The class is thin: validation and the yaw-independent preprocessing live in numpy
(``casadi_wake.wake.geometry``), the yaw-dependent computation is a CasADi graph
(``casadi_wake.wake.graph.wake``), built once per turbine count and cached.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .._util import validate as v
from .farm import WindFarm
from .geometry import DW_FLOOR, PairTerms, pair_terms
from .graph.wake import GraphOptions, TurbineCurves, WakeGraph
from .pairs import PairStructure, cached_sector_structure, sector_key, structured_terms

SUPERPOSITIONS = ("modified-linear", "linear")
YAW_MODES = ("ct", "ct-prime")
YAW_LOSSES = ("power", "rotor-speed")
QUADRATURES = ("accurate", "paper")
NEGATIVE_KW = ("error", "clip", "allow")
PRUNED_GRAPH_CACHE = 16   # pruned batch graphs kept per model
BATCH_MIN_SCENARIOS = 256  # batches from this size in one sector get a pruned graph ...
BATCH_MAX_SECTOR_DEG = 60.0  # ... when their directions span at most this (with margins)
BATCH_MAX_FRACTION = 0.5   # ... and it holds at most this share of the pairs


@dataclass(frozen=True)
class Conditions:
    """Validated, broadcast inputs of S scenarios (original turbine order).

    ``wind_direction_deg_s``, ``wind_speed_ms_s`` (S,); ``yaw_rad_sn``, ``kw_sn``,
    ``sigma0_sn`` (S, N).
    """

    wind_direction_deg_s: np.ndarray
    wind_speed_ms_s: np.ndarray
    yaw_rad_sn: np.ndarray
    kw_sn: np.ndarray
    sigma0_sn: np.ndarray
    single: bool


class LiftingLineModel:
    """Lifting-line yawed-wake model (Shapiro et al. 2018) with the options of the paper's code.

    Parameters
    ----------
    ct : float
        Thrust coefficient, held constant in yaw (``yaw_mode="ct"``), 0 < ct < 1. Default 0.75.
    power_exponent : float
        ``Pp`` in ``P(gamma) = P(0) cos^Pp(gamma)``. Default 2.5 (paper's LES); 2 for utility.
    superposition : {"modified-linear", "linear"}
        Deficits scale with the wake-generating turbine's own incident speed (modified) or with U.
    secondary_steering : bool
        Accumulate upstream lateral velocity into each wake's deflection (Howland & Dabiri 2021).
    footprint : bool
        Count a wake at a turbine only if a rotor edge lies inside the undeflected wake diameter
        (the authors' code; needed for the paper's numbers). Off: every downstream pair interacts.
    yaw_mode : {"ct", "ct-prime"}
        ``ct``: Ct constant in yaw. ``ct-prime``: the local thrust coefficient ``ct_prime`` is
        constant and ``Ct(gamma) = 16 Ct' / (4 + Ct' cos^2 gamma)^2``.
    ct_prime : float, optional
        Local thrust coefficient for ``yaw_mode="ct-prime"`` (0 < ct_prime < 4); default is the
        value matching ``ct`` at zero yaw.
    quadrature : {"accurate", "paper"}
        Deflection-integral rule: composite Gauss-Legendre, or the authors' 500-point sum.
    jit : bool
        Compile the graph's numeric functions to C with the system compiler (about 2x faster
        batched evaluation and gradients; a one-off compile of ~0.5-1 s per function; falls
        back, with a warning, to CasADi's SX virtual machine when no compiler is found).
    shear_exponent : float
        Power-law shear exponent ``alpha`` of the inflow, ``U(z) = U (z / z_ref)^alpha`` with
        ``z_ref`` the farm's ``reference_height_m`` (only with turbine
        curves). Default 0: uniform inflow, today's model exactly.
    rotor_points : int
        Points per side of FLORIS's rotor grid over which a rotor's free-stream speed is
        averaged (cubic mean, ``rotor_speed_factor``): each turbine's
        power and thrust are taken at ``c_j ue_j U`` with ``c_j`` its rotor-averaged shear
        factor. FLORIS's defaults are ``shear_exponent=0.12, rotor_points=3`` (``c`` = 0.9967
        for the NREL 5 MW); default 1 (the hub: ``c = 1`` at the reference height).
    negative_kw : {"error", "clip", "allow"}
        What to do with ``kw < 0`` (an EnKF can produce it): raise; clip to 0 (a wake that does
        not grow, ``d_w = 1``); or allow it (the wake contracts, ``d_w < 1``; where ``d_w`` would
        fall below 0.05 D it is floored there, so the model stays finite).
    yaw_loss : {"power", "rotor-speed"}
        Where the yaw loss ``cos^p`` acts with turbine curves: on the power, ``P(U) cos^p``
        (the paper's model), or on the rotor-effective speed, ``P(U cos^(p/3))`` (FLORIS's
        cosine-loss operation model, the default with ``farm.floris``). The two agree where
        the power curve is cubic; above rated a yawed turbine keeps its power as long as
        ``U cos^(p/3)`` stays above rated. Without curves (normalised power) they are the same.
    deflection_gain : float
        Steering response ``g`` >= 0: a factor on every yawed wake's lateral deflection
        ``y_c`` (1, the default, is the paper's model exactly). Calibrated offline by
        ``fit_steering`` and online by
        ``ParameterFilter``; ``turbine_powers`` and
        ``evaluate`` also take it per call, shape ``(S,)``, without a new graph.
    """

    def __init__(self, ct: float = 0.75, power_exponent: float = 2.5,
                 superposition: str = "modified-linear", secondary_steering: bool = True,
                 footprint: bool = True, yaw_mode: str = "ct", ct_prime: float | None = None,
                 quadrature: str = "accurate", negative_kw: str = "error", jit: bool = False,
                 shear_exponent: float = 0.0, rotor_points: int = 1,
                 deflection_gain: float = 1.0, yaw_loss: str = "power"):
        ct = float(v.finite_array("ct", ct, ndim=(0,)))
        if not 0.0 < ct < 1.0:
            raise ValueError(f"ct must lie in (0, 1), got {ct!r}")
        pp = float(v.finite_array("power_exponent", power_exponent, ndim=(0,)))
        if pp < 0:
            raise ValueError(f"power_exponent must be >= 0, got {pp!r}")
        v.choice("superposition", superposition, SUPERPOSITIONS)
        v.choice("yaw_mode", yaw_mode, YAW_MODES)
        v.choice("quadrature", quadrature, QUADRATURES)
        v.choice("negative_kw", negative_kw, NEGATIVE_KW)
        for name, flag in (("secondary_steering", secondary_steering), ("footprint", footprint),
                           ("jit", jit)):
            if not isinstance(flag, (bool, np.bool_)):
                raise ValueError(f"{name} must be True or False, got {flag!r}")
        if yaw_mode == "ct-prime":
            if ct_prime is None:
                a = 0.5 * (1.0 - np.sqrt(1.0 - ct))
                ct_prime = ct / (1.0 - a) ** 2
            ct_prime = float(v.finite_array("ct_prime", ct_prime, ndim=(0,)))
            if not 0.0 < ct_prime < 4.0:
                raise ValueError(f"ct_prime must lie in (0, 4), got {ct_prime!r}")
        elif ct_prime is not None:
            raise ValueError(f"ct_prime={ct_prime!r} needs yaw_mode='ct-prime', got "
                             f"yaw_mode={yaw_mode!r}")
        alpha = float(v.finite_array("shear_exponent", shear_exponent, ndim=(0,)))
        if not -1.0 < alpha < 1.0:
            raise ValueError(f"shear_exponent must lie in (-1, 1), got {shear_exponent!r}")
        if isinstance(rotor_points, bool) or not float(rotor_points).is_integer() or \
                not 1 <= int(rotor_points) <= 20:
            raise ValueError(f"rotor_points must be a whole number from 1 to 20, got "
                             f"{rotor_points!r}")
        gain = float(v.finite_array("deflection_gain", deflection_gain, ndim=(0,)))
        if not 0.0 <= gain <= 5.0:
            raise ValueError(f"deflection_gain must lie in [0, 5], got {deflection_gain!r}")
        v.choice("yaw_loss", yaw_loss, YAW_LOSSES)
        self.yaw_loss = yaw_loss
        self.deflection_gain = gain
        self.shear_exponent = alpha
        self.rotor_points = int(rotor_points)
        self.ct = ct
        self.ct_prime = ct_prime
        self.power_exponent = pp
        self.superposition = superposition
        self.secondary_steering = bool(secondary_steering)
        self.footprint = bool(footprint)
        self.yaw_mode = yaw_mode
        self.quadrature = quadrature
        self.negative_kw = negative_kw
        self.jit = bool(jit)
        self._graphs: dict[tuple, WakeGraph] = {}

    # ------------------------------------------------------------------ configuration
    def options(self) -> dict:
        """The model's options as a plain dict (``LiftingLineModel(**d)`` rebuilds it)."""
        return dict(ct=self.ct, power_exponent=self.power_exponent,
                    superposition=self.superposition, secondary_steering=self.secondary_steering,
                    footprint=self.footprint, yaw_mode=self.yaw_mode, ct_prime=self.ct_prime,
                    quadrature=self.quadrature, negative_kw=self.negative_kw, jit=self.jit,
                    shear_exponent=self.shear_exponent, rotor_points=self.rotor_points,
                    deflection_gain=self.deflection_gain, yaw_loss=self.yaw_loss)

    def with_options(self, **changes) -> "LiftingLineModel":
        """A copy with some options changed; a copy that differs only in ``deflection_gain``
        shares this model's compiled graphs (the gain does not enter the graph)."""
        other = LiftingLineModel(**{**self.options(), **changes})
        same = {k: val for k, val in other.options().items() if k != "deflection_gain"} == \
            {k: val for k, val in self.options().items() if k != "deflection_gain"}
        if same:
            other._graphs = self._graphs
        return other

    def __repr__(self) -> str:
        return "LiftingLineModel(" + ", ".join(f"{k}={val!r}" for k, val in self.options().items()) + ")"

    def graph_options(self, farm: WindFarm | None = None) -> GraphOptions:
        """The graph's options: this model's, plus the turbine curves of ``farm`` if it has
        them (then ``ct`` is replaced by each turbine's ``Ct(U)``)."""
        curves = ()
        if farm is not None and farm.has_turbines:
            scale = farm.power_scale_kw
            c = self.rotor_factors(farm)
            curves = tuple(TurbineCurves(*_scaled(t.thrust_curve, c[k]),
                                         *_scaled(t.power_curve, c[k]), scale)
                           for k, t in enumerate(farm.turbine_types))
        return GraphOptions(self.ct, self.ct_prime if self.yaw_mode == "ct-prime" else None,
                            self.power_exponent, self.superposition, self.secondary_steering,
                            self.jit, curves, self.yaw_loss)

    def rotor_factors(self, farm: WindFarm) -> tuple:
        """Per turbine type of ``farm``, its rotor-averaged free-stream speed per unit ``U``
        (``rotor_speed_factor``; 1.0 each in uniform inflow)."""
        from .turbine import rotor_speed_factor

        if not farm.has_turbines:
            return ()
        z_ref = farm.reference_height_m
        return tuple(rotor_speed_factor(t.rotor_diameter_m, t.hub_height_m,
                                        self.shear_exponent, self.rotor_points, z_ref)
                     for t in farm.turbine_types)

    def graph(self, n_turbines: int, farm: WindFarm | None = None,
              structure: PairStructure | None = None) -> WakeGraph:
        """The (cached) CasADi graph for ``n_turbines`` turbines (with ``farm``'s turbine
        curves, if any): dense, or of a pruned pair ``structure``."""
        key = (n_turbines, None if farm is None else farm.turbine_key,
               None if structure is None else structure.key)
        if key not in self._graphs:
            if structure is not None:      # a bounded cache of pruned graphs, oldest out first
                pruned = [k for k in self._graphs if k[2] is not None]
                for k in pruned[:max(0, len(pruned) - PRUNED_GRAPH_CACHE + 1)]:
                    del self._graphs[k]
            self._graphs[key] = WakeGraph(n_turbines, self.graph_options(farm), structure)
        return self._graphs[key]

    def batch_structure(self, farm: WindFarm, cond: Conditions) -> PairStructure | None:
        """The pruned pair structure that evaluates a large batch of conditions, or None (the
        dense graph): with the footprint, at least ``BATCH_MIN_SCENARIOS`` scenarios whose
        directions fit one cached sector (``casadi_wake.wake.pairs``) holding at most
        ``BATCH_MAX_FRACTION`` of the pairs. Results equal the dense graph's (the pairs left out
        carry no wake in any scenario of the sector)."""
        s, n = cond.yaw_rad_sn.shape
        if not self.footprint or s < BATCH_MIN_SCENARIOS or n < 3 or farm.mixed_diameters:
            return None       # (the sector structures assume one rotor diameter)
        key = sector_key(cond.wind_direction_deg_s, float(np.max(cond.kw_sn)))
        if key[1] - key[0] > BATCH_MAX_SECTOR_DEG:
            return None
        st = cached_sector_structure(farm.x_m, farm.y_m, farm.diameter_m, key)
        if st is None or st.n_pairs > BATCH_MAX_FRACTION * n * (n - 1) / 2:
            return None
        return st

    @staticmethod
    def sorted_kinds(farm: WindFarm, order_sn: np.ndarray):
        """(S, N, T) one-hot turbine types of sorted positions (None unless T > 1)."""
        types = farm.turbine_types
        if len(types) < 2:
            return None
        return np.eye(len(types))[farm.type_index[order_sn]]

    # ------------------------------------------------------------------ inputs
    def conditions(self, farm: WindFarm, wind_direction_deg, wind_speed_ms, yaw_deg, kw,
                   sigma0) -> Conditions:
        """Validate and broadcast inputs (see ``turbine_powers`` for shapes and units)."""
        if not isinstance(farm, WindFarm):
            raise ValueError(f"farm must be a WindFarm, got {type(farm).__name__}")
        n = farm.n_turbines
        s = v.scenario_count(n, wind_direction_deg=wind_direction_deg,
                             wind_speed_ms=wind_speed_ms, yaw_deg=yaw_deg, kw=kw, sigma0=sigma0)
        single = all(np.ndim(a) < 2 for a in (yaw_deg, kw, sigma0)) and all(
            np.ndim(a) == 0 for a in (wind_direction_deg, wind_speed_ms))
        wd = v.per_scenario("wind_direction_deg", wind_direction_deg, s)
        ws = v.positive("wind_speed_ms", v.per_scenario("wind_speed_ms", wind_speed_ms, s))
        yaw = v.per_turbine("yaw_deg", yaw_deg, s, n)
        if np.any(np.abs(yaw) >= 90.0):
            bad = yaw[np.abs(yaw) >= 90.0][0]
            raise ValueError(f"yaw_deg must satisfy |yaw| < 90, got {bad:g}")
        kw_sn = v.per_turbine("kw", kw, s, n)
        if np.any(kw_sn < 0):
            if self.negative_kw == "error":
                raise ValueError(f"kw must be >= 0 (or set negative_kw='clip'/'allow'), got "
                                 f"{kw_sn[kw_sn < 0][0]:g}")
            if self.negative_kw == "clip":
                kw_sn = np.maximum(kw_sn, 0.0)
        sig = v.positive("sigma0", v.per_turbine("sigma0", sigma0, s, n))
        return Conditions(wd, ws, np.deg2rad(yaw), kw_sn, sig, single)

    def pair_terms(self, farm: WindFarm, cond: Conditions, deflection_gain=None) -> PairTerms:
        """The yaw-independent part of the model for validated conditions; the deflection
        integrals scaled by the steering response (``deflection_gain`` (S,) per scenario, or
        the model's own)."""
        floor = DW_FLOOR if self.negative_kw == "allow" else None
        terms = pair_terms(farm.x_m, farm.y_m, farm.diameter_m,
                           np.deg2rad(cond.wind_direction_deg_s), cond.kw_sn, cond.sigma0_sn,
                           footprint=self.footprint, quadrature=self.quadrature, dw_floor=floor,
                           diameter_n=farm.diameter_n if farm.mixed_diameters else None)
        scale = self.deflection_scale(deflection_gain, cond.yaw_rad_sn.shape[0])
        if not (np.isscalar(scale) and scale == 1.0):
            terms = replace(terms, integral_sp=terms.integral_sp * scale)
        return terms

    def deflection_scale(self, deflection_gain, n_scenarios: int):
        """The factor on the deflection integrals: the model's own gain (float), or the
        per-scenario ``deflection_gain`` (S,) as an (S, 1) column. The deflection is linear in
        the integral, so the graph and any NLP built on it serve every gain."""
        if deflection_gain is None:
            return self.deflection_gain
        g = v.per_scenario("deflection_gain", deflection_gain, n_scenarios)
        if np.any(g < 0):
            raise ValueError(f"deflection_gain must be >= 0, got {g[g < 0][0]:g}")
        return g[:, None]

    # ------------------------------------------------------------------ evaluation
    def _graph_call(self, farm, wind_direction_deg, wind_speed_ms, yaw_deg, kw, sigma0,
                    deflection_gain=None):
        """Validated conditions, their pair terms, the graph and its numeric arguments
        (sorted yaw, the four pair arrays, and the speed/type inputs of curve graphs).
        ``deflection_gain`` (S,) or float: a per-scenario steering response replacing the
        model's own."""
        cond = self.conditions(farm, wind_direction_deg, wind_speed_ms, yaw_deg, kw, sigma0)
        st = self.batch_structure(farm, cond)
        if st is None:
            terms = self.pair_terms(farm, cond, deflection_gain)
            order_sn = terms.order_sn
            pairs = (terms.amp_sp, terms.inv_width_sp, terms.integral_sp, terms.y_sp)
        else:        # a large batch in one sector: only the pairs its wakes can reach
            q = structured_terms(farm.x_m, farm.y_m, farm.diameter_m,
                                 np.deg2rad(cond.wind_direction_deg_s), cond.kw_sn,
                                 cond.sigma0_sn, st, quadrature=self.quadrature,
                                 dw_floor=DW_FLOOR if self.negative_kw == "allow" else None)
            order_sn = np.broadcast_to(st.order_n, cond.yaw_rad_sn.shape)
            scale = self.deflection_scale(deflection_gain, cond.yaw_rad_sn.shape[0])
            pairs = (q.amp_sq, q.inv_width_sq, q.integral_sq * scale, q.y_sq)
        gamma = np.take_along_axis(cond.yaw_rad_sn, order_sn, 1)
        args = (gamma, *pairs, cond.wind_speed_ms_s, self.sorted_kinds(farm, order_sn))
        return cond, order_sn, self.graph(farm.n_turbines, farm, st), args

    def evaluate(self, farm: WindFarm, wind_direction_deg, wind_speed_ms, yaw_deg, kw=0.1,
                 sigma0=0.25) -> dict:
        """Per-turbine outputs, each (S, N) in original order: ``power`` (as
        ``turbine_powers``: kW with turbine curves), ``ue`` rotor-averaged speed / U, ``du0`` initial wake deficit / U,
        ``tilt`` initial lateral velocity / wake speed scale; plus ``single`` (bool). Inputs as in
        ``turbine_powers``; the arrays keep the scenario axis even for one condition.
        """
        cond, order_sn, graph, args = self._graph_call(farm, wind_direction_deg,
                                                       wind_speed_ms, yaw_deg, kw, sigma0)
        out = graph.evaluate(*args)
        res = {name: _unsort(a, order_sn) for name, a in out.items()}
        res["power"] = res["power"] * farm.power_scale_kw
        res["single"] = cond.single
        return res

    def turbine_powers(self, farm: WindFarm, wind_direction_deg, wind_speed_ms, yaw_deg,
                       kw=0.1, sigma0=0.25, deflection_gain=None) -> np.ndarray:
        """Turbine powers: in kW for a farm with turbine curves, else normalised by a
        free-stream turbine's zero-yaw power (the paper's constant-``Ct`` mode).

        Parameters
        ----------
        farm : WindFarm
        wind_direction_deg : float or array (S,), degrees
            Meteorological direction the wind comes from (270 = westerly).
        wind_speed_ms : float or array (S,), m/s
            Free-stream speed (> 0). With turbine curves it sets every turbine's rotor speed,
            Ct and power. With constant ``ct`` the normalised powers do not depend on it; it is
            validated and kept for speed-dependent scenario weighting.
        yaw_deg : array (N,) or (S, N), degrees
            Yaw misalignment of each turbine, positive counter-clockwise seen from above
            (|yaw| < 90).
        kw, sigma0 : float, array (N,) or (S, N)
            Wake growth rate and Gaussian width (in D) of each turbine's wake.
        deflection_gain : float or array (S,), optional
            Steering response of each scenario (dimensionless, >= 0), replacing the model's
            ``deflection_gain`` (an ensemble of steering responses in one call).

        Returns
        -------
        array (N,) for a single condition, else (S, N).
        """
        cond, order_sn, graph, args = self._graph_call(farm, wind_direction_deg,
                                                       wind_speed_ms, yaw_deg, kw, sigma0,
                                                       deflection_gain)
        p = _unsort(graph.powers(*args), order_sn) * farm.power_scale_kw
        return p[0] if cond.single else p

    def farm_power_gradient(self, farm: WindFarm, wind_direction_deg, wind_speed_ms, yaw_deg,
                            kw=0.1, sigma0=0.25, weights=None):
        """Total (weighted) farm power and its exact gradient with respect to yaw.

        Returns ``(value, grad)`` with ``value = sum_s w_s sum_j P_sj`` and ``grad`` of shape
        (N,) or (S, N), in power per degree of yaw (kW and kW/deg with turbine curves). ``weights`` (S,) default to one each.
        """
        cond, order_sn, graph, args = self._graph_call(farm, wind_direction_deg,
                                                       wind_speed_ms, yaw_deg, kw, sigma0)
        s = cond.yaw_rad_sn.shape[0]
        w = np.ones(s) if weights is None else v.per_scenario("weights", weights, s)
        val, grad = graph.objective_gradient(*args[:5], w, *args[5:])
        scale = farm.power_scale_kw
        grad = _unsort(grad, order_sn) * (np.pi / 180.0) * scale
        return val * scale, (grad[0] if cond.single else grad)


def _scaled(curve, factor: float) -> tuple:
    """``(knots, coefficients)`` of ``u -> curve(factor * u)``."""
    c = curve.of_scaled_speed(factor)
    return c.knots, c.coefficients


def _unsort(a_sn: np.ndarray, order_sn: np.ndarray) -> np.ndarray:
    out = np.empty_like(a_sn)
    np.put_along_axis(out, order_sn, a_sn, 1)
    return out
