"""The deflection integral ``I(x, k_w) = int_0^x r(s) / d_w(s)^2 ds`` at O(1) cost per pair
(numpy only).

``I`` depends on the distance and ``k_w`` alone, and a set of conditions holds few distinct
``k_w`` (one per turbine and parameter scenario) but many pairs. So, per distinct ``k_w >= 0``:

- **near field** ``x <= X_FAR`` (12 D): on each of 192 panels of 1/16 D the integrand is
  interpolated at 7 Chebyshev points and integrated exactly; the panel's cumulative integral
  is cached as a degree-7 polynomial in the panel's local coordinate (its start value in the
  constant term), so a pair costs one table row and seven multiply-adds;
- **far field** ``x > X_FAR``: the ramp is 1 and ``softplus(2(s - 1)) = 2(s - 1)`` to within
  ``exp(-22)``, so ``int_{X_FAR}^x ds / (1 + 2 k_w (s - 1))^2`` has the closed form
  ``(x - X_FAR) / ((1 + 2 k_w (X_FAR - 1)) (1 + 2 k_w (x - 1)))``.

Agreement with the composite Gauss-Legendre rule of ``casadi_wake.wake.geometry`` is below
1e-12 relative (tested on random ``x`` in (0, 300] D, ``k_w`` in [0, 0.4]). Negative ``k_w``
(a contracting wake with a floored diameter, not smooth) stays with the per-pair rule.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
from numpy.polynomial import chebyshev as C

from .profiles import ramp, wake_diameter

X_FAR = 12.0
_PER_D = 16                              # near-field panels per rotor diameter
_PANELS = int(X_FAR) * _PER_D
_N = 7                                   # Chebyshev points per panel
_NODES = np.cos(np.pi * (np.arange(_N) + 0.5) / _N)      # first-kind points on [-1, 1]
_WIDTH = 1.0 / _PER_D


def _panel_map() -> np.ndarray:
    """(N, N + 1) linear map from integrand values at a panel's Chebyshev points to the power
    series (in the local ``t``) of its indefinite integral from the panel's left end: the
    interpolating Chebyshev series, integrated (``ds = width / 2 dt``), converted to powers."""
    to_cheb = np.linalg.inv(C.chebvander(_NODES, _N - 1))             # values -> coefficients
    integrate = np.stack([C.chebint(e, lbnd=-1.0, scl=0.5 * _WIDTH) for e in np.eye(_N)], 1)
    to_powers = np.zeros((_N + 1, _N + 1))
    for k, e in enumerate(np.eye(_N + 1)):
        p = C.cheb2poly(e)                  # trailing zeros trimmed
        to_powers[:p.size, k] = p
    return (to_powers @ integrate @ to_cheb).T


_MAP = _panel_map()
_CACHE: "OrderedDict[float, np.ndarray]" = OrderedDict()
_CACHE_SIZE = 4096


def _integrand(s, kw):
    return ramp(s) / wake_diameter(s, kw) ** 2


def _table(kw: float) -> np.ndarray:
    """(panels, _N + 1) power-series coefficients, in the local coordinate ``t`` in [-1, 1] of
    each near-field panel, of the cumulative integral ``I(x, kw)``."""
    hit = _CACHE.get(kw)
    if hit is not None:
        _CACHE.move_to_end(kw)
        return hit
    left = np.arange(_PANELS) * _WIDTH
    f = _integrand(left[:, None] + 0.5 * _WIDTH * (_NODES[None, :] + 1.0), kw)  # (panels, N)
    poly = f @ _MAP                                  # (panels, N + 1), zero at each left end
    poly[:, 0] += np.concatenate([[0.0], np.cumsum(poly.sum(axis=1))[:-1]])     # + I(left)
    _CACHE[kw] = poly
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return poly


def _near(poly: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The near-field integral at ``x`` (D, in [0, X_FAR]) from one ``k_w``'s table."""
    u = x * _PER_D
    k = np.minimum(u.astype(np.int16), _PANELS - 1)
    t = 2.0 * (u - k) - 1.0
    c = poly[k]                                      # (P, _N + 1): one table row per point
    out = c[:, -1].copy()
    for i in range(c.shape[1] - 2, -1, -1):
        out *= t
        out += c[:, i]
    return out


def integral_by_kw(x: np.ndarray, kw: np.ndarray) -> np.ndarray:
    """``I(x, k_w)`` for a 1-d ``x`` (D, > 0) and ``k_w >= 0`` of the same length or a scalar
    (see the module docstring)."""
    x = np.asarray(x, float)
    kw = np.asarray(kw, float)
    near_x = np.minimum(x, X_FAR)
    if kw.ndim == 0:          # one k_w for every point
        out = _near(_table(float(kw)), near_x)
        kw = np.broadcast_to(kw, x.shape)
    else:
        out = np.empty_like(x)
        uniq, inv = np.unique(kw, return_inverse=True)
        # points grouped by k_w: a stable radix-free sort of the inverse index
        order = np.argsort(inv, kind="stable")
        bounds = np.searchsorted(inv[order], np.arange(uniq.size + 1))
        for u, k in enumerate(uniq):
            sel = order[bounds[u]:bounds[u + 1]]
            out[sel] = _near(_table(float(k)), near_x[sel])
    far = x > X_FAR
    if far.any():
        k = kw[far]
        a = 1.0 + 2.0 * k * (X_FAR - 1.0)
        b = 1.0 + 2.0 * k * (x[far] - 1.0)
        out[far] += (x[far] - X_FAR) / (a * b)
    return out
