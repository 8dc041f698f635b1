"""What a controller sees of the last window: per-turbine mean directions, speeds, applied
misalignments and 1-min mean powers (``WindowStats``), computed from the window's 1-s
series (``window_stats``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._util.angles import circular_mean_deg as circ_mean
from .._util.angles import wrap180


@dataclass
class WindowStats:
    """What a controller knows about the last window (per turbine unless noted).

    Parameters
    ----------
    direction_deg : array (N,)
        Circular-mean wind direction of each turbine (deg).
    speed_ms : float
        Farm-mean speed (m/s).
    direction_dev_deg : array (T,)
        The farm direction's 1-s deviations from its mean (deg).
    speed_samples_ms : array (T,)
        The farm-mean speed every second (m/s).
    gamma_mean_deg : array (N,)
        Mean applied misalignment (deg).
    power_ratio_mean, power_ratio_std : array (N,)
        ``P_i / P_ref`` of the window and the spread of its 1-min averages.
    power_mn, aligned_power_mn : array (M, N), optional
        1-min mean powers, and those of ``P / cos^p(gamma)``.
    """

    direction_deg: np.ndarray          # (N,) circular means
    speed_ms: float                    # farm-mean speed
    direction_dev_deg: np.ndarray      # (T,) farm direction deviations from its mean (1 s)
    speed_samples_ms: np.ndarray       # (T,) farm-mean speed (1 s)
    gamma_mean_deg: np.ndarray         # (N,) applied misalignment
    power_ratio_mean: np.ndarray       # (N,) P_i / P_ref of the window
    power_ratio_std: np.ndarray        # (N,) spread of 1-min averages of P_i / P_ref
    power_mn: np.ndarray | None = None           # (M, N) 1-min mean powers
    aligned_power_mn: np.ndarray | None = None   # (M, N) 1-min means of P / cos^p(gamma)

    @property
    def mean_direction_deg(self) -> float:
        return float(circ_mean(self.direction_deg))


def _minutes(x_tn: np.ndarray) -> np.ndarray:
    t = x_tn.shape[0]
    if t < 60:
        return x_tn.mean(0, keepdims=True)
    m = t // 60
    return x_tn[: m * 60].reshape(m, 60, x_tn.shape[1]).mean(1)


def window_stats(direction_deg_tn, speed_ms_tn, gamma_deg_tn, power_tn, ref: int,
                 power_exponent: float = 0.0) -> WindowStats:
    """The window's statistics from its 1-s series (T, N): directions ``direction_deg_tn``
    (deg), speeds ``speed_ms_tn`` (m/s), misalignments ``gamma_deg_tn`` (deg) and powers
    ``power_tn``, with ``ref`` the reference turbine's index; ``power_exponent`` is the
    ``cos^p`` yaw loss used for the aligned-equivalent powers."""
    mean_dir = circ_mean(direction_deg_tn, 0)
    farm_dir = circ_mean(direction_deg_tn, 1)
    farm_mean = circ_mean(farm_dir, 0)
    p1 = _minutes(power_tn)
    ratio = p1 / np.maximum(p1[:, [ref]], 1e-9)
    cos_p = np.maximum(np.cos(np.radians(np.clip(gamma_deg_tn, -89.0, 89.0))), 1e-3) ** \
        float(power_exponent)
    return WindowStats(mean_dir, float(speed_ms_tn.mean()), wrap180(farm_dir - farm_mean),
                       speed_ms_tn.mean(1), wrap180(gamma_deg_tn.mean(0)),
                       power_tn.mean(0) / max(power_tn[:, ref].mean(), 1e-9),
                       ratio.std(0, ddof=1) if ratio.shape[0] > 1 else np.zeros(ratio.shape[1]),
                       p1, _minutes(power_tn / cos_p))
