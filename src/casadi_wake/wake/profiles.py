"""The wake's streamwise profiles (numpy only): the wake diameter and the near-rotor ramp,
shared by the pair geometry (``geometry``) and the deflection integral's
tables (``deflection``). Lengths in rotor diameters."""

from __future__ import annotations

import numpy as np
from scipy.special import erf

SQRT2 = np.sqrt(2.0)


def softplus(z):
    """``ln(1 + exp(z))`` without overflow (``z`` itself beyond 700, where the two agree)."""
    z = np.asarray(z, float)
    out = np.log1p(np.exp(np.minimum(z, 700.0)))
    big = z > 700.0
    if big.any():
        out = np.where(big, z, out)
    return out


def wake_diameter(x, kw):
    """Normalised wake diameter ``d_w(x) = 1 + k_w ln(1 + exp(2(x - 1)))``."""
    return 1.0 + kw * softplus(2.0 * (x - 1.0))


def ramp(x):
    """Near-rotor ramp ``r(x) = (1 + erf(sqrt(2) x)) / 2``."""
    return 0.5 * (1.0 + erf(SQRT2 * x))
