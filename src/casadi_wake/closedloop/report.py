"""The closed-loop study's summary: Table 2/3 analogues, paired differences, readings
generated from the numbers, and the plant set-up they were measured on."""

from __future__ import annotations

import numpy as np

PAPER_ALIGNED_EFFICIENCY = (0.84, 0.87)   # the paper's LES, aligned control (its Table 3)


def _fmt_p(p) -> str:
    return "–" if not np.isfinite(p) else (f"{p:.3f}" if p >= 0.001 else f"{p:.1e}")


HEADLINE = "stochastic_parameters"


def _ci(r) -> str:
    return ("–" if not np.isfinite(r.diff_pct_ci_low) else
            f"[{r.diff_pct_ci_low:+.3f}, {r.diff_pct_ci_high:+.3f}]")


def _cell(r) -> str:
    return f"{r.diff_pct_mean:+.3f} {_ci(r)}"


def summary_markdown(er, rob, runs, paired, setups, hours, seeds, wall, updates=None,
                     previous=None) -> str:
    from .analysis import prediction_skill

    combos = list(dict.fromkeys(zip(runs.plant, runs.turbulence_intensity)))
    periods = sorted(runs.period_min.unique())
    first = next(iter(setups.values()))
    lines = ["# Closed-loop wake steering on the LES layout", "",
             f"{hours:g} h of 1-s inflow per seed, {len(seeds)} seeds ({list(seeds)}) in every "
             f"plant and turbulence intensity, reference turbine R aligned under every "
             f"controller. Wall time {wall:.0f} s ({wall / 60:.1f} min) for "
             f"{len(combos)} plant x TI set-ups, {runs.controller.nunique()} controllers, "
             f"{len(periods)} update period(s)" + _cache_note(runs) + ".", "",
             "## Set-up", ""]
    for (p, ti), st in setups.items():
        lines.append(f"- Plant `{p}` at TI {100 * ti:.0f} %: {st['plant']}.")
    lines += [f"- Controllers' model: the lifting-line model with yaw loss cos^"
              f"{first['controller_power_exponent']:g} (the plant turbine's: the operator "
              "knows its turbine's yaw loss; the structural error left is the wake model).",
              f"- Actuation: {first['actuation']}; every controller's direction scenarios "
              "describe that actuation (a direction deviation also shifts the misalignment).",
              "- Wake transport: " + ("advection delay on" if first["advection_delay"] else
                                      "instantaneous (no advection delay)") + ".",
              "- Estimation (`deterministic`, `stochastic_*`): an ensemble filter over time of "
              "kw, sigma0 and the steering response (deflection gain), random-walk drift "
              "between windows; it eats each waked turbine's power over the mean "
              "aligned-equivalent power of the turbines the model sees unwaked, predicted "
              "over the same direction nodes the optimiser plans with.",
              "- `stochastic_*` plan over the next window: the last window's direction "
              "deviations widened by the persistence error of the window-mean direction.",
              *_peer_lines(set(runs.controller)),
              "- Metric (headline): energy of the 8 non-reference turbines, paired against "
              "`aligned` on the same inflow (same seed); E_r (divided by R's energy) is kept "
              "beside it. Intervals: 95 % Student-t over seeds; paired t and Wilcoxon "
              "p-values in `paired.csv`.", ""]
    e = paired[(paired.metric == "energy")] if len(paired) else paired
    for period in periods:
        lines += [f"## Gain over aligned, non-reference energy (%), T = {period:g} min", "",
                  "| plant | TI | " + " | ".join(
                      k for k in dict.fromkeys(runs.controller) if k != "aligned") + " |",
                  "|---|---|" + "---|" * (runs.controller.nunique() - 1)]
        for p, ti in combos:
            cells = []
            for k in dict.fromkeys(runs.controller):
                if k == "aligned":
                    continue
                row = e[(e.plant == p) & (e.turbulence_intensity == ti)
                        & (e.period_min == period) & (e.controller == k) & (e.versus == "aligned")]
                cells.append(_cell(next(row.itertuples())) if len(row) else "–")
            lines.append(f"| {p} | {100 * ti:.0f} % | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["## Judgement of the headline controller (`stochastic_parameters`)", "",
              *judgement(e, combos, min(periods)), ""]
    if updates is not None and len(updates):
        skill = prediction_skill(updates)
        lines += ["## Predicted against realised gain per update", "",
                  "The model's expected gain of each update's set-points (over the scenarios it "
                  "planned with) against the gain the plant realised in the window that "
                  "followed, versus aligned on the same inflow (`updates.csv`, "
                  "`predicted_vs_realised.png`; the filter's parameters: "
                  "`filter_trajectory.png`).", "",
                  "| plant | TI | T (min) | controller | updates | predicted (%) | realised (%) | "
                  "correlation | solves not succeeded |", "|---|---|---|---|---|---|---|---|---|"]
        for r in skill.itertuples():
            lines.append(f"| {r.plant} | {100 * r.turbulence_intensity:.0f} % | "
                         f"{r.period_min:g} | {r.controller} | {r.updates} | "
                         f"{r.predicted_mean_pct:+.2f} | {r.realised_mean_pct:+.2f} | "
                         f"{r.correlation:+.2f} | {r.not_succeeded} |")
        lines.append("")
    lines += ["## Paired differences (% of the second controller's value)", "",
              "| plant | TI | metric | T (min) | controller | versus | mean | 95 % CI | "
              "t-test p | seeds |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in paired.itertuples():
        lines.append(f"| {r.plant} | {100 * r.turbulence_intensity:.0f} % | {r.metric} | "
                     f"{r.period_min:g} | {r.controller} | {r.versus} | {r.diff_pct_mean:+.3f} | "
                     f"{_ci(r)} | {_fmt_p(r.diff_pct_t_pvalue)} | {r.n_seeds} |")
    lines += ["", "## Energy ratio E_r (Table 3 analogue; mean ± sd over seeds)", "",
              "| plant | TI | controller | " + " | ".join(f"T = {p:g} min" for p in periods)
              + " |", "|---|---|---|" + "---|" * len(periods)]
    for (p, ti, kind), g in er.groupby(["plant", "turbulence_intensity", "controller"],
                                       sort=False):
        cells = []
        for r in g.sort_values("period_min").itertuples():
            sd = "" if np.isnan(r.energy_ratio_sd) else f" ± {r.energy_ratio_sd:.4f}"
            cells.append(f"{r.energy_ratio_mean:.4f}{sd}")
        lines.append(f"| {p} | {100 * ti:.0f} % | {kind} | " + " | ".join(cells) + " |")
    al = er[er.controller == "aligned"]
    if len(al):
        lo, hi = PAPER_ALIGNED_EFFICIENCY
        lines += ["", f"Aligned farm efficiency E_r: {al.energy_ratio_mean.min():.3f}–"
                  f"{al.energy_ratio_mean.max():.3f} (the paper's LES: {lo:.2f}–{hi:.2f})."]
    lines += ["", "## Set-point robustness Δγ_s between update periods (Table 2 analogue, deg²)",
              ""]
    if rob.empty:
        lines.append("Not applicable: Δγ_s compares two update periods; this run has one.")
    else:
        lines += ["| plant | TI | controller | " + " | ".join(rob.periods.unique()) + " |",
                  "|---|---|---|" + "---|" * rob.periods.nunique()]
        for (p, ti, kind), g in rob.groupby(["plant", "turbulence_intensity", "controller"],
                                            sort=False):
            cells = [f"{r.dgamma_deg2_mean:.1f}" + ("" if np.isnan(r.dgamma_deg2_sd)
                                                     else f" ± {r.dgamma_deg2_sd:.1f}")
                     for r in g.itertuples()]
            lines.append(f"| {p} | {100 * ti:.0f} % | {kind} | " + " | ".join(cells) + " |")
    lines += ["", "## Yaw activity", "",
              "| plant | TI | controller | T (min) | travel per turbine (deg) | time at the rate "
              "limit |", "|---|---|---|---|---|---|"]
    for r in er.itertuples():
        lines.append(f"| {r.plant} | {100 * r.turbulence_intensity:.0f} % | {r.controller} | "
                     f"{r.period_min:g} | {r.travel_deg:.0f} | {100 * r.saturation:.2f} % |")
    lines += ["", "## What changed against the run this one replaced", "",
              *changes(paired, previous)]
    return "\n".join(lines) + "\n"


def _peer_lines(kinds) -> list[str]:
    out = []
    if "floris_table" in kinds:
        out.append("- `floris_table`: FLORIS's UncertainFlorisModel (wd_std = the inflow's 10-min "
                   "spread of the farm-mean direction) + YawOptimizationSR on FLORIS's GCH "
                   "defaults at the plant's TI, read with hycon-style hysteresis zones (8 deg); "
                   "on the GCH plant it runs the plant's own model (a home advantage), on "
                   "`floris-cc` neither controller's model is the plant.")
    if "oracle" in kinds:
        out.append("- `oracle`: set-points optimised in the plant itself over the next "
                   "window's actual inflow (clairvoyant; the upper bound).")
    return out


def _row(e, p, ti, period, a, b):
    if e.empty:                      # one controller alone: nothing is paired
        return None
    g = e[(e.plant == p) & (e.turbulence_intensity == ti) & (e.period_min == period)
          & (e.controller == a) & (e.versus == b)]
    return next(g.itertuples()) if len(g) else None


def judgement(e, combos, period) -> list[str]:
    """The issue's tests of the headline controller, each said plainly as met or not."""
    out = []
    for p, ti in combos:
        sp = _row(e, p, ti, period, HEADLINE, "aligned")
        if sp is None:
            continue
        head = f"- `{p}`, TI {100 * ti:.0f} %: {HEADLINE} vs aligned {_cell(sp)}"
        if sp.n_seeds < MIN_SEEDS_FOR_SIGNIFICANCE:
            out.append(head + f" ({sp.n_seeds} seeds: no significance claimed).")
            continue
        if ti <= 0.07:
            test = ("significantly above aligned: met" if sp.diff_pct_ci_low > 0 else
                    "significantly above aligned: **not met**")
        elif ti <= 0.12:
            test = ("above aligned in mean: met" if sp.diff_pct_mean > 0 else
                    "above aligned in mean: **not met**")
        else:
            test = ("not significantly below aligned: met" if sp.diff_pct_ci_high >= 0 else
                    "not significantly below aligned: **not met**")
        orc = _row(e, p, ti, period, "oracle", "aligned")
        if orc is not None and orc.diff_pct_mean > 0:
            frac = sp.diff_pct_mean / orc.diff_pct_mean
            test += (f"; oracle {_cell(orc)}, so {frac:.0%} of the oracle's gain "
                     + ("(at least half: met)" if frac >= 0.5 else "(at least half: **not "
                                                                     "met**)"))
        ft = _row(e, p, ti, period, HEADLINE, "floris_table")
        if ft is not None:
            test += (f"; vs floris_table {_cell(ft)} (lower end above −0.1: "
                     + ("met" if ft.diff_pct_ci_low > -0.1 else "**not met**") + ")")
        out.append(head + ": " + test + ".")
    return out or ["- Not applicable: the headline controller did not run against aligned."]


def changes(paired, previous) -> list[str]:
    """The headline rows against the same rows of the run this one replaced (read from its
    own ``paired.csv`` and ``metadata.json`` before the new run was written)."""
    if previous is None:
        return ["No earlier run in this folder."]
    old = previous["paired"]
    meta = previous.get("metadata", {})
    rev = str(meta.get("git_revision", "?"))[:10]
    cfg = meta.get("config", {})
    plants = cfg.get("plants", [cfg.get("plant", "floris")])
    tis = cfg.get("turbulence_intensities",
                  [cfg.get("inflow", {}).get("turbulence_intensity", np.nan)])
    out = [f"The replaced run: git {rev}, plants {', '.join(map(str, plants))}, turbulence "
           f"{', '.join(f'{100 * t:.0f} %' for t in tis)}, "
           f"{len(meta.get('seeds', {}).get('inflow', []))} seeds.", ""]
    if "metric" not in old:
        old = old.assign(metric="energy_ratio")
    for col in ("plant", "turbulence_intensity"):
        if col not in old:
            old[col] = cfg.get("plant", "floris") if col == "plant" else cfg.get(
                "inflow", {}).get("turbulence_intensity", np.nan)
    keys = ["plant", "turbulence_intensity", "metric", "period_min", "controller", "versus"]
    m = paired.merge(old[keys + ["diff_pct_mean"]], on=keys, how="inner", suffixes=("", "_old"))
    if m.empty:
        return out + ["No row of this run has a counterpart in the replaced run (other plants, "
                      "turbulence, metrics or controllers)."]
    out += ["| plant | TI | metric | T (min) | controller | versus | before | now |",
            "|---|---|---|---|---|---|---|---|"]
    for r in m.itertuples():
        out.append(f"| {r.plant} | {100 * r.turbulence_intensity:.0f} % | {r.metric} | "
                   f"{r.period_min:g} | {r.controller} | {r.versus} | {r.diff_pct_mean_old:+.3f} | "
                   f"{r.diff_pct_mean:+.3f} |")
    return out


#: Paired seeds below which the summary claims no significance (the paired t-test decides
#: from here on; the Wilcoxon p, reported beside it, cannot fall below 0.05 before 6 seeds):
#: with 2-4 seeds the t-test's normality is an assumption nothing checks, and one degree of
#: freedom turns a lucky pair into "p = 0.049".
MIN_SEEDS_FOR_SIGNIFICANCE = 5


def _cache_note(runs) -> str:
    """How many runs a peer cache gave the study (their time is not in its wall time)."""
    n = int(runs.from_peer_cache.sum()) if "from_peer_cache" in runs else 0
    if not n:
        return ""
    kinds = ", ".join(sorted(runs[runs.from_peer_cache].controller.unique()))
    return (f"; {n} of {len(runs)} runs ({kinds}) reused from the peer cache, their "
            f"original compute {runs[runs.from_peer_cache].wall_time_s.sum() / 60:.1f} "
            "min not in this wall time (identical set-up, code and versions)")
