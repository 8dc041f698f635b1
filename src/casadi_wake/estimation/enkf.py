"""Wake-parameter scenarios from binned SCADA power: the ensemble Kalman filter (spec section 6).

numpy beside the graph: every iteration evaluates all members of all runs in **one** batched
model call. For each ``z_p`` in ``linspace(-z_max, z_max, n_p)`` a run targets
``P_mean + z_p * P_std`` (all turbines shifted together) and returns ``psi_p``; its mass is the
standard-normal probability of the cell around ``z_p`` (edges midway between nodes, outer edges
``+-(z_max + h/2)``, renormalised), or equal masses. A run at ``z = 0`` is the deterministic fit.

One run, per iteration: members ``psi_mean + chi``, ``chi ~ N(0, param_var I)``; model powers of
every member; targets perturbed by ``eps ~ N(0, obs_var I)``; the analysis

    Psi_p = Psi_+ + Psi'_+ Pi'_+^T (Pi'_+ Pi'_+^T + Sigma Sigma^T)^-1 (Xi - Pi_+)

whose ensemble mean becomes the next iterate; the iterate with the smallest mean absolute power
error is kept. The authors used 10 iterations with ``param_var = obs_var = 9e-4``, which leaves
errors of 0.02-0.07: with a fixed perturbation the analysed mean settles where the *ensemble
mean* of the predictions meets the target, which differs from the prediction *at* the mean by
the model's curvature over a 0.03-wide ensemble. The defaults here keep the authors' member and
iteration counts and variances but anneal both variances geometrically to ``anneal = 1e-3`` of
their start over the iterations, so the last steps are nearly linear; on the synthetic tests the
deterministic fit then matches to about 1e-4 (``authors_settings()`` gives the original).

Which parameters are estimated: ``kw`` and ``sigma0`` of every turbine whose wake reaches at
least one other turbine at this direction (the footprint at the prior parameters); the others
(at least the most downstream turbine) cannot affect any power and stay at the prior.
Non-physical members are handled explicitly: ``kw < 0`` is evaluated as a contracting wake
(the model's ``negative_kw="allow"``, ``d_w`` floored at 0.05 D) unless the model clips it;
``sigma0`` is clipped to at least ``SIGMA0_MIN``. A bin with identical powers for every member
or any NaN prediction raises ``EstimationError`` naming the bin.

Identifiability: in one bin, at one spacing, the depth and width of a wake dip both depend on
``sigma0 * d_w(x)``, so ``kw`` and ``sigma0`` trade off and are not separately determined; the
EnKF returns one of the many pairs that reproduce the powers. ``fit_sector`` fits them
jointly over the direction bins of a sector, which separates them when wakes are seen at two
or more distances.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.special import ndtr     # the normal cdf (scipy.stats costs a second to import)
from scipy.optimize import least_squares

from .._util import validate as v
from ..runs.cache import CACHE
from ..wake.model import LiftingLineModel
from ..wake.scenarios import ScenarioSet

SIGMA0_MIN = 0.02


class EstimationError(ValueError):
    """A bin that cannot be fitted (reported and skipped by batch runs)."""


@dataclass(frozen=True)
class EnKFSettings:
    n_members: int = 100
    n_iterations: int = 10
    param_var: float = 9e-4
    obs_var: float = 9e-4
    prior_kw: float = 0.1
    prior_sigma0: float = 0.25
    z_max: float = 1.0
    anneal: float = 1e-3

    def __post_init__(self):
        for name in ("n_members", "n_iterations"):
            val = getattr(self, name)
            if not isinstance(val, (int, np.integer)) or val < 2:
                raise ValueError(f"{name} must be an integer >= 2, got {val!r}")
        for name in ("param_var", "obs_var", "prior_sigma0", "z_max", "anneal"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")

    def variance_scale(self, it: int) -> float:
        """Factor on both variances at iteration ``it``: geometric from 1 to ``anneal``."""
        if self.n_iterations < 2:
            return 1.0
        return float(self.anneal ** (it / (self.n_iterations - 1)))


def authors_settings() -> EnKFSettings:
    """The authors' EnKF settings: 100 members, 10 iterations, both variances 9e-4."""
    return EnKFSettings(n_members=100, n_iterations=10, param_var=9e-4, obs_var=9e-4, anneal=1.0)



