"""The model fitted to a FLORIS farm (casadi_wake.bridges.fit, `casadi-wake fit`, and a
table's default `model.fit = "floris"`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from casadi_wake.bridges.fit import (DEFAULT, FitDesign, design_conditions, fit_parameters,
                                     floris_truth, wakers)
from casadi_wake.wake.farm import WindFarm
from casadi_wake.wake.model import LiftingLineModel
from casadi_wake.wake.turbine import Turbine, floris_library_yaml

floris = pytest.importorskip("floris")
EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "configs"
FARM_YAML = EXAMPLES / "floris_farm.yaml"


def test_the_fit_recovers_known_parameters_from_a_floris_free_truth():
    """The truth is the model itself with kw 0.07, sigma0 0.3, gain 1.6 (no FLORIS): the fit
    started from 0.05 / 0.25 / 1 finds them to 1e-3."""
    nrel = Turbine.from_floris_yaml(floris_library_yaml("nrel_5MW"))
    farm = WindFarm.grid(1, 3, 6.0, turbine=nrel)
    model = LiftingLineModel(power_exponent=1.88, footprint=False)
    known = dict(kw=0.07, sigma0=0.3, deflection_gain=1.6)

    def truth(wd, ws, yaw):
        return model.turbine_powers(farm, wd, ws, yaw, known["kw"], known["sigma0"],
                                    deflection_gain=np.full(np.size(wd), known["deflection_gain"]))

    res = fit_parameters(model, farm, truth, FitDesign(direction_step_deg=15.0))
    for k, v in known.items():
        assert res.params[k] == pytest.approx(v, abs=1e-3), k
    assert res.rms_held_out < 1e-5 < res.rms_held_out_default


def test_the_design_yaws_only_turbines_whose_wake_reaches_a_rotor():
    """A west-east row of three in a westerly: the first two wake a rotor, the last none; in a
    northerly nobody wakes anybody (the row lies across the wind)."""
    farm = WindFarm.grid(1, 3, 6.0)
    assert wakers(farm, 270.0, 20.0).tolist() == [0, 1]
    assert wakers(farm, 90.0, 20.0).tolist() == [1, 2]
    assert wakers(farm, 0.0, 20.0).tolist() == []
    c = design_conditions(farm, FitDesign(direction_step_deg=90.0, speeds_ms=(8.0,)))
    west = c[c.wind_direction_deg == 270.0]
    assert sorted(west.kind) == ["aligned", "multi"] + ["single"] * 4
    single = np.vstack(west[west.kind == "single"].yaw_deg)
    assert set(np.abs(single).sum(1)) == {20.0} and not single[:, 2].any()
    held = design_conditions(farm, FitDesign(direction_step_deg=90.0, speeds_ms=(6.0, 8.0)),
                             held_out=True)
    assert set(held.wind_direction_deg) == {45.0, 135.0, 225.0, 315.0}
    assert set(held.wind_speed_ms) == {7.0}


def test_on_a_floris_farm_the_fit_beats_the_prescribed_default_on_held_out_conditions():
    """FLORIS GCH on the example 2 x 3 NREL 5 MW farm at TI 6 %: on the held-out directions
    and speeds the fitted model's rms turbine-power error is below the prescribed default's
    (0.05, 0.25, gain 1) by a third at least, and its wake loss is nearer FLORIS's."""
    from casadi_wake.bridges.fit import wake_losses
    from casadi_wake.bridges.floris import farm_from_floris, floris_model

    farm = farm_from_floris(str(FARM_YAML))
    fm = floris_model(str(FARM_YAML))
    model = LiftingLineModel(power_exponent=1.88, shear_exponent=0.12, rotor_points=3)
    design = FitDesign(direction_step_deg=10.0)
    res = fit_parameters(model, farm, floris_truth(fm, 0.06), design)
    assert res.rms_held_out < 0.67 * res.rms_held_out_default
    held = design_conditions(farm, design, held_out=True)
    fitted = wake_losses(model, farm, fm, res.params, held, 0.06)
    default = wake_losses(model, farm, fm, DEFAULT, held, 0.06)
    assert abs(fitted["model"] - fitted["floris"]) < abs(default["model"] - default["floris"])
    # FLORIS's own free stream and aligned powers, computed here without the fit's helper
    fm.set(wind_directions=[270.0], wind_speeds=[8.0], turbulence_intensities=[0.06],
           yaw_angles=np.zeros((1, 6)))
    fm.run()
    direct = fm.get_turbine_powers()[0] / 1e3
    assert np.allclose(floris_truth(fm, 0.06)(np.array([270.0]), np.array([8.0]),
                                              np.zeros((1, 6)))[0], direct)


