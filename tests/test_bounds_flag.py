"""Issue 21: a fit pinned at a bound says so (validate's methods and calibrate's summary)."""

import numpy as np

from casadi_wake.estimation.pooling import KW_BOUNDS, SIGMA0_BOUNDS, at_bounds
from casadi_wake.skill.methods import Pooled


def test_at_bounds_names_each_pinned_value():
    assert at_bounds([0.1, 0.2], [0.3, 0.3]) == []
    assert at_bounds([KW_BOUNDS[1]], [0.3]) == ["kw = 0.400 (upper bound)"]
    assert at_bounds([0.1], [SIGMA0_BOUNDS[0]]) == ["sigma0 = 0.050 (lower bound)"]
    # 1e-3 of the range from a bound counts; 1e-2 does not
    span = KW_BOUNDS[1] - KW_BOUNDS[0]
    assert at_bounds([KW_BOUNDS[1] - 5e-4 * span], [0.3]) != []
    assert at_bounds([KW_BOUNDS[1] - 1e-2 * span], [0.3]) == []


def test_pooled_description_flags_a_shared_fit_at_the_kw_bound():
    m = Pooled(shared=True)
    m.kw, m.sigma0 = np.full(3, 0.4), np.full(3, 0.3)
    assert "at a bound" in m.describe() and "kw = 0.400 (upper bound)" in m.describe()
    m.kw = np.full(3, 0.12)
    assert "bound" not in m.describe()
