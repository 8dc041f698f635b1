"""Out-of-sample skill of the calibration (``casadi-wake validate``).

Train on one period, predict another period's binned power ratios with the test bins' own
conditions, and score every candidate calibration against persistence (the training bins
themselves as the forecast), "no wake" and FLORIS; the candidate is chosen by cross-validation
over blocks of training months, never on the test period. See ``validate``.
"""

from .bintable import BinTable, period_bins
from .methods import METHODS, make_method
from .study import Validation, validate, write_validation

__all__ = ["BinTable", "METHODS", "Validation", "make_method", "period_bins", "validate",
           "write_validation"]
