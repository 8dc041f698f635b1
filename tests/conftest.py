import numpy as np
import pytest

from casadi_wake import LiftingLineModel, WindFarm


@pytest.fixture(scope="session")
def paper_model():
    return LiftingLineModel(ct=0.75, power_exponent=2.5, quadrature="paper")


@pytest.fixture(scope="session")
def model():
    return LiftingLineModel(ct=0.75, power_exponent=2.5)


def random_farm(rng, n, spread_d=20.0, diameter_m=126.0):
    """A random layout with turbines at least 2 D apart."""
    pts = []
    while len(pts) < n:
        p = rng.uniform(0, spread_d, 2)
        if all(np.hypot(*(p - q)) >= 2.0 for q in pts):
            pts.append(p)
    pts = np.array(pts) * diameter_m
    return WindFarm(pts[:, 0], pts[:, 1], diameter_m)
