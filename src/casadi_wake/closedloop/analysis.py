"""Per-update diagnostics of a closed-loop study: what each update promised, what it earned.

For every update of a steering controller the model-predicted gain of its set-points over
aligned operation (non-reference turbines, over the scenarios it planned with) is set beside
the realised gain: the controller's non-reference energy in the window that followed over
the aligned controller's in the same window of the same inflow (same plant, turbulence, seed
and update period). Their correlation is the check that the estimator eats signal, not
noise.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

COLUMNS = ["plant", "turbulence_intensity", "seed", "period_min", "controller", "step",
           "time_s", "predicted_gain_pct", "realised_gain_pct", "kw", "sigma0",
           "deflection_gain", "kw_sd_log", "sigma0_sd_log", "gain_sd_log", "status",
           "n_observations"]


def update_table(results: dict) -> pd.DataFrame:
    """One row per update of every controller that solves (``results`` keyed by ``(plant,
    ti, seed, period, kind)``); realised gains in percent against ``aligned``."""
    rows = []
    for (plant, ti, seed, period, kind), res in results.items():
        aligned = results.get((plant, ti, seed, period, "aligned"))
        if kind == "aligned":
            continue
        n_t = res.power_tn.shape[0]
        step_s = int(round(period * 60))
        for h, t0 in zip(res.history, res.update_time_s):
            a, b = int(t0), min(int(t0) + step_s, n_t)
            realised = np.nan
            if aligned is not None:
                e_a = aligned.energy(a, b)
                realised = 100 * (res.energy(a, b) / e_a - 1) if e_a > 0 else np.nan
            pg = h.get("predicted_gain", np.nan)
            rows.append(dict(plant=plant, turbulence_intensity=ti, seed=seed, period_min=period,
                             controller=kind, step=h["step"], time_s=float(t0),
                             predicted_gain_pct=100 * pg if np.isfinite(pg) else np.nan,
                             realised_gain_pct=realised, kw=h.get("kw", np.nan),
                             sigma0=h.get("sigma0", np.nan),
                             deflection_gain=h.get("deflection_gain", np.nan),
                             kw_sd_log=h.get("kw_sd_log", np.nan),
                             sigma0_sd_log=h.get("sigma0_sd_log", np.nan),
                             gain_sd_log=h.get("gain_sd_log", np.nan),
                             status=h.get("status", ""),
                             n_observations=h.get("n_observations", 0)))
    df = pd.DataFrame(rows, columns=COLUMNS)
    numeric = [c for c in COLUMNS if c not in ("plant", "controller", "status")]
    return df.astype({c: float for c in numeric}) if df.empty else df   # typed when empty


def prediction_skill(updates: pd.DataFrame) -> pd.DataFrame:
    """Per plant, turbulence, period and solving controller: the number of updates, the mean
    predicted and realised gains (%) and their Pearson correlation (NaN with fewer than 3
    updates or no spread)."""
    rows = []
    solved = updates[np.isfinite(updates.predicted_gain_pct)]
    for key, g in solved.groupby(["plant", "turbulence_intensity", "period_min", "controller"],
                                 sort=False):
        g = g[np.isfinite(g.realised_gain_pct)]
        r = np.nan
        if len(g) >= 3 and g.predicted_gain_pct.std() > 0 and g.realised_gain_pct.std() > 0:
            r = float(np.corrcoef(g.predicted_gain_pct, g.realised_gain_pct)[0, 1])
        rows.append(dict(zip(["plant", "turbulence_intensity", "period_min", "controller"], key),
                         updates=len(g), predicted_mean_pct=g.predicted_gain_pct.mean(),
                         realised_mean_pct=g.realised_gain_pct.mean(), correlation=r,
                         not_succeeded=int((~g.status.isin(["Solve_Succeeded",
                                                            "Solved_To_Acceptable_Level"])
                                            ).sum())))
    return pd.DataFrame(rows)
