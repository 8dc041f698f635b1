"""One closed-loop set-up against hand computations: the plants by name (the model plant's
parameters over time by formula), the peers' set-up, the FLORIS user's wd_std as the rms
10-min spread of the farm-mean direction of a generated inflow, and the study's parts."""

import numpy as np
import pytest

from casadi_wake import WindFarm
from casadi_wake._util.angles import circular_mean_deg, wrap180
from casadi_wake.closedloop import setup as su
from casadi_wake.closedloop.inflow import InflowSpec, generate_inflow
from casadi_wake.closedloop.plant import FlorisPlant, ModelPlant

FARM = WindFarm.grid(1, 3, spacing_d=7.0)


def test_plants_by_name():
    spec = InflowSpec(duration_s=600, turbulence_intensity=0.08)
    m = su.make_plant("model", FARM, spec, kw=0.05, sigma0=0.3)
    assert isinstance(m, ModelPlant) and m.sigma0 == 0.3 and m.farm is FARM
    from casadi_wake import LiftingLineModel
    assert isinstance(m.model, LiftingLineModel)
    for t in (0.0, 1350.0, 2700.0, 4050.0):
        assert m.kw(t) == pytest.approx(0.05 * (1 + 0.2 * np.sin(2 * np.pi * t / 5400.0)))
    assert su.make_plant("model", FARM, spec).kw(1350.0) == pytest.approx(0.06 * 1.2)
    assert su.make_plant("model", FARM, spec).sigma0 == 0.25
    with pytest.raises(ValueError) as err:
        su.make_plant("les", FARM, spec)
    assert str(err.value) == "unknown plant 'les'; choose from floris, floris-cc, model"
    pytest.importorskip("floris")
    farm_f = WindFarm([0.0, 881.16, 1762.32], [0.0, 0.0, 0.0], 125.88)
    g = su.make_plant("floris", farm_f, spec)
    c = su.make_plant("floris-cc", farm_f, spec)
    assert isinstance(g, FlorisPlant) and isinstance(c, FlorisPlant)
    assert g.ti == 0.08 == c.ti
    assert g.fm.core.wake.model_strings["velocity_model"] == "gauss"
    assert c.fm.core.wake.model_strings["velocity_model"] == "cc"


def test_the_wd_std_is_the_rms_10_min_spread_of_three_hours_of_seed_0():
    spec = InflowSpec(duration_s=600, turbulence_intensity=0.08)
    su._WINDOW_SD.clear()
    got = su.window_direction_sd(FARM, spec)
    inflow = generate_inflow(FARM, InflowSpec(**{**spec.__dict__, "duration_s": 3 * 3600}), 0)
    fd = circular_mean_deg(inflow.direction_deg_tn, 1)
    var = []
    for a in range(0, fd.size - 600 + 1, 600):
        w = fd[a:a + 600]
        var.append(np.var(wrap180(w - circular_mean_deg(w))))
    assert len(var) == 18
    assert got == pytest.approx(np.sqrt(np.mean(var)), rel=1e-12)
    # kept per set-up and window
    assert su.window_direction_sd(FARM, spec) == got and len(su._WINDOW_SD) == 1
    w5 = su.window_direction_sd(FARM, spec, window_s=300)
    assert w5 != got and len(su._WINDOW_SD) == 2


def test_the_peers_set_up():
    spec = InflowSpec(duration_s=600, turbulence_intensity=0.08)
    plant = su.make_plant("model", FARM, spec)
    assert su.peer_options("oracle", FARM, 2, plant, spec) == {"plant": plant}
    assert su.peer_options("stochastic_parameters", FARM, 2, plant, spec) == {}
    assert su.peer_options("aligned", FARM, 2, plant, spec) == {}


def test_the_floris_users_table_is_set_up_from_the_inflow(monkeypatch):
    import casadi_wake.closedloop.peers as peers

    seen = {}

    def fake(farm, ti, wd_std, ref, directions_deg, config):
        seen.update(farm=farm, ti=ti, wd_std=wd_std, ref=ref, dirs=directions_deg,
                    config=config)
        return "table"

    monkeypatch.setattr(peers, "floris_table", fake)
    spec = InflowSpec(duration_s=600, turbulence_intensity=0.08, drift_sd_deg=6.0,
                      direction_sd_deg=6.0)
    out = su.peer_options("floris_table", FARM, 1, None, spec, floris_config="cfg")
    assert out == {"table": "table"}
    # half-width 2 ceil(2 hypot(6, 6)) = 2 ceil(16.97) = 34 deg, directions every 2 deg
    np.testing.assert_allclose(seen["dirs"], np.arange(236.0, 304.0 + 1e-9, 2.0))
    assert seen["ti"] == 0.08 and seen["ref"] == 1 and seen["config"] == "cfg"
    assert seen["farm"] is FARM
    assert seen["wd_std"] == su.window_direction_sd(FARM, spec)
    # a calm inflow still gets +-20 deg
    calm = InflowSpec(duration_s=600, drift_sd_deg=1.0, direction_sd_deg=1.0)
    su.peer_options("floris_table", FARM, 1, None, calm)
    np.testing.assert_allclose(seen["dirs"], np.arange(250.0, 290.0 + 1e-9, 2.0))
    assert seen["config"] == "defaults"


def test_the_studys_parts():
    farm, spec, plant, model, ref, pp = su.study_parts(1.5, "model", "defaults",
                                                       turbulence_intensity=0.1)
    assert farm.diameter_m == 126.0 and farm.names.index("R") == ref
    assert spec.duration_s == 5400 and spec.turbulence_intensity == 0.1
    assert isinstance(plant, ModelPlant) and model.negative_kw == "allow"
    assert pp == plant.yaw_loss_exponent == model.power_exponent
    _, _, plant2, m2, _, p2 = su.study_parts(0.25, "model", "defaults", power_exponent=1.7)
    assert p2 == 1.7 == m2.power_exponent and plant2.yaw_loss_exponent != 1.7
    pytest.importorskip("floris")
    farm_f, spec_f, plant_f, _, _, _ = su.study_parts(0.25, "floris", "defaults")
    assert farm_f.diameter_m == pytest.approx(125.88) and spec_f.turbulence_intensity == 0.15
    assert isinstance(plant_f, FlorisPlant)


def test_the_plant_and_the_study_take_the_given_floris_configuration(monkeypatch):
    import casadi_wake.closedloop.setup as setup_mod

    seen = []

    class Fake:
        yaw_loss_exponent = 2.0

        def __init__(self, farm, turbulence_intensity, config, velocity_model):
            seen.append((config, velocity_model, turbulence_intensity))

    monkeypatch.setattr(setup_mod, "FlorisPlant", Fake)
    monkeypatch.setattr(setup_mod, "floris_rotor_diameter", lambda config: 126.0)
    spec = InflowSpec(duration_s=600, turbulence_intensity=0.07)
    su.make_plant("floris-cc", FARM, spec, floris_config="my.yaml")
    su.study_parts(0.25, "floris", "other.yaml", turbulence_intensity=0.09)
    assert seen == [("my.yaml", "cc", 0.07), ("other.yaml", None, 0.09)]
