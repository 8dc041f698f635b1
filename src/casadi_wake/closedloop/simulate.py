"""The closed loop, read like its block diagram:

    inflow --> plant(nacelle) --> window statistics --> controller --> nacelle targets
                 ^                                                        |
                 +------------- yaw drive (rate-limited tracking) <-------+

At each update (every ``T``) the controller turns the last window's statistics into nacelle
targets; during the next window each yaw drive moves towards its target at no more than
``rate_deg_s`` and then **holds the nacelle** until the next update (so the realised
misalignment follows the wind: ``gamma_i(t) = alpha_i(t) - phi_i``); the plant is evaluated for
the whole window at once with those actual misalignments. With ``advection_delay`` a
downstream turbine sees its upstream turbines' misalignments from ``x'_ij D / U`` seconds
earlier (wake transport at the window-mean speed), one plant evaluation per group of turbines
with the same delays.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .._util.angles import wrap180
from .._util.angles import circular_mean_deg
from .inflow import Inflow
from .plant import advection_views
from .protocols import LoopController, Plant
from .window import window_stats


def yaw_drive(phi0_n: np.ndarray, target_n: np.ndarray, n_steps: int, rate_deg_s: float,
              dt_s: float = 1.0) -> np.ndarray:
    """Nacelle positions tracking fixed targets at a limited rate (the shortest way round).

    Parameters
    ----------
    phi0_n : array (N,)
        Nacelle positions at the start (compass deg).
    target_n : array (N,)
        Target nacelle positions (compass deg).
    n_steps : int
        Time steps to return.
    rate_deg_s : float
        Yaw rate (deg/s).
    dt_s : float
        Step length (s).

    Returns
    -------
    array (n_steps, N)
        Nacelle positions (deg, 0-360); the first row is ``phi0_n``.
    """
    delta = wrap180(target_n - phi0_n)
    t = np.arange(n_steps)[:, None] * dt_s
    move = np.sign(delta) * np.minimum(rate_deg_s * t, np.abs(delta))
    return (phi0_n[None, :] + move) % 360.0


@dataclass
class LoopResult:
    controller: str
    period_min: float
    power_tn: np.ndarray
    nacelle_deg_tn: np.ndarray
    gamma_deg_tn: np.ndarray
    setpoints_kn: np.ndarray          # (updates, N) steering set-points
    update_time_s: np.ndarray         # (updates,)
    reference: int
    wall_time_s: float
    history: list = field(default_factory=list)
    from_cache: bool = False          # read from a peer cache (wall_time_s: the stored run's)

    def energy(self, start_s: int = 0, stop_s: int | None = None) -> float:
        """The headline metric: energy of the turbines other than the reference (power x s,
        in the plant's power unit) over ``[start_s, stop_s)``; R is aligned under every
        controller, so its own power never enters."""
        p = self.power_tn[start_s:stop_s]
        others = [i for i in range(p.shape[1]) if i != self.reference]
        return float(p[:, others].sum())

    def energy_ratio(self, start_s: int = 0) -> float:
        """``E_r = sum_i int P_i dt / (N int P_ref dt)`` over the turbines other than the
        reference (from ``start_s`` on)."""
        p = self.power_tn[start_s:]
        others = [i for i in range(p.shape[1]) if i != self.reference]
        return float(p[:, others].sum() / (len(others) * p[:, self.reference].sum()))

    def yaw_travel_deg(self) -> float:
        """Mean total nacelle travel per turbine (deg)."""
        return float(np.abs(wrap180(np.diff(self.nacelle_deg_tn, axis=0))).sum(0).mean())

    def saturation_fraction(self, rate_deg_s: float, tol: float = 1e-6) -> float:
        """Fraction of the time a yaw drive moves at its rate limit (mean over turbines)."""
        step = np.abs(wrap180(np.diff(self.nacelle_deg_tn, axis=0)))
        return float((step >= rate_deg_s - tol).mean())


def delayed_powers(plant, inflow: Inflow, gamma_tn: np.ndarray, start: int, stop: int):
    """Plant powers over ``[start, stop)`` where each turbine sees its upstream turbines'
    misalignments ``gamma_tn`` (filled up to ``stop``) advected from upstream."""
    sl = slice(start, stop)
    wd = float(circular_mean_deg(inflow.direction_deg_tn[sl].ravel()))
    u = float(inflow.speed_ms_tn[sl].mean())
    t = np.arange(start, stop)
    out = np.empty((stop - start, gamma_tn.shape[1]))
    for turbines, delay_n in advection_views(plant.farm, wd, u):
        idx = np.maximum(t[:, None] - delay_n[None, :], 0)
        seen = np.take_along_axis(gamma_tn, idx, 0)
        p = plant.powers(inflow.time_s[sl], inflow.direction_deg_tn[sl], inflow.speed_ms_tn[sl],
                         seen)
        out[:, turbines] = p[:, turbines]
    return out


def simulate(inflow: Inflow, plant: Plant, controller: LoopController, period_min: float,
             progress=None, advection_delay: bool = False) -> LoopResult:
    """Run one controller with one update period over the whole inflow: every period the
    controller sees the last window's statistics and sets new targets, which the yaw drive
    follows at its rate limit; the plant is evaluated every second.

    Parameters
    ----------
    inflow : Inflow
        The 1-s inflow (``direction_deg_tn``, ``speed_ms_tn`` of shape (T, N)).
    plant : Plant
        Any object with ``farm`` and ``powers`` (``
        Plant``): ``FlorisPlant``, ``ModelPlant`` or a user's own.
    controller : LoopController
        Any object with ``update`` and ``setpoints`` (``LoopController``), e.g. one of ``
        REGISTRY``.
    period_min : float
        Update period T (min).
    progress : callable, optional
        ``progress(k, n)`` after each window (seconds done, total).
    advection_delay : bool
        The plant's wakes carry upstream yaw changes at the mean speed.

    Returns
    -------
    LoopResult
        Per-second powers, nacelle positions and misalignments (T, N), the set-points per
        update (K, N) and the controller's history.
    """
    t0 = time.perf_counter()
    period = int(round(period_min * 60))
    if period < 2:
        raise ValueError(f"period_min must give at least 2 s, got {period_min!r}")
    n_t, n = inflow.direction_deg_tn.shape
    power = np.zeros((n_t, n))
    nac = np.zeros((n_t, n))
    gam = np.zeros((n_t, n))
    phi = inflow.direction_deg_tn[0].copy()           # start aligned
    target = phi.copy()
    setpoints, times = [], []
    k = 0
    for start in range(0, n_t, period):
        stop = min(start + period, n_t)
        if start > 0:
            prev = slice(max(start - period, 0), start)
            st = window_stats(inflow.direction_deg_tn[prev], inflow.speed_ms_tn[prev],
                              gam[prev], power[prev], controller.reference,
                              controller.power_exponent)
            future = None
            if controller.needs_future:          # a clairvoyant bound sees what comes
                nxt = slice(start, stop)
                future = dict(time_s=inflow.time_s[nxt],
                              direction_deg_tn=inflow.direction_deg_tn[nxt],
                              speed_ms_tn=inflow.speed_ms_tn[nxt])
            target = controller.update(st, phi, period, k, future)
            setpoints.append(controller.setpoints())
            times.append(float(start))
            k += 1
            if progress:
                progress(start, n_t)
        traj = yaw_drive(phi, target, stop - start + 1, controller.rate_deg_s)
        nac[start:stop] = traj[:-1]
        phi = traj[-1]
        gam[start:stop] = wrap180(inflow.direction_deg_tn[start:stop] - nac[start:stop])
        if advection_delay:
            power[start:stop] = delayed_powers(plant, inflow, gam, start, stop)
        else:
            power[start:stop] = plant.powers(inflow.time_s[start:stop],
                                             inflow.direction_deg_tn[start:stop],
                                             inflow.speed_ms_tn[start:stop], gam[start:stop])
    return LoopResult(controller.name, period_min, power, nac, gam,
                      np.array(setpoints).reshape(-1, n), np.array(times),
                      controller.reference, time.perf_counter() - t0, controller.history)


def setpoint_robustness(a: LoopResult, b: LoopResult) -> float:
    """``dgamma_s = (1/N) sum_i <(gamma_a - interp(gamma_b))^2>`` (deg^2): the slower series
    linearly interpolated onto the faster one's update times (reference turbine excluded);
    the paper's Table 2 metric.

    Parameters
    ----------
    a, b : LoopResult
        Two runs of the same inflow with different update periods.
    """
    fast, slow = (a, b) if a.period_min <= b.period_min else (b, a)
    others = [i for i in range(fast.setpoints_kn.shape[1]) if i != fast.reference]
    if len(slow.update_time_s) < 2 or len(fast.update_time_s) < 1:
        return float("nan")
    tt = fast.update_time_s
    inside = (tt >= slow.update_time_s[0]) & (tt <= slow.update_time_s[-1])
    diffs = []
    for i in others:
        g = np.interp(tt[inside], slow.update_time_s, slow.setpoints_kn[:, i])
        diffs.append(np.mean((fast.setpoints_kn[inside, i] - g) ** 2))
    return float(np.mean(diffs))
