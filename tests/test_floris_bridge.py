"""The FLORIS bridge: farms in, tables out and back, AEP evaluated in FLORIS."""

import numpy as np
import pandas as pd
import pytest

floris = pytest.importorskip("floris")

from casadi_wake import LiftingLineModel, WindFarm, solve_setpoints  # noqa: E402
from casadi_wake.energy import WindRose  # noqa: E402
from casadi_wake.floris import (evaluate_in_floris, farm_from_floris, floris_model_for,  # noqa: E402
                                table_from_floris, table_to_floris, turbines_from_floris)
from casadi_wake.turbine import Turbine, floris_library_yaml  # noqa: E402


@pytest.fixture(scope="module")
def nrel():
    return Turbine.from_floris_yaml(floris_library_yaml("nrel_5MW"))


def test_farm_from_floris_model_and_back(nrel):
    fm = floris.FlorisModel("defaults")
    fm.set(layout_x=[0.0, 630.0, 1260.0], layout_y=[0.0, 0.0, 300.0])
    farm = farm_from_floris(fm)
    assert np.allclose(farm.x_m, [0, 630, 1260]) and np.allclose(farm.y_m, [0, 0, 300])
    assert farm.diameter_m == pytest.approx(125.88)
    assert all(t.key == nrel.key for t in farm.turbines)        # FLORIS's own NREL 5 MW
    back = farm_from_floris(floris_model_for(farm))
    assert np.allclose(back.x_m, farm.x_m) and back.turbine_key == farm.turbine_key


def test_farm_from_floris_yaml(tmp_path):
    import yaml

    fm = floris.FlorisModel("defaults")
    fm.set(layout_x=[0.0, 882.0], layout_y=[0.0, 0.0])
    path = tmp_path / "farm.yaml"
    path.write_text(yaml.safe_dump(_plain(fm.core.as_dict())))
    farm = farm_from_floris(path)
    assert farm.n_turbines == 2 and np.allclose(farm.x_m, [0.0, 882.0])
    assert turbines_from_floris(path)[0].name == "nrel_5MW"
    with pytest.raises(FileNotFoundError, match="nothere.yaml"):
        farm_from_floris(tmp_path / "nothere.yaml")


def test_table_to_floris_and_back_is_identity():
    rows = []
    for strategy in ("a0_det", "a5_param"):
        for ws in (6.0, 8.0):
            for wd in (265.0, 270.0, 275.0):
                for j, name in enumerate(("A", "B", "C")):
                    rows.append(dict(strategy=strategy, wind_speed_ms=ws, wind_direction_deg=wd,
                                     turbine=name, yaw_deg=float(np.sin(ws + wd + 3 * j))))
    table = pd.DataFrame(rows)
    df = table_to_floris(table, "a5_param", names=["A", "B", "C"])
    assert list(df.columns[:4]) == ["wind_direction", "wind_speed", "turbulence_intensity",
                                    "yaw_angles_opt"]
    assert len(df) == 6 and df.yaw_angles_opt.iloc[0].shape == (3,)
    back = table_from_floris(df, ["A", "B", "C"], strategy="a5_param")
    key = ["wind_speed_ms", "wind_direction_deg", "turbine"]
    a = table[table.strategy == "a5_param"].sort_values(key).reset_index(drop=True)
    b = back.sort_values(key).reset_index(drop=True)
    pd.testing.assert_frame_equal(a[["strategy"] + key + ["yaw_deg"]],
                                  b[["strategy"] + key + ["yaw_deg"]])
    with pytest.raises(ValueError, match="name one"):
        table_to_floris(table)
    with pytest.raises(ValueError, match="missing"):
        table_from_floris(df.drop(columns="yaw_angles_opt"), ["A", "B", "C"])


