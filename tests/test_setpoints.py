"""IPOPT set-point solves: bounds, rate limits, sign convention, expectation, brute force."""

import re

import numpy as np
import pytest

from casadi_wake import (LiftingLineModel, ScenarioSet, SetpointOptimizer, WindFarm,
                         gradient_ascent, solve_setpoints)

D = 126.0
PAIR = WindFarm([0.0, 7 * D], [0.0, 0.3 * D], D)
ROW3 = WindFarm([0.0, 5 * D, 10 * D], [0.0, 0.0, 0.0], D)


@pytest.fixture(scope="module")
def m():
    return LiftingLineModel()


def robust_set():
    return (ScenarioSet.uniform_direction(5.0, 5)
            * ScenarioSet.parameters([0.03, 0.05, 0.08], [0.22, 0.25, 0.28], [0.25, 0.5, 0.25])
            * ScenarioSet.gaussian_yaw_error(0.4, 5.6, 3))


def weighted_sum(m, farm, res, wd, ws, kw, sigma0, sc):
    r = sc.resolve(farm.n_turbines, wd, ws, kw, sigma0)
    yaw = np.asarray(res.yaw_deg)[None, :] + r["yaw_error_deg"]
    p = m.turbine_powers(farm, r["wind_direction_deg"], r["wind_speed_ms"], yaw, r["kw"],
                         r["sigma0"]).sum(1) * r["speed_weight"]
    return p, float(np.dot(r["weights"], p))


@pytest.mark.parametrize("bounds", [(-30.0, 30.0), (-10.0, 5.0), (0.0, 12.0)])
def test_bounds_respected(m, bounds):
    farm = WindFarm.grid(2, 3, 5.0, D)
    res = solve_setpoints(m, farm, 272.0, 8.0, 0.05, 0.25, scenarios=robust_set(),
                          yaw_bounds_deg=bounds)
    assert res.success
    assert np.all(res.yaw_deg >= bounds[0] - 1e-7) and np.all(res.yaw_deg <= bounds[1] + 1e-7)
    assert res.bound_violation_deg < 1e-6
    # with tight bounds at least one bound is active
    if bounds != (-30.0, 30.0):
        assert np.min(np.abs(np.subtract.outer(res.yaw_deg, bounds))) < 1e-6


def test_expected_power_is_weighted_sum_of_scenarios(m):
    sc = robust_set() * ScenarioSet.weibull_speed(3.8, 7.0, 7.0, 9.0, 3)
    res = solve_setpoints(m, ROW3, 268.0, 8.0, 0.05, 0.25, scenarios=sc)
    per, total = weighted_sum(m, ROW3, res, 268.0, 8.0, 0.05, 0.25, sc)
    np.testing.assert_allclose(res.scenario_power, per, rtol=1e-10)
    assert res.expected_power == pytest.approx(total, rel=1e-10)


@pytest.mark.parametrize("one", [ScenarioSet.uniform_direction(5.0, 1),
                                 ScenarioSet.gaussian_yaw_error(0.0, 0.0, 1),
                                 ScenarioSet.uniform_direction(0.0, 7) *
                                 ScenarioSet.parameters([0.05], [0.25])])
def test_one_node_set_is_deterministic(m, one):
    det = solve_setpoints(m, ROW3, 273.0, 8.0, 0.05, 0.25)
    res = solve_setpoints(m, ROW3, 273.0, 8.0, 0.05, 0.25, scenarios=one)
    np.testing.assert_allclose(res.yaw_deg, det.yaw_deg, atol=1e-9)
    assert res.expected_power == pytest.approx(det.expected_power, rel=1e-12)


