"""The FLORIS bridge: farms in, tables out and back, AEP evaluated in FLORIS."""

import dataclasses
import json

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

floris = pytest.importorskip("floris")

from casadi_wake import LiftingLineModel, WindFarm, solve_setpoints  # noqa: E402
from casadi_wake.energy import WindRose  # noqa: E402
from casadi_wake.bridges.floris import (evaluate_in_floris, farm_from_floris,  # noqa: E402
                                floris_input_dict, floris_model_for, table_from_floris,
                                table_to_floris, turbines_from_floris)
from casadi_wake.wake.turbine import Turbine, floris_library_yaml  # noqa: E402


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
    path.write_text(yaml.safe_dump(floris_input_dict(fm)))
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
    res = evaluate_in_floris({"opt": yaw}, floris_model_for(farm), rose, nodes=(1, 1)).iloc[0]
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
    from casadi_wake.config.schema import ConfigError, load_config

    d = floris_input_dict("defaults")
    d["wake"]["model_strings"]["velocity_model"] = "jensen"
    d["wake"]["model_strings"]["deflection_model"] = "jimenez"
    d["wake"]["model_strings"]["turbulence_model"] = "crespo_hernandez"
    d["wake"]["model_strings"]["combination_model"] = "sosfs"
    d["farm"].pop("turbine_library_path", None)
    path = tmp_path / "jensen.yaml"
    path.write_text(yaml.safe_dump(d))
    farm = WindFarm([0.0, 882.0], [0.0, 0.0], 125.88)
    plant = FlorisPlant(farm, 0.08, config=path)
    assert "jensen" in plant.describe()
    p = plant.powers(np.zeros(1), np.full((1, 2), 270.0), np.full((1, 2), 8.0), np.zeros((1, 2)))
    assert p[0, 1] < p[0, 0]
    assert load_config({"closed_loop": {"floris": str(path)}}).closed_loop.floris == str(path)
    with pytest.raises(ConfigError, match="closed_loop.floris"):
        load_config({"closed_loop": {"floris": str(tmp_path / "none.yaml")}})


def test_a_turbine_round_trips_whole_to_floris_powers():
    """IEA 15 MW with its yaw-loss exponent set to 3.0 and its reference density to 1.10: the
    package's FLORIS model of that turbine gives the powers of FLORIS run on the YAML itself,
    aligned and yawed, to 1e-9 (relative)."""
    import yaml

    raw = yaml.safe_load(floris_library_yaml("iea_15MW").read_text())
    raw["power_thrust_table"]["cosine_loss_exponent_yaw"] = 3.0
    raw["power_thrust_table"]["ref_air_density"] = 1.10
    t = Turbine.from_floris_dict(raw)
    x, y = np.array([0.0, 7 * t.rotor_diameter_m]), np.array([0.0, 0.3 * t.rotor_diameter_m])
    farm = WindFarm(x, y, t.rotor_diameter_m, ("A", "B"), [t, t])
    ours = floris_model_for(farm)
    own = floris.FlorisModel("defaults")
    own.set(layout_x=x, layout_y=y, turbine_type=[raw, raw])
    own.assign_hub_height_to_ref_height()
    for yaw in (0.0, 20.0):
        powers = []
        for fm in (ours, own):
            fm.set(wind_directions=[270.0], wind_speeds=[9.0], turbulence_intensities=[0.06],
                   yaw_angles=np.array([[yaw, 0.0]]))
            fm.run()
            powers.append(fm.get_turbine_powers()[0])
        np.testing.assert_allclose(powers[0], powers[1], rtol=1e-9)
    # the density and exponent matter: the package's default turbine would differ
    plain = dataclasses.replace(t, cosine_loss_exponent_yaw=1.88, ref_air_density=1.225)
    fm = floris_model_for(WindFarm(x, y, t.rotor_diameter_m, ("A", "B"), [plain, plain]))
    fm.set(wind_directions=[270.0], wind_speeds=[9.0], turbulence_intensities=[0.06],
           yaw_angles=np.array([[20.0, 0.0]]))
    fm.run()
    assert abs(fm.get_turbine_powers()[0][0] / powers[1][0] - 1) > 0.02