@dataclass
class ParameterEstimate:
    """Parameter scenarios of one bin.

    Parameters
    ----------
    kw, sigma0 : array (n_scenarios, N)
        Wake expansion rate (dimensionless) and initial width (rotor diameters) of every
        scenario and turbine.
    weights, z : array (n_scenarios,)
        The scenarios' masses (sum to one) and their standard-normal shifts ``z_p``.
    targets, predicted : array (n_scenarios, N)
        The shifted target power ratios and the model's fit to them.
    error : array (n_scenarios,)
        Mean absolute power error of each run.
    kw_mean, sigma0_mean, predicted_mean : array (N,)
        The deterministic fit to the bin's mean ratios.
    error_mean : float
        Its mean absolute power error.
    estimated : array (N,) of bool
        Turbines whose wake reaches another turbine (the others keep the prior).
    info : dict
        Settings and diagnostics of the runs.
    """

    kw: np.ndarray
    sigma0: np.ndarray
    weights: np.ndarray
    z: np.ndarray
    targets: np.ndarray
    predicted: np.ndarray
    error: np.ndarray
    kw_mean: np.ndarray
    sigma0_mean: np.ndarray
    predicted_mean: np.ndarray
    error_mean: float
    estimated: np.ndarray
    info: dict = field(default_factory=dict)

    def scenario_set(self) -> ScenarioSet:
        """The scenarios as a ``ScenarioSet`` of wake parameters with their masses."""
        return ScenarioSet.parameters(self.kw, self.sigma0, self.weights)


def scenario_masses(z: np.ndarray, equal: bool = False, z_max: float = 1.0) -> np.ndarray:
    """The masses of the EnKF's scenarios (spec §6): the standard-normal probability of the
    cell around each node.

    Parameters
    ----------
    z : array (P,)
        Equally spaced nodes, ``linspace(-z_max, z_max, P)``.
    equal : bool
        Equal masses ``1/P`` instead.
    z_max : float
        The outermost node; the outer cell edges are ``±(z_max + h/2)``, ``h`` the spacing.

    Returns
    -------
    array (P,)
        Masses, renormalised to sum to one.
    """
    if equal or z.size == 1:
        return np.full(z.size, 1.0 / z.size)
    h = z[1] - z[0]
    edges = np.concatenate([[-(z_max + h / 2)], 0.5 * (z[1:] + z[:-1]), [z_max + h / 2]])
    mass = np.diff(ndtr(edges))
    return mass / mass.sum()


def estimator_model(model: LiftingLineModel) -> LiftingLineModel:
    """The model an estimator evaluates: ``model`` itself, or for ``negative_kw="error"`` the
    same model with ``"allow"`` (a member or a fit may try ``kw < 0``: a contracting wake)."""
    if model.negative_kw != "error":
        return model
    opts = {**model.options(), "negative_kw": "allow"}
    return CACHE.get("model", tuple(sorted(opts.items())), lambda: LiftingLineModel(**opts))


