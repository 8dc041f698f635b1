"""Everything of the wake model that does not depend on yaw (numpy only).

For each scenario (a wind direction and a set of wake parameters) this module computes, once:
the wind-aligned frame, the upstream-first turbine order, and per upstream/downstream pair the
wake diameter, the near-rotor ramp, the deflection integral and the footprint mask. The
yaw-dependent CasADi graph (``casadi_wake.wake.graph.wake``) then only sees four packed pair
arrays, so evaluation and gradients never redo this work.

Units: lengths in rotor diameters, angles in radians. Arrays carry their shape in their suffix:
``_s`` scenarios, ``_n`` turbines, ``_p`` packed pairs.

Pair packing: turbines are sorted upstream-first; pair ``(i, j)`` with sorted indices ``i < j``
is stored at ``j (j - 1) / 2 + i``, so the pairs of downstream turbine ``j`` are contiguous.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .profiles import SQRT2, ramp, softplus, wake_diameter  # noqa: F401  (re-exported)

SQRT2PI = np.sqrt(2.0 * np.pi)
DW_FLOOR = 0.05  # smallest wake diameter (D) used when negative k_w are allowed


def n_pairs(n: int) -> int:
    return n * (n - 1) // 2


@lru_cache(maxsize=64)
def pair_index(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Sorted indices ``(i_p, j_p)`` (upstream, downstream) of every packed pair."""
    i_p = np.concatenate([np.arange(j) for j in range(n)]).astype(int) if n > 1 else np.zeros(0, int)
    j_p = np.concatenate([np.full(j, j) for j in range(n)]).astype(int) if n > 1 else np.zeros(0, int)
    return i_p, j_p


def wind_frame(x_m, y_m, wind_direction_rad_s, diameter_m):
    """Downstream ``x'`` and cross-stream ``y'`` (left looking downstream) in D, shape (S, N)."""
    a = wind_direction_rad_s[:, None]
    e = np.asarray(x_m)[None, :] / diameter_m
    n = np.asarray(y_m)[None, :] / diameter_m
    xp = -e * np.sin(a) - n * np.cos(a)
    yp = e * np.cos(a) - n * np.sin(a)
    return xp, yp


_GL_X, _GL_W = np.polynomial.legendre.leggauss(12)
RAMP_END = 4.0  # beyond 4 D the ramp equals 1 to machine precision (1 - r(4) < 1e-15)
_RAMP_PANELS = 2
_TAIL_PANELS = 5
_TAIL_RATIO = 3.0  # geometric panel growth over [4, x]: the integrand decays fast near 4 D


def _gauss_sum(lo, hi, kw, dw_floor, with_ramp):
    width = hi - lo
    s = lo[..., None] + 0.5 * width[..., None] * (_GL_X + 1.0)
    dw = wake_diameter(s, kw[..., None])
    if dw_floor is not None:
        dw = np.maximum(dw, dw_floor)
    f = (ramp(s) if with_ramp else 1.0) / dw**2
    return 0.5 * width * (f * _GL_W).sum(axis=-1)


