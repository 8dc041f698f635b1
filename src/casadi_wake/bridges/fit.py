"""The wake model fitted to a FLORIS farm: least squares on FLORIS's own turbine powers.

FLORIS is deterministic, so the model's free parameters are fitted to it directly, not through
a noisy campaign: the farm-wide wake growth rate ``kw``, the initial wake width ``sigma0`` (in
rotor diameters) and the steering response ``deflection_gain`` (the factor on the lifting-line
deflection), at each turbulence intensity asked for, minimise the squared difference of every
turbine's power (as a fraction of its rated power) over a designed set of conditions:

- **aligned** operation in every direction of a grid and at speeds across the thrust curve;
- **single-turbine yaw**: in each direction, up to ``max_single`` of the turbines whose wake
  reaches another rotor (in turn across the directions) yawed to ``+yaw`` and ``-yaw`` alone;
- **multi-turbine yaw**: every such turbine yawed at once, to angles drawn (seeded) in
  ``[-yaw, +yaw]``;

plus two farm-level terms: the aligned farm's mean error at each speed (so that the fitted
wake loss is FLORIS's) and, in every yawed condition, the error of the farm's power change
from the aligned condition in the same direction and speed (so that the fitted steering
response earns what FLORIS's does: the gain a set-point is chosen for).

The held-out conditions are the same kinds in the directions halfway between the fit's and
at speeds halfway between its speeds: nothing of them enters the fit. Reported on them: the
rms turbine-power error of the fit and of the prescribed default, the zero-yaw wake loss of
both models, and the steering check -- the fitted model's own optimum (IPOPT) in the held-out
directions where a wake reaches a rotor, its predicted gain beside FLORIS's realised gain at
the same set-points.

``fit_parameters`` takes any "truth" (a function of directions, speeds and yaw angles returning
turbine powers), so the fit is tested on a FLORIS-free truth (the model itself with known
parameters); ``fit_floris`` runs it on a FLORIS model.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd


#: the fitted parameters, their start and bounds
FIT_KEYS = ("kw", "sigma0", "deflection_gain")
START = {"kw": 0.05, "sigma0": 0.25, "deflection_gain": 1.0}
BOUNDS = {"kw": (0.002, 0.3), "sigma0": (0.08, 1.2), "deflection_gain": (0.0, 5.0)}
#: the fit's starts in kw (the cost is piecewise smooth in kw: see ``fit_parameters``)
KW_STARTS = (0.03, 0.06, 0.12)
#: the prescribed default the fit is compared with (``data.kw``, ``data.sigma0``, gain 1)
DEFAULT = dict(START)


@dataclass(frozen=True)
class FitDesign:
    """The designed conditions of a fit.

    Parameters
    ----------
    direction_step_deg : float, deg
        Fit directions ``0, step, 2 step, ...``; held-out ones halfway between them.
    speeds_ms : tuple of float, m/s, optional
        Fit speeds (default: three speeds across the thrust curve below rated, from the
        turbine: ``cut_in + 0.3 (rated - cut_in)``, ``+ 0.55``, ``+ 0.8``); held-out ones
        halfway between them.
    yaw_deg : float, deg
        The yaw angle of the single-turbine cases and the bound of the multi-turbine draws.
    reach_d : float, rotor diameters
        A turbine "wakes" another when the other lies downstream within ``reach_d`` and
        within 1.5 D of its axis.
    seed : int
        Seed of the multi-turbine yaw draws.
    max_single : int
        Waking turbines yawed alone per direction (taken in turn across the directions, so
        every waking turbine is yawed somewhere): the conditions grow with the directions,
        not with the farm.
    """

    direction_step_deg: float = 6.0
    speeds_ms: tuple | None = None
    yaw_deg: float = 20.0
    reach_d: float = 20.0
    seed: int = 0
    max_single: int = 3

    def __post_init__(self):
        if not 0.5 <= float(self.direction_step_deg) <= 90.0:
            raise ValueError(f"direction_step_deg must lie in [0.5, 90], got "
                             f"{self.direction_step_deg}")
        if not (isinstance(self.max_single, int) and self.max_single >= 1):
            raise ValueError(f"max_single must be a whole number >= 1, got {self.max_single}")
        if not 0.0 < float(self.yaw_deg) <= 35.0:
            raise ValueError(f"yaw_deg must lie in (0, 35], got {self.yaw_deg}")
        if self.speeds_ms is not None:
            s = np.asarray(self.speeds_ms, float)
            if s.ndim != 1 or s.size < 1 or not np.all(np.isfinite(s)) or np.any(s <= 0):
                raise ValueError(f"speeds_ms must be positive speeds (m/s), got "
                                 f"{list(self.speeds_ms)}")


def design_speeds(farm, design: FitDesign) -> np.ndarray:
    """The fit's speeds (m/s): the design's, or three across the first turbine's thrust
    curve below rated."""
    if design.speeds_ms is not None:
        return np.asarray(design.speeds_ms, float)
    if not farm.has_turbines:
        return np.array([6.0, 8.0, 10.0])
    t = farm.turbines[0]
    lo, hi = t.cut_in_ms, t.rated_speed_ms
    return np.round(lo + np.array([0.3, 0.55, 0.8]) * (hi - lo), 2)


def wakers(farm, wind_direction_deg: float, reach_d: float) -> np.ndarray:
    """Indices of the turbines whose wake reaches another rotor in this direction (a
    downstream turbine within ``reach_d`` D and 1.5 D of the axis)."""
    th = np.deg2rad(270.0 - float(wind_direction_deg))   # where the wind blows to (math)
    ex, ey = np.cos(th), np.sin(th)
    dx = farm.x_m[None, :] - farm.x_m[:, None]
    dy = farm.y_m[None, :] - farm.y_m[:, None]
    d = farm.diameter_m
    down = (dx * ex + dy * ey) / d                  # i -> j, in D
    lat = np.abs(-dx * ey + dy * ex) / d
    hit = (down > 0.5) & (down < reach_d) & (lat < 1.5)
    return np.flatnonzero(hit.any(1))


def design_conditions(farm, design: FitDesign, held_out: bool = False) -> pd.DataFrame:
    """The designed conditions, one row per condition: ``kind`` (aligned, single, multi),
    ``wind_direction_deg``, ``wind_speed_ms`` and ``yaw_deg`` ((N,) deg). ``held_out``:
    the directions halfway between the fit's, the speeds halfway between its speeds (and
    beyond the last by half a step)."""
    step = float(design.direction_step_deg)
    dirs = np.arange(0.0, 360.0 - 1e-9, step) + (0.5 * step if held_out else 0.0)
    speeds = design_speeds(farm, design)
    if held_out:
        mids = 0.5 * (speeds[1:] + speeds[:-1]) if speeds.size > 1 else speeds + 0.5
        speeds = np.asarray(mids, float)
    rng = np.random.default_rng(design.seed + (1 if held_out else 0))
    n = farm.n_turbines
    rows = []
    for k, wd in enumerate(dirs):
        who = wakers(farm, wd, design.reach_d)
        alone = who[(k * design.max_single + np.arange(min(design.max_single, who.size)))
                    % max(who.size, 1)] if who.size else who
        for ws in speeds:
            rows.append(("aligned", wd, ws, np.zeros(n)))
            for i in alone:
                for sign in (1.0, -1.0):
                    y = np.zeros(n)
                    y[i] = sign * design.yaw_deg
                    rows.append(("single", wd, ws, y))
            if who.size > 1:
                y = np.zeros(n)
                y[who] = rng.uniform(-design.yaw_deg, design.yaw_deg, who.size)
                rows.append(("multi", wd, ws, y))
    return pd.DataFrame({"kind": [r[0] for r in rows],
                         "wind_direction_deg": [float(r[1]) for r in rows],
                         "wind_speed_ms": [float(r[2]) for r in rows],
                         "yaw_deg": [r[3] for r in rows]})


def _arrays(cond: pd.DataFrame):
    return (cond.wind_direction_deg.to_numpy(float), cond.wind_speed_ms.to_numpy(float),
            np.vstack(cond.yaw_deg.to_numpy()))


def model_powers(model, farm, cond: pd.DataFrame, params: dict) -> np.ndarray:
    """The model's turbine powers (S, N) in the conditions ``cond`` with ``params``
    (``kw``, ``sigma0``, ``deflection_gain``)."""
    wd, ws, yaw = _arrays(cond)
    return model.turbine_powers(farm, wd, ws, yaw, params["kw"], params["sigma0"],
                                deflection_gain=np.full(wd.size, params["deflection_gain"]))


def _rated_n(farm) -> np.ndarray:
    if farm.has_turbines:
        return np.array([t.rated_power_kw for t in farm.turbines], float)
    return np.ones(farm.n_turbines)


@dataclass
class FitResult:
    """One fit: the fitted ``params``, the least-squares cost history and the errors.

    ``rms_fit``, ``rms_held_out``: rms turbine-power error on the fit's and the held-out
    conditions, as a fraction of rated power; ``rms_held_out_default``: the same for the
    prescribed default parameters (``DEFAULT``); ``n_fit``, ``n_held_out``: conditions;
    ``evaluations``: model evaluations; ``seconds``: wall time."""

    params: dict
    rms_fit: float
    rms_held_out: float
    rms_held_out_default: float
    n_fit: int
    n_held_out: int
    evaluations: int
    seconds: float
    by_kind: dict = field(default_factory=dict)


#: weight of the steering term of the fit (see ``fit_parameters``): chosen on one development
#: case (studies/floris_user.py, iea10_row6_5d at TI 6 %: 0 gave 13.6 % model vs 29.3 % FLORIS
#: steering gain in the steering check, 3 gave 23.8 vs 29.4, 10 gave 29.2 vs 29.6)
STEERING_WEIGHT = 10.0


def fit_parameters(model, farm, truth, design: FitDesign = FitDesign(),
                   fixed: dict | None = None, energy_weight: float = 10.0,
                   steering_weight: float | None = None) -> FitResult:
    """Least-squares fit of ``kw``, ``sigma0`` and ``deflection_gain`` to ``truth``.

    Parameters
    ----------
    model : LiftingLineModel; farm : WindFarm
    truth : callable ``(wind_direction_deg (S,), wind_speed_ms (S,), yaw_deg (S, N)) ->
        power (S, N)`` in the model's power unit (kW with turbine curves)
    design : FitDesign
    fixed : dict, optional, parameters held at a value instead of fitted (e.g.
        ``{"deflection_gain": 1.0}``)
    energy_weight : float
        Weight of the aligned farm's mean error per speed (the wake loss).
    steering_weight : float, optional (default ``STEERING_WEIGHT``)
        Weight of the steering term: in every yawed condition, the error of the farm's power
        change from the aligned condition in the same direction and speed (the gain a yaw
        set-point earns), as a fraction of the farm's rated power.

    Returns
    -------
    FitResult
    """
    from scipy import optimize

    t0 = time.perf_counter()
    fixed = dict(fixed or {})
    free = [k for k in FIT_KEYS if k not in fixed]
    fit_c = design_conditions(farm, design)
    held_c = design_conditions(farm, design, held_out=True)
    rated = _rated_n(farm)
    target = truth(*_arrays(fit_c)) / rated
    held = truth(*_arrays(held_c)) / rated
    calls = [0]

    def params_of(x):
        return {**fixed, **dict(zip(free, (float(v) for v in x)))}

    aligned = fit_c.kind.to_numpy() == "aligned"
    speed_s = fit_c.wind_speed_ms.to_numpy(float)
    groups = [aligned & (speed_s == u) for u in np.unique(speed_s)]
    n_res = target.size
    w_steer = STEERING_WEIGHT if steering_weight is None else float(steering_weight)
    dir_s = fit_c.wind_direction_deg.to_numpy(float)
    at = {(d, u): i for i, (d, u, a) in enumerate(zip(dir_s, speed_s, aligned)) if a}
    yawed = np.flatnonzero(~aligned)
    partner = np.array([at[(dir_s[i], speed_s[i])] for i in yawed], int)
    gain_target = target[yawed].sum(1) - target[partner].sum(1)
    n_farm = farm.n_turbines

    def resid(x):
        calls[0] += 1
        err = model_powers(model, farm, fit_c, params_of(x)) / rated - target
        # the energy term: the mean error of the aligned farm's power, weighted as much as
        # all turbine residuals together, so that the fitted wake loss is FLORIS's
        energy = [energy_weight * np.sqrt(n_res / len(groups)) * err[g].mean() for g in groups]
        if w_steer <= 0.0 or not yawed.size:
            return np.concatenate([err.ravel(), energy])
        p = err + target
        gain = p[yawed].sum(1) - p[partner].sum(1)
        steer = w_steer * np.sqrt(n_res / yawed.size) * (gain - gain_target) / n_farm
        return np.concatenate([err.ravel(), energy, steer])

    lo = [BOUNDS[k][0] for k in free]
    hi = [BOUNDS[k][1] for k in free]
    # the footprint makes the cost jump where a wake's edge crosses a rotor's: several
    # starts in kw, the lowest cost kept
    sol = None
    for kw0 in KW_STARTS:
        x0 = [kw0 if k == "kw" else START[k] for k in free]
        s = optimize.least_squares(resid, x0, bounds=(lo, hi), x_scale="jac",
                                   diff_step=1e-3, xtol=1e-10, ftol=1e-10, gtol=1e-10)
        if sol is None or s.cost < sol.cost:
            sol = s
        if "kw" not in free:
            break
    params = params_of(sol.x)
    err_held = model_powers(model, farm, held_c, params) / rated - held
    err_default = model_powers(model, farm, held_c, {**DEFAULT, **fixed}) / rated - held
    by_kind = {k: float(np.sqrt(np.mean(err_held[held_c.kind.to_numpy() == k] ** 2)))
               for k in ("aligned", "single", "multi") if (held_c.kind == k).any()}
    return FitResult(params=params, rms_fit=float(np.sqrt(np.mean(sol.fun[:n_res] ** 2))),
                     rms_held_out=float(np.sqrt(np.mean(err_held ** 2))),
                     rms_held_out_default=float(np.sqrt(np.mean(err_default ** 2))),
                     n_fit=len(fit_c), n_held_out=len(held_c), evaluations=calls[0],
                     seconds=time.perf_counter() - t0, by_kind=by_kind)


# ------------------------------------------------------------------ FLORIS as the truth
def floris_truth(fmodel, turbulence_intensity: float):
    """A truth for ``fit_parameters``: FLORIS's turbine powers (kW) of ``fmodel`` (a
    ``FlorisModel`` holding the farm, copied) at ``turbulence_intensity`` (fraction)."""
    from .floris import quiet

    fm = fmodel.copy()

    def truth(wd, ws, yaw):
        with quiet():
            fm.set(wind_directions=np.mod(wd, 360.0), wind_speeds=ws,
                   turbulence_intensities=np.full(np.size(wd), float(turbulence_intensity)),
                   yaw_angles=np.asarray(yaw, float))
            fm.run()
            return np.asarray(fm.get_turbine_powers(), float) / 1e3
    return truth


def free_stream_farm(farm):
    """The farm's turbines in a row 1,000 rotor diameters apart across the x axis: no wake
    ever reaches another rotor, so its powers are each turbine's free-stream power."""
    from ..wake.farm import WindFarm

    n = farm.n_turbines
    far = 1000.0 * farm.diameter_m
    return WindFarm(np.zeros(n), far * np.arange(n), farm.diameter_m, farm.names,
                    list(farm.turbines) if farm.has_turbines else None)


