"""What makes a FLORIS farm's tables earn inside FLORIS (issue 37), each checked by hand:

- the yaw loss on the rotor-effective speed (FLORIS's cosine-loss operation model,
  ``P(U cos^(p/3))``): a yawed turbine above rated keeps its rated power, below rated in the
  cubic stretch it is ``P(U) cos^p``, and the graph's gradient matches finite differences;
- the fit's steering term: the farm's power change from aligned in every yawed condition,
  whose error the fit removes (a truth with a known gain is recovered with it);
- two starts whose optima tie to round-off (the mirror optima of a row aligned with the
  wind) keep the default start's sign, whatever the neighbour's start;
- a bin where the small default start gains nothing is tried again from halfway to either
  bound."""

import numpy as np
import pytest

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.bridges.fit import FitDesign, fit_parameters
from casadi_wake.control.setpoints import solve_setpoints
from casadi_wake.wake.turbine import Turbine, floris_library_yaml

NREL = Turbine.from_floris_yaml(floris_library_yaml("nrel_5MW"))


def _curve(speed_ms):
    """The NREL 5 MW power (kW) as FLORIS reads its library table: linear between the rows
    (the package's curve rounds each corner within 0.05 m/s)."""
    import yaml

    table = yaml.safe_load(floris_library_yaml("nrel_5MW").read_text())["power_thrust_table"]
    return float(np.interp(speed_ms, table["wind_speed"], table["power"]))


def test_the_yaw_loss_on_the_rotor_speed_is_floris_cosine_loss():
    farm = WindFarm([0.0], [0.0], NREL.rotor_diameter_m, ("T0",), [NREL])
    speed = LiftingLineModel(power_exponent=1.88, yaw_loss="rotor-speed")
    power = LiftingLineModel(power_exponent=1.88, yaw_loss="power")
    for u, yaw in ((8.0, 20.0), (9.0, 25.0), (15.0, 20.0), (15.0, 0.0)):
        c = np.cos(np.deg2rad(yaw))
        p_speed = speed.turbine_powers(farm, 270.0, u, [yaw], 0.05, 0.25)[0]
        p_power = power.turbine_powers(farm, 270.0, u, [yaw], 0.05, 0.25)[0]
        assert p_speed == pytest.approx(_curve(u * c ** (1.88 / 3.0)), rel=1e-3)
        assert p_power == pytest.approx(_curve(u) * c ** 1.88, rel=1e-3)
    rated = _curve(20.0)
    # above rated: 15 cos(20)^0.627 = 14.4 m/s, still above rated, so no yaw loss at all
    assert speed.turbine_powers(farm, 270.0, 15.0, [20.0], 0.05, 0.25)[0] == \
        pytest.approx(rated, rel=1e-9)
    assert power.turbine_powers(farm, 270.0, 15.0, [20.0], 0.05, 0.25)[0] < 0.9 * rated


def test_the_rotor_speed_yaw_loss_has_the_gradient_of_its_powers():
    farm = WindFarm.grid(1, 3, 6.0, turbine=NREL)
    model = LiftingLineModel(power_exponent=1.88, yaw_loss="rotor-speed")
    yaw = np.array([18.0, 9.0, 0.0])
    val, grad = model.farm_power_gradient(farm, 272.0, 9.0, yaw, 0.05, 0.25)

    def total(y):
        return float(np.sum(model.turbine_powers(farm, 272.0, 9.0, y, 0.05, 0.25)))

    assert val == pytest.approx(total(yaw), rel=1e-12)
    h = 1e-4
    fd = [(total(yaw + h * e) - total(yaw - h * e)) / (2 * h) for e in np.eye(3)]
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-6 * abs(val))


def test_the_steering_term_recovers_a_known_gain():
    """The truth is the model itself with kw 0.06, sigma0 0.32, gain 2.2: with the steering
    term (weight 10) the fit still finds every parameter to 1e-3."""
    farm = WindFarm.grid(1, 3, 6.0, turbine=NREL)
    model = LiftingLineModel(power_exponent=1.88, footprint=False)
    known = dict(kw=0.06, sigma0=0.32, deflection_gain=2.2)

    def truth(wd, ws, yaw):
        return model.turbine_powers(farm, wd, ws, yaw, known["kw"], known["sigma0"],
                                    deflection_gain=np.full(np.size(wd), 2.2))

    res = fit_parameters(model, farm, truth, FitDesign(direction_step_deg=15.0),
                         steering_weight=10.0)
    for k, v in known.items():
        assert res.params[k] == pytest.approx(v, abs=1e-3), k


