"""Set-points for the blocks of a steering campaign (``casadi_wake.estimation.steering``):
what a controller built on a fitted model would run in each block."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..estimation.steering import N_NODES, OFFSETS_DEG, replay_blocks, steering_gains
from ..wake.scenarios import ScenarioSet
from .setpoints import solve_setpoints


CAMPAIGN_BOUND_DEG = max(OFFSETS_DEG)   # the campaign's range: a fit has seen no larger yaw


def block_setpoints(model, farm, blocks: pd.DataFrame, reference, kw: float, sigma0: float,
                    bound_deg: float = CAMPAIGN_BOUND_DEG) -> np.ndarray:
    """The set-points an IPOPT solve of ``model`` picks for each campaign block.

    The objective is the expected farm power over the block's direction nodes, nacelle held
    (each node ``d`` shifts the direction and adds ``d`` to every misalignment, as the block's
    SCADA means see it); the reference turbine stays aligned, the others within
    ``+-bound_deg``.

    Parameters
    ----------
    model : LiftingLineModel
        With the steering response to plan with (``model.deflection_gain``).
    farm : WindFarm
    blocks : pandas.DataFrame
        Campaign blocks (``steering_campaign`` rows):
        ``direction_deg`` (deg), ``speed_ms`` (m/s) and ``node_k`` (deg).
    reference : int or None
        Index of the reference turbine kept aligned (None: every turbine may yaw).
    kw, sigma0 : float
        Wake growth rate and initial width (rotor diameters) of the fit.
    bound_deg : float
        Yaw bound (deg) of the non-reference turbines (default: the campaign's largest offset,
        the largest yaw a fit has seen).

    Returns
    -------
    numpy.ndarray
        (B, N) set-points (deg, relative to each block's mean direction); a block whose solve
        fails stays aligned (zeros).
    """
    b = float(bound_deg)
    if not np.isfinite(b) or b <= 0:
        raise ValueError(f"bound_deg must be a positive number of degrees, got {bound_deg}")
    bounds = np.tile([-b, b], (farm.n_turbines, 1))
    if reference is not None:
        bounds[reference] = 0.0
    out = []
    for blk in blocks.itertuples():
        nodes = np.array([getattr(blk, f"node_{k}") for k in range(N_NODES)])
        res = solve_setpoints(model, farm, blk.direction_deg, blk.speed_ms, kw=kw,
                              sigma0=sigma0, scenarios=ScenarioSet.held_nacelle(nodes),
                              yaw_bounds_deg=bounds)
        out.append(np.clip(res.yaw_deg, bounds[:, 0], bounds[:, 1]) if res.success
                   else np.zeros(farm.n_turbines))
    return np.array(out).reshape(len(blocks), farm.n_turbines)


def own_setpoint_gains(model, farm, runs, reference, fit, bound_deg: float = CAMPAIGN_BOUND_DEG
                       ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Score a steering fit at the set-points its own model picks: each run's held-out steered
    blocks are replayed in their plant at ``block_setpoints`` of ``model`` with the fit's
    ``kw``, ``sigma0`` and response, and the model-predicted gain is set against the realised
    one (``steering_gains``).

    Parameters
    ----------
    model : LiftingLineModel
        The fit's model (its own ``deflection_gain`` is replaced by the fit's).
    farm : WindFarm
    runs : sequence of (plant, inflow, blocks)
        Each campaign's plant, 1-s inflow and the steered blocks to replay.
    reference : int or None
        Index of the reference turbine kept aligned.
    fit : SteeringFit
    bound_deg : float
        Yaw bound of the non-reference turbines (deg).

    Returns
    -------
    (pandas.DataFrame, pandas.DataFrame)
        The gains (``steering_gains`` columns) and the replayed blocks, in the runs' order.
    """
    planner = model.with_options(deflection_gain=fit.deflection_gain)
    gains, replays = [], []
    for plant, inflow, blocks in runs:
        sp = block_setpoints(planner, farm, blocks, reference, fit.kw, fit.sigma0, bound_deg)
        replay = replay_blocks(plant, farm, inflow, blocks, sp)
        replays.append(replay)
        gains.append(steering_gains(model, farm, replay, reference, fit))
    return pd.concat(gains, ignore_index=True), pd.concat(replays)
