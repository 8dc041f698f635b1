"""A turbine's contract, each part against a computation that does not call the code under
test: every refusal's whole message (a user reads it), the derived speeds read off a small
table by eye, the curves against scipy's interpolants and numpy's linear one, the speed
scaling and the rotor's shear factor by hand, the loaders' fields against the files written
here."""

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from casadi_wake.wake.turbine import (CT_MAX, Curve, Turbine, floris_library_yaml,
                                      rotor_speed_factor)

BASE = dict(name="t", rotor_diameter_m=100.0, hub_height_m=90.0,
            wind_speed_ms=(3.0, 8.0, 12.0, 25.0), power_kw=(0.0, 800.0, 2000.0, 2000.0),
            thrust_coefficient=(0.8, 0.8, 0.4, 0.1))


@pytest.mark.parametrize("change, message", [
    (dict(name=""), "name must be a non-empty string, got ''"),
    (dict(name=3), "name must be a non-empty string, got 3"),
    (dict(rotor_diameter_m=-1.0), "rotor_diameter_m must be positive, got -1 in -1.0"),
    (dict(hub_height_m=0.0), "hub_height_m must be positive, got 0 in 0.0"),
    (dict(rotor_diameter_m=(100.0, 90.0)),
     "rotor_diameter_m must have 0 dimension(s), got shape (2,)"),
    (dict(hub_height_m=(90.0,)), "hub_height_m must have 0 dimension(s), got shape (1,)"),
    (dict(wind_speed_ms=3.0), "wind_speed_ms must have 1 dimension(s), got shape ()"),
    (dict(power_kw=800.0), "power_kw must have 1 dimension(s), got shape ()"),
    (dict(thrust_coefficient=0.8), "thrust_coefficient must have 1 dimension(s), got shape ()"),
    (dict(wind_speed_ms=(3.0,), power_kw=(1.0,), thrust_coefficient=(0.5,)),
     "wind_speed_ms needs at least 2 speeds, got [3.0]"),
    (dict(power_kw=(0.0, 800.0, 2000.0)),
     "power_kw (3) and thrust_coefficient (4) need one value per wind_speed_ms (4)"),
    (dict(thrust_coefficient=(0.8, 0.8, 0.4)),
     "power_kw (4) and thrust_coefficient (3) need one value per wind_speed_ms (4)"),
    (dict(wind_speed_ms=(3.0, 8.0, 8.0, 25.0)),
     "wind_speed_ms must increase strictly, got 8 then 8"),
    (dict(wind_speed_ms=(3.0, 9.0, 8.5, 25.0)),
     "wind_speed_ms must increase strictly, got 9 then 8.5"),
    (dict(wind_speed_ms=(-2.0, 8.0, 12.0, 25.0)), "wind_speed_ms must be >= 0, got -2"),
    (dict(power_kw=(0.0, -800.0, 2000.0, 2000.0)), "power_kw must be >= 0, got -800"),
    (dict(thrust_coefficient=(0.8, -0.1, 0.4, 0.1)),
     "thrust_coefficient must be >= 0, got -0.1"),
    (dict(power_kw=(0.0, 0.0, 0.0, 0.0)), "power_kw of turbine 't' is zero at every speed"),
    (dict(cosine_loss_exponent_yaw=-1.0),
     "cosine_loss_exponent_yaw of turbine t must be a positive number, got -1.0"),
    (dict(cosine_loss_exponent_tilt=0.0),
     "cosine_loss_exponent_tilt of turbine t must be a positive number, got 0.0"),
    (dict(ref_air_density=float("inf")),
     "ref_air_density of turbine t must be a positive number, got inf"),
    (dict(tsr="8"), "tsr of turbine t must be a positive number, got 8"),
    (dict(ref_tilt=float("nan")), "ref_tilt of turbine t must be a number, got nan"),
    (dict(ref_tilt="5"), "ref_tilt of turbine t must be a number, got 5"),
    (dict(interpolation="cubic"),
     "interpolation of turbine t must be one of pchip, linear, got cubic"),
])
def test_every_refusal_is_one_whole_message(change, message):
    with pytest.raises(ValueError) as err:
        Turbine(**(BASE | change))
    assert str(err.value) == message


