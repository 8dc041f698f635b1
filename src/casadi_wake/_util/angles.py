"""Angle helpers shared by every layer (numpy only; degrees)."""

from __future__ import annotations

import numpy as np


def wrap180(a):
    """Angles wrapped to [-180, 180)."""
    return (np.asarray(a, float) + 180.0) % 360.0 - 180.0


def wrap360(a):
    """Angles wrapped to [0, 360)."""
    return np.mod(np.asarray(a, float), 360.0)


def circular_mean_deg(a, axis=None):
    """Circular mean (deg, in [0, 360)) along ``axis``, ignoring NaN."""
    r = np.deg2rad(a)
    return np.rad2deg(np.arctan2(np.nanmean(np.sin(r), axis=axis),
                                 np.nanmean(np.cos(r), axis=axis))) % 360.0
