"""Turbines with power and thrust curves: loaders, the curves inside the graph, kW outputs."""

import dataclasses

import numpy as np
import pytest

from casadi_wake import LiftingLineModel, SetpointOptimizer, WindFarm, solve_setpoints
from casadi_wake.wake.turbine import CT_MAX, Curve, Turbine, floris_library_yaml

NREL = floris_library_yaml("nrel_5MW")


@pytest.fixture(scope="module")
def nrel():
    return Turbine.from_floris_yaml(NREL)


def test_floris_yaml_fields(nrel):
    import yaml

    raw = yaml.safe_load(NREL.read_text())
    assert nrel.name == "nrel_5MW"
    assert nrel.rotor_diameter_m == raw["rotor_diameter"]
    assert nrel.hub_height_m == raw["hub_height"]
    assert nrel.rated_power_kw == 5000.0
    assert nrel.cut_in_ms == 3.0 and nrel.cut_out_ms == 25.0
    assert 11.0 <= nrel.rated_speed_ms <= 11.5
    # the NREL 5 MW's Ct of 1.13 at 3 m/s: the table is kept as given, the model's curve is
    # capped (and the notes say so)
    pt = raw["power_thrust_table"]
    assert list(nrel.thrust_coefficient) == list(pt["thrust_coefficient"])
    assert max(nrel.thrust_coefficient) > 1.1
    assert float(nrel.ct(3.0)) == CT_MAX and float(nrel.ct(10.0)) == pytest.approx(
        float(np.interp(10.0, pt["wind_speed"], pt["thrust_coefficient"])), rel=1e-12)
    assert any("capped" in n for n in nrel.notes)
    # the FLORIS fields the model does not use are read too
    assert nrel.cosine_loss_exponent_yaw == pt["cosine_loss_exponent_yaw"]
    assert nrel.ref_air_density == pt["ref_air_density"] and nrel.ref_tilt == pt["ref_tilt"]
    assert nrel.operation_model == raw["operation_model"]


def test_export_keeps_the_tables_and_fields_as_read(nrel):
    import yaml

    raw = yaml.safe_load(NREL.read_text())
    out = nrel.to_floris_dict()
    pt, opt = raw["power_thrust_table"], out["power_thrust_table"]
    for key in ("wind_speed", "power", "thrust_coefficient", "ref_air_density", "ref_tilt",
                "cosine_loss_exponent_yaw", "cosine_loss_exponent_tilt"):
        assert opt[key] == pt[key], key            # NREL's Ct table survives export unchanged
    assert out["operation_model"] == raw["operation_model"] and out["TSR"] == raw["TSR"]
    assert Turbine.from_dict(nrel.to_dict()) == nrel


def test_floris_yaml_round_trip(nrel, tmp_path):
    path = nrel.to_floris_yaml(tmp_path / "t.yaml")
    back = Turbine.from_floris_yaml(path)
    assert back.key == nrel.key
    assert back.name == nrel.name and back.hub_height_m == nrel.hub_height_m


def test_csv_round_trip(nrel, tmp_path):
    back = Turbine.from_csv(nrel.to_csv(tmp_path / "t.csv"), name="nrel_5MW")
    assert back.key == nrel.key


@pytest.mark.parametrize("change, match", [
    (dict(wind_speed_ms=(3.0, 2.0, 4.0)), "increase strictly"),
    (dict(power_kw=(0.0, -1.0, 5.0)), "power_kw must be >= 0"),
    (dict(thrust_coefficient=(0.5, 0.5)), "one value per wind_speed_ms"),
    (dict(rotor_diameter_m=-1.0), "rotor_diameter_m must be positive"),
    (dict(power_kw=(0.0, 0.0, 0.0)), "zero at every speed"),
])
def test_bad_turbines_name_the_field(change, match):
    args = dict(name="t", rotor_diameter_m=100.0, hub_height_m=90.0, wind_speed_ms=(3.0, 8.0, 12.0),
                power_kw=(0.0, 800.0, 2000.0), thrust_coefficient=(0.8, 0.8, 0.4)) | change
    with pytest.raises(ValueError, match=match):
        Turbine(**args)