def test_exported_df_opt_is_complete_ordered_and_in_farm_order(tmp_path):
    """A 12-turbine table with an empty bin, a failed bin and a missing (direction, speed):
    the df_opt lists every combination in direction-then-speed order, in the farm's turbine
    order (T0 ... T11, not T0, T1, T10, ...), with zero yaw and ``setpoints_solved = False``
    where nothing was solved, no NaN, no -0.0, and it passes the df_opt checks hycon 0.8
    applies (written here from its documented conditions)."""
    from casadi_wake.bridges.floris import check_df_opt, write_floris_table

    names = [f"T{i}" for i in range(12)]
    rows = []
    for wd in (260.0, 270.0, 280.0):
        for ws in (6.0, 8.0):
            if (wd, ws) == (280.0, 8.0):
                continue                                      # no row at all
            status = {(260.0, 6.0): "empty bin", (270.0, 8.0): "Maximum_Iterations_Exceeded"
                      }.get((wd, ws), "Solve_Succeeded")
            for j, n in enumerate(sorted(names)):             # alphabetical row order
                rows.append(dict(strategy="s", wind_direction_deg=wd, wind_speed_ms=ws,
                                 turbine=n, yaw_deg=np.nan if status == "empty bin" else
                                 (-0.0 if j == 0 else float(names.index(n))),
                                 success=status == "Solve_Succeeded", status=status))
    table = pd.DataFrame(rows)
    df = table_to_floris(table, "s", names=names)
    check_df_opt(df)
    assert len(df) == 6 and list(df.wind_direction) == [260, 260, 270, 270, 280, 280]
    assert list(df.wind_speed) == [6, 8] * 3
    yaw = np.vstack(df.yaw_angles_opt)
    assert np.isfinite(yaw).all() and not np.signbit(yaw).any()
    assert list(df.setpoints_solved) == [False, True, True, False, True, False]
    ok = yaw[1]                                              # (260, 8): solved
    assert list(ok[1:]) == [float(i) for i in range(1, 12)]  # farm order, T1 ... T11
    assert (yaw[[0, 3, 5]] == 0).all()
    assert df.attrs["turbine_names"] == names
    default = table_to_floris(table, "s")                    # natural order without names
    assert default.attrs["turbine_names"] == names
    path = write_floris_table(df, tmp_path / "table_floris.csv")
    back = pd.read_csv(path)
    assert json.loads(back.turbine_names.iloc[0]) == names
    assert json.loads(back.yaw_angles_opt.iloc[1]) == list(ok)
    shuffled = df.iloc[[1, 0, 2, 3, 4, 5]].reset_index(drop=True)
    with pytest.raises(ValueError, match="ordered"):
        check_df_opt(shuffled)
    with pytest.raises(ValueError, match="every combination"):
        check_df_opt(df.iloc[:5])


