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


# Hypothesis: CI (CI=true) replays a fixed, derandomised set of examples and keeps no example
# database, so a run never flickers and a failure reproduces from the printed blob; local runs
# draw new examples every time (FUZZ_SCALE=10 for ten times as many, or pass
# --hypothesis-seed=N to repeat one draw).
import os  # noqa: E402

from hypothesis import settings  # noqa: E402

settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
settings.register_profile("dev", print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE",
                                     "ci" if os.environ.get("CI") else "dev"))


@pytest.fixture(autouse=True)
def _package_logging_as_the_library_leaves_it():
    """A CLI call in this process (``main([...])``) gives the ``casadi_wake`` logger its
    stderr handler and stops propagation (``runs.progress.configure``): undone after each
    test, so a later test's ``caplog`` sees the package's warnings whatever ran before."""
    import logging

    yield
    root = logging.getLogger("casadi_wake")
    for h in list(root.handlers):
        if getattr(h, "_casadi_wake", False):
            root.removeHandler(h)
    root.propagate = True
    root.setLevel(logging.NOTSET)
