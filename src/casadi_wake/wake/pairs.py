"""Pruned pair structures: only the pairs whose wakes can reach each other (numpy only).

With the footprint rule a pair interacts only where the downstream rotor overlaps the
undeflected wake, ``|dy| <= (1 + d_w) / 2``, which does not depend on yaw. So for a set of
scenarios (directions, ``kw``) the pairs that can ever interact are known before the NLP is
built, and the graph needs only those: in a large farm a wake reaches a handful of turbines,
so the pair count grows with N, not N^2.

A ``PairStructure`` fixes one turbine order (upstream-first for every interacting pair of
every scenario it serves) and the interacting pairs ``(up_q, down_q)`` (positions in that
order, sorted by downstream then upstream position). ``sector_structure`` computes it for a
direction sector (sampled every 0.25 deg) at the largest ``kw``, so neighbouring bins share one
structure (and one built NLP); ``gather`` turns dense ``
PairTerms`` into the structure's arrays, zeroing pairs a scenario does not have.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .geometry import (PairTerms, pair_index, pair_values, upstream_values, wake_diameter,
                       wind_frame, mixed_diameter_pairs)

SECTOR_DEG = 15.0          # sector grid of the cached structures
SECTOR_MARGIN_DEG = 2.0    # directions this close to a sector edge take the next sector too
KW_GRID = 0.05             # kw of a structure, rounded up to this grid
SAMPLE_DEG = 0.25


@dataclass(frozen=True)
class PairStructure:
    """``order_n`` (N,) original turbine indices in the structure's order; ``up_q``,
    ``down_q`` (Q,) positions in that order of each interacting pair."""

    order_n: np.ndarray
    up_q: np.ndarray
    down_q: np.ndarray

    @property
    def n_pairs(self) -> int:
        return int(self.up_q.size)

    @cached_property
    def key(self) -> tuple:
        return (tuple(self.order_n.tolist()), tuple(self.up_q.tolist()),
                tuple(self.down_q.tolist()))

    @cached_property
    def pair_ids(self) -> frozenset:
        """``(up, down)`` original turbine indices of the structure's pairs."""
        return frozenset(zip(self.order_n[self.up_q].tolist(),
                             self.order_n[self.down_q].tolist()))


def dense_structure(n: int) -> PairStructure:
    """Every pair, identity order: the dense graph's packing."""
    i_p, j_p = pair_index(n)
    return PairStructure(np.arange(n), i_p.copy(), j_p.copy())


def active_pairs(terms: PairTerms) -> set:
    """``(up, down)`` original indices of every pair with a non-zero wake in some scenario."""
    n = terms.order_sn.shape[1]
    i_p, j_p = pair_index(n)
    s, p = np.nonzero(terms.amp_sp)
    return set(zip(terms.order_sn[s, i_p[p]].tolist(), terms.order_sn[s, j_p[p]].tolist()))


def _sector_pairs(x_m, y_m, diameter_m, lo_deg, hi_deg, kw) -> tuple[set, np.ndarray]:
    """Every pair ``(up, down)`` whose wake reaches the downstream rotor for some direction in
    ``[lo_deg, hi_deg]`` and some ``k_w <= kw``, and the turbines' mean downstream coordinate
    over the sector (the order's tie-break).

    Exact, not sampled: a pair at distance ``rho`` (D) whose separation makes the angle
    ``beta`` with the wind has ``dx = rho cos(beta)``, ``|dy| = rho |sin(beta)|``; the footprint
    test ``dx > 0``, ``|dy| <= (1 + d_w(dx)) / 2`` only gets easier as ``|beta|`` falls (``d_w``
    grows with ``dx`` and ``k_w``), so it holds somewhere in the sector iff it holds at the
    sector's direction of smallest ``|beta|``."""
    x = np.asarray(x_m, float) / diameter_m
    y = np.asarray(y_m, float) / diameter_m
    de = x[None, :] - x[:, None]                    # [up, down] separations, east and north
    dn = y[None, :] - y[:, None]
    rho = np.hypot(de, dn)
    # dx = -(de sin a + dn cos a) = rho cos(beta), beta = a - psi - pi, psi = atan2(de, dn)
    lo, width = np.radians(lo_deg), np.radians(hi_deg - lo_deg)
    beta_lo = np.angle(np.exp(1j * (lo - np.arctan2(de, dn) - np.pi)))     # in (-pi, pi]
    if width >= 2.0 * np.pi:
        beta = np.zeros_like(beta_lo)
    else:
        beta_hi = np.angle(np.exp(1j * (beta_lo + width)))
        contains = (beta_lo <= 0.0) & (beta_lo + width >= 0.0) | (beta_lo + width >= 2 * np.pi)
        beta = np.where(contains, 0.0, np.minimum(np.abs(beta_lo), np.abs(beta_hi)))
    dx = rho * np.cos(beta)
    inside = dx > 1e-9
    inside[inside] = rho[inside] * np.abs(np.sin(beta[inside])) <= 0.5 * (
        1.0 + wake_diameter(dx[inside], kw))
    np.fill_diagonal(inside, False)
    up, down = np.nonzero(inside)
    th = np.radians(np.arange(lo_deg, hi_deg + 1e-9, SAMPLE_DEG))
    xp, _ = wind_frame(x_m, y_m, th, diameter_m)
    return set(zip(up.tolist(), down.tolist())), xp.mean(axis=0)