def model_wake_loss(model, farm, params: dict, cond: pd.DataFrame) -> float:
    """Zero-yaw wake loss (%, 1 - farm power / free-stream power, summed over ``cond``'s
    aligned rows with equal weight) of the model with ``params``."""
    c = cond[cond.kind == "aligned"]
    wd, ws, yaw = _arrays(c)
    p_model = model_powers(model, farm, c, params).sum()
    p_free = model.turbine_powers(free_stream_farm(farm), np.full(wd.size, 270.0), ws, yaw,
                                  params["kw"], params["sigma0"]).sum()
    return float(100.0 * (1.0 - p_model / p_free))


def floris_wake_loss(fmodel, cond: pd.DataFrame, turbulence_intensity: float) -> float:
    """The same wake loss (%) of FLORIS (``fmodel`` against its copy without wakes)."""
    from .floris import free_stream_floris

    wd, ws, yaw = _arrays(cond[cond.kind == "aligned"])
    p_fl = floris_truth(fmodel, turbulence_intensity)(wd, ws, yaw).sum()
    p_free = floris_truth(free_stream_floris(fmodel), turbulence_intensity)(wd, ws, yaw).sum()
    return float(100.0 * (1.0 - p_fl / p_free))


def wake_losses(model, farm, fmodel, params: dict, cond: pd.DataFrame,
                turbulence_intensity: float) -> dict:
    """``{"model": model_wake_loss, "floris": floris_wake_loss}`` (%) over ``cond``."""
    return {"model": model_wake_loss(model, farm, params, cond),
            "floris": floris_wake_loss(fmodel, cond, turbulence_intensity)}


