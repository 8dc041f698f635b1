"""Calibrate the model's steering response on FLORIS-generated yawed data (issue 21).

    python studies/steering_calibration.py [--hours 96] [--out results/steering/seed0] [--overwrite]

A field campaign with toggled 10-min blocks (steering off / upstream turbines at 10, 20 or
25 deg, nacelle held) on the LES layout, run in FLORIS GCH at TI 6, 10 and 15 % on the
closed loop's turbulent inflow; every steered block also run aligned on the same seconds (its
counterfactual). The first two thirds of the blocks (in time) train, the last third tests.
Two fits per TI: **before** (``kw`` only, the steering response held at the model's 1) and
**after** (``kw`` and ``deflection_gain``). On the test blocks: the model-predicted against
FLORIS's realised steering gain, pooled (the ratio of their sums) and per block, and the
coverage of the 90 % predictive interval (the fit's parameter spread and the gain discrepancy
of its training blocks). The same steered test blocks are then run again at the set-points
each fit's model picks for them (``own_setpoints.csv``, ``own_setpoint_gains.csv``,
``own_setpoint_blocks.csv``): the gain a controller built on the fit promises against the gain
FLORIS gives. Writes ``summary.md``, ``gains.csv``, ``blocks.csv``, ``steering_gain.png`` and
``metadata.json`` besides.
"""

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from casadi_wake import LiftingLineModel, WindFarm
from casadi_wake.closedloop.inflow import InflowSpec, generate_inflow
from casadi_wake.closedloop.plant import FlorisPlant, floris_rotor_diameter
from casadi_wake.control.campaign import CAMPAIGN_BOUND_DEG, own_setpoint_gains
from casadi_wake.estimation.steering import (fit_steering, steering_campaign, steering_gains,
                                             steering_skill)
from casadi_wake.runs.metadata import write_metadata
from casadi_wake.runs.outputs import OutputSet