def test_the_yaw_loss_exponent_comes_from_the_floris_yaml(tmp_path):
    """farm.floris with no model.power_exponent: the turbine's cosine_loss_exponent_yaw (1.88
    for FLORIS's NREL 5 MW; 2.5 when the YAML says so), with its source; a stated one wins."""
    import yaml

    from casadi_wake.config.schema import parse

    base = {"data": {"source": "prescribed"}, "table": {"strategies": ["a0_det"]}}
    cfg = parse({**base, "farm": {"floris": str(FARM_YAML)}})
    assert cfg.model.power_exponent == 1.88
    assert "cosine_loss_exponent_yaw" in cfg._sources["model.power_exponent"]
    d = yaml.safe_load(FARM_YAML.read_text())
    turb = yaml.safe_load(floris_library_yaml("nrel_5MW").read_text())
    turb["power_thrust_table"]["cosine_loss_exponent_yaw"] = 2.5
    d["farm"]["turbine_type"] = [turb]
    (tmp_path / "f.yaml").write_text(yaml.safe_dump(d))
    assert parse({**base, "farm": {"floris": str(tmp_path / "f.yaml")}}).model.power_exponent \
        == 2.5
    stated = parse({**base, "farm": {"floris": str(tmp_path / "f.yaml")},
                    "model": {"power_exponent": 2.0}})
    assert stated.model.power_exponent == 2.0 and "model.power_exponent" not in stated._sources


def test_fit_is_the_default_for_a_floris_farm_and_a_prescribed_one_stays_possible():
    from casadi_wake.config.schema import ConfigError, parse

    base = {"data": {"source": "prescribed"}, "table": {"strategies": ["a0_det"]},
            "farm": {"floris": str(FARM_YAML)}}
    assert parse(base).model.fit == "floris"
    given = parse({**base, "data": {"source": "prescribed", "kw": 0.05}})
    assert given.model.fit == "none"
    with pytest.raises(ConfigError, match="leave out data.kw"):
        parse({**base, "data": {"source": "prescribed", "kw": 0.05}, "model": {"fit": "floris"}})
    with pytest.raises(ConfigError, match="model.fit = 'floris' needs farm.floris"):
        parse({"data": {"source": "prescribed"}, "table": {"strategies": ["a0_det"]},
               "model": {"fit": "floris"}})
    assert parse({}).model.fit is None        # no FLORIS farm: nothing to fit


@pytest.mark.slow
def test_a_table_on_a_floris_farm_is_built_with_the_fit_and_says_so(tmp_path):
    """The example FLORIS-farm config (no kw, sigma0 or yaw exponent given): the table's bins
    carry the fitted values of fit.json, model.md names each value's source, and the command
    prints it."""
    import contextlib
    import io

    from casadi_wake.cli.main import main

    out = tmp_path / "t"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["table", "--config", str(EXAMPLES / "table_floris_farm.toml"), "--out",
                     str(out), "--scheduler", "inprocess", "--no-progress"]) == 0
    fit = json.loads((out / "fit.json").read_text())["fits"][0]
    assert fit["turbulence_intensity"] == 0.06
    meta = json.loads((out / "metadata.json").read_text())["config"]
    assert meta["data"]["kw"] == pytest.approx(fit["kw"])
    assert meta["data"]["sigma0"] == pytest.approx(fit["sigma0"])
    assert meta["model"]["deflection_gain"] == pytest.approx(fit["deflection_gain"])
    assert meta["model"]["power_exponent"] == 1.88
    md = (out / "model.md").read_text()
    assert md.count("fitted to farm.floris floris_farm.yaml at TI 0.06") == 3
    assert "cosine_loss_exponent_yaw" in md and "fitted to farm.floris" in buf.getvalue()
    table = pd.read_csv(out / "table.csv")
    assert table.success.all()