def test_the_fields_a_turbine_keeps_and_the_ct_cap_note():
    t = Turbine(**(BASE | dict(thrust_coefficient=(1.13, 0.99, 0.4, 0.1),
                               cosine_loss_exponent_yaw=2, tsr=np.float32(7.5),
                               operation_model=5)))
    # every field as a plain float or tuple of floats
    assert t.rotor_diameter_m == 100.0 and type(t.rotor_diameter_m) is float
    assert t.hub_height_m == 90.0 and type(t.hub_height_m) is float
    assert t.wind_speed_ms == (3.0, 8.0, 12.0, 25.0) and type(t.wind_speed_ms) is tuple
    assert t.power_kw == (0.0, 800.0, 2000.0, 2000.0) and type(t.power_kw) is tuple
    assert t.thrust_coefficient == (1.13, 0.99, 0.4, 0.1)
    assert type(t.cosine_loss_exponent_yaw) is float and t.cosine_loss_exponent_yaw == 2.0
    assert type(t.tsr) is float and t.tsr == 7.5
    assert type(t.ref_tilt) is float and t.operation_model == "5"
    assert t.notes == ("thrust coefficients above 0.96 (max 1.13, at 3-8 m/s) capped at 0.96 "
                       "inside the model (the lifting-line induction needs Ct < 1); the table "
                       "is kept as given",)
    # a note already given is not repeated
    again = Turbine(**(BASE | dict(thrust_coefficient=t.thrust_coefficient, notes=t.notes)))
    assert again.notes == t.notes
    assert Turbine(**BASE).notes == ()
    # the model's Ct is the capped table, the power curve the table itself
    np.testing.assert_allclose(t.ct(np.array([3.0, 8.0, 12.0])), [CT_MAX, CT_MAX, 0.4])
    np.testing.assert_allclose(t.power(np.array(BASE["wind_speed_ms"])), BASE["power_kw"])


def test_derived_speeds_read_off_the_table():
    t = Turbine(**(BASE | dict(wind_speed_ms=(1.0, 3.0, 8.0, 11.0, 12.0, 25.0, 26.0),
                               power_kw=(0.0, 10.0, 800.0, 1991.0, 2000.0, 1995.0, 0.0),
                               thrust_coefficient=(0.0, 0.8, 0.8, 0.5, 0.4, 0.1, 0.0))))
    assert t.rated_power_kw == 2000.0
    assert t.cut_in_ms == 3.0                       # the first speed with power > 0
    assert t.cut_out_ms == 25.0                     # the last speed with power > 0
    # 1991 kW is 99.55 % of rated: the lowest speed at or above 99.5 % is 11 m/s
    assert t.rated_speed_ms == 11.0
    t2 = Turbine(**(BASE | dict(power_kw=(0.0, 1990.0, 2000.0, 2000.0))))
    assert t2.rated_speed_ms == 8.0                 # exactly 99.5 % counts
    t3 = Turbine(**(BASE | dict(power_kw=(0.0, 1989.0, 2000.0, 2000.0))))
    assert t3.rated_speed_ms == 12.0


def test_the_rated_speed_at_99_5_percent():
    t = Turbine(**(BASE | dict(wind_speed_ms=(3.0, 8.0, 11.0, 12.0),
                               power_kw=(10.0, 800.0, 1991.0, 2000.0),
                               thrust_coefficient=(0.8, 0.8, 0.5, 0.4))))
    assert t.rated_speed_ms == 11.0 and t.cut_in_ms == 3.0 and t.cut_out_ms == 12.0