@pytest.mark.parametrize("scen", [None, "robust"])
def test_matches_brute_force_grid(m, scen):
    sc = robust_set() if scen else None
    res = solve_setpoints(m, PAIR, 270.0, 8.0, 0.05, 0.25, scenarios=sc)
    step = 0.25
    g1, g2 = np.meshgrid(np.arange(-30, 30 + step, step), np.arange(-30, 30 + step, step))
    yaw = np.column_stack([g1.ravel(), g2.ravel()])
    sc = sc or ScenarioSet.deterministic()
    r = sc.resolve(2, 270.0, 8.0, 0.05, 0.25)
    best = -np.inf
    for s in range(sc.n):  # grid over yaw for each scenario, accumulated
        p = m.turbine_powers(PAIR, np.full(len(yaw), r["wind_direction_deg"][s]), 8.0,
                             yaw + r["yaw_error_deg"][s], r["kw"][s], r["sigma0"][s]).sum(1)
        best = p * r["weights"][s] if s == 0 else best + p * r["weights"][s]
    i = int(np.argmax(best))
    assert res.expected_power >= best[i] - 1e-9
    np.testing.assert_allclose(res.yaw_deg, yaw[i], atol=step)


def test_rate_limit_active_and_met(m):
    """The wind holds at 275 deg where the optimum is ~18 deg of yaw; the nacelle starts aligned
    and may turn only 6 deg per step: the first steps ride the limit exactly."""
    farm = WindFarm([0.0, 5 * D], [0.0, 0.0], D)
    free = solve_setpoints(m, farm, 275.0, 8.0, 0.05, 0.25)
    assert free.yaw_deg[0] > 12.0
    res = solve_setpoints(m, farm, [275.0] * 4, 8.0, 0.05, 0.25, dt_s=60.0,
                          rate_limit_deg_s=0.1, nacelle_deg=275.0)
    assert res.success
    phi = np.vstack([[275.0, 275.0], res.nacelle_deg])
    dphi = np.abs(np.diff(phi, axis=0))
    assert dphi.max() <= 6.0 + 1e-6
    assert dphi.max() == pytest.approx(6.0, abs=1e-6)          # active
    assert dphi[0, 0] == pytest.approx(6.0, abs=1e-6)
    assert res.rate_violation_deg < 1e-6
    np.testing.assert_allclose(res.yaw_deg[-1], free.yaw_deg, atol=1e-3)  # reached later


def test_sign_convention_nacelle_is_alpha_minus_gamma(m):
    """A nacelle that cannot move while the wind veers clockwise sees gamma = alpha - phi > 0."""
    farm = WindFarm([0.0], [0.0], D)
    res = solve_setpoints(m, farm, [280.0], 8.0, 0.05, 0.25, dt_s=1.0, rate_limit_deg_s=1e-9,
                          nacelle_deg=270.0)
    assert res.yaw_deg[0] == pytest.approx(10.0, abs=1e-5)
    assert res.nacelle_deg[0, 0] == pytest.approx(270.0, abs=1e-5)
    # across north: nacelle 355, wind from 5 deg -> misalignment +10 deg
    res = solve_setpoints(m, farm, [5.0], 8.0, 0.05, 0.25, dt_s=1.0, rate_limit_deg_s=1e-9,
                          nacelle_deg=355.0)
    assert res.yaw_deg[0] == pytest.approx(10.0, abs=1e-5)


def test_infeasible_bounds_become_reported_violation(m):
    farm = WindFarm([0.0, 5 * D], [0.0, 0.0], D)
    res = solve_setpoints(m, farm, [330.0], 8.0, 0.05, 0.25, dt_s=10.0, rate_limit_deg_s=0.5,
                          nacelle_deg=270.0)
    assert res.success
    assert res.bound_violation_deg == pytest.approx(60.0 - 5.0 - 30.0, abs=1e-4)
    assert res.rate_violation_deg < 1e-6
    assert "exceeded" in res.status
    hard = solve_setpoints(m, farm, [330.0], 8.0, 0.05, 0.25, dt_s=10.0, rate_limit_deg_s=0.5,
                           nacelle_deg=270.0, soft_bounds=False)
    assert not hard.success and "nfeasible" in hard.status
    np.testing.assert_allclose(hard.yaw_deg, 0.0)  # documented fallback without previous yaw


def test_travel_penalty_reduces_travel(m):
    farm = WindFarm([0.0, 5 * D], [0.0, 0.0], D)
    wd = [275.0, 265.0, 275.0, 265.0]
    free = solve_setpoints(m, farm, wd, 8.0, 0.05, 0.25, dt_s=60.0, nacelle_deg=275.0)
    pen = solve_setpoints(m, farm, wd, 8.0, 0.05, 0.25, dt_s=60.0, nacelle_deg=275.0,
                          travel_penalty=0.05)

    def travel(r):
        return np.abs(np.diff(np.vstack([[275.0, 275.0], r.nacelle_deg]), axis=0)).sum()

    assert travel(pen) < travel(free) - 1.0
    assert pen.expected_power <= free.expected_power + 1e-9