def test_evaluate_in_floris_matches_a_direct_floris_call(nrel):
    farm = WindFarm.grid(1, 2, 7.0, turbine=nrel)
    rose = WindRose(np.array([270.0, 275.0]), np.array([8.0, 9.0]),
                    np.array([[0.3, 0.2], [0.4, 0.1]]), 2.5, 0.5)
    m = LiftingLineModel(power_exponent=1.88)
    yaw = np.zeros((2, 2, 2))
    for i, wd in enumerate(rose.wind_direction_deg):
        for k, ws in enumerate(rose.wind_speed_ms):
            yaw[i, k] = solve_setpoints(m, farm, wd, ws, 0.05, 0.25).yaw_deg
    res = evaluate_in_floris({"opt": yaw}, floris_model_for(farm), rose).iloc[0]
    fm = floris.FlorisModel("defaults")
    wd = np.array([270.0, 270.0, 275.0, 275.0])
    ws = np.array([8.0, 9.0, 8.0, 9.0])
    f = np.array([0.3, 0.2, 0.4, 0.1])
    fm.set(layout_x=farm.x_m, layout_y=farm.y_m, wind_directions=wd, wind_speeds=ws,
           turbulence_intensities=np.full(4, 0.06), yaw_angles=yaw.reshape(4, 2))
    fm.run()
    direct = float(fm.get_farm_power() @ f) * 8766 / 1e6
    fm.set(yaw_angles=np.zeros((4, 2)))
    fm.run()
    base = float(fm.get_farm_power() @ f) * 8766 / 1e6
    assert res.aep_mwh == pytest.approx(direct, rel=1e-9)
    assert res.aep_baseline_mwh == pytest.approx(base, rel=1e-9)
    assert res.aep_gain_mwh > 0          # the steering our model chose also pays in FLORIS


def test_floris_plant_uses_the_farms_turbines(nrel):
    from casadi_wake.closedloop.plant import FlorisPlant

    import dataclasses

    small = dataclasses.replace(nrel, name="derated", notes=(),
                                power_kw=tuple(min(p, 3000.0) for p in nrel.power_kw))
    farm = WindFarm([0.0, 0.0], [0.0, 1000.0], nrel.rotor_diameter_m, turbines=[nrel, small])
    plant = FlorisPlant(farm, 0.08)
    p = plant.powers(np.zeros(1), np.full((1, 2), 270.0), np.full((1, 2), 14.0), np.zeros((1, 2)))
    assert p[0, 0] == pytest.approx(5e6, rel=1e-6) and p[0, 1] == pytest.approx(3e6, rel=1e-6)


def test_floris_plant_from_a_floris_yaml(tmp_path):
    """The closed-loop plant from a FLORIS input file: its turbine and wake model."""
    import yaml

    from casadi_wake.closedloop.plant import FlorisPlant
    from casadi_wake.config import ConfigError, load_config

    fm = floris.FlorisModel("defaults")
    d = fm.core.as_dict()
    d["wake"]["model_strings"]["velocity_model"] = "jensen"
    d["wake"]["model_strings"]["deflection_model"] = "jimenez"
    d["wake"]["model_strings"]["turbulence_model"] = "crespo_hernandez"
    d["wake"]["model_strings"]["combination_model"] = "sosfs"
    d["farm"].pop("turbine_library_path", None)
    path = tmp_path / "jensen.yaml"
    path.write_text(yaml.safe_dump(_plain(d)))
    farm = WindFarm([0.0, 882.0], [0.0, 0.0], 125.88)
    plant = FlorisPlant(farm, 0.08, config=path)
    assert "jensen" in plant.describe()
    p = plant.powers(np.zeros(1), np.full((1, 2), 270.0), np.full((1, 2), 8.0), np.zeros((1, 2)))
    assert p[0, 1] < p[0, 0]
    assert load_config({"closed_loop": {"floris": str(path)}}).closed_loop.floris == str(path)
    with pytest.raises(ConfigError, match="closed_loop.floris"):
        load_config({"closed_loop": {"floris": str(tmp_path / "none.yaml")}})


def _plain(x):
    """A FLORIS dict as plain YAML types (FLORIS's own ``to_file`` writes Path objects its
    loader cannot read back)."""
    from pathlib import Path

    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return str(x) if isinstance(x, Path) else x