def steering_check(model, farm, fmodel, params: dict, cond: pd.DataFrame,
                   turbulence_intensity: float, yaw_bounds_deg=(-25.0, 25.0),
                   max_conditions: int = 24) -> pd.DataFrame:
    """The fitted model's own optimum (IPOPT, deterministic) in ``cond``'s aligned
    conditions where a wake reaches a rotor (at most ``max_conditions``, the ones with the
    largest FLORIS wake loss), beside FLORIS's realised gain at the same set-points.

    One row per condition: direction, speed, ``model_gain_pct`` (the model's predicted farm
    gain over aligned), ``floris_gain_pct`` (FLORIS's, at those set-points)."""
    from ..control.setpoints import solve_setpoints

    c = cond[cond.kind == "aligned"].reset_index(drop=True)
    wd, ws, yaw0 = _arrays(c)
    truth = floris_truth(fmodel, turbulence_intensity)
    p0_fl = truth(wd, ws, yaw0)
    loss = 1.0 - p0_fl.sum(1) / p0_fl.max(1) / farm.n_turbines
    pick = np.argsort(-loss)[:max_conditions]
    pick = pick[loss[pick] > 1e-3]
    rows = []
    ys = []
    planner = model.with_options(deflection_gain=params["deflection_gain"])
    for i in pick:
        res = solve_setpoints(planner, farm, float(wd[i]), float(ws[i]), params["kw"],
                              params["sigma0"], yaw_bounds_deg=yaw_bounds_deg)
        ys.append(np.asarray(res.yaw_deg, float))
        p_opt = model.turbine_powers(farm, wd[i], ws[i], ys[-1], params["kw"], params["sigma0"],
                                     deflection_gain=params["deflection_gain"]).sum()
        p_al = model.turbine_powers(farm, wd[i], ws[i], np.zeros(farm.n_turbines),
                                    params["kw"], params["sigma0"],
                                    deflection_gain=params["deflection_gain"]).sum()
        rows.append(dict(wind_direction_deg=float(wd[i]), wind_speed_ms=float(ws[i]),
                         model_gain_pct=100.0 * (p_opt / p_al - 1.0),
                         floris_aligned_kw=float(p0_fl[i].sum())))
    if not rows:
        return pd.DataFrame(columns=["wind_direction_deg", "wind_speed_ms", "model_gain_pct",
                                     "floris_gain_pct"])
    df = pd.DataFrame(rows)
    p_fl = truth(df.wind_direction_deg.to_numpy(), df.wind_speed_ms.to_numpy(), np.vstack(ys))
    df["floris_gain_pct"] = 100.0 * (p_fl.sum(1) / df.floris_aligned_kw - 1.0)
    df["yaw_deg"] = [list(np.round(y, 3)) for y in ys]
    return df.drop(columns="floris_aligned_kw")