def test_failed_solve_falls_back_to_previous(m):
    opt = SetpointOptimizer(m, ROW3, 1, ipopt_options={"max_iter": 1})
    res = opt.solve(273.0, 8.0, 0.05, 0.25, yaw_prev_deg=[3.0, 2.0, 1.0])
    assert not res.success and res.status == "Maximum_Iterations_Exceeded"
    np.testing.assert_allclose(res.yaw_deg, [3.0, 2.0, 1.0])
    base = m.turbine_powers(ROW3, 273.0, 8.0, [3.0, 2.0, 1.0], 0.05, 0.25).sum()
    assert res.expected_power == pytest.approx(base, rel=1e-10)


def test_built_once_and_resolved(m):
    from casadi_wake.runs.cache import CACHE

    CACHE.clear()
    model = LiftingLineModel()
    sc = ScenarioSet.uniform_direction(4.0, 5)
    results = [solve_setpoints(model, ROW3, wd, 8.0, kw, 0.25, scenarios=sc)
               for wd, kw in [(268.0, 0.04), (272.0, 0.06), (275.0, 0.05)]]
    twin = LiftingLineModel()        # same options: shares the built NLP
    results.append(solve_setpoints(twin, ROW3, 268.0, 8.0, 0.04, 0.25, scenarios=sc))
    opts = CACHE.entries("optimizer")
    assert len(opts) == 1 and opts[0].n_solves == 4
    np.testing.assert_allclose(results[3].yaw_deg, results[0].yaw_deg, atol=1e-9)
    assert len({tuple(np.round(r.yaw_deg, 6)) for r in results}) == 3


def test_gradient_ascent_baseline(m):
    sc = ScenarioSet.uniform_direction(half_width_deg=5.0, n=9)
    ip = solve_setpoints(m, PAIR, 270.0, 8.0, 0.03, 0.25, scenarios=sc)
    ga = gradient_ascent(m, PAIR, 270.0, 8.0, 0.03, 0.25, scenarios=sc)
    assert ga.method == "adam" and ga.n_evals_grad == ga.n_evals_f
    assert ga.expected_power <= ip.expected_power + 1e-9
    assert ga.expected_power == pytest.approx(ip.expected_power, rel=1e-4)


def test_gradient_ascent_tie_break_and_clip(m):
    farm = WindFarm([0.0, 7 * D], [0.0, 0.0], D)  # aligned: zero gradient at zero yaw
    ga = gradient_ascent(m, farm, 270.0, 8.0, 0.03, 0.25)
    assert ga.info["tie_break"] and ga.yaw_deg[0] == pytest.approx(18.5, abs=0.5)
    ip = solve_setpoints(m, farm, 270.0, 8.0, 0.03, 0.25)
    assert ip.yaw_deg[0] == pytest.approx(ga.yaw_deg[0], abs=0.2)  # same branch, same tie-break
    clipped = gradient_ascent(m, farm, 270.0, 8.0, 0.1, 0.25, clip_to_bounds=True,
                              yaw_bounds_deg=(-5.0, 5.0))
    assert clipped.yaw_deg.max() <= 5.0 + 1e-12 and clipped.bound_violation_deg == 0.0


@pytest.mark.parametrize("kwargs, words", [
    (dict(yaw_bounds_deg=(10.0, -10.0)), ["yaw_bounds_deg", "min > max"]),
    (dict(yaw_bounds_deg=(-95.0, 10.0)), ["yaw_bounds_deg"]),
    (dict(dt_s=60.0, rate_limit_deg_s=0.0), ["rate_limit_deg_s", "0.0"]),
    (dict(dt_s=-5.0), ["dt_s", "-5"]),
    (dict(dt_s=0.0), ["dt_s", "0"]),
    (dict(scenarios=ScenarioSet.parameters(np.full((2, 4), 0.05), np.full((2, 4), 0.25))),
     ["kw", "4", "3"]),
    (dict(scenarios=ScenarioSet.gaussian_yaw_error(0.0, 30.0, 7)), ["yaw error", "90"]),
])
def test_bad_solver_input(m, kwargs, words):
    with pytest.raises(ValueError) as err:
        solve_setpoints(m, ROW3, 270.0, 8.0, 0.05, 0.25, **kwargs)
    for w in words:
        assert w in str(err.value)