def estimate_parameters(model: LiftingLineModel, farm, wind_direction_deg: float,
                        wind_speed_ms: float, yaw_deg, power_mean, power_std,
                        n_scenarios: int = 9, seed: int = 0, equal_weights: bool = False,
                        settings: EnKFSettings | None = None, bin_label: str = "") \
        -> ParameterEstimate:
    """EnKF parameter scenarios for one bin.

    Parameters
    ----------
    model : LiftingLineModel
    farm : WindFarm
    wind_direction_deg : float, deg (northing-corrected bin direction)
    wind_speed_ms : float, m/s
    yaw_deg : (N,), deg, the yaw misalignments applied while the data was recorded
    power_mean, power_std : (N,), normalised power ``P_j / P_ref`` of the bin and its standard
        deviation (the reference turbine has std 0)
    n_scenarios : int, ``n_p`` (default 9)
    seed : int, seeds every random draw
    equal_weights : bool, equal masses instead of Gaussian cell masses
    settings : EnKFSettings (default: this package's; ``authors_settings()`` for the paper's)
    bin_label : str
        The bin's name in error messages (e.g. ``"7 m/s, 330 deg"``).

    Returns
    -------
    ParameterEstimate
        ``kw``, ``sigma0`` of shape (n_scenarios, N) with their masses ``weights``
        (n_scenarios,); ``ParameterEstimate.scenario_set`` gives the optimiser's input.
    """
    st = settings or EnKFSettings()
    n = farm.n_turbines
    pm = v.finite_array("power_mean", power_mean, ndim=(1,))
    ps = v.finite_array("power_std", power_std, ndim=(1,))
    yaw = v.finite_array("yaw_deg", yaw_deg, ndim=(1,))
    for name, arr in (("power_mean", pm), ("power_std", ps), ("yaw_deg", yaw)):
        if arr.shape != (n,):
            raise ValueError(f"{name} has {arr.shape[0]} entries, the farm has {n} turbines")
    if np.any(ps < 0):
        raise ValueError(f"power_std must be >= 0, got {ps[ps < 0][0]:g}")
    if not isinstance(n_scenarios, (int, np.integer)) or n_scenarios < 1:
        raise ValueError(f"n_scenarios must be a positive integer, got {n_scenarios!r}")
    m_eval = estimator_model(model)
    est = _estimated_turbines(m_eval, farm, wind_direction_deg, wind_speed_ms, yaw, st)
    z = np.linspace(-st.z_max, st.z_max, n_scenarios) if n_scenarios > 1 else np.zeros(1)
    runs_z = z if np.any(np.isclose(z, 0.0)) else np.append(z, 0.0)
    targets = pm[None, :] + runs_z[:, None] * ps[None, :]
    label = bin_label or f"bin at {wind_direction_deg:g} deg, {wind_speed_ms:g} m/s"
    if not est.any():
        raise EstimationError(f"{label}: no turbine's wake reaches another turbine; the powers "
                              f"carry no information on the wake parameters")
    psi, pred, err = _run(m_eval, farm, wind_direction_deg, wind_speed_ms, yaw, targets, est,
                          st, np.random.default_rng(seed), label)
    kw, sig = _unpack(psi, est, n, st)
    i0 = int(np.flatnonzero(np.isclose(runs_z, 0.0))[0])
    k = z.size
    return ParameterEstimate(
        kw=kw[:k], sigma0=sig[:k], weights=scenario_masses(z, equal_weights, st.z_max), z=z,
        targets=targets[:k], predicted=pred[:k], error=err[:k], kw_mean=kw[i0],
        sigma0_mean=sig[i0], predicted_mean=pred[i0], error_mean=float(err[i0]), estimated=est,
        info={"seed": seed, "settings": st, "bin": label})


def _estimated_turbines(model, farm, wd, ws, yaw, st) -> np.ndarray:
    cond = model.conditions(farm, wd, ws, yaw, st.prior_kw, st.prior_sigma0)
    terms = model.pair_terms(farm, cond)
    from ..wake.geometry import pair_index

    i_p, _ = pair_index(farm.n_turbines)
    reaches = np.zeros(farm.n_turbines, bool)
    sorted_up = i_p[terms.amp_sp[0] > 0]
    reaches[terms.order_sn[0, sorted_up]] = True
    return reaches


def _unpack(psi, est, n, st):
    """``psi`` (..., 2m) -> kw, sigma0 (..., N) with the fixed turbines at the prior."""
    m = int(est.sum())
    shape = psi.shape[:-1] + (n,)
    kw = np.full(shape, st.prior_kw)
    sig = np.full(shape, st.prior_sigma0)
    kw[..., est] = psi[..., :m]
    sig[..., est] = np.maximum(psi[..., m:], SIGMA0_MIN)
    return kw, sig