def test_floris_farm_yaml_to_table_and_df_opt_from_the_command_line(tmp_path):
    """The worked example: a FLORIS farm YAML in (`farm.floris`), a table, its AEP in MWh/yr
    and `table_floris.csv` out; each strategy's df_opt passes the hycon ordering checks and
    its angles drive FLORIS directly."""
    from casadi_wake.cli.main import main
    from casadi_wake.bridges.floris import check_df_opt

    root = Path(__file__).resolve().parents[1] / "examples" / "configs"
    out = tmp_path / "ft"
    assert main(["-q", "table", "--config", str(root / "table_floris_farm.toml"), "--out",
                 str(out), "--scheduler", "inprocess", "--no-progress"]) == 0
    aep = pd.read_csv(out / "aep.csv")
    assert set(aep.strategy) == {"a0_det", "a5_det"} and (aep.aep_baseline_mwh > 0).all()
    # both conventions, labelled: FLORIS at this model's bin quadrature and at bin centres
    assert set(aep.model) == {"casadi-wake", "FLORIS", "FLORIS (bin centres)"}
    md = (out / "aep.md").read_text()
    assert "**Bin quadrature**" in md and "**Bin centres**" in md and "get_farm_AEP" in md
    flo = pd.read_csv(out / "table_floris.csv")
    fm = floris.FlorisModel(str(root / "floris_farm.yaml"))
    for strategy, df in flo.groupby("strategy"):
        df = df.assign(yaw_angles_opt=[np.array(json.loads(a)) for a in df.yaw_angles_opt])
        check_df_opt(df.reset_index(drop=True))
        assert json.loads(df.turbine_names.iloc[0]) == [f"T{i}" for i in range(6)]
        assert (df.turbulence_intensity == 0.06).all()        # the YAML's own TI
    row = df[(df.wind_direction == 270.0) & (df.wind_speed == 8.0)].iloc[0]
    fm.set(wind_directions=[270.0], wind_speeds=[8.0], turbulence_intensities=[0.06],
           yaw_angles=np.atleast_2d(row.yaw_angles_opt))
    fm.run()
    steered = fm.get_farm_power()[0]
    fm.set(yaw_angles=np.zeros((1, 6)))
    fm.run()
    assert steered > fm.get_farm_power()[0]               # the table's steering pays in FLORIS
    # --floris with a config that also names a layout: one line
    cfg = tmp_path / "c.toml"
    cfg.write_text('[farm]\nlayout = "x.csv"\n[data]\nsource = "prescribed"\n'
                   '[table]\nstrategies = ["a0_det"]\n')
    (tmp_path / "x.csv").write_text("turbine,x_m,y_m,rotor_diameter_m\nA,0,0,100\n")
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = main(["table", "--config", str(cfg), "--floris", str(root / "floris_farm.yaml"),
                   "--out", str(tmp_path / "o")])
    assert rc == 2 and "--floris gives the layout and turbines" in err.getvalue()


def test_aep_keeps_frequency_outside_the_bins_like_get_farm_aep_with_explicit_freq(nrel):
    """A rose whose bins hold 90 % of the record: the AEP equals FLORIS's own get_farm_AEP
    with the same frequency array F passed explicitly (a FLORIS WindRose would renormalise
    it to 100 %), at the 5 x 3 Gauss nodes of each bin built here by hand."""
    farm = WindFarm.grid(1, 2, 7.0, turbine=nrel)
    f = np.array([[0.3, 0.2], [0.3, 0.1]])
    rose = WindRose(np.array([270.0, 275.0]), np.array([8.0, 9.0]), f, 2.5, 0.5)
    assert rose.outside == pytest.approx(0.1)
    res = evaluate_in_floris({"zero": np.zeros((2, 2, 2))}, floris_model_for(farm), rose)
    xd, wd_w = np.polynomial.legendre.leggauss(5)
    xs, ws_w = np.polynomial.legendre.leggauss(3)
    wd, ws, freq = [], [], []
    for i, c in enumerate([270.0, 275.0]):
        for k, u in enumerate([8.0, 9.0]):
            for a, wa in zip(xd, wd_w):
                for b, wb in zip(xs, ws_w):
                    wd.append(c + 2.5 * a), ws.append(u + 0.5 * b)
                    freq.append(f[i, k] * wa * wb / 4)
    fm = floris.FlorisModel("defaults")
    fm.set(layout_x=farm.x_m, layout_y=farm.y_m, wind_directions=wd, wind_speeds=ws,
           turbulence_intensities=np.full(len(wd), 0.06))
    fm.run()
    direct = fm.get_farm_AEP(freq=np.array(freq), hours_per_year=8766) / 1e6
    assert sum(freq) == pytest.approx(0.9)
    assert res.aep_baseline_mwh.iloc[0] == pytest.approx(direct, rel=1e-9)
    with pytest.raises(ValueError, match="10 % of its frequency lies outside its bins"):
        rose.to_floris()
    assert rose.to_floris(renormalise=True).freq_table.sum() == pytest.approx(1.0)