def test_horizon_sets_must_share_shape(m):
    with pytest.raises(ValueError, match="share one shape"):
        solve_setpoints(m, ROW3, [270.0, 271.0], 8.0, 0.05, 0.25, dt_s=30.0,
                        scenarios=[ScenarioSet.uniform_direction(3.0, 3),
                                   ScenarioSet.uniform_direction(3.0, 5)])


def test_baseline_power_is_zero_yaw_expected_power(m):
    from casadi_wake.control.setpoints import expected_power

    sc = robust_set()
    res = solve_setpoints(m, ROW3, 268.0, 8.0, 0.05, 0.25, scenarios=sc)
    base = expected_power(m, ROW3, np.zeros(3), 268.0, 8.0, 0.05, 0.25, sc)
    assert res.baseline_power == pytest.approx(base, rel=1e-10)
    assert res.gain == pytest.approx(res.expected_power / base - 1.0)


@pytest.mark.parametrize("case", ["dense", "pruned", "turbine curves"])
def test_nlp_objective_gradient_equals_automatic_differentiation(case):
    """The static NLP's objective gradient (mapped per-scenario SX reverse sweeps, given to
    IPOPT as nlp_grad_f) equals CasADi's differentiation of the expected-power expression."""
    import casadi as ca

    from casadi_wake import SetpointOptimizer
    from casadi_wake.control.setpoints import build_problem

    if case == "turbine curves":
        from casadi_wake.wake.turbine import Turbine, floris_library_yaml

        farm = WindFarm.grid(2, 3, 6.0, turbine=Turbine.from_floris_yaml(
            floris_library_yaml("nrel_5MW")))
    else:
        farm = WindFarm.grid(3, 3, 5.0) if case == "dense" else WindFarm.grid(4, 5, 5.0)
    model = LiftingLineModel()
    sc = ScenarioSet.uniform_direction(3.0, 5) * ScenarioSet.gaussian_yaw_error(0.4, 5.6, 3)
    opt = SetpointOptimizer(model, farm, sc.n, pairs="pruned" if case == "pruned" else "dense")
    assert opt.solve(270.0, 9.0, 0.05, 0.25, sc).success
    nlp = opt.nlp
    assert nlp.sweep_gradient and opt.pruned == (case == "pruned")
    prob = build_problem(model, farm, 270.0, 9.0, 0.05, 0.25, sc,
                         pick_structure=opt._pick_structure if opt.pruned else None)
    n = farm.n_turbines
    p = np.concatenate([nlp.expect.pack(st) for st in prob.steps] + [np.zeros(n), [0.0]])
    x = np.deg2rad(np.random.default_rng(1).uniform(-20, 20, n))
    f_custom, g_custom = nlp.solver.get_function("nlp_grad_f")(x, p)
    xs, ps = ca.MX.sym("x", n), ca.MX.sym("p", p.size)
    v, _ = nlp.expect.expression(xs, ps[:nlp.expect.size])
    f_ad, g_ad = ca.Function("ad", [xs, ps], [-v, -ca.gradient(v, xs)])(x, p)
    assert float(f_custom) == pytest.approx(float(f_ad), rel=1e-14)
    assert np.max(np.abs(np.array(g_custom) - np.array(g_ad))) <= 1e-12 * np.abs(g_ad).max()