def order_for(pairs: set, n: int, rank_n: np.ndarray) -> np.ndarray | None:
    """A turbine order with every ``up`` before its ``down`` (Kahn's algorithm, ties by
    ``rank_n``), or None if the pairs contain a cycle."""
    indeg = np.zeros(n, int)
    succ: dict[int, list[int]] = {}
    for u, d in pairs:
        indeg[d] += 1
        succ.setdefault(u, []).append(d)
    out = []
    heap = [(rank_n[i], i) for i in range(n) if indeg[i] == 0]
    heapq.heapify(heap)
    while heap:
        _, i = heapq.heappop(heap)
        out.append(i)
        for d in succ.get(i, ()):
            indeg[d] -= 1
            if indeg[d] == 0:
                heapq.heappush(heap, (rank_n[d], d))
    return np.array(out) if len(out) == n else None


def make_structure(pairs: set, n: int, rank_n: np.ndarray) -> PairStructure | None:
    order = order_for(pairs, n, rank_n)
    if order is None:
        return None
    pos = np.empty(n, int)
    pos[order] = np.arange(n)
    q = sorted((pos[d], pos[u]) for u, d in pairs)
    down = np.array([a for a, _ in q], int)
    up = np.array([b for _, b in q], int)
    return PairStructure(order, up, down)


def sector_key(directions_deg: np.ndarray, kw_max: float) -> tuple[float, float, float]:
    """``(lo, hi, kw)`` of the cached sector covering ``directions_deg`` (deg): the 15-deg grid
    cells they touch (with a 2-deg margin) and ``kw_max`` rounded up to 0.05."""
    d = np.asarray(directions_deg, float)
    # unwrap around the circular mean so a sector through north stays contiguous
    c = np.degrees(np.arctan2(np.sin(np.radians(d)).mean(), np.cos(np.radians(d)).mean()))
    rel = (d - c + 180.0) % 360.0 - 180.0 + c
    lo = np.floor((rel.min() - SECTOR_MARGIN_DEG) / SECTOR_DEG) * SECTOR_DEG
    hi = np.ceil((rel.max() + SECTOR_MARGIN_DEG) / SECTOR_DEG) * SECTOR_DEG
    kw = max(KW_GRID, np.ceil(max(kw_max, 0.0) / KW_GRID - 1e-9) * KW_GRID)
    width = hi - lo
    lo = lo % 360.0                       # one key per sector however the directions wrap
    return float(lo), float(lo + width), float(round(kw, 6))


def sector_structure(x_m, y_m, diameter_m, key: tuple, extra: set = frozenset()
                     ) -> PairStructure | None:
    """The structure of a sector ``key`` (see ``sector_key``) plus ``extra`` pairs."""
    lo, hi, kw = key
    pairs, mean_x = _sector_pairs(x_m, y_m, diameter_m, lo, hi, kw)
    return make_structure(pairs | set(extra), len(np.asarray(x_m)), mean_x)


@dataclass(frozen=True)
class StructuredTerms:
    """Pair inputs of S scenarios in a structure: ``yaw order`` is the structure's; pair arrays
    (S, Q)."""

    amp_sq: np.ndarray
    inv_width_sq: np.ndarray
    integral_sq: np.ndarray
    y_sq: np.ndarray