def test_the_curves_are_scipys_pchip_inside_and_hold_their_ends():
    u, p = np.array([3.0, 5.0, 8.0, 12.0]), np.array([0.0, 200.0, 900.0, 2000.0])
    c = Curve.pchip(u, p)
    ref = PchipInterpolator(u, p)
    x = np.linspace(3.0, 12.0, 181)
    np.testing.assert_allclose(c(x), ref(x), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(c(np.array([0.0, 2.9, 12.1, 40.0])), [0.0, 0.0, 2000.0, 2000.0])
    assert c(7.0).shape == () and c(np.ones((2, 3))).shape == (2, 3)
    # the last interval is the cubic of the last knots, not the one before
    np.testing.assert_allclose(c(11.999), ref(11.999), rtol=1e-12)
    np.testing.assert_allclose(c(3.001), ref(3.001), rtol=1e-12)
    # one tabulated value: a constant everywhere
    k = Curve.pchip([4.0], [7.5])
    np.testing.assert_allclose(k(np.array([0.0, 4.0, 4.5, 9.0])), 7.5)
    # two values: the straight line
    two = Curve.pchip([0.0, 2.0], [1.0, 3.0])
    np.testing.assert_allclose(two(np.array([0.5, 1.0, 1.5])), [1.5, 2.0, 2.5])


def test_the_linear_reading_adds_its_corner_knots_by_hand():
    x, y = np.array([0.0, 1.0, 2.0, 4.0, 5.0]), np.array([0.0, 1.0, 2.0, 1.0, 1.0])
    c = Curve.linear(x, y, corner_ms=0.1)
    # 1 m/s is no corner (the same slope either side); 2 and 4 are; at 4 the quarter of the
    # shorter interval (0.25) exceeds 0.1, so 0.1 either side
    np.testing.assert_allclose(c.knots, [0.0, 1.0, 1.9, 2.0, 2.1, 3.9, 4.0, 4.1, 5.0])
    # straight wherever no corner is near, exact at every tabulated point
    far = np.array([0.3, 1.0, 1.5, 1.85, 2.15, 3.0, 3.85, 4.15, 4.9])
    np.testing.assert_allclose(c(far), np.interp(far, x, y), atol=1e-12)
    np.testing.assert_allclose(c(x), y, atol=1e-12)
    # the shortest neighbouring interval bounds a corner: 0.25 x 0.2 = 0.05 either side of
    # 1.0 and of 1.2
    xs, ys = np.array([0.0, 1.0, 1.2, 3.0]), np.array([0.0, 1.0, 2.0, 2.0])
    np.testing.assert_allclose(Curve.linear(xs, ys, corner_ms=1.0).knots,
                               [0.0, 0.95, 1.0, 1.05, 1.15, 1.2, 1.25, 3.0])
    # tables of two points are the straight line
    np.testing.assert_allclose(Curve.linear([0.0, 2.0], [0.0, 4.0])(1.0), 2.0)
    # the default corner is 0.05 m/s
    assert Curve.linear(x, y).knots == Curve.linear(x, y, corner_ms=0.05).knots
    assert 1.95 in Curve.linear(x, y).knots


def test_a_scaled_speed_is_the_curve_at_the_scaled_speed():
    c = Curve.pchip([3.0, 5.0, 8.0, 12.0], [0.0, 200.0, 900.0, 2000.0])
    u = np.linspace(0.0, 16.0, 97)
    for factor in (0.8, 1.25, 2.0):
        np.testing.assert_allclose(c.of_scaled_speed(factor)(u), c(factor * u),
                                   rtol=1e-12, atol=1e-9)
    assert c.of_scaled_speed(1.0) is c
    for bad, shown in ((0.0, "0.0"), (-2.0, "-2.0")):
        with pytest.raises(ValueError) as err:
            c.of_scaled_speed(bad)
        assert str(err.value) == f"a speed factor must be > 0, got {shown}"


def test_the_rotor_speed_factor_by_hand():
    # one point: the hub's own speed in the power law
    assert rotor_speed_factor(126.0, 90.0, 0.12, 1, 100.0) == pytest.approx((0.9) ** 0.12,
                                                                             rel=1e-13)
    # three points at hub -D/4, hub, hub +D/4: the cube root of the mean cube
    z = np.array([90.0 - 31.5, 90.0, 90.0 + 31.5])
    want = np.cbrt(np.mean((z / 90.0) ** (3 * 0.12)))
    assert rotor_speed_factor(126.0, 90.0, 0.12, 3, 90.0) == pytest.approx(want, rel=1e-13)
    assert rotor_speed_factor(126.0, 90.0, 0.12, 3, 90.0) == pytest.approx(0.99670, abs=5e-6)
    # no shear: 1 at every point count
    assert rotor_speed_factor(126.0, 90.0, 0.0, 5, 50.0) == 1.0
    z5 = 90.0 + np.linspace(-0.25, 0.25, 5) * 126.0
    assert rotor_speed_factor(126.0, 90.0, 0.2, 5, 80.0) == pytest.approx(
        np.cbrt(np.mean((z5 / 80.0) ** 0.6)), rel=1e-13)
    with pytest.raises(ValueError) as err:
        rotor_speed_factor(126.0, 90.0, 0.12, 0, 90.0)
    assert str(err.value) == "rotor_points must be >= 1, got 0"
    with pytest.raises(ValueError) as err:
        rotor_speed_factor(200.0, 40.0, 0.12, 3, 90.0)
    assert str(err.value) == ("rotor points of a 200 m rotor at hub height 40 m reach below "
                              "the ground")
    # a point exactly on the ground is below it too (z <= 0)
    with pytest.raises(ValueError):
        rotor_speed_factor(200.0, 50.0, 0.12, 3, 90.0)


def test_the_graph_key_and_the_linear_turbine_read_linearly():
    t = Turbine(**BASE)
    assert t.key == (100.0, BASE["wind_speed_ms"], BASE["power_kw"],
                     BASE["thrust_coefficient"], "pchip")
    lin = Turbine(**(BASE | dict(interpolation="linear")))
    u = np.array([4.0, 5.5, 10.0, 20.0])
    np.testing.assert_allclose(lin.power(u), np.interp(u, BASE["wind_speed_ms"],
                                                       BASE["power_kw"]), atol=1e-9)
    np.testing.assert_allclose(lin.ct(u), np.interp(u, BASE["wind_speed_ms"],
                                                    BASE["thrust_coefficient"]), atol=1e-9)
    np.testing.assert_allclose(t.power(u), PchipInterpolator(BASE["wind_speed_ms"],
                                                             BASE["power_kw"])(u), rtol=1e-12)


FLORIS = {"turbine_type": "x15", "hub_height": 150.0, "rotor_diameter": 240.0, "TSR": 9.0,
          "operation_model": "simple", "power_thrust_table": {
              "ref_air_density": 1.2, "ref_tilt": 6.0, "cosine_loss_exponent_yaw": 1.5,
              "cosine_loss_exponent_tilt": 1.7, "wind_speed": [3.0, 10.0, 25.0],
              "power": [0.0, 15000.0, 15000.0], "thrust_coefficient": [0.8, 0.7, 0.1]}}


def test_a_floris_definition_is_read_field_by_field_and_written_back():
    t = Turbine.from_floris_dict(FLORIS, where="here")
    assert (t.name, t.rotor_diameter_m, t.hub_height_m) == ("x15", 240.0, 150.0)
    assert (t.tsr, t.operation_model, t.ref_air_density, t.ref_tilt) == (9.0, "simple", 1.2, 6.0)
    assert (t.cosine_loss_exponent_yaw, t.cosine_loss_exponent_tilt) == (1.5, 1.7)
    assert t.wind_speed_ms == (3.0, 10.0, 25.0) and t.power_kw == (0.0, 15000.0, 15000.0)
    assert t.thrust_coefficient == (0.8, 0.7, 0.1) and t.interpolation == "linear"
    assert t.notes == ("from here; tables read linearly between their speeds, as FLORIS reads "
                       "them",)
    assert t.to_floris_dict() == FLORIS
    # fields FLORIS leaves out (or gives as null) take the turbine's defaults
    bare = {k: FLORIS[k] for k in ("turbine_type", "hub_height", "rotor_diameter")}
    bare["power_thrust_table"] = {k: FLORIS["power_thrust_table"][k]
                                  for k in ("wind_speed", "power", "thrust_coefficient")}
    bare["power_thrust_table"]["ref_tilt"] = None
    bare["TSR"] = None
    b = Turbine.from_floris_dict(bare)
    assert (b.tsr, b.operation_model, b.ref_air_density, b.ref_tilt,
            b.cosine_loss_exponent_yaw) == (8.0, "cosine-loss", 1.225, 0.0, 1.88)
    assert b.notes[0].startswith("from FLORIS turbine;")


@pytest.mark.parametrize("d, message", [
    ([1, 2], "here: expected a mapping, got list"),
    ({"turbine_type": "x"}, "here: missing key(s) ['hub_height', 'rotor_diameter', "
                            "'power_thrust_table']"),
    ({**FLORIS, "power_thrust_table": {"wind_speed": [3.0, 4.0]}},
     "here: power_thrust_table is missing ['power', 'thrust_coefficient'] (multi-dimensional "
     "Cp/Ct tables are not supported)"),
])
def test_a_bad_floris_definition_is_named(d, message):
    with pytest.raises(ValueError) as err:
        Turbine.from_floris_dict(d, where="here")
    assert str(err.value) == message


def test_yaml_files_round_trip_and_bad_ones_are_named(tmp_path):
    t = Turbine.from_floris_dict(FLORIS)
    path = t.to_floris_yaml(tmp_path / "t.yaml")
    assert path == tmp_path / "t.yaml"
    import yaml
    assert yaml.safe_load(path.read_text()) == FLORIS
    assert list(yaml.safe_load(path.read_text())) == list(FLORIS)      # key order kept
    over = t.to_floris_yaml(tmp_path / "o.yaml", cosine_loss_exponent_yaw=2.2)
    assert yaml.safe_load(over.read_text())["power_thrust_table"][
        "cosine_loss_exponent_yaw"] == 2.2
    back = Turbine.from_floris_yaml(path)
    assert back.to_floris_dict() == FLORIS
    assert back.notes == ("from turbine YAML t.yaml; tables read linearly between their "
                          "speeds, as FLORIS reads them",)
    missing = tmp_path / "none.yaml"
    with pytest.raises(FileNotFoundError) as err:
        Turbine.from_floris_yaml(missing)
    assert str(err.value) == f"turbine YAML not found: {str(missing)!r}"
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [1, 2\n")
    with pytest.raises(ValueError) as err:
        Turbine.from_floris_yaml(bad)
    assert str(err.value).startswith(f"turbine YAML {bad}: not valid YAML (")


def test_csv_files_round_trip_and_bad_ones_are_named(tmp_path):
    t = Turbine(**(BASE | dict(interpolation="linear")))
    path = t.to_csv(tmp_path / "t.csv")
    assert path == tmp_path / "t.csv"
    import pandas as pd
    df = pd.read_csv(path)
    assert list(df.columns) == ["wind_speed_ms", "power_kw", "thrust_coefficient",
                                "rotor_diameter_m", "hub_height_m", "interpolation"]
    back = Turbine.from_csv(path)
    assert back.name == "t" and back.key == t.key and back.hub_height_m == 90.0
    assert back.notes == ("from t.csv",)
    # rows in any order are sorted by speed; given sizes win over the columns
    df.iloc[::-1].to_csv(tmp_path / "rev.csv", index=False)
    rev = Turbine.from_csv(tmp_path / "rev.csv", name="r", rotor_diameter_m=80.0,
                           hub_height_m=70.0)
    assert rev.wind_speed_ms == BASE["wind_speed_ms"] and rev.power_kw == BASE["power_kw"]
    assert (rev.name, rev.rotor_diameter_m, rev.hub_height_m) == ("r", 80.0, 70.0)
    # no interpolation column: pchip
    df.drop(columns="interpolation").to_csv(tmp_path / "p.csv", index=False)
    assert Turbine.from_csv(tmp_path / "p.csv").interpolation == "pchip"
    # interpolation read with its spaces stripped
    df.assign(interpolation=" linear ").to_csv(tmp_path / "s.csv", index=False)
    assert Turbine.from_csv(tmp_path / "s.csv").interpolation == "linear"
    cases = [
        (df.assign(interpolation=["linear", "pchip", "linear", "linear"]),
         "turbine csv c.csv: interpolation must be one of pchip, linear on every row, got "
         "linear, pchip"),
        (df.assign(interpolation="cubic"),
         "turbine csv c.csv: interpolation must be one of pchip, linear on every row, got "
         "cubic"),
        (df.drop(columns="hub_height_m"),
         "turbine csv c.csv: give hub_height_m or add a hub_height_m column"),
        (df.assign(rotor_diameter_m=[100.0, 100.0, 90.0, 100.0]),
         "turbine csv c.csv: rotor_diameter_m must be one value, got [100.0, 90.0]"),
    ]
    for frame, message in cases:
        frame.to_csv(tmp_path / "c.csv", index=False)
        with pytest.raises(ValueError) as err:
            Turbine.from_csv(tmp_path / "c.csv")
        assert str(err.value) == message
    # a constant column with gaps is still one value
    df.assign(rotor_diameter_m=[100.0, None, 100.0, None]).to_csv(tmp_path / "g.csv",
                                                                  index=False)
    assert Turbine.from_csv(tmp_path / "g.csv").rotor_diameter_m == 100.0


def test_to_dict_and_back_keep_every_field():
    t = Turbine(**(BASE | dict(notes=("a",), cosine_loss_exponent_yaw=1.5, tsr=7.0,
                               interpolation="linear", ref_tilt=5.0)))
    d = t.to_dict()
    assert d["notes"] == ["a"] and d["wind_speed_ms"] == list(BASE["wind_speed_ms"])
    assert Turbine.from_dict(d) == t
    # a dict without the FLORIS fields takes the defaults
    short = {k: d[k] for k in ("name", "rotor_diameter_m", "hub_height_m", "wind_speed_ms",
                               "power_kw", "thrust_coefficient")}
    s = Turbine.from_dict(short)
    assert s.notes == () and s.interpolation == "pchip" and s.tsr == 8.0


def test_a_library_turbine_that_floris_lacks_is_named():
    with pytest.raises(FileNotFoundError) as err:
        floris_library_yaml("no_such_turbine")
    assert str(err.value).startswith("FLORIS has no turbine 'no_such_turbine' in ")
    assert floris_library_yaml().name == "nrel_5MW.yaml"


def test_three_points_with_a_corner_get_the_corner_knots():
    c = Curve.linear([0.0, 1.0, 2.0], [0.0, 1.0, 0.0], corner_ms=0.1)
    np.testing.assert_allclose(c.knots, [0.0, 0.9, 1.0, 1.1, 2.0])
    np.testing.assert_allclose(c(np.array([0.5, 1.5])), [0.5, 0.5], atol=1e-12)
    # a straight three-point table needs no corner
    assert Curve.linear([0.0, 1.0, 2.0], [0.0, 2.0, 4.0]).knots == (0.0, 1.0, 2.0)
    # a corner after a straight run is still found (the loop goes on past a straight knot)
    c4 = Curve.linear([0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 2.0, 2.0], corner_ms=0.1)
    np.testing.assert_allclose(c4.knots, [0.0, 1.0, 1.9, 2.0, 2.1, 3.0])
    # a tiny change of a steep slope is a corner (the tolerance is relative to the slopes)
    steep = Curve.linear([0.0, 1.0, 2.0], [0.0, 1e6, 2e6 + 1.0], corner_ms=0.1)
    assert len(steep.knots) == 5
    # slopes that differ by their sign are a corner, however small they are
    small = Curve.linear([0.0, 1.0, 2.0], [0.0, 1e-3, 0.0], corner_ms=0.1)
    assert len(small.knots) == 5


def test_messages_quote_at_most_four_values_and_the_parsers_first_100_characters(tmp_path):
    import pandas as pd
    import yaml

    base = pd.DataFrame({"wind_speed_ms": [3.0, 5.0, 8.0, 10.0, 12.0, 25.0],
                         "power_kw": [0.0, 100.0, 800.0, 1500.0, 2000.0, 2000.0],
                         "thrust_coefficient": [0.8] * 6, "hub_height_m": 90.0,
                         "rotor_diameter_m": [100.0, 101.0, 102.0, 103.0, 104.0, 105.0]})
    base.to_csv(tmp_path / "d.csv", index=False)
    with pytest.raises(ValueError) as err:
        Turbine.from_csv(tmp_path / "d.csv")
    assert str(err.value) == ("turbine csv d.csv: rotor_diameter_m must be one value, got "
                              "[100.0, 101.0, 102.0, 103.0]")
    base.assign(rotor_diameter_m=100.0, interpolation=list("abcdef")).to_csv(
        tmp_path / "i.csv", index=False)
    with pytest.raises(ValueError) as err:
        Turbine.from_csv(tmp_path / "i.csv")
    assert str(err.value).endswith("on every row, got a, b, c, d")
    bad = tmp_path / "long.yaml"
    bad.write_text("key: value\n" + "x" * 30 + ": [unclosed, " + "y" * 200 + "\n")
    try:
        yaml.safe_load(bad.read_text())
    except yaml.YAMLError as exc:
        said = " ".join(str(exc).split())
    assert len(said) > 100
    with pytest.raises(ValueError) as err:
        Turbine.from_floris_yaml(bad)
    assert str(err.value) == f"turbine YAML {bad}: not valid YAML ({said[:100]})"


def test_a_rotor_point_just_above_the_ground_is_accepted():
    # the lowest point of a 200 m rotor at 50.5 m hub height is 0.5 m above the ground
    assert rotor_speed_factor(200.0, 50.5, 0.12, 3, 90.0) > 0


def test_fields_given_as_ints_lists_or_arrays_are_stored_as_floats_and_tuples():
    t = Turbine("t", 100, 90, [3, 8, 12], np.array([0, 800, 2000]), [0.8, 0.8, 0.4],
                ref_tilt=5)
    for name in ("rotor_diameter_m", "hub_height_m", "ref_tilt"):
        assert type(getattr(t, name)) is float, name
    for name in ("wind_speed_ms", "power_kw", "thrust_coefficient", "notes"):
        assert type(getattr(t, name)) is tuple, name
    assert all(type(x) is float for x in t.wind_speed_ms + t.power_kw + t.thrust_coefficient)
    assert t.power_kw == (0.0, 800.0, 2000.0) and t.ref_tilt == 5.0
    # hashable: what the graph caches are keyed by
    assert hash(t.key) == hash(Turbine("t", 100.0, 90.0, (3.0, 8.0, 12.0), (0.0, 800.0, 2000.0),
                                       (0.8, 0.8, 0.4)).key)


def test_what_a_turbine_accepts_at_the_edges():
    # two speeds are enough; small positive powers and exponents are positive
    two = Turbine("t", 100.0, 90.0, (3.0, 12.0), (0.0, 0.5), (0.8, 0.4),
                  cosine_loss_exponent_yaw=0.5, tsr=0.5)
    assert two.rated_power_kw == 0.5 and two.tsr == 0.5
    # a Ct of exactly CT_MAX is not capped and not noted
    assert Turbine(**(BASE | dict(thrust_coefficient=(CT_MAX, 0.8, 0.4, 0.1)))).notes == ()
    # the note's speeds are those strictly above the cap
    t = Turbine(**(BASE | dict(thrust_coefficient=(1.1, CT_MAX, 0.4, 0.1))))
    assert "(max 1.1, at 3-3 m/s)" in t.notes[0]
    t = Turbine(**(BASE | dict(thrust_coefficient=(CT_MAX, 1.1, 0.4, 0.1))))
    assert "(max 1.1, at 8-8 m/s)" in t.notes[0]
    # a capped turbine with notes of its own keeps them before the cap's
    n = Turbine(**(BASE | dict(thrust_coefficient=(1.1, 0.8, 0.4, 0.1), notes=("mine",))))
    assert n.notes[0] == "mine" and n.notes[1].startswith("thrust coefficients above")
    # the first offending value is named, not the first zero
    with pytest.raises(ValueError) as err:
        Turbine(**(BASE | dict(thrust_coefficient=(0.8, 0.0, -0.1, 0.1))))
    assert str(err.value) == "thrust_coefficient must be >= 0, got -0.1"
    with pytest.raises(ValueError) as err:
        Turbine(**(BASE | dict(wind_speed_ms=(3.0, 3.5, 8.0, 7.0))))
    assert str(err.value) == "wind_speed_ms must increase strictly, got 8 then 7"


def test_a_steep_straight_run_is_not_a_corner():
    # rounding makes the slopes of y = 1e6 x over 0, 0.1, 0.3 differ by 1e-10: far inside a
    # tolerance relative to the slope
    assert Curve.linear([0.0, 0.1, 0.3], [0.0, 1e5, 3e5]).knots == (0.0, 0.1, 0.3)
    # slopes, not products of the differences: uneven spacing of a straight line
    assert Curve.linear([0.0, 1.0, 3.0], [0.0, 1.0, 3.0]).knots == (0.0, 1.0, 3.0)


def test_loaders_name_their_kind_of_file(tmp_path):
    import pandas as pd

    pd.DataFrame({"x": [1]}).to_csv(tmp_path / "t.csv", index=False)
    with pytest.raises(ValueError) as err:
        Turbine.from_csv(tmp_path / "t.csv")
    assert str(err.value) == ("turbine csv t.csv: missing column(s) ['wind_speed_ms', "
                              "'power_kw', 'thrust_coefficient']; has ['x']")
    dup = tmp_path / "dup.yaml"
    dup.write_text("a: 1\na: 2\n")
    with pytest.raises(ValueError) as err:
        Turbine.from_floris_yaml(dup)
    assert str(err.value) == (f"turbine YAML {dup}: the key a appears twice in one table "
                              f"(lines 1 and 2); keep one")


def test_two_rotor_points_span_a_quarter_diameter_either_side():
    z = np.array([90.0 - 31.5, 90.0 + 31.5])
    assert rotor_speed_factor(126.0, 90.0, 0.12, 2, 90.0) == pytest.approx(
        np.cbrt(np.mean((z / 90.0) ** 0.36)), rel=1e-13)


def test_without_floris_the_library_turbine_says_what_to_install(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "floris", None)
    with pytest.raises(ImportError) as err:
        floris_library_yaml()
    assert str(err.value) == "FLORIS is not installed: pip install 'casadi_wake[floris]'"