@pytest.mark.parametrize("rows, s, wd", [(20, 1, 315.0), (10, 9, 315.0), (15, 1, 301.7)])
def test_large_diagonal_solves_converge_to_a_stationary_point(rows, s, wd):
    """The cases that stopped at IPOPT's iteration limit (20x20, 315 deg: 300 iterations,
    zero gain) or at its 'acceptable' level before the objective was scaled to the farm
    total: converged, within 100 iterations, and first-order optimal by central finite
    differences of the model's farm power (turbines off their bounds: zero slope; on a bound:
    the slope points outwards)."""
    farm = WindFarm.grid(rows, rows, 7.0, 126.0)
    m = LiftingLineModel(power_exponent=2.5)
    sc = ScenarioSet.deterministic() if s == 1 else ScenarioSet.uniform_direction(5.0, s)
    res = solve_setpoints(m, farm, wd, 8.0, 0.05, 0.25, sc, yaw_bounds_deg=(-25.0, 25.0))
    assert res.status == "Solve_Succeeded" and res.iterations <= 100
    assert res.gain > 0.0
    r = sc.resolve(farm.n_turbines, wd, 8.0, 0.05, 0.25)

    def farm_power(yaw):
        p = m.turbine_powers(farm, r["wind_direction_deg"], r["wind_speed_ms"],
                             yaw[None, :] + r["yaw_error_deg"], r["kw"], r["sigma0"])
        return float(r["weights"] @ p.sum(1))

    y = np.asarray(res.yaw_deg, float)
    h = 1e-3
    scale = farm_power(np.zeros_like(y)) / farm.n_turbines     # a turbine's power
    rng = np.random.default_rng(0)
    for j in rng.choice(farm.n_turbines, 12, replace=False):
        e = np.zeros_like(y)
        e[j] = h
        slope = (farm_power(y + e) - farm_power(y - e)) / (2 * h) / scale   # per degree
        if abs(abs(y[j]) - 25.0) > 1e-3:
            assert abs(slope) < 1e-4, (j, y[j], slope)
        else:
            assert slope * np.sign(y[j]) > -1e-4, (j, y[j], slope)


def test_cvar_objective_is_no_better_in_the_mean_and_no_worse_in_the_tail():
    """risk_alpha (issue 20): the CVaR solution's worst-share mean gain is at least the
    mean-optimal solution's, and its mean gain at most the mean-optimal one's (each is the
    optimum of its own objective); the CVaR is computed here by hand from the scenario gains."""
    from casadi_wake import LiftingLineModel, WindFarm, solve_setpoints
    from casadi_wake.wake.scenarios import ScenarioSet

    farm = WindFarm.les_layout(126.0)
    model = LiftingLineModel(power_exponent=1.88)
    d = np.linspace(-6.0, 6.0, 10)
    sc = ScenarioSet.from_samples(direction_offset_deg=d, yaw_error_deg=d[:, None])
    bounds = np.tile([-30.0, 30.0], (9, 1))
    bounds[8] = 0.0
    r = sc.resolve(9, 272.0, 8.0, 0.06, 0.25)

    def gains(g):
        p = model.turbine_powers(farm, r["wind_direction_deg"], 8.0, g[None, :] +
                                 r["yaw_error_deg"], 0.06, 0.25).sum(1)
        p0 = model.turbine_powers(farm, r["wind_direction_deg"], 8.0, r["yaw_error_deg"], 0.06,
                                  0.25).sum(1)
        return p - p0

    def cvar(x, alpha):                  # equal masses: the mean of the worst alpha share
        return np.sort(x)[: int(round(alpha * x.size))].mean()

    out = {}
    for alpha in (None, 0.3):
        res = solve_setpoints(model, farm, 272.0, 8.0, 0.06, 0.25, scenarios=sc,
                              yaw_bounds_deg=bounds, risk_alpha=alpha)
        assert res.success, res.status
        out[alpha] = gains(res.yaw_deg)
    assert out[0.3].mean() <= out[None].mean() + 1e-6
    assert cvar(out[0.3], 0.3) >= cvar(out[None], 0.3) - 1e-6
    assert cvar(out[0.3], 0.3) >= -1e-6             # aligned (gain 0) is feasible
    with pytest.raises(ValueError, match="risk_alpha"):
        solve_setpoints(model, farm, 272.0, 8.0, 0.06, 0.25, scenarios=sc, risk_alpha=1.0)


