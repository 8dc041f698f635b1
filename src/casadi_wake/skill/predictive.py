"""Predictive distributions of ``validate``: does the uncertainty a method claims cover what a
held-out bin shows? (numpy/scipy only).

The target is a test bin's mean ``P_down / P_ref``, so every method's predictive distribution
is Gaussian around its point prediction with the variance

    s^2 = se_test^2 + v_method + sigma_d^2

``se_test`` the test bin's own standard error (its sampling noise, ``std / sqrt(n)``);
``v_method`` the method's own predictive variance (persistence: the training bin's standard
error squared; the model methods: 0, their parameter fit is a point); ``sigma_d`` an explicit
**model-discrepancy** term of each method, fitted on the training period only: from the
method's cross-validated errors ``e`` (held-out training blocks), the **minimum-CRPS**
estimate: the ``sigma_d >= 0`` whose Gaussians have the least sample-weighted CRPS on those
errors (Gneiting et al. 2005's EMOS fit of the spread; CRPS is proper, so for Gaussian errors
it finds the same spread as the moment estimate ``max(0, sum w (e^2 - se^2 - v) / sum w)``,
and a few heavy-tailed errors do not widen every interval as they do the moment estimate's). A fold's own score uses the
discrepancy fitted on the *other* folds' errors (so it is cross-validated like the rest); the
test period's uses all folds.

Scores, sample-weighted as the RMSE is (weights = the test bins' sample counts): the coverage
of the central 50, 80 and 90 % intervals (fractions 0-1) and the CRPS of the Gaussian (closed
form, Gneiting & Raftery 2007: ``s [z (2 Phi(z) - 1) + 2 phi(z) - 1 / sqrt(pi)]``, in units of
the power ratio; lower is better, it rewards sharpness subject to calibration), and the PIT
``Phi(z)`` of every cell (uniform when calibrated).
"""

from __future__ import annotations

import numpy as np
from scipy import stats

LEVELS = (0.5, 0.8, 0.9)


DISCREPANCY_FITS = ("crps", "moment")


def discrepancy_var(err_k, se2_k, var_k, w_k, fit: str = "crps") -> float:
    """The discrepancy variance from errors ``err_k`` (K,), the targets' sampling variances
    ``se2_k``, the methods' own variances ``var_k`` and weights ``w_k``: the minimum-CRPS
    estimate (``fit="crps"``) or the moment estimate (``fit="moment"``); 0 when the data show
    no excess spread; NaN without data."""
    from scipy.optimize import minimize_scalar

    if fit not in DISCREPANCY_FITS:
        raise ValueError(f"fit must be one of {', '.join(DISCREPANCY_FITS)}, got {fit!r}")
    e, se2, v, w = (np.asarray(a, float) for a in (err_k, se2_k, var_k, w_k))
    ok = np.isfinite(e) & np.isfinite(se2) & np.isfinite(v) & (w > 0)
    if not ok.any():
        return float("nan")
    e, se2, v, w = e[ok], se2[ok], v[ok], w[ok]
    moment = float(max(0.0, np.sum(w * (e ** 2 - se2 - v)) / np.sum(w)))
    if fit == "moment":
        return moment

    def mean_crps(sd):
        return gaussian_scores(e, np.sqrt(se2 + v + sd ** 2), w)["crps"]

    top = 2.0 * np.sqrt(max(moment, float(np.average(e ** 2, weights=w)))) + 1e-9
    best = minimize_scalar(mean_crps, bounds=(0.0, top), method="bounded",
                           options=dict(xatol=1e-5))
    sd = float(best.x)
    if mean_crps(0.0) <= best.fun:        # the bounded search's end point
        sd = 0.0
    return sd ** 2


def gaussian_scores(err_k, sd_k, w_k) -> dict:
    """``coverage_50, coverage_80, coverage_90`` (weighted fractions of cells whose error lies
    inside the central interval) and ``crps`` (weighted mean) of Gaussian predictive
    distributions with errors ``err_k = predicted - observed`` (K,) and standard deviations
    ``sd_k`` (K,)."""
    e, s, w = (np.asarray(a, float) for a in (err_k, sd_k, w_k))
    out = {f"coverage_{int(100 * q)}": np.nan for q in LEVELS} | {"crps": np.nan}
    ok = np.isfinite(e) & np.isfinite(s) & (s > 0) & (w > 0)
    if not ok.any():
        return out
    e, s, w = e[ok], s[ok], w[ok]
    for q in LEVELS:
        half = stats.norm.ppf(0.5 + q / 2.0) * s
        out[f"coverage_{int(100 * q)}"] = float(np.sum(w * (np.abs(e) <= half)) / w.sum())
    z = -e / s                                       # (observed - predicted) / s
    crps = s * (z * (2 * stats.norm.cdf(z) - 1) + 2 * stats.norm.pdf(z) - 1 / np.sqrt(np.pi))
    out["crps"] = float(np.sum(w * crps) / w.sum())
    return out


def pit(err_k, sd_k) -> np.ndarray:
    """PIT values ``Phi((observed - predicted) / s)`` (K,)."""
    return stats.norm.cdf(-np.asarray(err_k, float) / np.asarray(sd_k, float))