def deflection_integral(x, kw, quadrature="accurate", dw_floor=None):
    """``I(x) = int_0^x r(s) / d_w(s)^2 ds`` for arrays ``x`` (D, > 0) and ``k_w`` of one shape.

    ``accurate``: composite 12-point Gauss-Legendre, two panels over the ramp ``[0, min(x, 4)]``
    and five geometrically growing panels over ``[4, x]`` (relative error below 1e-10 against
    adaptive quadrature for x up to 1000 D and k_w in [-0.03, 0.3]); where few distinct
    ``k_w >= 0`` serve many points, the same integral from cached per-``k_w`` panel
    polynomials and a closed-form far field (``casadi_wake.wake.deflection``, within 1e-12 of the
    Gauss rule).
    ``gauss`` forces the per-point Gauss-Legendre rule.
    ``paper``: the authors' rule ``h * sum f(s_k)`` over 500 equally spaced points on ``[0, x]``
    (``h`` the point spacing), which over-counts the end points and is kept for reproduction.
    """
    x = np.asarray(x, float)
    if quadrature == "accurate" and x.size and np.ndim(kw) == 0 and float(kw) >= 0.0 \
            and x.size >= 4:
        from .deflection import integral_by_kw   # one k_w for every point: one table

        return integral_by_kw(x, float(kw))
    kw = np.broadcast_to(np.asarray(kw, float), x.shape)
    if quadrature == "accurate" and x.size:
        # O(1) per pair where few distinct k_w >= 0 serve many pairs (casadi_wake.wake.deflection)
        fast = kw >= 0.0
        n_kw = np.unique(kw[fast]).size if fast.any() else 0
        if n_kw and n_kw * 4 <= fast.sum():
            from .deflection import integral_by_kw

            out = np.empty(x.shape)
            out[fast] = integral_by_kw(x[fast], kw[fast])
            if (~fast).any():
                out[~fast] = deflection_integral(x[~fast], kw[~fast], "gauss", dw_floor)
            return out
    if quadrature == "paper":
        s = x[..., None] * np.linspace(0.0, 1.0, 500)
        dw = wake_diameter(s, kw[..., None])
        if dw_floor is not None:
            dw = np.maximum(dw, dw_floor)
        return x / 499.0 * (ramp(s) / dw**2).sum(axis=-1)
    if quadrature not in ("accurate", "gauss"):
        raise ValueError(f"quadrature must be 'accurate', 'gauss' or 'paper', got "
                         f"{quadrature!r}")
    a = np.minimum(x, RAMP_END)
    total = np.zeros_like(x)
    for k in range(_RAMP_PANELS):
        total += _gauss_sum(a * k / _RAMP_PANELS, a * (k + 1) / _RAMP_PANELS, kw, dw_floor, True)
    tail = x > RAMP_END
    if tail.any():
        at, xt, kt = a[tail], x[tail], kw[tail]
        q = _TAIL_RATIO ** np.arange(_TAIL_PANELS + 1)
        edges = (q - 1.0) / (q[-1] - 1.0)
        for k in range(_TAIL_PANELS):
            lo = at + (xt - at) * edges[k]
            hi = at + (xt - at) * edges[k + 1]
            total[tail] += _gauss_sum(lo, hi, kt, dw_floor, False)
    return total


@dataclass(frozen=True)
class PairTerms:
    """Yaw-independent inputs of the wake graph for S scenarios, in upstream-first order.

    ``order_sn[s]`` lists original turbine indices upstream-first; ``amp_sp`` folds the footprint
    mask, the ramp/decay ``r/d_w^2`` and the Gaussian line-average prefactor
    ``sqrt(2 pi) d_w / (16 sigma0)``; ``inv_width_sp = 1 / (sqrt(2) sigma0 d_w)``;
    ``integral_sp`` is the deflection integral; ``y_sp`` the lateral offset (D).
    """

    order_sn: np.ndarray
    amp_sp: np.ndarray
    inv_width_sp: np.ndarray
    integral_sp: np.ndarray
    y_sp: np.ndarray


def upstream_values(a_sn: np.ndarray, order_sn: np.ndarray, i_p: np.ndarray):
    """(S, P) values of each pair's upstream turbine (``a_sn`` (S, N) in original order,
    ``order_sn`` the turbine order, ``i_p`` each pair's upstream position in it), or the one
    value (a float) when every entry of ``a_sn`` is the same."""
    v = a_sn.flat[0]
    if np.all(a_sn == v):
        return float(v)
    return np.take_along_axis(a_sn, order_sn, 1)[:, i_p]


def _at(a, idx):
    """``a.ravel()[idx]``, or the scalar ``a`` itself."""
    return a if np.ndim(a) == 0 else a.ravel()[idx]


def pair_terms(x_m, y_m, diameter_m, wind_direction_rad_s, kw_sn, sigma0_sn, *,
               footprint=True, quadrature="accurate", dw_floor=None,
               diameter_n=None) -> PairTerms:
    """Compute ``PairTerms`` for S scenarios (``kw_sn``/``sigma0_sn`` in original order).

    ``diameter_n`` (N,) m: each turbine's rotor diameter when they differ (None: all
    ``diameter_m``); then every pair is normalised by its own turbines
    (``mixed_diameter_pairs``)."""
    xp_sn, yp_sn = wind_frame(x_m, y_m, wind_direction_rad_s, diameter_m)
    order_sn = np.argsort(xp_sn, axis=1, kind="stable")
    xs = np.take_along_axis(xp_sn, order_sn, 1)
    ys = np.take_along_axis(yp_sn, order_sn, 1)
    n = xs.shape[1]
    i_p, j_p = pair_index(n)
    dx = xs[:, j_p] - xs[:, i_p]
    dy = ys[:, j_p] - ys[:, i_p]
    # one value for every turbine and scenario (the common case): scalars, no gathers
    kw_p, sig_p = (upstream_values(a, order_sn, i_p) for a in (kw_sn, sigma0_sn))
    if diameter_n is not None:
        ds = np.asarray(diameter_n, float)[order_sn] / float(diameter_m)
        return PairTerms(order_sn, *mixed_diameter_pairs(
            dx, dy, ds[:, i_p], ds[:, j_p], kw_p, sig_p, footprint=footprint,
            quadrature=quadrature, dw_floor=dw_floor))
    amp, inv_width, integral = pair_values(dx, dy, kw_p, sig_p, footprint=footprint,
                                           quadrature=quadrature, dw_floor=dw_floor)
    return PairTerms(order_sn, amp, inv_width, integral, dy)


