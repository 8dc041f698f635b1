"""The FLORIS bridge's edges against FLORIS itself and messages written out: FLORIS missing,
input files without their sections, FLORIS's own complaints turned into one line, a farm of
two rotor sizes, the free-stream copy's switches, the AEP's baseline at zero yaw whatever yaw
the caller's model held, and the table defaults."""

import sys

import numpy as np
import pandas as pd
import pytest

floris = pytest.importorskip("floris")

from casadi_wake.bridges import floris as fb  # noqa: E402
from casadi_wake.energy import WindRose  # noqa: E402
from casadi_wake.energy.aep import HOURS_PER_YEAR  # noqa: E402


def _nrel5() -> dict:
    """FLORIS's NREL 5 MW turbine definition, as a dict of its own."""
    from casadi_wake.wake.turbine import Turbine, floris_library_yaml

    return Turbine.from_floris_yaml(floris_library_yaml("nrel_5MW")).to_floris_dict()


def test_without_floris_the_bridge_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "floris", None)
    with pytest.raises(ImportError) as err:
        fb.floris_model()
    assert str(err.value) == "the FLORIS bridge needs FLORIS 4.x: pip install 'casadi-wake[floris]'"


def test_an_input_file_without_its_sections_is_named(tmp_path):
    p = tmp_path / "f.yaml"
    p.write_text("farm: {}\nname: x\n")
    with pytest.raises(ValueError) as err:
        fb.floris_model(p)
    assert str(err.value) == (f"FLORIS input {p} is not a FLORIS input file: no flow_field, "
                              f"wake section")
    with pytest.raises(ValueError) as err:
        fb.floris_model({"farm": {}})
    assert str(err.value).startswith("FLORIS input: ")


@pytest.mark.parametrize("text, said", [
    ("initialization for FlowField was given extraneous inputs: ['air_dens', 'x']",
     "unknown key(s) air_dens, x in its flow_field section"),
    ("initialization for Turbine was given extraneous inputs: ['q']",
     "unknown key(s) q in its turbine definition section"),
    ("initialization for Grid was given extraneous inputs: ['q']",
     "unknown key(s) q in its grid section"),
    ("initialization for WakeModelManager was given extraneous inputs: ['q']",
     "unknown key(s) q in its wake section"),
    ("initialization for Farm was given extraneous inputs: ['q']",
     "unknown key(s) q in its farm section"),
    ("The class definition for Farm is missing the following inputs: ['layout_x']",
     "missing key(s) layout_x in farm"),
    ("The class definition for FlowField is missing the following inputs: ['wind_shear']",
     "missing key(s) wind_shear in flow_field"),
    ("The class definition for Core is missing the following inputs: ['farm']",
     "missing key(s) farm at the top level"),
    ("The class definition for WakeModelManager is missing the following inputs: ['a', 'b']",
     "missing key(s) a, b in wake"),
    ("The class definition for Grid is missing the following inputs: ['z']",
     "missing key(s) z in grid"),
    ("__init__() missing 2 required keyword-only arguments: 'x' and 'y'",
     "missing key(s) x and y"),
    ("__init__() missing 1 required keyword-only argument: 'x'", "missing key(s) x"),
])
def test_floris_complaints_in_one_line(text, said):
    assert fb._floris_error(ValueError(text)) == said


def test_other_floris_complaints_are_quoted_or_named():
    assert fb._floris_error(KeyError("gauss2")) == (
        "FLORIS does not know gauss2 (a model name in wake.model_strings or a turbine_type?)")
    long = "x" * 300
    assert fb._floris_error(TypeError("bad  \n value " + long)) == (
        "FLORIS refused it: " + ("bad value " + long)[:200])


def test_a_farm_of_two_rotor_sizes_takes_the_first_as_its_length():
    d = fb.floris_input_dict(floris.FlorisModel("defaults"))
    t5 = _nrel5()
    big = dict(t5, turbine_type="big", rotor_diameter=2 * float(t5["rotor_diameter"]))
    d["farm"].update(layout_x=[0.0, 1000.0], layout_y=[0.0, 0.0], turbine_type=[t5, big])
    farm = fb.farm_from_floris(d)
    assert farm.diameter_m == float(t5["rotor_diameter"])
    assert [t.rotor_diameter_m for t in farm.turbines] == [float(t5["rotor_diameter"]),
                                                           2 * float(t5["rotor_diameter"])]