_STRUCTURES: dict = {}       # (layout, sector key) -> PairStructure or None
_STRUCTURE_CACHE = 64


def cached_sector_structure(x_m, y_m, diameter_m, key: tuple) -> PairStructure | None:
    """``sector_structure`` of a layout and sector ``key``, cached (bounded, oldest out)."""
    x = np.ascontiguousarray(x_m, float)
    y = np.ascontiguousarray(y_m, float)
    ck = (x.tobytes(), y.tobytes(), float(diameter_m), key)
    if ck not in _STRUCTURES:
        while len(_STRUCTURES) >= _STRUCTURE_CACHE:
            del _STRUCTURES[next(iter(_STRUCTURES))]
        _STRUCTURES[ck] = sector_structure(x, y, diameter_m, key)
    return _STRUCTURES[ck]


def structured_terms(x_m, y_m, diameter_m, wind_direction_rad_s, kw_sn, sigma0_sn,
                     st: PairStructure, *, quadrature="accurate", dw_floor=None,
                     diameter_n=None) -> StructuredTerms:
    """The structure's pair arrays (S, Q) computed directly, without the dense pairs: the
    numbers ``gather`` would give from ``pair_terms`` (with the
    footprint), at the cost of Q instead of N (N - 1) / 2 pairs per scenario. Every scenario
    must lie in the structure's sector with ``kw`` at most its ``kw`` (a pair the structure
    lacks carries no wake there). ``kw_sn``, ``sigma0_sn`` (S, N) in original order."""
    u = st.order_n[st.up_q]
    d = st.order_n[st.down_q]
    # the wind frame of each pair's separation (as geometry.wind_frame, per pair: (S, Q))
    e_q = (np.asarray(x_m, float)[d] - np.asarray(x_m, float)[u]) / diameter_m
    n_q = (np.asarray(y_m, float)[d] - np.asarray(y_m, float)[u]) / diameter_m
    sin_s = np.sin(wind_direction_rad_s)[:, None]
    cos_s = np.cos(wind_direction_rad_s)[:, None]
    dx = -(sin_s * e_q + cos_s * n_q)
    dy = cos_s * e_q - sin_s * n_q
    order_sn = np.broadcast_to(st.order_n, np.shape(kw_sn))
    kw_q, sig_q = (upstream_values(np.asarray(a, float), order_sn, st.up_q)
                   for a in (kw_sn, sigma0_sn))
    if diameter_n is not None:
        dn = np.asarray(diameter_n, float) / float(diameter_m)
        return StructuredTerms(*mixed_diameter_pairs(
            dx, dy, dn[u][None, :], dn[d][None, :], kw_q, sig_q, footprint=True,
            quadrature=quadrature, dw_floor=dw_floor))
    amp, inv_width, integral = pair_values(dx, dy, kw_q, sig_q, footprint=True,
                                           quadrature=quadrature, dw_floor=dw_floor)
    return StructuredTerms(amp, inv_width, integral, dy)


def gather(terms: PairTerms, st: PairStructure) -> StructuredTerms:
    """Dense per-scenario pair arrays -> the structure's pairs. A pair a scenario orders the
    other way (it cannot interact there) gets ``amp = 0``. Raises if a scenario has an active
    pair the structure lacks (the structure would be wrong)."""
    s, n = terms.order_sn.shape
    pos = np.empty((s, n), int)
    np.put_along_axis(pos, terms.order_sn, np.arange(n)[None, :].repeat(s, 0), 1)
    u = st.order_n[st.up_q]
    d = st.order_n[st.down_q]
    pu, pd = pos[:, u], pos[:, d]
    valid = pu < pd
    slot = np.where(valid, pd * (pd - 1) // 2 + pu, 0)
    rows = np.arange(s)[:, None]
    amp = np.where(valid, terms.amp_sp[rows, slot], 0.0)
    kept = np.count_nonzero(amp)
    if kept != np.count_nonzero(terms.amp_sp):
        raise ValueError(f"pair structure misses {np.count_nonzero(terms.amp_sp) - kept} "
                         f"interacting pair(s) of these scenarios")
    return StructuredTerms(amp, np.where(valid, terms.inv_width_sp[rows, slot], 1.0),
                           np.where(valid, terms.integral_sp[rows, slot], 0.0),
                           np.where(valid, terms.y_sp[rows, slot], 0.0))
