"""The closed loop's peers: what a FLORIS user deploys today, and the clairvoyant bound.

``floris_table``
    A yaw-offset lookup table from FLORIS's ``UncertainFlorisModel`` (its ``wd_std`` from the
    inflow) and ``YawOptimizationSR`` on FLORIS's GCH defaults at the plant's turbulence
    intensity, the reference turbine held aligned, read at the last window's mean direction and
    speed (linear in both) with **hysteresis zones** in wind direction. The zones follow the
    method of hycon 0.8 (``whoc.design_tools.wake_steering_design.compute_hysteresis_zones``,
    re-implemented here: hycon pins pandas ~2.0): wherever a turbine's offset jumps by at
    least ``yaw_rate_threshold`` degrees per degree of direction between two table directions,
    a zone of ``min_zone_width`` degrees is centred on the jump (overlapping zones merged);
    inside a zone the turbine keeps the side of the jump it came from (the table's value at
    that edge of the zone).
``oracle``
    Set-points optimised in the plant itself over the *next* window's actual inflow (every
    ``stride_s``-th second of it, nacelle held, so the misalignment follows the wind as in the
    simulation), a serial-refine search over each upstream turbine in turn; the reference
    turbine stays aligned. It is an upper bound no real controller can reach (it knows the
    future and the plant); the yaw drive's rate limit is applied by the simulation as for
    every controller.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from .._util.angles import circular_mean_deg, wrap180
from ..wake.farm import WindFarm
from .base import BaseController

_TABLES: dict = {}


def hysteresis_zones(directions_deg, offsets_dn, min_zone_width: float = 8.0,
                     yaw_rate_threshold: float = 10.0) -> list[list[tuple[float, float]]]:
    """Hysteresis zones per turbine: ``[[(lower_deg, upper_deg), ...] per turbine]``.

    Parameters
    ----------
    directions_deg : array (D,)
        Increasing table directions (deg).
    offsets_dn : array (D, N)
        The offsets (deg) at one speed (``FlorisTable`` merges the zones of every
        speed).
    min_zone_width : float
        Width of a zone centred on a jump (deg of direction).
    yaw_rate_threshold : float
        A jump of at least this many degrees of offset per degree of direction between two
        table directions opens a zone.
    """
    wd = np.asarray(directions_deg, float)
    off = np.asarray(offsets_dn, float)
    if wd.ndim != 1 or wd.size < 2 or off.shape[0] != wd.size:
        raise ValueError("hysteresis zones need at least two table directions and one offset "
                         "row per direction")
    step = np.diff(wd)
    centres = wd[:-1] + 0.5 * step
    jump = np.abs(np.diff(off, axis=0)) >= yaw_rate_threshold * step[:, None]
    zones = []
    for i in range(off.shape[1]):
        raw = sorted((c - 0.5 * min_zone_width, c + 0.5 * min_zone_width)
                     for c in centres[jump[:, i]])
        zones.append(_merge(raw))
    return zones


def _merge(sorted_zones) -> list[tuple[float, float]]:
    """Overlapping ``(lower, upper)`` zones (sorted by lower bound) merged into one."""
    merged: list[tuple[float, float]] = []
    for lo, hi in sorted_zones:
        if merged and lo <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(hi, merged[-1][1]))
        else:
            merged.append((float(lo), float(hi)))
    return merged


@dataclass
class FlorisTable:
    """A FLORIS yaw-offset table with hysteresis zones, read by ``lookup``.

    Parameters
    ----------
    directions_deg : array (D,)
        Table directions (deg), increasing.
    speeds_ms : array (S,)
        Table speeds (m/s), increasing.
    offsets_dsn : array (D, S, N)
        Yaw offsets (deg) per direction, speed and turbine.
    min_zone_width : float
        Width of a hysteresis zone (deg of direction).
    yaw_rate_threshold : float
        A jump of at least this many degrees of offset per degree of direction opens a zone.
    zones : list, optional
        Per turbine, the ``(lo, hi)`` direction zones (default: from the table).
    """

    directions_deg: np.ndarray
    speeds_ms: np.ndarray
    offsets_dsn: np.ndarray
    min_zone_width: float = 8.0
    yaw_rate_threshold: float = 10.0
    zones: list = field(default_factory=list)

    def __post_init__(self):
        if not self.zones:
            # a jump at any speed opens a zone (hycon drops the speed axis the same way)
            per_speed = [hysteresis_zones(self.directions_deg, self.offsets_dsn[:, k, :],
                                          self.min_zone_width, self.yaw_rate_threshold)
                         for k in range(self.offsets_dsn.shape[1])]
            self.zones = [_merge(sorted(set().union(*(set(z[i]) for z in per_speed))))
                          for i in range(self.offsets_dsn.shape[2])]

    def value(self, direction_deg: float, speed_ms: float) -> np.ndarray:
        """(N,) offsets (deg) linearly interpolated in direction and speed (held at the
        table's edges)."""
        wd = float(np.clip(direction_deg, self.directions_deg[0], self.directions_deg[-1]))
        ws = float(np.clip(speed_ms, self.speeds_ms[0], self.speeds_ms[-1]))
        per_speed = np.array([[np.interp(wd, self.directions_deg, self.offsets_dsn[:, k, i])
                               for i in range(self.offsets_dsn.shape[2])]
                              for k in range(self.speeds_ms.size)])
        if self.speeds_ms.size == 1:
            return per_speed[0]
        return np.array([np.interp(ws, self.speeds_ms, per_speed[:, i])
                         for i in range(per_speed.shape[1])])

    def lookup(self, direction_deg: float, speed_ms: float, previous_deg=None) -> np.ndarray:
        """(N,) offsets at the window's mean direction and speed; inside a turbine's
        hysteresis zone the edge whose offset is nearer the ``previous_deg`` offset (N,) is
        kept (no previous: the plain table value)."""
        out = self.value(direction_deg, speed_ms)
        if previous_deg is None:
            return out
        for i, zones in enumerate(self.zones):
            for lo, hi in zones:
                if lo <= direction_deg <= hi:
                    a = self.value(lo, speed_ms)[i]
                    b = self.value(hi, speed_ms)[i]
                    out[i] = a if abs(a - previous_deg[i]) <= abs(b - previous_deg[i]) else b
        return out


def floris_table(farm: WindFarm, turbulence_intensity: float, wd_std_deg: float,
                 reference: int, bounds_deg=(-30.0, 30.0), directions_deg=None,
                 speeds_ms=(7.0, 8.0, 9.0), config="defaults") -> FlorisTable:
    """The FLORIS user's table for ``farm`` (cached per argument set in this process):
    ``UncertainFlorisModel(wd_std=wd_std_deg)`` on FLORIS's ``config`` (GCH defaults),
    ``YawOptimizationSR`` over the directions and speeds, the reference turbine held at 0.

    Parameters
    ----------
    farm : WindFarm
    turbulence_intensity : float
        FLORIS's turbulence intensity (fraction).
    wd_std_deg : float
        Direction spread of ``UncertainFlorisModel`` (deg).
    reference : int
        Index of the turbine held at zero offset.
    bounds_deg : (min, max)
        Yaw-offset bounds (deg).
    directions_deg : array (D,), optional
        Table directions (deg; default 220-320 every 2 deg).
    speeds_ms : sequence of float
        Table speeds (m/s).
    config : str or FlorisModel
        FLORIS's input: ``"defaults"`` (GCH) or a FLORIS YAML.

    Returns
    -------
    FlorisTable
    """
    directions = (np.arange(220.0, 320.0 + 1e-9, 2.0) if directions_deg is None
                  else np.asarray(directions_deg, float))
    speeds = np.asarray(speeds_ms, float)
    key = (farm.x_m.tobytes(), farm.y_m.tobytes(), farm.diameter_m, float(turbulence_intensity),
           float(wd_std_deg), int(reference), tuple(bounds_deg), directions.tobytes(),
           speeds.tobytes(), str(config))
    if key in _TABLES:
        return _TABLES[key]
    from floris import UncertainFlorisModel
    from floris.optimization.yaw_optimization.yaw_optimizer_sr import YawOptimizationSR

    from ..bridges.floris import floris_model_for, quiet

    fm = floris_model_for(farm, config, turbulence_intensity) if farm.has_turbines else None
    if fm is None:
        from ..bridges.floris import floris_model

        fm = floris_model(config)
        fm.set(layout_x=farm.x_m, layout_y=farm.y_m)
    wd_g, ws_g = np.meshgrid(directions, speeds, indexing="ij")
    lo = np.full(farm.n_turbines, float(bounds_deg[0]))
    hi = np.full(farm.n_turbines, float(bounds_deg[1]))
    lo[reference] = hi[reference] = 0.0
    with quiet(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ufm = UncertainFlorisModel(fm.core.as_dict(), wd_std=float(wd_std_deg))
        ufm.set(wind_directions=wd_g.ravel(), wind_speeds=ws_g.ravel(),
                turbulence_intensities=np.full(wd_g.size, float(turbulence_intensity)))
        opt = YawOptimizationSR(ufm, minimum_yaw_angle=lo, maximum_yaw_angle=hi)
        df = opt.optimize(print_progress=False)
    yaw = np.vstack(df["yaw_angles_opt"].to_numpy()).reshape(directions.size, speeds.size,
                                                               farm.n_turbines)
    table = FlorisTable(directions, speeds, yaw)
    _TABLES[key] = table
    return table


def _downstream_most(farm: WindFarm, direction_deg: float) -> np.ndarray:
    """(N,) True for turbines whose wake reaches no other turbine (nothing within 4 D
    cross-stream and more than 1 D downstream): their best offset is 0."""
    from ..wake.geometry import wind_frame

    xp, yp = wind_frame(farm.x_m, farm.y_m, np.radians([direction_deg]), farm.diameter_m)
    xp, yp = xp[0], yp[0]
    dx = xp[None, :] - xp[:, None]
    dy = np.abs(yp[None, :] - yp[:, None])
    return ~np.any((dx > 1.0) & (dy < 4.0), axis=1)


def oracle_offsets(plant, farm: WindFarm, reference: int, time_s, direction_deg_tn,
                   speed_ms_tn, bounds_deg=(-30.0, 30.0), stride_s: int = 30,
                   passes=(11, 4)) -> np.ndarray:
    """Offsets maximising the plant's non-reference energy over the coming window's inflow
    with the nacelle held at ``window mean - offset``: a serial refine, upstream turbines
    first, ``passes[0]`` values over the bounds, then ``passes[1]`` around the best at half
    the spacing.

    Parameters
    ----------
    plant : FlorisPlant or ModelPlant
    farm : WindFarm
    reference : int
        Index of the reference turbine (held aligned).
    time_s : array (T,)
        Times of the window (s).
    direction_deg_tn, speed_ms_tn : array (T, N)
        The window's 1-s directions (deg) and speeds (m/s) per turbine.
    bounds_deg : (min, max)
        Offset bounds (deg).
    stride_s : int
        Every ``stride_s``-th second of the window is evaluated.
    passes : (int, int)
        Candidates of the coarse and of the fine pass.

    Returns
    -------
    array (N,)
        Offsets (deg).
    """
    sl = slice(0, None, max(int(stride_s), 1))
    wd, ws, t = direction_deg_tn[sl], speed_ms_tn[sl], np.asarray(time_s)[sl]
    dev = wrap180(wd - circular_mean_deg(wd, 0)[None, :])
    mean_dir = float(circular_mean_deg(wd.ravel()))
    from ..wake.geometry import wind_frame

    xp, _ = wind_frame(farm.x_m, farm.y_m, np.radians([mean_dir]), farm.diameter_m)
    order = np.argsort(xp[0], kind="stable")
    skip = _downstream_most(farm, mean_dir)
    others = np.array([i for i in range(farm.n_turbines) if i != reference])
    g = np.zeros(farm.n_turbines)
    lo, hi = float(bounds_deg[0]), float(bounds_deg[1])

    def energy(cands_cn):
        c = cands_cn.shape[0]
        gam = (cands_cn[:, None, :] + dev[None, :, :]).reshape(-1, farm.n_turbines)
        p = plant.powers(np.tile(t, c), np.tile(wd, (c, 1)), np.tile(ws, (c, 1)), gam)
        return p.reshape(c, t.size, -1)[:, :, others].sum((1, 2))

    spacing = (hi - lo) / (passes[0] - 1)
    for n_pass, n_vals in enumerate(passes):
        for i in order:
            if i == reference or skip[i]:
                continue
            if n_pass == 0:
                vals = np.linspace(lo, hi, n_vals)
            else:
                half = spacing / 2.0 ** n_pass          # steps of half the last spacing
                k = np.arange(1, n_vals // 2 + 1) / (n_vals // 2)
                vals = np.concatenate([[g[i]], np.clip(g[i] + np.concatenate([-k, k]) * half,
                                                       lo, hi)])
            cands = np.repeat(g[None, :], vals.size, 0)
            cands[:, i] = vals
            g[i] = vals[int(np.argmax(energy(cands)))]
    g[reference] = 0.0
    return g


# ------------------------------------------------------------------ the peers as controllers
@dataclass
class Aligned(BaseController):
    """``gamma = 0``: each nacelle to its turbine's window-mean direction."""

    name: ClassVar[str] = "aligned"

    def plan(self, st, nacelle_deg, period_s, step, future):
        return np.zeros(self.farm.n_turbines), st.direction_deg, dict(status="aligned",
                                                                       kw=np.nan)


@dataclass
class FlorisTableController(BaseController):
    """A FLORIS user's table (``FlorisTable``) read at the last window's mean direction
    and speed, with its hysteresis.

    Parameters
    ----------
    table : FlorisTable
        The table it reads (see ``floris_table``).
    """

    name: ClassVar[str] = "floris_table"
    table: object = None

    def __post_init__(self):
        super().__post_init__()
        if self.table is None:
            raise ValueError("the floris_table controller needs its table (table=)")

    def plan(self, st, nacelle_deg, period_s, step, future):
        gamma = self.table.lookup(st.mean_direction_deg, st.speed_ms, self._last_gamma)
        gamma = np.clip(gamma, *self.bounds_deg)
        gamma[self.reference] = 0.0
        return gamma, st.direction_deg, dict(status="table", kw=np.nan)


@dataclass
class Oracle(BaseController):
    """The clairvoyant bound: set-points optimised in the plant itself over the coming
    window's actual inflow (``oracle_offsets``), nacelles at its mean direction.

    Parameters
    ----------
    plant : Plant
        The plant it optimises in.
    oracle_stride_s : int
        Every this many seconds of the coming window are evaluated.
    """

    name: ClassVar[str] = "oracle"
    needs_future: ClassVar[bool] = True
    plant: object = None
    oracle_stride_s: int = 30

    def __post_init__(self):
        super().__post_init__()
        if self.plant is None:
            raise ValueError("the oracle controller needs the plant it optimises in (plant=)")

    def plan(self, st, nacelle_deg, period_s, step, future):
        if future is None:
            raise ValueError("the oracle needs the coming window (future=)")
        gamma = oracle_offsets(self.plant, self.farm, self.reference, future["time_s"],
                               future["direction_deg_tn"], future["speed_ms_tn"],
                               self.bounds_deg, self.oracle_stride_s)
        heading = circular_mean_deg(future["direction_deg_tn"], 0)
        return gamma, heading, dict(status="oracle", kw=np.nan)
