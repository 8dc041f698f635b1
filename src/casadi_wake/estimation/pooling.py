"""Pooling the bins: one wake-parameter pair per turbine fitted over every bin, and bin
targets shrunk toward it (empirical Bayes).

A bin's mean power ratio from ``n`` samples carries its own sampling error; a pair per turbine
fitted over all bins carries the model's structural error. The shrunk target

    T_b = M_b + n_b / (n_b + k) * (O_b - M_b)

(``O_b`` the bin's mean, ``M_b`` the pooled model at the bin's conditions) weighs the bin's own
evidence by its sample count against a prior worth ``k`` samples. ``casadi-wake validate``
chooses ``k`` by cross-validation over training months; the per-bin EnKF then fits ``T_b``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from .enkf import estimator_model

# kw may go slightly negative (a contracting wake) as the per-bin EnKF's members may: both
# stages of a calibration evaluate such values the same way, through ``estimator_model``
# (``negative_kw="allow"`` for a model that would refuse them), so a short record whose
# best pooled kw is below zero calibrates instead of failing.
KW_BOUNDS = (-0.05, 0.4)
SIGMA0_BOUNDS = (0.05, 1.0)


DIRECTION_NODES = 5


def reference_ratios(model, farm, direction_deg_b, speed_ms_b, yaw_deg_bn, ref_b, kw,
                     sigma0, direction_sd_deg_b=None) -> np.ndarray:
    """Model ``P_j / P_ref`` (B, N) at bin conditions: mean direction (B,) deg, mean speed
    (B,) m/s, vane means (B, N) deg (clipped to +-60), reference-turbine index (B,); ``kw``,
    ``sigma0`` (N,) or (B, N). With ``direction_sd_deg_b`` (B,) deg, the bin's mean ratio
    over a Gaussian spread of directions (5-node Gauss-Hermite): a bin's samples straddle wake
    edges that its mean direction alone would put on one side."""
    model = estimator_model(model)
    wd = np.asarray(direction_deg_b, float)
    b, n = wd.size, farm.n_turbines
    ref = np.asarray(ref_b)
    if direction_sd_deg_b is None:
        x, w = np.zeros(1), np.ones(1)
    else:
        x, w = np.polynomial.hermite_e.hermegauss(DIRECTION_NODES)
        w = w / w.sum()
    q = x.size
    sd = np.zeros(b) if direction_sd_deg_b is None else np.nan_to_num(
        np.asarray(direction_sd_deg_b, float))

    def rep(a):
        return np.repeat(np.broadcast_to(a, (b, n)), q, 0)

    p = model.turbine_powers(farm, (wd[:, None] + sd[:, None] * x[None, :]).ravel(),
                             np.repeat(np.broadcast_to(speed_ms_b, (b,)), q),
                             rep(np.clip(yaw_deg_bn, -60.0, 60.0)), rep(kw), rep(sigma0))
    p = np.asarray(p).reshape(b, q, n)
    ratio = p / p[np.arange(b), :, ref][:, :, None]
    return np.einsum("bqn,q->bn", ratio, w)


def fit_pooled(model, farm, direction_deg_b, speed_ms_b, yaw_deg_bn, ref_b, obs_bn, n_b,
               shared: bool = False, direction_sd_deg_b=None):
    """Least-squares ``(kw, sigma0)``, each (N,), over all bins: observed ratios ``obs_bn``
    (B, N; NaN ignored) weighted by the bins' sample counts ``n_b`` (B,); ``shared``: one pair
    for the farm; ``direction_sd_deg_b`` as in ``reference_ratios``. Turbines whose wake reaches no other turbine in any bin keep the start
    values (0.08, 0.3)."""
    n = farm.n_turbines
    m = 1 if shared else n
    obs_bn = np.asarray(obs_bn, float)
    ok = np.isfinite(obs_bn)
    w = np.sqrt(np.asarray(n_b, float))[:, None] * ok
    obs = np.where(ok, obs_bn, 0.0)

    def expand(th):
        return np.resize(th[:m], n), np.resize(th[m:], n)

    def resid(th):
        pred = reference_ratios(model, farm, direction_deg_b, speed_ms_b, yaw_deg_bn, ref_b,
                                *expand(th), direction_sd_deg_b)
        return ((np.nan_to_num(pred, nan=0.0) - obs) * w).ravel()

    x0 = np.r_[np.full(m, 0.08), np.full(m, 0.3)]
    lo = np.r_[np.full(m, KW_BOUNDS[0]), np.full(m, SIGMA0_BOUNDS[0])]
    hi = np.r_[np.full(m, KW_BOUNDS[1]), np.full(m, SIGMA0_BOUNDS[1])]
    res = least_squares(resid, x0, bounds=(lo, hi), diff_step=1e-4, x_scale=0.1)
    return expand(res.x)


def at_bounds(kw, sigma0, rel: float = 1e-3) -> list[str]:
    """Which fitted values sit at the fit's bounds (``KW_BOUNDS``,
    ``SIGMA0_BOUNDS``), in words (``"kw = 0.400 (upper bound)"``): such a fit says the data
    wanted a value the bounds refused, not that it found one."""
    out = []
    for name, vals, (lo, hi) in (("kw", kw, KW_BOUNDS), ("sigma0", sigma0, SIGMA0_BOUNDS)):
        tol = rel * (hi - lo)
        for v in np.unique(np.round(np.asarray(vals, float), 6)):
            if v >= hi - tol:
                out.append(f"{name} = {v:.3f} (upper bound)")
            elif v <= lo + tol:
                out.append(f"{name} = {v:.3f} (lower bound)")
    return out


def shrink_weights(n_b, k: float) -> np.ndarray:
    """``n / (n + k)`` (B,): the weight of a bin's own mean against a prior of ``k`` samples."""
    if not k >= 0:
        raise ValueError(f"shrinkage_samples must be >= 0, got {k!r}")
    n_b = np.asarray(n_b, float)
    return n_b / (n_b + k) if k > 0 else np.ones_like(n_b)


