"""The deflection integral ``I(x, k_w) = int_0^x r(s) / d_w(s)^2 ds`` at O(1) cost per pair
(numpy only).

``I`` depends on the distance and ``k_w`` alone, and a set of conditions holds few distinct
``k_w`` (one per turbine and parameter scenario) but many pairs. So, per distinct ``k_w >= 0``:

- **near field** ``x <= X_FAR`` (12 D): the integrand on unit panels ``[m, m + 1]`` is sampled
  at Chebyshev points and integrated spectrally; the cumulative panel integrals and the panels'
  Chebyshev series of the indefinite integral are cached, so a pair costs one short series
  evaluation;
- **far field** ``x > X_FAR``: the ramp is 1 and ``softplus(2(s - 1)) = 2(s - 1)`` to within
  ``exp(-22)``, so ``int_{X_FAR}^x ds / (1 + 2 k_w (s - 1))^2`` has the closed form
  ``(x - X_FAR) / ((1 + 2 k_w (X_FAR - 1)) (1 + 2 k_w (x - 1)))``.

Agreement with the composite Gauss-Legendre rule of :mod:`casadi_wake.geometry` is below
1e-12 relative (tested on random ``x`` in (0, 200] D, ``k_w`` in [0, 0.4]). Negative ``k_w``
(a contracting wake with a floored diameter, not smooth) stays with the per-pair rule.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
from numpy.polynomial import chebyshev as C

X_FAR = 12.0
_N = 24                                 # Chebyshev points per unit panel
_NODES = np.cos(np.pi * (np.arange(_N) + 0.5) / _N)     # first-kind points on [-1, 1]
_PANELS = int(X_FAR)
_CACHE: "OrderedDict[float, tuple]" = OrderedDict()
_CACHE_SIZE = 4096


def _integrand(s, kw):
    from .geometry import ramp, wake_diameter

    return ramp(s) / wake_diameter(s, kw) ** 2


def _table(kw: float):
    """Per unit panel: Chebyshev coefficients of the indefinite integral from the panel's left
    end, and the cumulative integral at each panel's left end."""
    hit = _CACHE.get(kw)
    if hit is not None:
        _CACHE.move_to_end(kw)
        return hit
    left = np.arange(_PANELS, dtype=float)
    s = left[:, None] + 0.5 * (_NODES[None, :] + 1.0)             # (panels, N)
    f = _integrand(s, kw)
    coef = np.stack([C.chebfit(_NODES, row, _N - 1) for row in f])  # in t on [-1, 1]
    # indefinite integral in s = integral in t times ds/dt = 1/2, zero at t = -1
    integ = np.stack([C.chebint(c, lbnd=-1.0, scl=0.5) for c in coef])
    panel_total = C.chebval(1.0, integ.T)                          # (panels,)
    start = np.concatenate([[0.0], np.cumsum(panel_total)])
    # per panel, the series without its negligible tail (beyond the ramp the integrand is
    # smooth and a dozen terms reach machine precision)
    trimmed = []
    for c in integ:
        big = np.flatnonzero(np.abs(c) > 1e-17 * max(np.abs(c).max(), 1e-300))
        trimmed.append(c[:big[-1] + 1] if big.size else c[:1])
    out = (integ, start, trimmed)
    _CACHE[kw] = out
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return out


def _clenshaw(coef_pn: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Chebyshev series with per-point coefficients (P, n) at points t (P,)."""
    b1 = np.zeros_like(t)
    b2 = np.zeros_like(t)
    for k in range(coef_pn.shape[1] - 1, 0, -1):
        b1, b2 = 2.0 * t * b1 - b2 + coef_pn[:, k], b1
    return t * b1 - b2 + coef_pn[:, 0]


def integral_by_kw(x: np.ndarray, kw: np.ndarray) -> np.ndarray:
    """``I(x, k_w)`` for a 1-d ``x`` and ``k_w >= 0`` of the same length or a scalar (see the
    module docstring)."""
    x = np.asarray(x, float)
    kw = np.asarray(kw, float)
    out = np.empty_like(x)
    if kw.ndim == 0:          # one k_w for every point
        uniq, inv = kw.reshape(1), np.zeros(x.size, int)
        kw = np.broadcast_to(kw, x.shape)
    else:
        uniq, inv = np.unique(kw, return_inverse=True)
    near_x = np.minimum(x, X_FAR)
    panel = np.minimum(np.floor(near_x).astype(int), _PANELS - 1)
    t = 2.0 * (near_x - panel) - 1.0
    for u, k in enumerate(uniq):
        sel = np.flatnonzero(inv == u) if uniq.size > 1 else np.arange(x.size)
        integ, start, trimmed = _table(float(k))
        p = panel[sel]
        if sel.size > 8 * _PANELS:      # many pairs: one short series per panel
            order = np.argsort(p, kind="stable")
            bounds = np.searchsorted(p[order], np.arange(_PANELS + 1))
            for m in range(_PANELS):
                idx = sel[order[bounds[m]:bounds[m + 1]]]
                if idx.size:
                    out[idx] = start[m] + C.chebval(t[idx], trimmed[m])
        else:
            out[sel] = start[p] + _clenshaw(integ[p], t[sel])
    far = x > X_FAR
    if far.any():
        k = kw[far]
        a = 1.0 + 2.0 * k * (X_FAR - 1.0)
        b = 1.0 + 2.0 * k * (x[far] - 1.0)
        out[far] += (x[far] - X_FAR) / (a * b)
    return out