# ------------------------------------------------------------------ a FLORIS farm's fit
@dataclass
class FlorisFit:
    """The fit of the model to a FLORIS farm at one or more turbulence intensities.

    ``table``: one row per TI (``turbulence_intensity``, the fitted ``kw``, ``sigma0``,
    ``deflection_gain``, ``rms_fit``, ``rms_held_out``, ``rms_held_out_default`` (fractions
    of rated power), ``wake_loss_model_pct``, ``wake_loss_floris_pct``,
    ``wake_loss_default_pct`` (held-out aligned conditions), the steering check's
    ``steering_model_gain_pct`` and ``steering_floris_gain_pct`` (mean over its conditions)
    and ``seconds``); ``steering``: the steering check's rows with their TI; ``design``,
    ``model_options``: what determined it."""

    table: pd.DataFrame
    steering: pd.DataFrame
    design: FitDesign
    model_options: dict

    def at(self, turbulence_intensity: float) -> dict:
        """The fitted ``kw``, ``sigma0``, ``deflection_gain`` at a TI (fraction): linear
        between the fitted TIs, the nearest one's outside them."""
        t = self.table.sort_values("turbulence_intensity")
        x = t.turbulence_intensity.to_numpy(float)
        return {k: float(np.interp(float(turbulence_intensity), x, t[k].to_numpy(float)))
                for k in FIT_KEYS}