def test_a_per_scenario_steering_response_is_a_mixture_of_models(m):
    """Two steering responses with masses 0.3 / 0.7: the solve's per-scenario and expected
    powers equal two separate models, each built with its own deflection gain and evaluated
    on its own, at the solve's set-points; on a pruned pair graph (a 5 x 5 grid) too. A
    product with direction nodes carries each node's gain."""
    gains, w = np.array([0.5, 1.8]), np.array([0.3, 0.7])
    sc = ScenarioSet.parameters([0.05, 0.05], [0.25, 0.25], w, deflection_gain=gains)
    for farm, pruned in ((ROW3, False), (WindFarm.grid(5, 5, 5.0, D), True)):
        res = solve_setpoints(m, farm, 272.0, 8.0, 0.05, 0.25, scenarios=sc)
        assert res.success and res.info["pruned"] is pruned
        per = [np.asarray(m.with_options(deflection_gain=g).turbine_powers(
            farm, 272.0, 8.0, res.yaw_deg, 0.05, 0.25)).sum() for g in gains]
        np.testing.assert_allclose(res.scenario_power, per, rtol=1e-9)
        assert res.expected_power == pytest.approx(float(np.dot(w, per)), rel=1e-9)
    prod = ScenarioSet.uniform_direction(3.0, 3) * sc
    np.testing.assert_array_equal(prod.deflection_gain, np.tile(gains, 3))
    assert prod.shape_key == (ScenarioSet.uniform_direction(3.0, 3)
                              * ScenarioSet.parameters([0.05, 0.05], [0.25, 0.25])).shape_key


def test_one_steering_response_node_is_the_model_with_that_gain(m):
    """A one-node set with deflection gain 0.4 solves the problem of a model whose own gain is
    0.4 (same set-points and power), starting from a model of gain 1 and of gain 0."""
    ref = solve_setpoints(m.with_options(deflection_gain=0.4), ROW3, 275.0, 8.0, 0.05, 0.25)
    assert np.max(np.abs(ref.yaw_deg)) > 5.0                 # it steers
    one = ScenarioSet.parameters([0.05], [0.25], deflection_gain=[0.4])
    for base in (m, m.with_options(deflection_gain=0.0)):
        res = solve_setpoints(base, ROW3, 275.0, 8.0, 0.05, 0.25, scenarios=one)
        np.testing.assert_allclose(res.yaw_deg, ref.yaw_deg, atol=1e-6)
        assert res.expected_power == pytest.approx(ref.expected_power, rel=1e-10)


def test_a_stronger_steering_response_steers_no_less_and_gains_more(m):
    """Monotone physics: planning with a stronger deflection (gain 1.5 vs 0.5) promises a
    larger steering gain over aligned operation."""
    out = []
    for g in (0.5, 1.5):
        res = solve_setpoints(m, ROW3, 270.0, 8.0, 0.05, 0.25, scenarios=ScenarioSet.parameters(
            [0.05], [0.25], deflection_gain=[g]))
        out.append(res.expected_power / res.baseline_power - 1.0)
    assert out[1] > out[0] > 0.0


@pytest.mark.parametrize("gain, words", [([-0.2], "deflection_gain must be >= 0, got -0.2"),
                                         ([1.0, 1.0], "deflection_gain has shape (2,)"),
                                         ([float("nan")], "deflection_gain")])
def test_bad_steering_response_scenarios(gain, words):
    with pytest.raises(ValueError, match=re.escape(words)):
        ScenarioSet(np.array([1.0]), deflection_gain=np.array(gain))


@pytest.mark.parametrize("own", [0.0, 0.6, 1.0])
def test_a_per_scenario_gain_replaces_the_models_own_even_zero(m, own):
    """``turbine_powers(deflection_gain=g)`` of a model whose own gain is 0, 0.6 or 1 equals
    the model built with gain g (a gain-0 model does not swallow the per-scenario gain)."""
    yaw = np.array([25.0, 10.0, 0.0])
    for g in (0.4, 1.7):
        got = m.with_options(deflection_gain=own).turbine_powers(
            ROW3, 271.0, 8.0, yaw, 0.05, 0.25, deflection_gain=[g])
        want = m.with_options(deflection_gain=g).turbine_powers(ROW3, 271.0, 8.0, yaw, 0.05,
                                                                0.25)
        np.testing.assert_allclose(np.ravel(got), np.ravel(want), rtol=1e-12)