def _predict(model, farm, wd, ws, yaw, psi, est, st, label):
    """Model powers for parameter vectors ``psi`` (R, M, 2m) in one batched call; ``wd`` is a
    scalar or (R,) and ``yaw`` (N,) or (R, N) (per run)."""
    r, mem, _ = psi.shape
    n = farm.n_turbines
    kw, sig = _unpack(psi.reshape(r * mem, -1), est, n, st)
    wd_rm = np.repeat(np.broadcast_to(np.asarray(wd, float), (r,)), mem)
    yaw_rm = np.repeat(np.broadcast_to(np.asarray(yaw, float), (r, n)), mem, axis=0)
    p = model.turbine_powers(farm, wd_rm, ws, yaw_rm, kw, sig)
    if not np.all(np.isfinite(p)):
        raise EstimationError(f"{label}: the model gave NaN/inf for some ensemble members")
    return p.reshape(r, mem, -1)


def _run(model, farm, wd, ws, yaw, targets, est, st, rng, label):
    """All runs in lockstep. Returns best ``psi`` (R, 2m), predictions (R, N), errors (R,)."""
    r_runs, n_obs = targets.shape
    m = int(est.sum())
    mean = np.tile(np.concatenate([np.full(m, st.prior_kw), np.full(m, st.prior_sigma0)]),
                   (r_runs, 1))
    best_err = np.full(r_runs, np.inf)
    best_psi = mean.copy()
    best_pred = np.zeros((r_runs, n_obs))
    ne = st.n_members
    for it in range(st.n_iterations):
        scale = st.variance_scale(it)
        chi = rng.normal(0.0, np.sqrt(st.param_var * scale), (r_runs, ne, 2 * m))
        members = mean[:, None, :] + chi                                 # (R, Ne, 2m)
        members[..., m:] = np.maximum(members[..., m:], SIGMA0_MIN)
        pred = _predict(model, farm, wd, ws, yaw, members, est, st, label)  # (R, Ne, N)
        eps = rng.normal(0.0, np.sqrt(st.obs_var * scale), (r_runs, ne, n_obs))
        xi = targets[:, None, :] + eps
        dpsi = members - members.mean(axis=1, keepdims=True)
        dpred = pred - pred.mean(axis=1, keepdims=True)
        c_pp = np.einsum("rei,rej->rij", dpred, dpred) + np.einsum("rei,rej->rij", eps, eps)
        c_xp = np.einsum("rei,rej->rij", dpsi, dpred)                    # (R, 2m, N)
        innov = xi - pred                                                # (R, Ne, N)
        try:
            gain_innov = np.linalg.solve(c_pp, np.transpose(innov, (0, 2, 1)))  # (R, N, Ne)
        except np.linalg.LinAlgError as exc:
            raise EstimationError(f"{label}: singular ensemble covariance ({exc})") from exc
        analysed = members + np.einsum("rij,rje->rei", c_xp, gain_innov)
        mean = analysed.mean(axis=1)
        mean[:, m:] = np.maximum(mean[:, m:], SIGMA0_MIN)
        p_mean = _predict(model, farm, wd, ws, yaw, mean[:, None, :], est, st, label)[:, 0]
        err = np.mean(np.abs(p_mean - targets), axis=1)
        better = err < best_err
        best_err[better] = err[better]
        best_psi[better] = mean[better]
        best_pred[better] = p_mean[better]
    return best_psi, best_pred, best_err