def test_evaluate_in_floris_uses_the_roses_turbulence_per_bin(nrel):
    farm = WindFarm.grid(1, 2, 7.0, turbine=nrel)
    rose = WindRose(np.array([270.0]), np.array([8.0, 9.0]), np.array([[0.5, 0.5]]), 2.5,
                    0.5, ti_dv=np.array([[0.06, 0.12]]))
    fm = floris_model_for(farm)
    got = evaluate_in_floris({"zero": np.zeros((1, 2, 2))}, fm, rose, nodes=(1, 1))
    direct = []
    for u, ti in ((8.0, 0.06), (9.0, 0.12)):
        g = floris.FlorisModel("defaults")
        g.set(layout_x=farm.x_m, layout_y=farm.y_m, wind_directions=[270.0],
              wind_speeds=[u], turbulence_intensities=[ti])
        g.run()
        direct.append(float(g.get_farm_power()[0]))
    assert got.aep_baseline_mwh.iloc[0] == pytest.approx(0.5 * sum(direct) * 8766 / 1e6,
                                                         rel=1e-9)
    with pytest.raises(ValueError, match="carries its own turbulence intensity"):
        evaluate_in_floris({"zero": np.zeros((1, 2, 2))}, fm, rose, turbulence_intensity=0.1)
    back = WindRose.from_floris(rose.to_floris())
    assert np.allclose(back.ti_dv, rose.ti_dv)


def test_the_bridge_leaves_a_callers_floris_model_alone(nrel):
    farm = WindFarm.grid(1, 2, 7.0, turbine=nrel)
    fm = floris_model_for(farm)
    fm.set(wind_directions=[250.0], wind_speeds=[7.0], turbulence_intensities=[0.08])
    rose = WindRose(np.array([270.0]), np.array([8.0]), np.array([[1.0]]), 2.5, 0.5)
    evaluate_in_floris({"s": np.full((1, 1, 2), 10.0)}, fm, rose)
    assert list(fm.core.flow_field.wind_directions) == [250.0]     # not the rose's 270
    assert list(fm.core.flow_field.turbulence_intensities) == [0.08]
    other = floris.FlorisModel("defaults")
    before = list(other.layout_x)
    floris_model_for(farm, other)
    assert list(other.layout_x) == before                          # copied, not moved
    assert "power_kw" not in repr(farm) and len(repr(farm)) < 200


def test_bins_with_nothing_to_gain_get_zero_yaw(tmp_path, nrel):
    """At the NREL 5 MW's cut-in (3 m/s) no turbine makes power to speak of: the objective is
    flat, and the table says zero yaw instead of IPOPT's tie-breaking start."""
    from casadi_wake.tables import synthesize_table

    cfg = {"farm": {"grid": {"rows": 1, "cols": 3, "spacing_d": 6.0},
                    "turbine": "floris:nrel_5MW"},
           "data": {"source": "prescribed", "kw": 0.05, "sigma0": 0.25},
           "bins": {"speeds_ms": [3.0, 8.0], "speed_half_width_ms": 0.5,
                    "directions_deg": [268.0, 270.0, 272.0]},
           "table": {"strategies": ["a0_det"]}}
    tab = synthesize_table(cfg, tmp_path / "t", scheduler="inprocess", progress=False)
    low = tab[tab.wind_speed_ms == 3.0]
    assert (low.yaw_deg == 0.0).all() and (low.expected_gain == 0.0).all()
    assert (tab[tab.wind_speed_ms == 8.0].yaw_deg.abs() > 1.0).any()   # real steering at 8
