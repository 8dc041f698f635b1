"""Calibrating the steering response from yawed data (issue 21), numpy + scipy.

There is no open yawed SCADA, so the data are generated as a field campaign runs them: the
closed loop's turbulent 1-s inflow through an independent plant (FLORIS), cut into
``block_min``-minute blocks, each block **toggled** between steering off (aligned) and one of
the campaign's offset sets (the upstream turbines at ``+-offset`` deg, the sign following the
side the wind comes from, nacelle held over the block so the misalignment follows the wind),
the reference turbine aligned. Each block keeps the 10-min statistics a SCADA system logs: mean
direction and speed, the direction deviations' quantile nodes, each turbine's mean
misalignment and mean power. The plant is also run aligned on the same inflow, so every steered
block has its counterfactual: the **realised steering gain** of the block is the non-reference
energy with steering over that without, on the same seconds.

``fit_steering`` fits ``kw`` and the model's ``deflection_gain`` by least squares to the
training blocks' power ratios (each waked turbine over the mean aligned-equivalent power of the
turbines the model sees unwaked, the filter's observation of ``casadi_wake.estimation.
tracking``), at each block's direction nodes. ``steering_skill`` scores a fit on blocks it
did not see: the model-predicted gain of every steered block against the realised one, pooled
and per direction bin, with a predictive interval from the fit's parameter uncertainty and a
discrepancy fitted on the training blocks' gain residuals. ``replay_blocks`` runs held-out
blocks again on their own seconds at other set-points (those a fitted model's optimiser picks,
``casadi_wake.control.campaign.block_setpoints``), so the gain a controller built on the fit
promises can be scored against the gain the plant gives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from .._util.angles import circular_mean_deg, wrap180

N_NODES = 9
OFFSETS_DEG = (10.0, 20.0, 25.0)   # a campaign's steering offsets (deg)


def _nodes(dev):
    return np.quantile(dev, (np.arange(N_NODES) + 0.5) / N_NODES)


def steering_campaign(plant, farm, inflow, reference: int, offsets_deg=OFFSETS_DEG,
                      block_min: float = 10.0, seed: int = 0) -> pd.DataFrame:
    """A toggled steering campaign in a plant: blocks of ``inflow`` alternately aligned and
    steered (see the module docstring).

    Parameters
    ----------
    plant : FlorisPlant or ModelPlant
        The plant the campaign runs in.
    farm : WindFarm
    inflow : Inflow
        The 1-s inflow, ``direction_deg_tn`` and ``speed_ms_tn`` of shape (T, N).
    reference : int
        Index of the reference turbine (never steered).
    offsets_deg : sequence of float
        Steering offsets a steered block draws from (deg).
    block_min : float
        Block length (min).
    seed : int
        Seed of the offsets' draws.

    Returns
    -------
    pandas.DataFrame
        One row per block: ``block, steered, offset_deg, direction_deg, speed_ms, node_k``
        (K direction nodes, deg), ``gamma_<i>`` (mean misalignment, deg), ``power_<i>``
        (mean power, plant units), ``aligned_power_<i>`` (the same seconds run aligned) for
        every turbine ``i``. Block ``b`` is steered when ``b`` is odd.
    """
    from ..wake.geometry import wind_frame

    rng = np.random.default_rng(seed)
    n = farm.n_turbines
    length = int(round(block_min * 60))
    rows = []
    for b, a in enumerate(range(0, inflow.time_s.size - length + 1, length)):
        sl = slice(a, a + length)
        wd_tn = inflow.direction_deg_tn[sl]
        mean_n = circular_mean_deg(wd_tn, 0)
        farm_dir = circular_mean_deg(wd_tn, 1)
        mean = float(circular_mean_deg(farm_dir))
        dev = wrap180(farm_dir - mean)
        steered = bool(b % 2)
        off = float(rng.choice(offsets_deg)) if steered else 0.0
        g = np.zeros(n)
        if steered:
            # the upstream turbines of the block's mean direction (anything with a turbine
            # 1-10 D behind it within 2 D cross-stream) at +off; the side flips with the
            # direction's side of the row, as a table would
            xp, yp = wind_frame(farm.x_m, farm.y_m, np.radians([mean]), farm.diameter_m)
            dx = xp[0][None, :] - xp[0][:, None]
            dy = yp[0][None, :] - yp[0][:, None]
            hit = (dx > 1.0) & (dx < 10.0) & (np.abs(dy) < 2.0)
            for i in range(n):
                if i != reference and hit[i].any():
                    side = np.sign(np.mean(dy[i][hit[i]])) or 1.0
                    g[i] = off * side
        row = dict(block=b, steered=steered, offset_deg=off, direction_deg=mean,
                   speed_ms=float(inflow.speed_ms_tn[sl].mean()))
        row.update({f"node_{k}": v for k, v in enumerate(_nodes(dev))})
        row.update(_run_block(plant, inflow, sl, g, mean_n, aligned=steered))
        rows.append(row)
    return pd.DataFrame(rows)


def _run_block(plant, inflow, sl, setpoint_n, mean_n, aligned=True) -> dict:
    """One block's SCADA means at set-points ``setpoint_n`` (deg, nacelle held at the block's
    mean direction per turbine ``mean_n``), and (``aligned``) the same seconds run aligned."""
    wd_tn = inflow.direction_deg_tn[sl]
    n = setpoint_n.size
    vane = wrap180(wd_tn - mean_n[None, :])
    gam = setpoint_n[None, :] + vane
    p = plant.powers(inflow.time_s[sl], wd_tn, inflow.speed_ms_tn[sl], gam)
    p0 = plant.powers(inflow.time_s[sl], wd_tn, inflow.speed_ms_tn[sl], vane) if aligned else p
    row = {f"setpoint_{i}": float(setpoint_n[i]) for i in range(n)}
    row.update({f"gamma_{i}": float(np.mean(gam[:, i])) for i in range(n)})
    row.update({f"power_{i}": float(p[:, i].mean()) for i in range(n)})
    row.update({f"aligned_power_{i}": float(p0[:, i].mean()) for i in range(n)})
    return row


def replay_blocks(plant, farm, inflow, blocks: pd.DataFrame, setpoint_bn,
                  block_min: float = 10.0) -> pd.DataFrame:
    """The steered ``blocks`` of a campaign run again on their own seconds at other set-points
    (e.g. the ones a model's optimiser picks for them). Their aligned counterfactuals are the
    campaign's (``aligned_power_<i>``: the same seconds, and the plant keeps no state between
    calls), so only the new set-points are run.

    Parameters
    ----------
    plant : FlorisPlant or ModelPlant
    farm : WindFarm
    inflow : Inflow
        The campaign's 1-s inflow (the one ``steering_campaign`` cut the blocks from).
    blocks : pandas.DataFrame
        Steered campaign blocks (``steering_campaign`` rows with ``steered`` true).
    setpoint_bn : array (B, N)
        Set-points of each block (deg, relative to the block's mean direction, nacelle held).
    block_min : float
        The campaign's block length (min).

    Returns
    -------
    pandas.DataFrame
        The blocks' rows with ``setpoint_<i>``, ``gamma_<i>``, ``power_<i>`` and
        ``aligned_power_<i>`` (kept) of the new set-points; ``offset_deg`` is the largest
        |set-point|.
    """
    sp = np.asarray(setpoint_bn, float)
    if sp.shape != (len(blocks), farm.n_turbines) or not np.all(np.isfinite(sp)):
        raise ValueError(f"setpoint_bn must be a finite ({len(blocks)}, {farm.n_turbines}) "
                         f"array of degrees, got shape {sp.shape}")
    length = int(round(block_min * 60))
    rows = []
    for (_, blk), g in zip(blocks.iterrows(), sp):
        sl = slice(int(blk.block) * length, (int(blk.block) + 1) * length)
        mean_n = circular_mean_deg(inflow.direction_deg_tn[sl], 0)
        row = blk.to_dict()
        row.update(offset_deg=float(np.abs(g).max()), steered=True)
        row.update(_run_block(plant, inflow, sl, g, mean_n, aligned=False))
        row.update({f"aligned_power_{i}": blk[f"aligned_power_{i}"]
                    for i in range(farm.n_turbines)})     # the campaign's counterfactual
        rows.append(row)
    return pd.DataFrame(rows, columns=blocks.columns, index=blocks.index)


def _block_arrays(blocks: pd.DataFrame, n: int):
    nodes = blocks[[f"node_{k}" for k in range(N_NODES)]].to_numpy(float)
    sp = blocks[[f"setpoint_{i}" for i in range(n)]].to_numpy(float)
    p = blocks[[f"power_{i}" for i in range(n)]].to_numpy(float)
    p0 = blocks[[f"aligned_power_{i}" for i in range(n)]].to_numpy(float)
    return blocks.direction_deg.to_numpy(float), blocks.speed_ms.to_numpy(float), nodes, sp, p, p0


def model_block_powers(model, farm, direction_b, speed_b, nodes_bk, setpoint_bn, kw, sigma0,
                       gain) -> np.ndarray:
    """(B, N) the model's mean powers of each block over its direction nodes (nacelle held:
    the misalignment at node ``d`` is ``setpoint + d``)."""
    b, k = nodes_bk.shape
    wd = (direction_b[:, None] + nodes_bk).ravel()
    yaw = np.clip(np.repeat(setpoint_bn, k, 0) + nodes_bk.ravel()[:, None], -89.0, 89.0)
    p = model.turbine_powers(farm, wd, np.repeat(speed_b, k), yaw, kw, sigma0,
                             deflection_gain=np.full(wd.size, float(gain)))
    return p.reshape(b, k, -1).mean(1)


def _ratios(p_bn, free_n, setpoint_bn, power_exponent):
    cos_p = np.cos(np.radians(setpoint_bn[:, free_n])) ** power_exponent
    ref = (p_bn[:, free_n] / np.maximum(cos_p, 1e-3)).mean(1)
    return p_bn[:, ~free_n] / ref[:, None]


@dataclass
class SteeringFit:
    """A least-squares fit of a campaign's power ratios (``fit_steering``).

    Attributes
    ----------
    kw : float
        Wake growth rate.
    deflection_gain : float
        Steering response (dimensionless; the model's 1 is the lifting-line deflection).
    sigma0 : float
        Initial wake width held fixed (rotor diameters).
    covariance : array (2, 2)
        Covariance of ``(kw, deflection_gain)`` from the Jacobian.
    residual_sd : float
        rms power-ratio residual of the training blocks.
    gain_discrepancy_sd : float
        rms of the training blocks' predicted minus realised steering gain (% points): the
        predictive interval's model-error term.
    free_n : array (N,) of bool
        The turbines the ratios are taken against (free stream).
    """

    kw: float
    deflection_gain: float
    sigma0: float
    covariance: np.ndarray          # (2, 2) of (kw, gain) from the Jacobian
    residual_sd: float              # rms ratio residual of the training blocks
    gain_discrepancy_sd: float      # sd of the training blocks' gain residuals (% points)
    free_n: np.ndarray


def fit_steering(model, farm, blocks: pd.DataFrame, reference: int, sigma0: float = 0.25,
                 free_n=None, fit_gain: bool = True) -> SteeringFit:
    """Least-squares ``kw`` (and ``deflection_gain`` with ``fit_gain``) to the blocks' power
    ratios.

    Parameters
    ----------
    model : LiftingLineModel
    farm : WindFarm
    blocks : pandas.DataFrame
        Campaign blocks as ``steering_campaign`` returns them.
    reference : int
        Index of the reference turbine.
    sigma0 : float
        Initial wake width held fixed (rotor diameters).
    free_n : array (N,) of bool, optional
        The turbines used as the free-stream reference (default: those the model sees
        unwaked at the blocks' median direction, aligned).
    fit_gain : bool
        Fit the steering response too (else it stays 1).

    Returns
    -------
    SteeringFit
        ``kw``, ``deflection_gain``, their covariance and the residual spreads.
    """
    n = farm.n_turbines
    wd, ws, nodes, sp, p, p0 = _block_arrays(blocks, n)
    pe = model.power_exponent
    if free_n is None:
        ue = model.evaluate(farm, float(np.median(wd)), float(np.median(ws)), np.zeros(n),
                            0.06, sigma0)["ue"][0]
        free_n = ue >= 0.995
    obs = _ratios(p, free_n, sp, pe)

    def resid(th):
        g = th[1] if fit_gain else 1.0
        pm = model_block_powers(model, farm, wd, ws, nodes, sp, th[0], sigma0, g)
        return (_ratios(pm, free_n, sp, pe) - obs).ravel()

    res = least_squares(resid, [0.08, 1.0] if fit_gain else [0.08, 1.0],
                        bounds=([0.005, 0.0], [0.4, 5.0]) if fit_gain else ([0.005, 0.999],
                                                                              [0.4, 1.001]),
                        diff_step=1e-3)
    dof = max(res.fun.size - 2, 1)
    s2 = float(np.sum(res.fun ** 2) / dof)
    jac = res.jac if fit_gain else res.jac[:, :1]
    try:
        cov = np.linalg.inv(jac.T @ jac) * s2
    except np.linalg.LinAlgError:
        cov = np.full((jac.shape[1],) * 2, np.nan)
    if not fit_gain:
        cov = np.array([[cov[0, 0], 0.0], [0.0, 0.0]])
    fit = SteeringFit(float(res.x[0]), float(res.x[1]) if fit_gain else 1.0, sigma0, cov,
                      float(np.sqrt(s2)), 0.0, free_n)
    tr = steering_gains(model, farm, blocks, reference, fit)
    fit.gain_discrepancy_sd = float(np.sqrt(max(0.0, np.mean(
        (tr.predicted_pct - tr.realised_pct) ** 2)))) if len(tr) else 0.0
    return fit


def steering_gains(model, farm, blocks: pd.DataFrame, reference: int, fit: SteeringFit,
                   n_draws: int = 40, seed: int = 0) -> pd.DataFrame:
    """Per steered block: the model-predicted and the realised steering gain (% of the
    non-reference energy) and the predicted gain's sd from the fit's parameter uncertainty.

    Parameters
    ----------
    model : LiftingLineModel
    farm : WindFarm
    blocks : pandas.DataFrame
        Campaign blocks (``steering_campaign``); only the steered ones are scored.
    reference : int
        Index of the reference turbine.
    fit : SteeringFit
    n_draws : int
        Draws of ``(kw, gain)`` from the fit's covariance for the predicted gain's spread.
    seed : int
        Seed of those draws.

    Returns
    -------
    pandas.DataFrame
        ``block, direction_deg, offset_deg, predicted_pct, realised_pct, predicted_sd_pct``.
    """
    n = farm.n_turbines
    st = blocks[blocks.steered]
    if st.empty:
        return pd.DataFrame(columns=["block", "direction_deg", "offset_deg", "predicted_pct",
                                     "realised_pct", "predicted_sd_pct"])
    wd, ws, nodes, sp, p, p0 = _block_arrays(st, n)
    others = np.arange(n) != reference
    real = 100 * (p[:, others].sum(1) / p0[:, others].sum(1) - 1)

    def gain_of(kw, g):
        return _predicted(model, farm, (wd, ws, nodes, sp), others, kw, fit.sigma0, g)

    pred = gain_of(fit.kw, fit.deflection_gain)
    rng = np.random.default_rng(seed)
    cov = np.nan_to_num(fit.covariance)
    draws = rng.multivariate_normal([fit.kw, fit.deflection_gain], cov, n_draws)
    draws = np.clip(draws, [0.005, 0.0], [0.4, 5.0])
    spread = np.array([gain_of(*d) for d in draws]).std(0)
    return pd.DataFrame(dict(block=st.block.to_numpy(), direction_deg=wd,
                             offset_deg=st.offset_deg.to_numpy(), predicted_pct=pred,
                             realised_pct=real, predicted_sd_pct=spread))


def _predicted(model, farm, arrays, others, kw, sigma0, gain) -> np.ndarray:
    wd, ws, nodes, sp = arrays
    on = model_block_powers(model, farm, wd, ws, nodes, sp, kw, sigma0, gain)
    off = model_block_powers(model, farm, wd, ws, nodes, np.zeros_like(sp), kw, sigma0, gain)
    return 100 * (on[:, others].sum(1) / off[:, others].sum(1) - 1)


def planning_sd(model, farm, blocks: pd.DataFrame, reference, fit: SteeringFit,
                step: float = 0.1) -> tuple[float, float]:
    """The steering response's sd to plan over: the fit's parameter sd and its gain
    discrepancy (% points) in gain units, i.e. divided by the rms sensitivity of the steered
    ``blocks``' predicted gain to the response (% per unit, a forward difference of ``step``).

    ``model`` and ``farm`` are the fit's; ``blocks`` campaign blocks
    (``steering_campaign``); ``reference`` the index of the reference turbine (None: none);
    ``fit`` a ``SteeringFit``. Returns ``(sd, sensitivity_pct)``."""
    n = farm.n_turbines
    st = blocks[blocks.steered]
    wd, ws, nodes, sp, _, _ = _block_arrays(st, n)
    others = np.arange(n) != reference
    lo, hi = (_predicted(model, farm, (wd, ws, nodes, sp), others, fit.kw, fit.sigma0,
                         fit.deflection_gain + d) for d in (0.0, step))
    slope = float(np.sqrt(np.mean(((hi - lo) / step) ** 2)))
    param_sd = float(np.sqrt(max(fit.covariance[1, 1], 0.0)))
    return float(np.hypot(param_sd, fit.gain_discrepancy_sd / max(slope, 1e-6))), slope


def steering_skill(gains: pd.DataFrame, discrepancy_sd_pct: float, level: float = 0.9) -> dict:
    """Pooled ratio of predicted to realised gain (sum over blocks), the least-squares slope of
    predicted on realised through the origin (a factor that gains of opposite sign do not
    cancel in), and the coverage of the ``level`` predictive interval (parameter spread and the
    training discrepancy).

    ``gains`` are ``steering_gains`` rows; ``discrepancy_sd_pct`` the model-error sd
    (% points, e.g. ``SteeringFit.gain_discrepancy_sd``) added in quadrature to each
    block's ``predicted_sd_pct``; ``level`` the interval's probability (0-1)."""
    if gains.empty:
        return dict(n_blocks=0, ratio=np.nan, slope=np.nan, coverage=np.nan)
    sd = np.sqrt(gains.predicted_sd_pct ** 2 + discrepancy_sd_pct ** 2)
    from scipy.special import ndtri

    half = ndtri(0.5 + level / 2) * sd
    inside = np.abs(gains.predicted_pct - gains.realised_pct) <= half
    real = gains.realised_pct.sum()
    return dict(n_blocks=int(len(gains)), predicted_mean_pct=float(gains.predicted_pct.mean()),
                realised_mean_pct=float(gains.realised_pct.mean()),
                ratio=float(gains.predicted_pct.sum() / real) if real != 0 else np.nan,
                slope=float(np.dot(gains.predicted_pct, gains.realised_pct)
                            / np.dot(gains.realised_pct, gains.realised_pct))
                if np.any(gains.realised_pct != 0) else np.nan,
                coverage=float(inside.mean()))