def fit_samples(model: LiftingLineModel, farm, wind_direction_deg, wind_speed_ms, yaw_deg,
                power, seed: int = 0, settings: EnKFSettings | None = None):
    """Per-sample parameters that best explain each sample's normalised power (the open-loop
    case study's fit), all samples' EnKF runs in lockstep with one batched model call per
    iteration. ``wind_direction_deg`` (R,), ``yaw_deg`` and ``power`` (R, N). Returns
    ``kw, sigma0, predicted`` (R, N) and ``error`` (R,)."""
    st = settings or EnKFSettings(n_members=40)
    wd = v.finite_array("wind_direction_deg", wind_direction_deg, ndim=(1,))
    r, n = wd.size, farm.n_turbines
    yaw = v.per_turbine("yaw_deg", yaw_deg, r, n)
    target = v.per_turbine("power", power, r, n)
    m_eval = estimator_model(model)
    est = np.zeros(n, bool)
    for d in np.unique(np.round(wd, 1)):
        est |= _estimated_turbines(m_eval, farm, float(d), wind_speed_ms, np.zeros(n), st)
    if not est.any():
        raise EstimationError("no wake reaches any turbine in these samples")
    psi, pred, err = _run(m_eval, farm, wd, wind_speed_ms, yaw, target, est, st,
                          np.random.default_rng(seed), "case-study samples")
    kw, sig = _unpack(psi, est, n, st)
    return kw, sig, pred, err


def fit_sector(model: LiftingLineModel, farm, wind_direction_deg, wind_speed_ms, yaw_deg,
               power_mean, power_std=None, kw0=0.1, sigma0_0=0.25, shared=False,
               bounds=((0.0, 0.4), (0.05, 1.0))):
    """Joint least-squares fit of ``kw``, ``sigma0`` over the bins (or samples) of a sector.

    One pair per turbine whose wake reaches another turbine in some bin (the others stay at
    the start values), or, with ``shared=True``, one pair for the whole farm. A turbine's
    pair is separable only if its wake is seen at two or more distances.

    Parameters
    ----------
    model : LiftingLineModel
    farm : WindFarm
    wind_direction_deg : array (B,)
        Bin directions (deg).
    wind_speed_ms : float
        Speed of the bins (m/s).
    yaw_deg : array (B, N)
        Applied yaw misalignments (deg).
    power_mean : array (B, N)
        Normalised powers ``P_j / P_ref``.
    power_std : array (B, N), optional
        Their standard deviations, used as weights (floored at 0.01).
    kw0, sigma0_0 : float
        Start values (dimensionless; rotor diameters).
    shared : bool
        One pair for the whole farm.
    bounds : ((kw_lo, kw_hi), (sigma0_lo, sigma0_hi))
        Bounds of the fit.

    Returns
    -------
    kw : array (N,)
    sigma0 : array (N,)
    result : scipy.optimize.OptimizeResult
    """
    wd = v.finite_array("wind_direction_deg", wind_direction_deg, ndim=(1,))
    b, n = wd.size, farm.n_turbines
    pm = v.per_turbine("power_mean", power_mean, b, n)
    yaw = v.per_turbine("yaw_deg", yaw_deg, b, n)
    w = 1.0 / np.maximum(v.per_turbine("power_std", power_std, b, n), 0.01) if power_std is \
        not None else np.ones((b, n))
    est = np.zeros(n, bool)
    st = EnKFSettings(prior_kw=kw0, prior_sigma0=sigma0_0)
    for i in range(b):
        est |= _estimated_turbines(model, farm, wd[i], wind_speed_ms, yaw[i], st)
    if not est.any():
        raise EstimationError("no wake reaches any turbine in this sector")
    m = 1 if shared else int(est.sum())

    def expand(theta):
        kw = np.full(n, kw0)
        sig = np.full(n, sigma0_0)
        if shared:
            kw[:], sig[:] = theta[0], theta[1]
        else:
            kw[est], sig[est] = theta[:m], theta[m:]
        return kw, sig

    def residual(theta):
        p = model.turbine_powers(farm, wd, wind_speed_ms, yaw, *expand(theta))
        return ((p - pm) * w).ravel()

    x0 = np.concatenate([np.full(m, kw0), np.full(m, sigma0_0)])
    lo = np.concatenate([np.full(m, bounds[0][0]), np.full(m, bounds[1][0])])
    hi = np.concatenate([np.full(m, bounds[0][1]), np.full(m, bounds[1][1])])
    res = least_squares(residual, x0, bounds=(lo, hi), x_scale=np.concatenate(
        [np.full(m, 0.05), np.full(m, 0.1)]), xtol=1e-12, ftol=1e-12)
    kw, sig = expand(res.x)
    return kw, sig, res
