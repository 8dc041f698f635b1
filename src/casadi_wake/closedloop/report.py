"""The closed-loop study's summary: Table 2/3 analogues, paired differences, readings
generated from the numbers, and the plant set-up they were measured on."""

from __future__ import annotations

import numpy as np
import pandas as pd

PAPER_ALIGNED_EFFICIENCY = (0.84, 0.87)   # the paper's LES, aligned control (its Table 3)


def _fmt_p(p) -> str:
    return "–" if not np.isfinite(p) else (f"{p:.3f}" if p >= 0.001 else f"{p:.1e}")


def summary_markdown(er, rob, runs, paired, setup, hours, seeds, wall) -> str:
    periods = sorted(er.period_min.unique())
    lines = ["# Closed-loop wake steering on the LES layout", "",
             f"{hours:g} h of 1-s inflow per seed, {len(seeds)} seeds ({list(seeds)}), "
             f"reference turbine R aligned. Wall time {wall:.0f} s.", "",
             "## Set-up", "",
             f"- Plant: {setup['plant']}.",
             f"- Controllers' model: the lifting-line model with yaw loss cos^"
             f"{setup['controller_power_exponent']:g} (plant's true exponent "
             f"{setup['plant_yaw_loss_exponent']:g}: "
             + ("the same, a deliberate choice: the operator knows its turbine's yaw loss; the "
                "structural error left is the wake model)" if np.isclose(
                    setup['controller_power_exponent'], setup['plant_yaw_loss_exponent'])
                else "a deliberate mismatch)") + ".",
             f"- Actuation: {setup['actuation']}; every controller's direction scenarios "
             "describe that actuation (a direction deviation also shifts the misalignment).",
             f"- Wake transport: " + ("advection delay on (a downstream turbine sees upstream "
                                     "yaw changes x'D/U later)" if setup["advection_delay"]
                                     else "instantaneous (no advection delay)") + ".",
             f"- Inflow turbulence intensity {100 * setup['inflow_turbulence_intensity']:.0f} %.",
             "- Tests: differences between controllers are paired (same seed, same T): mean "
             "with a 95 % Student-t interval over seeds, paired t-test and Wilcoxon signed-rank "
             "p-values (scipy).", ""]
    al = er[er.controller == "aligned"]
    if len(al):
        lo, hi = PAPER_ALIGNED_EFFICIENCY
        lines += [f"Aligned farm efficiency (E_r of the aligned controller): "
                  f"{al.energy_ratio_mean.min():.3f}–{al.energy_ratio_mean.max():.3f} over T "
                  f"(the paper's LES: {lo:.2f}–{hi:.2f}).", ""]
    lines += ["## Energy ratio E_r (Table 3 analogue; mean ± sd over seeds)", "",
              "| controller | " + " | ".join(f"T = {p:g} min" for p in periods) + " |",
              "|---|" + "---|" * len(periods)]
    for kind, g in er.groupby("controller", sort=False):
        cells = []
        for r in g.sort_values("period_min").itertuples():
            sd = "" if np.isnan(r.energy_ratio_sd) else f" ± {r.energy_ratio_sd:.4f}"
            cells.append(f"{r.energy_ratio_mean:.4f}{sd}")
        lines.append(f"| {kind} | " + " | ".join(cells) + " |")
    above = er[er.energy_ratio_mean > 1.0]
    if len(above):
        lines += ["", f"**Warning: E_r above 1** ({', '.join(sorted(set(above.controller)))}): "
                  "the waked turbines made more energy than the reference turbine R, which no "
                  "wake model does in steady flow; over short runs the inflow's own speed "
                  "fluctuations at R dominate E_r. Simulate longer (hours) or more seeds "
                  "before reading these ratios."]
    lines += ["", "## Paired differences of E_r (% of the second controller's E_r)", ""]
    if paired.empty:
        lines.append("Not applicable: no controller pair ran on the same inflow.")
    else:
        lines += ["| T (min) | controller | versus | mean | 95 % CI | t-test p | Wilcoxon p | "
                  "seeds |", "|---|---|---|---|---|---|---|---|"]
        for r in paired.itertuples():
            ci = ("–" if not np.isfinite(r.diff_pct_ci_low) else
                  f"[{r.diff_pct_ci_low:+.3f}, {r.diff_pct_ci_high:+.3f}]")
            lines.append(f"| {r.period_min:g} | {r.controller} | {r.versus} | "
                         f"{r.diff_pct_mean:+.3f} | {ci} | {_fmt_p(r.diff_pct_t_pvalue)} | "
                         f"{_fmt_p(r.diff_pct_wilcoxon_pvalue)} | {r.n_seeds} |")
    lines += ["", "## Set-point robustness Δγ_s between update periods (Table 2 analogue, deg²)",
              ""]
    if rob.empty:
        lines.append("Not applicable: Δγ_s compares two update periods; this run has one.")
    else:
        lines += ["| controller | " + " | ".join(rob.periods.unique()) + " |",
                  "|---|" + "---|" * rob.periods.nunique()]
        for kind, g in rob.groupby("controller", sort=False):
            cells = [f"{r.dgamma_deg2_mean:.1f}" + ("" if np.isnan(r.dgamma_deg2_sd)
                                                     else f" ± {r.dgamma_deg2_sd:.1f}")
                     for r in g.itertuples()]
            lines.append(f"| {kind} | " + " | ".join(cells) + " |")
    lines += ["", "## Yaw activity", "",
              "| controller | T (min) | travel per turbine (deg) | time at the rate limit |",
              "|---|---|---|---|"]
    for r in er.itertuples():
        lines.append(f"| {r.controller} | {r.period_min:g} | {r.travel_deg:.0f} | "
                     f"{100 * r.saturation:.2f} % |")
    lines += ["", "## Reading (generated from the numbers)", "", *reading(rob, paired), "",
              "Δγ_s averages the 8 non-reference turbines (the paper used turbines 1-6); the "
              "paper's Table 2 has 11.8-13.9 (deterministic), 8.5-9.9 (stochastic conditions) "
              "and 6.9-8.0 deg² (conditions and parameters), and its LES showed no significant "
              "E_r difference because the aligned baseline's efficiency varied by about 20 %. "
              "The plant here is a steady wake model under a synthetic inflow, so its power "
              "varies far less than an LES of a convective boundary layer."]
    return "\n".join(lines) + "\n"