def test_bad_yaml_is_named(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("turbine_type: x\nhub_height: 90\n")
    with pytest.raises(ValueError, match="bad.yaml.*missing key"):
        Turbine.from_floris_yaml(p)


def test_pchip_exact_at_knots_and_bounded(nrel):
    u = np.asarray(nrel.wind_speed_ms)
    assert np.allclose(nrel.power(u), nrel.power_kw, atol=1e-9)
    fine = np.linspace(0, 30, 3001)
    p = nrel.power(fine)
    assert p.min() >= -1e-9 and p.max() <= nrel.rated_power_kw + 1e-9   # no overshoot
    c = Curve.pchip([0.0, 1.0, 2.0], [0.0, 1.0, 1.0])
    assert c(-5.0) == 0.0 and c(9.0) == 1.0                                  # end values


def test_free_stream_power_matches_curve_at_every_tabulated_speed(nrel):
    """A lone turbine at zero yaw produces the power curve, in kW, at every tabulated speed."""
    farm = WindFarm([0.0], [0.0], nrel.rotor_diameter_m, turbines=nrel)
    u = np.asarray(nrel.wind_speed_ms)
    u = np.where(u > 0, u, 0.01)
    p = LiftingLineModel().turbine_powers(farm, np.full(u.size, 270.0), u,
                                          np.zeros((u.size, 1)))
    assert np.allclose(p[:, 0], np.where(np.asarray(nrel.wind_speed_ms) > 0, nrel.power_kw, 0),
                       rtol=1e-12, atol=1e-9)


def test_yawed_power_and_wake_use_the_curves(nrel):
    m = LiftingLineModel(power_exponent=1.88)
    lone = WindFarm([0.0], [0.0], nrel.rotor_diameter_m, turbines=nrel)
    p = m.turbine_powers(lone, 270.0, 8.0, [20.0])
    assert p[0] == pytest.approx(float(nrel.power(8.0)) * np.cos(np.deg2rad(20)) ** 1.88, rel=1e-12)
    # the downstream turbine sees the rotor-speed-dependent Ct: compare with a constant-Ct model
    pair = WindFarm([0.0, 7 * 125.88], [0.0, 0.0], 125.88, turbines=nrel)
    out = m.evaluate(pair, 270.0, 8.0, [0.0, 0.0], 0.05, 0.25)
    ct8 = float(nrel.ct(8.0))
    ref = LiftingLineModel(ct=ct8, power_exponent=1.88).evaluate(
        WindFarm(pair.x_m, pair.y_m, 125.88), 270.0, 8.0, [0.0, 0.0], 0.05, 0.25)
    assert out["ue"][0, 1] == pytest.approx(ref["ue"][0, 1], rel=1e-12)
    assert out["power"][0, 1] == pytest.approx(float(nrel.power(8.0 * ref["ue"][0, 1])), rel=1e-12)


def test_constant_ct_mode_unchanged_by_the_turbine_code():
    pair = WindFarm([0.0, 882.0], [0.0, 0.0], 126.0)
    p = LiftingLineModel().turbine_powers(pair, 270.0, 8.0, [20.0, 0.0], kw=0.1, sigma0=0.25)
    assert np.allclose(p, [0.85598182, 0.62499778], rtol=1e-7)


@pytest.mark.parametrize("yaw_mode", ["ct", "ct-prime"])
def test_gradient_with_ct_of_u_matches_finite_differences(nrel, yaw_mode):
    m = LiftingLineModel(power_exponent=1.88, yaw_mode=yaw_mode)
    farm = WindFarm.grid(2, 3, 6.0, turbine=nrel)
    yaw = np.array([15.0, -10.0, 5.0, 8.0, 0.0, 3.0])
    for ws in (6.0, 9.5, 11.0):      # the last one crosses rated inside the farm
        val, g = m.farm_power_gradient(farm, 265.0, ws, yaw, 0.05, 0.25)
        h = 1e-5
        fd = np.array([(m.farm_power_gradient(farm, 265.0, ws, yaw + h * e, 0.05, 0.25)[0]
                        - m.farm_power_gradient(farm, 265.0, ws, yaw - h * e, 0.05, 0.25)[0])
                       / (2 * h) for e in np.eye(6)])
        assert np.max(np.abs(g - fd)) <= 1e-6 * np.max(np.abs(g)), ws
        assert val == pytest.approx(m.turbine_powers(farm, 265.0, ws, yaw, 0.05, 0.25).sum())


def test_mixed_types_share_a_diameter(nrel):
    derated = dataclasses.replace(nrel, name="derated",
                                  power_kw=tuple(min(p, 4000.0) for p in nrel.power_kw), notes=())
    farm = WindFarm.grid(1, 2, 7.0, turbine=nrel).with_turbines([nrel, derated])
    p = LiftingLineModel().turbine_powers(farm, 0.0, 14.0, [0.0, 0.0], 0.05, 0.25)  # no wake
    assert np.allclose(p, [5000.0, 4000.0])
    with pytest.raises(ValueError, match="rotor diameter 125.88 m but the farm's diameter_m"):
        WindFarm(farm.x_m, farm.y_m, 100.0, turbines=nrel)
    # dense and pruned graphs agree with mixed types
    grid = WindFarm.grid(2, 3, 7.0, turbine=nrel)
    mixed = grid.with_turbines([nrel, derated] * 3)
    m = LiftingLineModel(power_exponent=1.88)
    a = SetpointOptimizer(m, mixed, 1, pairs="dense").solve(265.0, 12.0, 0.05, 0.25)
    b = SetpointOptimizer(m, mixed, 1, pairs="pruned").solve(265.0, 12.0, 0.05, 0.25)
    assert np.allclose(a.yaw_deg, b.yaw_deg, atol=1e-6)
    assert a.expected_power == pytest.approx(b.expected_power, rel=1e-9)


def test_zero_setpoints_above_rated_where_waked_turbines_reach_rated(nrel):
    """At 18 m/s the waked turbines of a 7 D row still reach rated: steering only costs, so
    the optimum is zero yaw; below rated the same farm steers."""
    farm = WindFarm.grid(1, 3, 7.0, turbine=nrel)
    m = LiftingLineModel(power_exponent=1.88)
    p0 = m.turbine_powers(farm, 270.0, 18.0, np.zeros(3), 0.05, 0.25)
    assert np.allclose(p0, nrel.rated_power_kw)            # waked turbines at rated
    hi = solve_setpoints(m, farm, 270.0, 18.0, 0.05, 0.25)
    assert hi.success and np.allclose(hi.yaw_deg, 0.0, atol=1e-4)
    assert hi.gain == pytest.approx(0.0, abs=1e-9)
    lo = solve_setpoints(m, farm, 270.0, 8.0, 0.05, 0.25)
    assert lo.success and np.abs(lo.yaw_deg[:2]).min() > 10 and lo.gain > 0.05
    assert lo.expected_power == pytest.approx(
        m.turbine_powers(farm, 270.0, 8.0, lo.yaw_deg, 0.05, 0.25).sum(), rel=1e-9)


def test_the_linear_reading_bends_only_within_its_corner_width():
    """A table with corners at 1 and 2 m/s: the curve is the straight interpolation of the
    table from ``corner_ms`` beyond a corner on (to 1e-12), bends inside that width (and is
    exact at the corner itself); a wider corner bends where a narrow one is still straight.
    PCHIP keeps a flat run flat, so the bend lies on the sloped side."""
    from casadi_wake.wake.turbine import Curve

    x, y = np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.0, 1.0, 1.0, 0.0])
    narrow, wide = Curve.linear(x, y, corner_ms=0.05), Curve.linear(x, y, corner_ms=0.2)
    straight = np.array([0.5, 0.94, 1.06, 1.5, 1.94, 2.06, 2.5])
    np.testing.assert_allclose(narrow(straight), np.interp(straight, x, y), atol=1e-12)
    np.testing.assert_allclose(narrow(x), y, atol=1e-12)
    inside = np.array([0.98, 2.02])              # the sloped side of each corner (PCHIP keeps
    assert np.all(np.abs(narrow(inside) - np.interp(inside, x, y)) > 1e-6)   # flat runs flat)
    between = np.array([0.9, 2.1])               # beyond 0.05, within 0.2
    np.testing.assert_allclose(narrow(between), np.interp(between, x, y), atol=1e-12)
    assert np.all(np.abs(wide(between) - np.interp(between, x, y)) > 1e-4)
    # at most a quarter of a short interval: corners 0.1 apart bend within 0.025 of each
    xs, ys = np.array([0.0, 1.0, 1.1, 2.0]), np.array([0.0, 1.0, 1.2, 1.2])
    c = Curve.linear(xs, ys, corner_ms=0.05)
    at = np.array([0.97, 1.05, 1.13])            # 0.03 from 1.0, mid-interval, 0.03 from 1.1
    np.testing.assert_allclose(c(at), np.interp(at, xs, ys), atol=1e-12)


def test_the_floris_export_takes_the_yaw_exponent_override(nrel):
    d = nrel.to_floris_dict()
    assert d["power_thrust_table"]["cosine_loss_exponent_yaw"] == nrel.cosine_loss_exponent_yaw
    over = nrel.to_floris_dict(cosine_loss_exponent_yaw=2.5)
    assert over["power_thrust_table"]["cosine_loss_exponent_yaw"] == 2.5
    assert over["power_thrust_table"]["cosine_loss_exponent_tilt"] == \
        nrel.cosine_loss_exponent_tilt
