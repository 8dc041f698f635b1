"""The paper's optimiser, kept as the comparison baseline (spec section 7).

Adam without bias correction on the same expected-power graph the IPOPT solver uses, with its
exact gradient: learning rate 1e-3 rad, betas (0.9, 0.999), eps 1e-12, at most 1000 iterations,
stop when the relative change of the objective falls below 1e-8, start from zero yaw, return the
best iterate seen. No bounds and no rate limits, unless ``clip_to_bounds`` asks to project each
iterate onto the bounds (for a fair comparison).

Tie-break: a perfectly aligned, symmetric layout has zero gradient at zero yaw, where Adam's
first step is 0/(0 + eps) = 0 and the paper's optimiser would stay. If the gradient at the start
is (numerically) zero, the start is moved to +1 deg on every turbine, the same tie-break the
IPOPT solver uses, and ``info["tie_break"]`` says so.
"""

from __future__ import annotations

import time

import numpy as np

from ..runs.cache import CACHE, model_key
from ..wake.farm import WindFarm
from ..wake.graph.expectation import ExpectedPower
from ..wake.graph.wake import BufferedCall
from ..wake.model import LiftingLineModel
from .result import SetpointResult
from .setpoints import DEFAULT_BOUNDS_DEG, TIE_BREAK_DEG, _bounds, build_problem, speed_factor


def _expected_function(model: LiftingLineModel, farm: WindFarm, s: int):
    n = farm.n_turbines

    def build():
        expect = ExpectedPower(model.graph(n, farm), s)
        return expect, BufferedCall(expect.function())

    return CACHE.get("expected", (model_key(model), n, farm.turbine_key, s), build)


def gradient_ascent(model: LiftingLineModel, farm: WindFarm, wind_direction_deg: float,
                    wind_speed_ms: float, kw=0.1, sigma0=0.25, scenarios=None,
                    clip_to_bounds: bool = False, yaw_bounds_deg=DEFAULT_BOUNDS_DEG,
                    learning_rate: float = 1e-3, betas=(0.9, 0.999), eps: float = 1e-12,
                    max_iter: int = 1000, rtol: float = 1e-8) -> SetpointResult:
    """Adam gradient ascent of the expected power (one decision, no rate limits): the
    paper's optimiser, kept as the comparison baseline.

    Parameters
    ----------
    model : LiftingLineModel
    farm : WindFarm
    wind_direction_deg : float
        Wind direction (deg, meteorological); one decision only.
    wind_speed_ms : float
        Nominal free-stream speed (m/s).
    kw, sigma0 : float or array (N,)
        Wake expansion rate (dimensionless) and initial wake width (rotor diameters); a
        scenario set with parameter scenarios replaces them.
    scenarios : ScenarioSet, optional
        Scenarios of the expectation (None: deterministic).
    clip_to_bounds : bool
        Project every iterate on ``yaw_bounds_deg``; otherwise the bounds are only used to
        report ``bound_violation_deg``.
    yaw_bounds_deg : (min, max) or array (N, 2)
        Yaw bounds (deg).
    learning_rate : float
        Adam step (rad), default 1e-3.
    betas : (float, float)
        Adam's moment decay rates, default (0.9, 0.999); no bias correction (the paper's).
    eps : float
        Adam's denominator offset, default 1e-12.
    max_iter : int
        Iteration limit, default 1000.
    rtol : float
        Stop when the relative change of the objective falls below it (default 1e-8).

    Returns
    -------
    SetpointResult
        The best iterate seen (``method = "gradient-ascent"``), the same type as
        ``solve_setpoints``.
    """
    if np.ndim(wind_direction_deg) != 0:
        raise ValueError(f"gradient_ascent solves one decision: wind_direction_deg must be a "
                         f"scalar, got shape {np.shape(wind_direction_deg)}")
    if not (isinstance(max_iter, int) and max_iter >= 1):
        raise ValueError(f"max_iter must be a positive integer, got {max_iter!r}")
    prob = build_problem(model, farm, wind_direction_deg, wind_speed_ms, kw, sigma0, scenarios)
    n = farm.n_turbines
    lo, hi = (np.deg2rad(b[0]) for b in _bounds(yaw_bounds_deg, n, 1, prob.resolved))
    expect, fn = _expected_function(model, farm, prob.steps[0].weight_s.size)
    p = expect.pack(prob.steps[0])
    b1, b2 = betas
    t0 = time.perf_counter()

    def evaluate(g):
        val, grad, farm_s = fn(g, p)
        return float(val[0]), grad, farm_s

    gamma = np.zeros(n)
    f, grad, farm_s = evaluate(gamma)
    evals, tie = 1, False
    if np.max(np.abs(grad)) < 1e-14:
        gamma = np.full(n, np.deg2rad(TIE_BREAK_DEG))
        f, grad, farm_s = evaluate(gamma)
        evals, tie = 2, True
    best = (f, gamma.copy(), farm_s)
    m = np.zeros(n)
    vv = np.zeros(n)
    status, it = "max_iter", 0
    for it in range(1, max_iter + 1):
        m = b1 * m + (1 - b1) * grad
        vv = b2 * vv + (1 - b2) * grad**2
        gamma = gamma + learning_rate * m / (np.sqrt(vv) + eps)
        if clip_to_bounds:
            gamma = np.clip(gamma, lo, hi)
        f_new, grad, farm_s = evaluate(gamma)
        evals += 1
        if not np.isfinite(f_new):
            status = "non-finite objective"
            break
        if f_new > best[0]:
            best = (f_new, gamma.copy(), farm_s)
        if abs(f_new - f) <= rtol * abs(f):
            f = f_new
            status = "converged"
            break
        f = f_new
    wall = time.perf_counter() - t0
    yaw = np.rad2deg(best[1])
    lo_d, hi_d = np.rad2deg(lo), np.rad2deg(hi)
    unit = farm.power_scale_kw
    speed = speed_factor(farm, prob.resolved[0]) * unit
    return SetpointResult(
        yaw_deg=yaw, expected_power=best[0] * n * unit, scenario_power=best[2] * speed,
        success=status == "converged", status=status,
        method="adam-clipped" if clip_to_bounds else "adam", iterations=it, n_evals_f=evals,
        n_evals_grad=evals, wall_time_s=wall,
        bound_violation_deg=float(max(np.max(lo_d - yaw), np.max(yaw - hi_d), 0.0)),
        nacelle_deg=np.mod(prob.wind_direction_deg_k[:, None] - yaw[None, :], 360.0),
        step_expected_power=np.array([best[0] * n * unit]), info={"tie_break": tie})