def mixed_diameter_pairs(dx, dy, d_up, d_down, kw_p, sig_p, **options):
    """``(amp, inv_width, integral, y)`` of pairs whose rotors differ: ``dx, dy`` the pair's
    separation and ``d_up, d_down`` its two rotor diameters, all in one reference length.

    The wake is the upstream rotor's: distance, wake diameter, width and deflection in its
    diameters ``D_i``; the downstream rotor spans ``rho = D_j / D_i`` of them, so the
    footprint is ``|dy| <= (rho + d_w) / 2`` and the line average runs over ``rho``. The graph
    sees every length in the downstream rotor's diameters (its rotor spans +-1/2): ``y`` and
    the deflection ``integral`` divided by ``rho``, ``inv_width`` multiplied by it, and
    ``amp`` divided by it (the average over ``rho`` instead of 1). Equal diameters give
    ``pair_values`` exactly."""
    d_up = np.broadcast_to(np.asarray(d_up, float), np.shape(dx))
    d_down = np.broadcast_to(np.asarray(d_down, float), np.shape(dx))
    rho = d_down / d_up
    dx_i, dy_i = dx / d_up, dy / d_up
    amp, inv_width, integral = pair_values(dx_i, dy_i, kw_p, sig_p, rho=rho, **options)
    return amp / rho, inv_width * rho, integral / rho, dy_i / rho


def pair_values(dx, dy, kw_p, sig_p, *, footprint=True, quadrature="accurate", dw_floor=None,
                rho=None):
    """``(amp, inv_width, integral)`` of pairs with downstream distance ``dx`` and lateral offset
    ``dy`` (D, arrays of one shape); ``kw_p``, ``sig_p`` of the wake-generating turbine (arrays
    of that shape, or floats). A pair with ``dx <= 1e-9`` (side by side or reversed) or, with
    the footprint, outside it carries no wake: ``amp = 0``, ``inv_width = 1``, ``integral = 0``.
    ``rho`` (that shape): the downstream rotor's diameter in upstream diameters, for the
    footprint of ``mixed_diameter_pairs`` (default 1).
    """
    # The wake diameter is computed on all pairs at once (in upstream-first order nearly every
    # pair is downstream); only the pairs a wake reaches are gathered for the deflection
    # integral.
    dx_f, dy_f = dx.ravel(), dy.ravel()
    dw = wake_diameter(dx_f, kw_p if np.ndim(kw_p) == 0 else kw_p.ravel())
    if dw_floor is not None:
        dw = np.maximum(dw, dw_floor)
    reach = dx_f > 1e-9
    if footprint:
        # the rotor overlaps the undeflected wake: |dy| <= (1 + d_w) / 2. Identical to the
        # authors' rule (a rotor edge inside the wake diameter) whenever d_w >= 1, and, unlike
        # it, keeps a wake narrower than the rotor (k_w < 0) acting on a rotor that contains it
        reach &= np.abs(dy_f) <= 0.5 * ((1.0 if rho is None else np.ravel(rho)) + dw)
    m_idx = np.flatnonzero(reach)
    integral = np.zeros(dx.shape)
    amp = np.zeros(dx.shape)
    inv_width = np.ones(dx.shape)
    if m_idx.size:
        x_m, dw_m = dx_f[m_idx], dw[m_idx]
        kw_m, sig_m = _at(kw_p, m_idx), _at(sig_p, m_idx)
        r = np.ones_like(x_m)               # the ramp is 1 to machine precision beyond 4 D
        near = np.flatnonzero(x_m < RAMP_END)
        if near.size:
            r[near] = ramp(x_m[near])
        sig_dw = sig_m * dw_m
        integral.reshape(-1)[m_idx] = deflection_integral(x_m, kw_m, quadrature, dw_floor)
        amp.reshape(-1)[m_idx] = r * (SQRT2PI / 16.0) / sig_dw
        inv_width.reshape(-1)[m_idx] = (1.0 / SQRT2) / sig_dw
    return amp, inv_width, integral
