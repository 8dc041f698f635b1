"""Bad input raises ValueError naming the argument and the value."""

import numpy as np
import pytest

from casadi_wake import LiftingLineModel, WindFarm

FARM = WindFarm([0.0, 630.0], [0.0, 0.0], 126.0)


@pytest.mark.parametrize("kwargs, words", [
    (dict(x_m=[0, 1, 2], y_m=[0, 1], diameter_m=1.0), ["x_m", "y_m", "3", "2"]),
    (dict(x_m=[0, np.nan], y_m=[0, 500], diameter_m=100.0), ["x_m", "nan"]),
    (dict(x_m=[0, 500], y_m=[0, np.inf], diameter_m=100.0), ["y_m", "inf"]),
    (dict(x_m=[0, 500], y_m=[0, 0], diameter_m=0.0), ["diameter_m", "0"]),
    (dict(x_m=[0, 500], y_m=[0, 0], diameter_m=-80.0), ["diameter_m", "-80"]),
    (dict(x_m=[0, 30], y_m=[0, 0], diameter_m=100.0), ["half a diameter", "30"]),
    (dict(x_m=[], y_m=[], diameter_m=100.0), ["x_m", "empty"]),
])
def test_bad_farm(kwargs, words):
    with pytest.raises(ValueError) as err:
        WindFarm(**kwargs)
    for w in words:
        assert w in str(err.value)


@pytest.mark.parametrize("kwargs, words", [
    (dict(superposition="momentum"), ["superposition", "momentum"]),
    (dict(yaw_mode="cp"), ["yaw_mode", "cp"]),
    (dict(quadrature="simpson"), ["quadrature", "simpson"]),
    (dict(negative_kw="ignore"), ["negative_kw", "ignore"]),
    (dict(ct=1.2), ["ct", "1.2"]),
    (dict(ct=float("nan")), ["ct", "nan"]),
    (dict(footprint="yes"), ["footprint", "yes"]),
    (dict(yaw_mode="ct-prime", ct_prime=5.0), ["ct_prime", "5.0"]),
    (dict(ct_prime=1.5), ["ct_prime", "yaw_mode"]),
])
def test_bad_model_options(kwargs, words):
    with pytest.raises(ValueError) as err:
        LiftingLineModel(**kwargs)
    for w in words:
        assert w in str(err.value)


GOOD = dict(wind_direction_deg=270.0, wind_speed_ms=8.0, yaw_deg=[0.0, 0.0], kw=0.05,
            sigma0=0.25)


@pytest.mark.parametrize("change, words", [
    (dict(yaw_deg=[0.0, 0.0, 0.0]), ["yaw_deg", "3", "2"]),
    (dict(yaw_deg=[90.0, 0.0]), ["yaw_deg", "90"]),
    (dict(yaw_deg=[0.0, -95.0]), ["yaw_deg", "-95"]),
    (dict(yaw_deg=[np.nan, 0.0]), ["yaw_deg", "nan"]),
    (dict(wind_speed_ms=0.0), ["wind_speed_ms", "0"]),
    (dict(wind_speed_ms=-3.0), ["wind_speed_ms", "-3"]),
    (dict(wind_speed_ms=np.inf), ["wind_speed_ms", "inf"]),
    (dict(wind_direction_deg=np.nan), ["wind_direction_deg", "nan"]),
    (dict(sigma0=0.0), ["sigma0", "0"]),
    (dict(sigma0=[0.25, -0.1]), ["sigma0", "-0.1"]),
    (dict(kw=-0.02), ["kw", "-0.02"]),
    (dict(kw=[0.1, 0.1, 0.1]), ["kw", "3"]),
    (dict(wind_direction_deg=[270.0, 280.0], yaw_deg=np.zeros((3, 2))), ["scenario"]),
    (dict(kw=np.zeros((2, 3))), ["kw", "(2, 3)"]),
    (dict(kw="abc"), ["kw", "abc"]),
])
def test_bad_conditions(model, change, words):
    with pytest.raises(ValueError) as err:
        model.turbine_powers(FARM, **{**GOOD, **change})
    for w in words:
        assert w in str(err.value)


def test_farm_must_be_windfarm(model):
    with pytest.raises(ValueError, match="farm must be a WindFarm"):
        model.turbine_powers({"x": [0]}, **GOOD)