#: Paired seeds below which the summary claims no significance (the paired t-test decides
#: from here on; the Wilcoxon p, reported beside it, cannot fall below 0.05 before 6 seeds):
#: with 2-4 seeds the t-test's normality is an assumption nothing checks, and one degree of
#: freedom turns a lucky pair into "p = 0.049".
MIN_SEEDS_FOR_SIGNIFICANCE = 5


def reading(rob: pd.DataFrame, paired: pd.DataFrame) -> list[str]:
    """Orderings and significance statements derived from the tables."""
    out = []
    if rob.empty or rob.dgamma_deg2_mean.isna().all():
        out.append("- Set-point robustness Δγ_s: not applicable (it compares the set-points of "
                   "two update periods over their common update times; this run has "
                   + ("a single update period" if rob.empty else
                      "no common update time, i.e. runs shorter than the longer period")
                   + ").")
    else:
        mean_rob = rob.groupby("controller", sort=False).dgamma_deg2_mean.mean().sort_values()
        order = " < ".join(f"{k} ({v:.1f})" for k, v in mean_rob.items())
        out.append(f"- Set-point robustness to T (mean Δγ_s over the period pairs, deg²): "
                   f"{order}. " + ("Accounting for parameter uncertainty makes the set-points "
                                   "the most robust to the update period, as in the paper."
                                   if mean_rob.index[0] == "stochastic_parameters" else
                                   "The paper's ordering is not reproduced."))
    for r in paired.itertuples():
        if not np.isfinite(r.diff_pct_ci_low):
            continue
        head = (f"- T = {r.period_min:g} min, `{r.controller}` vs `{r.versus}`: "
                f"{r.diff_pct_mean:+.3f} % [{r.diff_pct_ci_low:+.3f}, "
                f"{r.diff_pct_ci_high:+.3f}], p = {_fmt_p(r.diff_pct_t_pvalue)}: ")
        if r.n_seeds < MIN_SEEDS_FOR_SIGNIFICANCE:
            out.append(head + f"no significance claimed from {r.n_seeds} seeds (it needs at "
                       f"least {MIN_SEEDS_FOR_SIGNIFICANCE}: with fewer, the t-test's "
                       f"normality and the Wilcoxon test's resolution do not hold).")
            continue
        sig = r.diff_pct_t_pvalue < 0.05
        out.append(head + ("significant at 5 %." if sig else "not significant at 5 %."))
    return out