def shrink_power_table(model, farm, power: pd.DataFrame, conditions: pd.DataFrame,
                       k: float) -> tuple[pd.DataFrame, dict]:
    """Bins' ``power_ratio_mean`` shrunk toward a per-turbine pooled fit (see the module
    docstring): returns the power table with ``power_ratio_mean`` replaced by the target and
    the bin's own mean kept as ``power_ratio_observed``, and the pooled parameters."""
    names = list(farm.names)
    idx = ["wind_speed_ms", "wind_direction_deg"]
    cond = conditions.set_index(idx).sort_index()
    piv = power.pivot_table(index=idx, columns="turbine",
                            values=["power_ratio_mean", "yaw_mean_deg"]).reindex(cond.index)
    obs = piv["power_ratio_mean"][names].to_numpy(float)
    yaw = piv["yaw_mean_deg"][names].to_numpy(float)
    ref = np.array([names.index(r) for r in cond.reference])
    wd, ws = cond.direction_mean_deg.to_numpy(float), cond.speed_mean_ms.to_numpy(float)
    sd = cond.direction_std_deg.to_numpy(float)
    kw, sg = fit_pooled(model, farm, wd, ws, yaw, ref, obs, cond.n.to_numpy(float),
                        direction_sd_deg_b=sd)
    prior = reference_ratios(model, farm, wd, ws, yaw, ref, kw, sg, sd)
    target = prior + shrink_weights(cond.n.to_numpy(float), k)[:, None] * (obs - prior)
    tgt = pd.DataFrame(target, index=cond.index, columns=names).stack().rename("target")
    out = power.join(tgt, on=[*idx, "turbine"])
    out["power_ratio_observed"] = out.power_ratio_mean
    out["power_ratio_mean"] = out.target.where(np.isfinite(out.target), out.power_ratio_mean)
    return out.drop(columns="target"), dict(kw=kw.tolist(), sigma0=sg.tolist(),
                                            shrinkage_samples=float(k))
