"""Set-point optimisation: the problem description, IPOPT solves and their result.

Describe the problem (farm, nominal conditions, scenario sets, bounds, rate limit), then solve:
``SetpointOptimizer`` builds the NLP once per farm, scenario-set size and horizon and
re-solves it with new numbers; ``solve_setpoints`` is the one-call form (it keeps the
optimizers it built on the model, so repeated calls do not rebuild either).

Sign convention (fixed here, tested): yaw misalignment ``gamma`` is positive counter-clockwise
seen from above, and the nacelle's compass position is ``phi = alpha - gamma`` (alpha the
meteorological wind direction). A nacelle that stays put while the wind veers clockwise (alpha
grows) therefore sees its misalignment grow; a SCADA vane reading ``alpha - phi`` equals gamma.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._util import validate as v
from .._util.angles import wrap180 as wrap_deg
from .._util.angles import wrap360
from ..runs.cache import CACHE, model_key
from ..wake.farm import WindFarm
from ..wake.graph.expectation import StepNumbers
from ..wake.graph.nlp import SetpointNLP
from ..wake.model import LiftingLineModel
from ..wake.scenarios import ScenarioSet
from .result import SetpointResult

DEFAULT_BOUNDS_DEG = (-30.0, 30.0)
PAIRS = ("auto", "dense", "pruned")
PRUNE_MIN_TURBINES = 25
PRUNE_MIN_PAIR_SCENARIOS = 10_000   # ... or from this many scenarios x dense pairs per step
MAX_SECTOR_DEG = 90.0      # wider problems (a horizon over many directions) use the dense graph
DEFAULT_RATE_DEG_S = 0.5
TIE_BREAK_DEG = 1.0  # default start: a symmetric aligned layout has zero gradient at gamma = 0
TIE_RTOL = 1e-9     # two starts' optima closer than this (relative) tie: the default's is kept


@dataclass(frozen=True)
class Problem:
    """Concrete numbers of a (horizon) set-point problem, ready for any solver."""

    steps: list
    step_weight_k: np.ndarray      # time weights, sum to one
    wind_direction_deg_k: np.ndarray
    resolved: list                  # per step: the ScenarioSet.resolve dict
    n_turbines: int
    structure: object = None        # the PairStructure of a pruned problem (None: dense)

    @property
    def horizon(self) -> int:
        return len(self.steps)


def build_problem(model: LiftingLineModel, farm: WindFarm, wind_direction_deg, wind_speed_ms,
                  kw, sigma0, scenarios, dt_s=None, pick_structure=None) -> Problem:
    """Resolve nominal conditions and scenario sets into per-step numbers.

    Parameters
    ----------
    model : LiftingLineModel
    farm : WindFarm
    wind_direction_deg : float or array (K,)
        Nominal wind direction per step (deg).
    wind_speed_ms : float
        Nominal free-stream speed (m/s).
    kw, sigma0 : float or array (N,)
        Nominal wake parameters (dimensionless; rotor diameters); parameter scenarios
        replace them.
    scenarios : ScenarioSet, list of K ScenarioSets of one shape, or None
        None: deterministic.
    dt_s : float or array (K,), optional
        Step lengths (s), also the time weights of the steps.
    pick_structure : callable, optional
        ``pick_structure(active_pairs, directions_deg, kw_max)``: for a pruned problem, the
        ``PairStructure`` covering every interacting pair of every
        step.

    Returns
    -------
    Problem
        Per-step conditions, weights and pair arrays, ready for an NLP.
    """
    wd_k = v.finite_array("wind_direction_deg", wind_direction_deg, ndim=(0, 1)).reshape(-1)
    k = wd_k.size
    if scenarios is None:
        scenarios = ScenarioSet.deterministic()
    sets = list(scenarios) if isinstance(scenarios, (list, tuple)) else [scenarios] * k
    if len(sets) != k:
        raise ValueError(f"scenarios: got {len(sets)} sets for a horizon of {k} steps")
    for sc in sets:
        if not isinstance(sc, ScenarioSet):
            raise ValueError(f"scenarios must be ScenarioSet objects, got {type(sc).__name__}")
        if sc.shape_key != sets[0].shape_key:
            raise ValueError(f"scenario sets of a horizon must share one shape, got "
                             f"{sc.shape_key} and {sets[0].shape_key}")
    if dt_s is None:
        tw = np.full(k, 1.0 / k)
    else:
        dt = v.positive("dt_s", v.per_scenario("dt_s", dt_s, k))
        tw = dt / dt.sum()
    n = farm.n_turbines
    resolved, all_terms = [], []
    for i in range(k):
        r = sets[i].resolve(n, wd_k[i], wind_speed_ms, kw, sigma0)
        cond = model.conditions(farm, r["wind_direction_deg"], r["wind_speed_ms"],
                                np.zeros((sets[i].n, n)), r["kw"], r["sigma0"])
        all_terms.append(model.pair_terms(farm, cond, r["deflection_gain"]))
        resolved.append(r)
    structure = None
    if pick_structure is not None:
        from ..wake.pairs import active_pairs

        active = set().union(*(active_pairs(t) for t in all_terms))
        structure = pick_structure(active, np.concatenate([r["wind_direction_deg"]
                                                           for r in resolved]),
                                   float(max(np.max(r["kw"]) for r in resolved)))
    steps = []
    for i, (r, terms) in enumerate(zip(resolved, all_terms)):
        s = sets[i].n
        weight = r["weights"] * speed_factor(farm, r) * tw[i] / n
        if structure is None:
            perm = np.zeros((s, n, n))
            perm[np.arange(s)[:, None], np.arange(n)[None, :], terms.order_sn] = 1.0
            err = np.deg2rad(np.take_along_axis(r["yaw_error_deg"], terms.order_sn, 1))
            steps.append(StepNumbers(perm, err, terms.amp_sp, terms.inv_width_sp,
                                     terms.integral_sp, terms.y_sp, weight,
                                     r["wind_speed_ms"], model.sorted_kinds(farm,
                                                                            terms.order_sn)))
        else:
            from ..wake.pairs import gather

            g = gather(terms, structure)
            err = np.deg2rad(r["yaw_error_deg"][:, structure.order_n])
            order = np.broadcast_to(structure.order_n, (s, n))
            steps.append(StepNumbers(None, err, g.amp_sq, g.inv_width_sq, g.integral_sq,
                                     g.y_sq, weight, r["wind_speed_ms"],
                                     model.sorted_kinds(farm, order)))
    return Problem(steps, tw, wd_k, resolved, n, structure)


def speed_factor(farm: WindFarm, resolved: dict) -> np.ndarray:
    """(S,) factor turning a scenario's graph power into the result's unit: ``(U_s / U)^3``
    for an abstract farm (powers normalised at each scenario's own speed, results in units of
    the nominal free-stream power); 1 with turbine curves (the graph sees each speed)."""
    if farm.has_turbines:
        return np.ones_like(resolved["speed_weight"])
    return resolved["speed_weight"]


def _bounds(yaw_bounds_deg, n, k, resolved):
    b = v.finite_array("yaw_bounds_deg", yaw_bounds_deg, ndim=(1, 2, 3))
    if b.ndim == 1:
        if b.shape != (2,):
            raise ValueError(f"yaw_bounds_deg must be (min, max), got {b.tolist()}")
        lo, hi = np.full((k, n), b[0]), np.full((k, n), b[1])
    else:
        b = np.broadcast_to(b, (k, n, 2)) if b.ndim == 3 else np.broadcast_to(b, (n, 2))
        lo, hi = np.broadcast_to(b[..., 0], (k, n)), np.broadcast_to(b[..., 1], (k, n))
    if np.any(lo > hi):
        raise ValueError(f"yaw_bounds_deg: min > max ({lo[lo > hi][0]:g} > {hi[lo > hi][0]:g})")
    if np.any(np.abs(lo) >= 89.0) or np.any(np.abs(hi) >= 89.0):
        raise ValueError(f"yaw_bounds_deg must lie inside (-89, 89), got {b.tolist()}")
    worst_err = max(np.abs(r["yaw_error_deg"]).max() for r in resolved)
    if max(np.abs(lo).max(), np.abs(hi).max()) + worst_err >= 90.0:
        raise ValueError(f"yaw_bounds_deg {b.tolist()} plus the largest scenario yaw error "
                         f"{worst_err:.3g} deg reach 90 deg")
    return np.array(lo, float), np.array(hi, float)


class SetpointOptimizer:
    """IPOPT set-point solver for one farm, scenario-set size and horizon; built once.

    Parameters
    ----------
    model : LiftingLineModel
    farm : WindFarm
    n_scenarios : int, scenarios per step (S)
    horizon : int, decisions (K)
    rate_limited : bool, include yaw-rate rows (nacelle position limits between steps)
    soft_bounds : bool, with rate limits: penalised (reported) bound violations instead of
        infeasibility when the wind turns faster than the yaw drive
    hessian : {"exact", "limited-memory"}
    pairs : {"auto", "dense", "pruned"}
        ``pruned``: the graph holds only the pairs that can interact in the problem's direction
        sector (``casadi_wake.wake.pairs``; one NLP per sector structure, built on first use and
        kept); ``dense``: every pair, one NLP for all directions; ``auto``: pruned from
        ``PRUNE_MIN_TURBINES`` turbines on, or from ``PRUNE_MIN_PAIR_SCENARIOS`` scenarios x
        pairs per step (a small farm under many scenarios: 3x3 with 405 scenarios solves in
        about half the time), when the model has the footprint. Identical results.
    ipopt_options : dict, optional
        IPOPT (``ipopt.*`` names without the prefix) or CasADi ``nlpsol`` options merged
        into the defaults, e.g. ``{"tol": 1e-8}`` or ``{"jit": True, "compiler": "shell"}``.
    risk_alpha : float in (0, 1), optional
        Maximise the CVaR of the farm gain over the worst ``risk_alpha`` share of the
        scenarios instead of the expected power (see ``solve_setpoints``).
    """

    def __init__(self, model: LiftingLineModel, farm: WindFarm, n_scenarios: int,
                 horizon: int = 1, rate_limited: bool = False, soft_bounds: bool = True,
                 hessian: str = "limited-memory", ipopt_options: dict | None = None,
                 pairs: str = "auto", risk_alpha: float | None = None):
        v.choice("hessian", hessian, ("exact", "limited-memory"))
        v.choice("pairs", pairs, PAIRS)
        if pairs == "pruned" and not model.footprint:
            raise ValueError("pairs='pruned' needs a model with footprint=True (without it "
                             "every downstream pair interacts)")
        self.model, self.farm = model, farm
        n = farm.n_turbines
        self.pruned = pairs == "pruned" or (pairs == "auto" and model.footprint and (
            n >= PRUNE_MIN_TURBINES or n_scenarios * n * (n - 1) // 2 >= PRUNE_MIN_PAIR_SCENARIOS))
        if risk_alpha is not None and not 0.0 < float(risk_alpha) < 1.0:
            raise ValueError(f"risk_alpha must lie in (0, 1) (1 is the mean: leave it None), "
                             f"got {risk_alpha!r}")
        self._nlp_args = (n_scenarios, horizon, rate_limited, soft_bounds, hessian,
                          ipopt_options, risk_alpha)
        self._sectors: dict = {}      # sector key -> PairStructure
        self._nlps: dict = {}         # structure key -> SetpointNLP
        self._dense = None if self.pruned else SetpointNLP(
            model.graph(farm.n_turbines, farm), *self._nlp_args)
        self.nlp = self._dense
        self.n_solves = 0

    @property
    def n_built(self) -> int:
        """NLPs built so far (one per sector structure when pruned)."""
        return len(self._nlps) + (self._dense is not None)

    def _pick_structure(self, active: set, directions_deg, kw_max: float):
        """The cached sector structure covering ``active``, or None (the dense graph) when the
        problem spans more than ``MAX_SECTOR_DEG`` (a horizon over many directions) or no
        single turbine order serves all its pairs."""
        from ..wake.pairs import sector_key, sector_structure

        key = sector_key(directions_deg, kw_max)
        if key[1] - key[0] > MAX_SECTOR_DEG or self.farm.mixed_diameters:
            return None       # (the sector structures assume one rotor diameter)
        st = self._sectors.get(key)
        if st is None or not active <= st.pair_ids:
            extra = active | (st.pair_ids if st is not None else set())
            st = sector_structure(self.farm.x_m, self.farm.y_m, self.farm.diameter_m, key,
                                  extra)
            if st is None:
                return None
            self._sectors[key] = st
        return st

    def _nlp_for(self, structure) -> SetpointNLP:
        if structure is None:
            if self._dense is None:
                self._dense = SetpointNLP(self.model.graph(self.farm.n_turbines, self.farm),
                                          *self._nlp_args)
            return self._dense
        nlp = self._nlps.get(structure.key)
        if nlp is None:
            graph = self.model.graph(self.farm.n_turbines, self.farm, structure)
            nlp = self._nlps[structure.key] = SetpointNLP(graph, *self._nlp_args)
        return nlp

    def solve(self, wind_direction_deg, wind_speed_ms, kw, sigma0, scenarios=None,
              yaw_bounds_deg=DEFAULT_BOUNDS_DEG, dt_s=None, rate_limit_deg_s=DEFAULT_RATE_DEG_S,
              nacelle_deg=None, yaw_init_deg=None, yaw_prev_deg=None,
              travel_penalty=0.0, setpoint_step_limit_deg=None,
              deflection_gain=None, also_default_start: bool = False) -> SetpointResult:
        """Solve with new numbers; see ``solve_setpoints`` for the arguments.

        ``setpoint_step_limit_deg`` (rate-limited optimizers only) bounds the change of the
        set-point itself between consecutive steps, ``|gamma_k - gamma_{k-1}| <= limit``,
        instead of the nacelle rate: the rate-aware lookup table uses it over neighbouring
        direction bins (the first step is free). ``deflection_gain``: the steering response
        of this solve (default: the model's); it changes numbers only, not the NLP.
        ``also_default_start``: with a warm start (``yaw_init_deg`` / ``yaw_prev_deg``), solve
        the same problem from the default start too and keep the better optimum (the warm
        one only if strictly better); ``info["start"]`` says which (``"warm"`` /
        ``"default"``), ``iterations`` counts both solves."""
        model = (self.model if deflection_gain is None
                 or float(deflection_gain) == self.model.deflection_gain
                 else self.model.with_options(deflection_gain=float(deflection_gain)))
        prob = build_problem(model, self.farm, wind_direction_deg, wind_speed_ms, kw,
                             sigma0, scenarios, dt_s,
                             self._pick_structure if self.pruned else None)
        nlp = self.nlp = self._nlp_for(prob.structure)
        n, k = nlp.n, nlp.k
        if prob.horizon != k or prob.steps[0].weight_s.size != nlp.s:
            raise ValueError(f"problem has K={prob.horizon}, S={prob.steps[0].weight_s.size}; "
                             f"this optimizer was built for K={k}, S={nlp.s}")
        lo, hi = _bounds(yaw_bounds_deg, n, k, prob.resolved)
        wd = prob.wind_direction_deg_k
        if nlp.rate_limited and setpoint_step_limit_deg is not None:
            lim = float(v.finite_array("setpoint_step_limit_deg", setpoint_step_limit_deg,
                                       ndim=(0,)))
            if lim <= 0:
                raise ValueError(f"setpoint_step_limit_deg must be positive, got {lim!r}")
            c = np.zeros((k, n))
            allowed = np.full((k, n), lim)
            allowed[0] = 1e6
            phi0 = None
        elif nlp.rate_limited:
            if dt_s is None:
                raise ValueError("dt_s (step lengths, s) is required with rate limits")
            rate = float(v.finite_array("rate_limit_deg_s", rate_limit_deg_s, ndim=(0,)))
            if rate <= 0:
                raise ValueError(f"rate_limit_deg_s must be positive, got {rate!r}")
            dt = v.per_scenario("dt_s", dt_s, k)
            phi0 = (np.full(n, wd[0]) if nacelle_deg is None
                    else v.per_turbine("nacelle_deg", nacelle_deg, 1, n)[0])
            c = np.vstack([wrap_deg(wd[0] - phi0)[None, :],
                           np.repeat(wrap_deg(np.diff(wd))[:, None], n, 1)])
            allowed = np.repeat((rate * dt)[:, None], n, 1)
        else:
            c = allowed = np.zeros((k, n))
            phi0 = None
        def run(x0):
            raw = nlp.solve(prob.steps, np.deg2rad(c), np.deg2rad(allowed), np.deg2rad(lo),
                            np.deg2rad(hi), np.deg2rad(x0),
                            float(travel_penalty) * 180.0 / np.pi / n)
            self.n_solves += 1
            return self._result(raw, prob, lo, hi, c, allowed, phi0, yaw_prev_deg)

        warm_given = yaw_init_deg is not None or yaw_prev_deg is not None
        if not (also_default_start and warm_given):
            return run(self._initial(yaw_init_deg, yaw_prev_deg, k, n))
        # one problem, two starts: a warm start alone can hold IPOPT in the branch it came
        # from where the optimum flips (tests/test_tables.py)
        default = run(self._initial(None, None, k, n))
        warm = run(self._initial(yaw_init_deg, yaw_prev_deg, k, n))
        # mirror optima of a symmetric bin (a row aligned with the wind) tie to round-off:
        # the warm start is kept only where it is better beyond that, so that a tie goes to
        # the default start's sign, not to the neighbour's round-off
        keep_warm = warm.success and (
            not default.success or warm.expected_power > default.expected_power
            + TIE_RTOL * abs(default.expected_power))
        res = warm if keep_warm else default
        res.iterations = default.iterations + warm.iterations
        res.info["start"] = "warm" if keep_warm else "default"
        return res

    @staticmethod
    def _initial(yaw_init_deg, yaw_prev_deg, k, n):
        for name, val in (("yaw_init_deg", yaw_init_deg), ("yaw_prev_deg", yaw_prev_deg)):
            if val is not None:
                arr = v.finite_array(name, val, ndim=(0, 1, 2))
                return np.broadcast_to(arr if arr.ndim < 2 else arr, (k, n)).copy()
        return np.full((k, n), TIE_BREAK_DEG)

    def _result(self, raw, prob, lo, hi, c, allowed, phi0, yaw_prev_deg) -> SetpointResult:
        stats = raw["stats"]
        status = str(stats.get("return_status", "unknown"))
        success = bool(stats.get("success", False)) or status == "Solved_To_Acceptable_Level"
        gamma = np.rad2deg(raw["gamma_kn"])
        n, k = self.nlp.n, self.nlp.k

        def at(gamma_deg):  # per-step values and scenario farm powers of given set-points
            x = np.concatenate([np.deg2rad(gamma_deg).ravel(), np.zeros(self.nlp.n_x - n * k)])
            return self.nlp.diagnose(x, raw["p"])

        if not success:
            fallback = (np.zeros((k, n)) if yaw_prev_deg is None else
                        np.broadcast_to(v.finite_array("yaw_prev_deg", yaw_prev_deg), (k, n)))
            gamma = np.array(fallback, float)
            raw["step_values"], raw["farm_ks"] = at(gamma)
        unit = self.farm.power_scale_kw
        step_power = raw["step_values"] * n / prob.step_weight_k * unit
        step_base = at(np.zeros((k, n)))[0] * n / prob.step_weight_k * unit
        expected = float(np.dot(step_power, prob.step_weight_k))
        bound_viol = float(max(np.max(lo - gamma), np.max(gamma - hi), 0.0))
        nacelle = prob.wind_direction_deg_k[:, None] - gamma
        rate_viol = 0.0
        if self.nlp.rate_limited:
            prev = np.vstack([np.zeros((1, n)), gamma[:-1]])
            dphi = c - gamma + prev
            rate_viol = float(max(np.max(np.abs(dphi) - allowed), 0.0))
        # per-scenario farm power in the result's unit (nominal free-stream power, or kW)
        scen = raw["farm_ks"] * np.array([speed_factor(self.farm, r)
                                          for r in prob.resolved]) * unit
        if success and bound_viol > 1e-6:
            status += f" (soft yaw bounds exceeded by {bound_viol:.3g} deg: rate limit)"
        return SetpointResult(
            yaw_deg=gamma[0] if k == 1 else gamma, expected_power=expected,
            scenario_power=scen[0] if k == 1 else scen, success=success, status=status,
            method="ipopt", iterations=int(stats.get("iter_count", 0)),
            n_evals_f=int(stats.get("n_call_nlp_f", 0)),
            n_evals_grad=int(stats.get("n_call_nlp_grad_f", 0)), wall_time_s=raw["wall_s"],
            bound_violation_deg=bound_viol, rate_violation_deg=rate_viol,
            nacelle_deg=wrap360(nacelle), step_expected_power=step_power,
            baseline_power=float(np.dot(step_base, prob.step_weight_k)),
            step_baseline_power=step_base,
            info={"build_time_s": self.nlp.build_time_s, "n_pairs": self.nlp.expect.graph.n_pairs,
                  "pruned": prob.structure is not None})


def expected_power(model: LiftingLineModel, farm: WindFarm, yaw_deg, wind_direction_deg: float,
                   wind_speed_ms: float, kw=0.1, sigma0=0.25, scenarios=None) -> float:
    """Expected farm power of given set-points (deg) over a scenario set, in the units of
    ``SetpointResult.expected_power`` (evaluated directly, no optimisation)."""
    sc = scenarios or ScenarioSet.deterministic()
    r = sc.resolve(farm.n_turbines, wind_direction_deg, wind_speed_ms, kw, sigma0)
    yaw = np.asarray(yaw_deg, float)[None, :] + r["yaw_error_deg"]
    p = model.turbine_powers(farm, r["wind_direction_deg"], r["wind_speed_ms"], yaw, r["kw"],
                             r["sigma0"], deflection_gain=r["deflection_gain"])
    return float(np.dot(r["weights"] * speed_factor(farm, r), p.sum(1)))


def _optimizer_for(model, farm, n_scenarios, horizon, rate_limited, soft_bounds, hessian,
                   risk_alpha=None):
    # the steering response enters the pair numbers only: one NLP serves every gain
    key = (tuple(kv for kv in model_key(model) if kv[0] != "deflection_gain"), farm.x_m.tobytes(), farm.y_m.tobytes(), farm.diameter_m,
           farm.turbine_key, n_scenarios, horizon, rate_limited, soft_bounds, hessian,
           risk_alpha)
    return CACHE.get("optimizer", key, lambda: SetpointOptimizer(
        model, farm, n_scenarios, horizon, rate_limited, soft_bounds, hessian,
        risk_alpha=risk_alpha))


def solve_setpoints(model: LiftingLineModel, farm: WindFarm, wind_direction_deg, wind_speed_ms,
                    kw=0.1, sigma0=0.25, scenarios=None, yaw_bounds_deg=DEFAULT_BOUNDS_DEG,
                    dt_s=None, rate_limit_deg_s=DEFAULT_RATE_DEG_S, nacelle_deg=None,
                    yaw_init_deg=None, yaw_prev_deg=None, travel_penalty=0.0,
                    soft_bounds=True, hessian="limited-memory",
                    risk_alpha: float | None = None,
                    also_default_start: bool = False) -> SetpointResult:
    """Maximise expected farm power over yaw set-points with IPOPT.

    Parameters
    ----------
    model, farm
    wind_direction_deg : float, or (K,) for a horizon of K decisions (deg)
    wind_speed_ms : float, nominal free-stream speed (m/s)
    kw, sigma0 : float or (N,), nominal wake parameters (scenario sets may replace them)
    scenarios : ScenarioSet, list of K ScenarioSets of one shape, or None (deterministic)
    yaw_bounds_deg : (min, max), or (N, 2) / (K, N, 2) per turbine (deg); default +-30
    dt_s : float or (K,), step lengths (s). Given, the yaw-rate limit applies: the nacelle
        position ``phi = alpha - gamma`` may change by at most ``rate_limit_deg_s * dt_s[k]``
        per step, the first step measured from ``nacelle_deg`` (default: aligned with the
        first direction). Omitted: a static set-point problem without rate limits.
    rate_limit_deg_s : float, default 0.5 deg/s
    nacelle_deg : float or (N,), currently applied compass nacelle positions (deg)
    yaw_init_deg : (N,) or (K, N), initial guess (default +1 deg everywhere, which breaks the
        tie of a symmetric aligned layout; its two mirror optima are equally good and either
        may be returned)
    yaw_prev_deg : previous set-points: warm start, and the fallback if the solve fails
    travel_penalty : float, cost per degree of nacelle travel (farm-power units)
    soft_bounds : bool, with rate limits, bound violations are penalised and reported rather
        than making the problem infeasible
    hessian : {"exact", "limited-memory"}
    risk_alpha : float in (0, 1), optional
        Maximise the CVaR of the farm gain over the scenarios (the mean of the worst
        ``risk_alpha`` share of their gains over aligned operation) instead of the expected
        power: a risk-aware objective (``SetpointNLP``). None:
        the expected power.
    also_default_start : bool
        With a warm start, also solve from the default start and keep the better optimum
        (``SetpointOptimizer.solve``); the lookup tables' chains use it.

    Returns
    -------
    SetpointResult (never raises for a failed solve: ``success`` is False and ``yaw_deg`` the
    fallback). Invalid input raises ``ValueError`` before any work.
    """
    k = int(np.size(wind_direction_deg))
    s = (scenarios[0] if isinstance(scenarios, (list, tuple)) else
         scenarios or ScenarioSet.deterministic()).n
    rate_limited = dt_s is not None
    opt = _optimizer_for(model, farm, s, k, rate_limited, soft_bounds, hessian, risk_alpha)
    return opt.solve(wind_direction_deg, wind_speed_ms, kw, sigma0, scenarios, yaw_bounds_deg,
                     dt_s, rate_limit_deg_s, nacelle_deg, yaw_init_deg, yaw_prev_deg,
                     travel_penalty, deflection_gain=model.deflection_gain,
                     also_default_start=also_default_start)