def test_the_steering_term_moves_the_gain_towards_the_truths_steering():
    """A truth whose steering part is amplified beyond any of the model's parameter values
    (its yawed powers' deflection part 1.5 times the model's at gain 2.5), so that no fit is
    exact: with the steering term the fitted model's power change from aligned in the
    held-out yawed conditions is closer to the truth's than without it (computed here from
    the conditions' powers)."""
    from casadi_wake.bridges.fit import design_conditions, model_powers

    farm = WindFarm.grid(1, 3, 5.0, turbine=NREL)
    model = LiftingLineModel(power_exponent=1.88, footprint=False)

    def truth(wd, ws, yaw):
        steer = model.turbine_powers(farm, wd, ws, yaw, 0.05, 0.25,
                                     deflection_gain=np.full(np.size(wd), 2.5))
        base = model.turbine_powers(farm, wd, ws, np.zeros_like(yaw), 0.05, 0.25)
        flat = model.turbine_powers(farm, wd, ws, yaw, 0.05, 0.25,
                                    deflection_gain=np.full(np.size(wd), 0.0))
        return base + 1.5 * (steer - flat) + (flat - base)   # the steering part amplified

    design = FitDesign(direction_step_deg=15.0)
    cond = design_conditions(farm, design, held_out=True)
    yawed = cond.kind.to_numpy() != "aligned"
    at = {(d, u): i for i, (d, u, k) in enumerate(zip(cond.wind_direction_deg,
                                                      cond.wind_speed_ms, cond.kind))
          if k == "aligned"}
    partner = np.array([at[(d, u)] for d, u in zip(cond.wind_direction_deg[yawed],
                                                    cond.wind_speed_ms[yawed])])
    wd, ws = cond.wind_direction_deg.to_numpy(), cond.wind_speed_ms.to_numpy()
    p_true = truth(wd, ws, np.vstack(cond.yaw_deg)).sum(1)
    g_true = p_true[yawed] - p_true[partner]

    def gain_error(weight):
        res = fit_parameters(model, farm, truth, design, steering_weight=weight)
        p = model_powers(model, farm, cond, res.params).sum(1)
        return float(np.sqrt(np.mean((p[yawed] - p[partner] - g_true) ** 2)))

    assert gain_error(10.0) < 0.9 * gain_error(0.0)


def test_mirror_optima_keep_the_default_starts_sign():
    """A row aligned with the wind has two mirror optima of equal power; the neighbour's
    start on the negative side ties with the default (+1 deg) start to round-off, so the
    positive optimum is kept either way."""
    farm = WindFarm.grid(1, 3, 5.0)
    model = LiftingLineModel(power_exponent=2.0)
    pos = solve_setpoints(model, farm, 270.0, 8.0, 0.05, 0.25)
    neg = solve_setpoints(model, farm, 270.0, 8.0, 0.05, 0.25,
                          yaw_init_deg=[-20.0, -15.0, 0.0])
    assert pos.yaw_deg[0] > 5.0 and neg.yaw_deg[0] < -5.0          # the two mirror optima
    assert neg.expected_power == pytest.approx(pos.expected_power, rel=1e-8)
    both = solve_setpoints(model, farm, 270.0, 8.0, 0.05, 0.25,
                           yaw_init_deg=[-20.0, -15.0, 0.0], also_default_start=True)
    assert both.info["start"] == "default" and both.yaw_deg[0] > 5.0


def test_a_bin_whose_default_start_fails_is_solved_from_halfway_to_the_bounds(
        tmp_path, monkeypatch):
    """Where the default start does not converge (a power curve flat above rated held IPOPT
    at its 300-iteration limit in a 265-deg bin of a 6-turbine IEA 10 MW row at 12 m/s), the
    bin is solved again from +12.5 and -12.5 deg (halfway to +-25) and the better converged
    optimum that gains is kept, marked ``wide``, its gain the ratio of its expected and
    aligned powers. The failure is forced: the default start's solve is reported as not
    converged."""
    import casadi_wake.tables.synthesis as syn
    from casadi_wake.tables.run import synthesize_table

    real, starts = syn.solve_setpoints, []

    def solve(*args, **kw):
        res = real(*args, **kw)
        init = kw.get("yaw_init_deg")
        starts.append(None if init is None else float(np.asarray(init).ravel()[0]))
        if init is None:
            res.success, res.status = False, "Maximum_Iterations_Exceeded"
        return res

    monkeypatch.setattr(syn, "solve_setpoints", solve)
    cfg = {"farm": {"grid": {"rows": 1, "cols": 3, "spacing_d": 5.0, "diameter_m": 126.0}},
           "data": {"source": "prescribed", "kw": 0.05, "sigma0": 0.25},
           "bins": {"speeds_ms": [8.0], "directions_deg": [268.0]},
           "table": {"strategies": ["a0_det"], "yaw_bounds_deg": [-25.0, 25.0],
                     "warm_start": False}}
    t = synthesize_table(cfg, tmp_path / "t", scheduler="inprocess", progress=False)
    assert starts == [None, 12.5, -12.5]
    assert set(t.start) == {"wide"} and t.success.all()
    row = t.iloc[0]
    assert row.expected_gain == pytest.approx(row.expected_power / row.baseline_power - 1.0,
                                              rel=1e-9)
    assert row.expected_gain > 0.01 and np.abs(t.yaw_deg).max() > 5.0