def test_the_free_stream_copy_switches_every_wake_effect_off():
    fm = floris.FlorisModel("defaults")
    d = fb.floris_input_dict(fm)
    for flag in ("enable_secondary_steering", "enable_yaw_added_recovery",
                 "enable_transverse_velocities", "enable_active_wake_mixing"):
        d["wake"][flag] = True
    d["farm"].update(layout_x=[0.0, 600.0, 1200.0], layout_y=[0.0, 0.0, 0.0])
    free = fb.free_stream_floris(floris.FlorisModel(d))
    out = fb.floris_input_dict(free)
    assert out["wake"]["model_strings"]["velocity_model"] == "none"
    for flag in ("enable_secondary_steering", "enable_yaw_added_recovery",
                 "enable_transverse_velocities", "enable_active_wake_mixing"):
        assert out["wake"][flag] is False, flag
    free.set(wind_directions=[270.0], wind_speeds=[8.0], turbulence_intensities=[0.06])
    free.run()
    p = free.get_turbine_powers()[0]
    np.testing.assert_allclose(p, p[0], rtol=1e-9)             # nobody is waked


def test_the_free_stream_copy_keeps_one_definition_per_turbine_type():
    d = fb.floris_input_dict(floris.FlorisModel("defaults"))
    t = _nrel5()
    # one definition object for both turbines (what FLORIS accepts); the input dict of the
    # model copies it per turbine, which FLORIS would refuse as two different definitions
    d["farm"].update(layout_x=[0.0, 600.0], layout_y=[0.0, 0.0], turbine_type=[t, t])
    free = fb.free_stream_floris(floris.FlorisModel(d))
    free.set(wind_directions=[270.0], wind_speeds=[8.0], turbulence_intensities=[0.06])
    free.run()
    assert free.get_turbine_powers().shape == (1, 2)


def test_the_baseline_is_zero_yaw_whatever_the_callers_model_held():
    fm = floris.FlorisModel("defaults")
    fm.set(layout_x=[0.0, 630.0], layout_y=[0.0, 0.0])
    rose = WindRose(np.array([270.0, 275.0]), np.array([8.0]), np.array([[0.6], [0.4]]), 2.5,
                    0.5)
    ts, freq, _ = fb.floris_conditions(rose, (1, 1))
    fm.set(wind_data=ts, yaw_angles=np.full((freq.size, 2), 20.0))     # the caller's yaw
    yaw = np.zeros((2, 1, 2))
    yaw[0, 0, 0] = 15.0
    t = fb.evaluate_in_floris({"s": yaw}, fm, rose, nodes=(1, 1))
    clean = floris.FlorisModel("defaults")
    clean.set(layout_x=[0.0, 630.0], layout_y=[0.0, 0.0], wind_data=ts,
              yaw_angles=np.zeros((freq.size, 2)))
    clean.run()
    base = clean.get_farm_AEP(freq=freq, hours_per_year=HOURS_PER_YEAR) / 1e6
    r = t.iloc[0]
    assert r.aep_baseline_mwh == pytest.approx(base, rel=1e-12)
    assert r.aep_gain_pct == pytest.approx(100 * (r.aep_mwh / base - 1), rel=1e-10)
    assert r.quadrature == "1x1 Gauss nodes per bin"
    assert fb.evaluate_in_floris({"s": yaw}, fm, rose).quadrature.iloc[0] == \
        "5x3 Gauss nodes per bin"


def test_a_rose_with_its_own_ti_refuses_another_and_table_defaults(tmp_path):
    rose = WindRose(np.array([270.0]), np.array([8.0]), np.array([[1.0]]), 2.5, 0.5,
                    ti_dv=np.array([[0.08]]))
    with pytest.raises(ValueError) as err:
        fb.floris_conditions(rose, turbulence_intensity=0.1)
    assert str(err.value) == ("the wind rose carries its own turbulence intensity per bin; "
                              "turbulence_intensity must not be given as well")
    df = pd.DataFrame({"wind_direction": [270.0], "wind_speed": [8.0],
                       "turbulence_intensity": [0.06], "yaw_angles_opt": [np.array([5.0, 0.0])]})
    t = fb.table_from_floris(df, ["A", "B"])
    assert set(t.strategy) == {"floris"}
    path = fb.write_floris_table(fb.table_to_floris(t, names=["A", "B"]), tmp_path / "t.csv")
    cols = list(pd.read_csv(path).columns)
    assert cols[0] == "wind_direction" and "Unnamed: 0" not in cols


def test_the_free_stream_copy_keeps_two_turbine_types_apart():
    t5 = _nrel5()
    table = dict(t5["power_thrust_table"], power=[2 * p for p in t5["power_thrust_table"]["power"]])
    big = dict(t5, turbine_type="twice", power_thrust_table=table)
    d = fb.floris_input_dict(floris.FlorisModel("defaults"))
    d["farm"].update(layout_x=[0.0, 2000.0], layout_y=[0.0, 0.0], turbine_type=[t5, big])
    free = fb.free_stream_floris(floris.FlorisModel(d))
    free.set(wind_directions=[0.0], wind_speeds=[8.0], turbulence_intensities=[0.06])
    free.run()
    p = free.get_turbine_powers()[0]
    assert p[1] == pytest.approx(2.0 * p[0], rel=1e-9)   # each type its own table