def fit_floris(fmodel, model, farm, turbulence_intensities, design: FitDesign = FitDesign(),
               steering_conditions: int = 12) -> FlorisFit:
    """Fit ``model`` on ``farm`` to the FLORIS model ``fmodel`` (holding the same farm) at
    each of ``turbulence_intensities`` (fractions), with the held-out report of the module's
    description."""
    rows, steer = [], []
    held = design_conditions(farm, design, held_out=True)
    for ti in turbulence_intensities:
        ti = float(ti)
        if not 0.0 < ti < 1.0:
            raise ValueError(f"turbulence intensity must lie in (0, 1), got {ti}")
        t0 = time.perf_counter()
        res = fit_parameters(model, farm, floris_truth(fmodel, ti), design)
        loss = {"model": model_wake_loss(model, farm, res.params, held),
                "floris": floris_wake_loss(fmodel, held, ti)}       # FLORIS's once per TI
        loss0 = {"model": model_wake_loss(model, farm, DEFAULT, held)}
        sc = steering_check(model, farm, fmodel, res.params, held, ti,
                            max_conditions=steering_conditions)
        steer.append(sc.assign(turbulence_intensity=ti))
        rows.append(dict(turbulence_intensity=ti, **res.params, rms_fit=res.rms_fit,
                         rms_held_out=res.rms_held_out,
                         rms_held_out_default=res.rms_held_out_default,
                         **{f"rms_held_out_{k}": v for k, v in res.by_kind.items()},
                         wake_loss_model_pct=loss["model"], wake_loss_floris_pct=loss["floris"],
                         wake_loss_default_pct=loss0["model"],
                         steering_model_gain_pct=float(sc.model_gain_pct.mean())
                         if len(sc) else 0.0,
                         steering_floris_gain_pct=float(sc.floris_gain_pct.mean())
                         if len(sc) else 0.0,
                         n_fit=res.n_fit, n_held_out=res.n_held_out,
                         evaluations=res.evaluations, seconds=time.perf_counter() - t0))
    return FlorisFit(pd.DataFrame(rows), pd.concat(steer, ignore_index=True), design,
                     model.options())


