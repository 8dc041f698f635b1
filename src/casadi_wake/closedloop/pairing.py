"""Paired differences between closed-loop controllers in the same inflow.

Two controllers are compared only on runs that share the plant, the turbulence intensity,
the inflow seed and the update period; the difference is in percent of the second
controller's value, summarised over seeds (mean, 95 % t-interval, paired t and Wilcoxon).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .._util.statistics import paired_summary

PAIRS = (("deterministic", "aligned"), ("stochastic_conditions", "aligned"),
         ("stochastic_parameters", "aligned"), ("floris_table", "aligned"),
         ("oracle", "aligned"), ("stochastic_conditions", "deterministic"),
         ("stochastic_parameters", "deterministic"),
         ("stochastic_parameters", "stochastic_conditions"),
         ("stochastic_parameters", "floris_table"), ("stochastic_parameters", "oracle"))
METRICS = {"energy": "energy of the non-reference turbines (the headline)",
           "energy_ratio": "E_r (divides by the reference turbine's energy)"}


def paired_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Paired differences between controllers in the same inflow (same plant, turbulence,
    seed and T), in percent of the second controller's value, for both metrics: mean, 95 %
    t-interval, paired t and Wilcoxon p-values over seeds."""
    rows = []
    runs = runs.assign(plant=runs.get("plant", "floris"),
                       turbulence_intensity=runs.get("turbulence_intensity", np.nan))
    idx = runs.set_index(["plant", "turbulence_intensity", "seed", "period_min", "controller"])
    for (plant, ti, period), g in runs.groupby(["plant", "turbulence_intensity", "period_min"],
                                               sort=False, dropna=False):
        for metric in METRICS:
            if metric not in runs:
                continue
            val = idx[metric]
            for a, b in PAIRS:
                seeds = [s for s in g.seed.unique() if (plant, ti, s, period, a) in val.index
                         and (plant, ti, s, period, b) in val.index]
                if not seeds:
                    continue
                d = [100 * (val[(plant, ti, s, period, a)] / val[(plant, ti, s, period, b)] - 1)
                     for s in seeds]
                rows.append(dict(plant=plant, turbulence_intensity=ti, metric=metric,
                                 period_min=period, controller=a, versus=b,
                                 **{f"diff_pct_{k}" if k not in ("n",) else "n_seeds": v
                                    for k, v in paired_summary(d).items()}))
    return pd.DataFrame(rows)