TIS = (0.06, 0.10, 0.15)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=96.0,
                    help="campaign length per TI (h); 12 h left the fit to block noise")
    ap.add_argument("--out", default="results/steering/seed0")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--overwrite", action="store_true")
    ap.add_argument("--quick", action="store_true", help="a smoke run: 1.5 h at TI 6 %%")
    args = ap.parse_args(argv)
    tis = (0.06,) if args.quick else TIS
    if args.quick:
        args.hours = 1.5
    farm = WindFarm.les_layout(floris_rotor_diameter())
    ref = farm.names.index("R")
    rows, gains_all, blocks_all, own_rows, own_all, own_blocks = [], [], [], [], [], []
    with OutputSet(Path(args.out), "steering-calibration", overwrite=args.overwrite,
                   resumable=False) as work:
        for ti in tis:
            plant = FlorisPlant(farm, ti)
            model = LiftingLineModel(power_exponent=plant.yaw_loss_exponent,
                                     negative_kw="allow")
            spec = InflowSpec(duration_s=int(args.hours * 3600), turbulence_intensity=ti)
            inflow = generate_inflow(farm, spec, args.seed + int(round(1000 * ti)))
            blocks = steering_campaign(plant, farm, inflow, ref, seed=args.seed)
            cut = int(round(2 * len(blocks) / 3))
            train, test = blocks.iloc[:cut], blocks.iloc[cut:]
            blocks_all.append(blocks.assign(turbulence_intensity=ti,
                                            part=np.where(blocks.index < cut, "train", "test")))
            for label, fit_gain in (("before", False), ("after", True)):
                fit = fit_steering(model, farm, train, ref, fit_gain=fit_gain)
                g = steering_gains(model, farm, test, ref, fit)
                sk = steering_skill(g, fit.gain_discrepancy_sd)
                gains_all.append(g.assign(turbulence_intensity=ti, fit=label))
                rows.append(dict(turbulence_intensity=ti, fit=label, kw=fit.kw,
                                 deflection_gain=fit.deflection_gain,
                                 gain_sd=float(np.sqrt(max(fit.covariance[1, 1], 0.0))),
                                 ratio_residual_sd=fit.residual_sd,
                                 gain_discrepancy_sd_pct=fit.gain_discrepancy_sd, **sk))
                # the same held-out blocks steered at the set-points this fit's model picks
                g, replay = own_setpoint_gains(model, farm, [(plant, inflow, test[test.steered])],
                                               ref, fit)
                own_blocks.append(replay.assign(turbulence_intensity=ti, fit=label))
                sk = steering_skill(g, fit.gain_discrepancy_sd)
                own_all.append(g.assign(turbulence_intensity=ti, fit=label))
                own_rows.append(dict(turbulence_intensity=ti, fit=label,
                                     mean_abs_setpoint_deg=float(replay.offset_deg.mean()),
                                     **sk))
        table = pd.DataFrame(rows)
        gains = pd.concat(gains_all, ignore_index=True)
        table.to_csv(work / "summary.csv", index=False)
        gains.to_csv(work / "gains.csv", index=False)
        own = pd.DataFrame(own_rows)
        own_gains = pd.concat(own_all, ignore_index=True)
        own.to_csv(work / "own_setpoints.csv", index=False)
        own_gains.to_csv(work / "own_setpoint_gains.csv", index=False)
        pd.concat(own_blocks, ignore_index=True).to_csv(work / "own_setpoint_blocks.csv",
                                                        index=False)
        pd.concat(blocks_all, ignore_index=True).to_csv(work / "blocks.csv", index=False)
        _figure(gains, work / "steering_gain.png")
        skill, cover = _pooled(table, gains)
        pooled = {lab: skill[lab]["ratio"] for lab in skill}
        own_skill, own_cover = _pooled(own, own_gains)
        lines = ["# Steering response calibrated on FLORIS-generated yawed data", "",
                 f"LES layout, FLORIS GCH at TI {', '.join(f'{100 * t:.0f}' for t in tis)} %, "
                 f"{args.hours:g} h of the closed loop's 1-s inflow per TI cut into 10-min "
                 "blocks toggled between aligned and steering (upstream turbines at 10, 20 or "
                 "25 deg, nacelle held), every steered block also run aligned on the same "
                 "seconds. Train: the first two thirds of the blocks; test: the last third "
                 "(blocks the fit never saw). `python studies/steering_calibration.py"
                 f"{'' if args.hours == 96 else f' --hours {args.hours:g}'}"
                 f"{'' if args.seed == 0 else f' --seed {args.seed}'}`.", "",
                 "| TI | fit | kw | deflection gain | test blocks | predicted (%) | "
                 "realised (%) | predicted / realised | slope | 90 % coverage |",
                 "|---|---|---|---|---|---|---|---|---|---|"]
        lines += [_row(r, f"{r.kw:.3f} | {r.deflection_gain:.2f} ± {r.gain_sd:.2f}")
                  for r in table.itertuples()]
        lines += ["", f"Pooled over the TIs, predicted / realised steering gain: before "
                  f"{pooled['before']:.2f}, after {pooled['after']:.2f} (target [0.8, 1.25]); "
                  f"90 % interval coverage of the steered test blocks: before "
                  f"{100 * cover['before']:.0f} %, after {100 * cover['after']:.0f} % (target "
                  "≥ 85 %). The least-squares slope of predicted on realised gain over the "
                  f"steered test blocks (through the origin; gains of opposite sign at low and "
                  f"high turbulence do not cancel in it): before {skill['before']['slope']:.2f}, "
                  f"after {skill['after']['slope']:.2f}.", "",
                  "Reading: `before` is the lifting-line model with only its wake growth fitted "
                  "to the same blocks; `after` adds the steering response. The predictive "
                  "interval is Gaussian: the spread of the predicted gain over draws of the "
                  "fit's (kw, gain) covariance plus the rms gain residual of the training "
                  "blocks. That residual uses each training block's realised gain against "
                  "its aligned run on the same seconds, which a simulated campaign has and a "
                  "field campaign does not (it would estimate it from toggled neighbours).", "",
                  "## At the model's own set-points", "",
                  "The same held-out steered blocks run again in FLORIS on their own seconds, "
                  "steered at the set-points each fit's model picks for them (IPOPT, expected "
                  "power over the block's direction nodes, nacelle held, the reference aligned, "
                  f"the others within ±{CAMPAIGN_BOUND_DEG:g} deg): what a controller built on "
                  "the fit would promise and what it would get. The campaign's fixed offsets "
                  "identify the response; these blocks test the gain the model plans with.", "",
                  r"| TI | fit | mean max \|set-point\| (deg) | test blocks | predicted (%) | "
                  "realised (%) | predicted / realised | slope | 90 % coverage |",
                  "|---|---|---|---|---|---|---|---|---|"]
        lines += [_row(r, f"{r.mean_abs_setpoint_deg:.1f}") for r in own.itertuples()]
        lines += ["", f"Pooled over the TIs at the model's own set-points, predicted / realised "
                  f"steering gain: before {own_skill['before']['ratio']:.2f}, after "
                  f"{own_skill['after']['ratio']:.2f} (target [0.8, 1.25]); 90 % coverage: "
                  f"before {100 * own_cover['before']:.0f} %, after "
                  f"{100 * own_cover['after']:.0f} %; slope: before "
                  f"{own_skill['before']['slope']:.2f}, after "
                  f"{own_skill['after']['slope']:.2f}.", ""]
        (work / "summary.md").write_text("\n".join(lines))
        write_metadata(work, config=dict(hours=args.hours, turbulence_intensities=list(tis),
                                         offsets_deg=[10, 20, 25], block_min=10,
                                         own_setpoint_bound_deg=CAMPAIGN_BOUND_DEG),
                       seeds={"inflow": args.seed}, command="steering-calibration")
    print("\n".join(lines))
    return table