def fit_markdown(fit: FlorisFit, source: str) -> str:
    """The fit's report (``fit.md``): parameters and errors per TI, and what they mean."""
    from .._util.mdtable import md_table

    t = fit.table
    lines = [f"# The model fitted to {source}", "",
             "Least squares on FLORIS's own turbine powers (a fraction of rated power) over "
             f"{int(t.n_fit.iloc[0])} designed conditions per turbulence intensity: aligned "
             f"operation every {fit.design.direction_step_deg:g} deg at speeds "
             f"across the thrust curve, each waking turbine yawed alone to "
             f"+-{fit.design.yaw_deg:g} deg, and all of them at once (seeded draws, seed "
             f"{fit.design.seed}); plus the mean aligned error at each speed, so that the "
             "fitted wake loss is FLORIS's, and (weight "
             f"{STEERING_WEIGHT:g}) the error of each yawed condition's farm power change "
             "from aligned, so that the fitted steering earns what FLORIS's does. Errors on "
             f"{int(t.n_held_out.iloc[0])} held-out conditions (directions halfway between, "
             "speeds between the fit's): nothing of them entered the fit.", ""]
    cols = {"turbulence_intensity": "TI", "kw": "kw", "sigma0": "sigma0 (D)",
            "deflection_gain": "steering gain", "rms_held_out": "rms held out (of rated)",
            "rms_held_out_default": "rms held out, default 0.05/0.25/1",
            "wake_loss_model_pct": "wake loss, model (%)",
            "wake_loss_floris_pct": "wake loss, FLORIS (%)",
            "wake_loss_default_pct": "wake loss, default (%)",
            "steering_model_gain_pct": "steering: model's gain (%)",
            "steering_floris_gain_pct": "steering: FLORIS's gain (%)", "seconds": "s"}
    lines.append(md_table(t[list(cols)].rename(columns=cols), floatfmt="{:.4g}"))
    lines += ["", "The steering columns: in the held-out aligned conditions with the largest "
              "FLORIS wake loss, the fitted model's own optimum (IPOPT, bounds +-25 deg); the "
              "mean of the gain it predicts and of the gain FLORIS realises at the same "
              "set-points (`steering_check.csv`)."]
    return "\n".join(lines) + "\n"


def write_fit(fit: FlorisFit, folder, source: str) -> None:
    """``fit.json`` (what a table reads), ``fit.csv``, ``steering_check.csv`` and
    ``fit.md`` in ``folder``."""
    import json
    from dataclasses import asdict
    from pathlib import Path

    folder = Path(folder)
    fit.table.to_csv(folder / "fit.csv", index=False)
    fit.steering.to_csv(folder / "steering_check.csv", index=False)
    rec = {"source": source, "design": asdict(fit.design), "model": fit.model_options,
           "steering_weight": STEERING_WEIGHT,
           "fits": fit.table.to_dict(orient="records")}
    (folder / "fit.json").write_text(json.dumps(rec, indent=2, default=float) + "\n")
    (folder / "fit.md").write_text(fit_markdown(fit, source))