def test_the_fit_command_writes_its_report_and_refuses_bad_input(tmp_path, capsys):
    from casadi_wake.cli.main import main

    out = tmp_path / "f"
    assert main(["-q", "fit", "--floris", str(FARM_YAML), "--direction-step", "10",
                 "--out", str(out)]) == 0
    assert {p.name for p in out.iterdir()} >= {"fit.md", "fit.json", "fit.csv",
                                                "steering_check.csv", "metadata.json"}
    t = pd.read_csv(out / "fit.csv")
    assert t.turbulence_intensity.tolist() == [0.06]          # the YAML's own TI
    assert (t.rms_held_out < t.rms_held_out_default).all()
    capsys.readouterr()
    for args, words in ((["--ti", "1.5"], "--ti must be turbulence intensities"),
                        (["--direction-step", "0"], "--direction-step must lie in"),
                        (["--yaw", "50"], "--yaw must lie in")):
        rc = main(["fit", "--floris", str(FARM_YAML), *args, "--out", str(tmp_path / "x")])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and words in err and len(err.splitlines()) == 1
        assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_the_floris_user_study_quick(tmp_path):
    """studies/floris_user.py --quick: every table (ours, FLORIS SR and uncertain SR, each
    with the static rate limits) judged in FLORIS, nominal and under noise, with build times;
    the rate limits hold on the limited tables; a folder holding someone else's summary.md
    is refused before any work."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    cmd = [sys.executable, str(root / "studies" / "floris_user.py"), "--quick", "--out",
           str(tmp_path / "out"), "--work", str(tmp_path / "work")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    res = pd.read_csv(tmp_path / "out" / "results.csv")
    assert set(res.table) == {"a0_det", "a5_det", "a5_det_rate", "floris_sr", "floris_usr",
                              "floris_sr_rate", "floris_usr_rate"}
    assert np.isfinite(res[["gain_nominal_pct", "gain_noise_pct", "build_s"]]).all().all()
    sr = res.set_index("table").loc["floris_sr"]
    assert sr.gain_nominal_pct > 0.5                  # FLORIS's optimiser earns in FLORIS
    assert "Against the targets" in (tmp_path / "out" / "summary.md").read_text()
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "summary.md").write_text("my notes\n")
    refused = subprocess.run(cmd[:3] + ["--out", str(mine), "--work", str(tmp_path / "w2")],
                             capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2 and "not written by this study" in refused.stderr
    assert (mine / "summary.md").read_text() == "my notes\n" and not (tmp_path / "w2").exists()


def test_static_rate_limits_hold_and_leave_a_smooth_table_alone():
    """hycon's two-pass limit, re-implemented in the study: every neighbouring change within
    the limit after it, and a table already within it unchanged."""
    import importlib.util

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("floris_user", root / "studies" /
                                                  "floris_user.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rng = np.random.default_rng(3)
    yaw = rng.uniform(-25, 25, (72, 4, 5))
    out = mod.static_rate_limits(yaw, 5.0, 2.0, ws_rate=2.0)
    assert np.abs(np.diff(out, axis=0)).max() <= 5.0 + 1e-9
    smooth = np.cumsum(rng.uniform(-1, 1, (72, 1, 5)), axis=0) * 0.5 + \
        np.linspace(0, 1, 4)[None, :, None]
    assert np.allclose(mod.static_rate_limits(smooth, 5.0, 2.0, ws_rate=2.0), smooth)


def test_a_fit_at_several_turbulence_intensities_is_read_linearly_between_them():
    from casadi_wake.bridges.fit import FlorisFit

    t = pd.DataFrame(dict(turbulence_intensity=[0.10, 0.06], kw=[0.08, 0.04],
                          sigma0=[0.30, 0.26], deflection_gain=[1.2, 1.6]))
    fit = FlorisFit(t, pd.DataFrame(), FitDesign(), {})
    assert fit.at(0.08) == pytest.approx(dict(kw=0.06, sigma0=0.28, deflection_gain=1.4))
    assert fit.at(0.02) == pytest.approx(dict(kw=0.04, sigma0=0.26, deflection_gain=1.6))
    assert fit.at(0.15)["kw"] == pytest.approx(0.08)