def _pooled(table: pd.DataFrame, gains: pd.DataFrame):
    """Per fit: the skill of all its scored blocks pooled over the TIs, and its coverage
    weighted by the TIs' block counts."""
    labels = ("before", "after")
    skill = {lab: steering_skill(gains[gains.fit == lab], 0.0) for lab in labels}
    cover = {lab: float(np.average(table[table.fit == lab].coverage,
                                   weights=table[table.fit == lab].n_blocks)) for lab in labels}
    return skill, cover


def _row(r, middle: str) -> str:
    """One Markdown row: TI, fit, the table's own columns, then the skill columns."""
    return (f"| {100 * r.turbulence_intensity:.0f} % | {r.fit} | {middle} | {r.n_blocks} | "
            f"{r.predicted_mean_pct:+.2f} | {r.realised_mean_pct:+.2f} | {r.ratio:.2f} | "
            f"{r.slope:.2f} | {100 * r.coverage:.0f} % |")


def _figure(gains: pd.DataFrame, path: Path) -> None:
    from casadi_wake.plots.figures import plt

    fig, axes = plt.subplots(1, 2, figsize=(8, 3.4), sharex=True, sharey=True,
                             constrained_layout=True)
    for ax, lab in zip(axes, ("before", "after")):
        g = gains[gains.fit == lab]
        for j, (ti, h) in enumerate(g.groupby("turbulence_intensity")):
            ax.errorbar(h.realised_pct, h.predicted_pct, yerr=1.645 * h.predicted_sd_pct,
                        fmt="o", ms=3, color=f"C{j}", label=f"TI {100 * ti:.0f} %", alpha=0.7)
        lim = [float(min(gains[["predicted_pct", "realised_pct"]].min().min(), -1)),
               float(max(gains[["predicted_pct", "realised_pct"]].max().max(), 1))]
        ax.plot(lim, lim, "k:", lw=0.8)
        ax.set_title(f"{lab}: steering gain of test blocks", fontsize=9)
        ax.set_xlabel("FLORIS realised (%)")
    axes[0].set_ylabel("model predicted (%)")
    axes[0].legend(fontsize=7)
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
