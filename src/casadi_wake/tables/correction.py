"""The static-misalignment correction, reported as its own line (never as wake-steering gain).

A turbine with static misalignment ``s`` runs at ``vane + s``; the correction ``-s`` on its vane
set-point removes it and recovers ``1 / cos^p(s) - 1`` of its power *if the estimate holds*.
Where a later period's own estimate ``s'`` is known, the correction realises
``cos^p(s' - s) / cos^p(s') - 1`` there instead: the check that says whether the training
estimate carried over.
"""

from __future__ import annotations

import numpy as np
import pandas as pd


def _cos(x_deg, p):
    return np.cos(np.radians(x_deg)) ** p


def correction_table(train: pd.DataFrame, test: pd.DataFrame | None, power_exponent: float
                     ) -> pd.DataFrame:
    """Per turbine: the training estimate and its interval, the correction applied (``-s``
    where significant, else 0) and its power gain if the estimate holds; with ``test`` (the
    same estimate on a later period) the test estimate and the gain the correction would
    realise there. Gains in %, of each turbine's own power; the ``farm`` row averages them
    (equal weights: a free-stream approximation)."""
    t = train.set_index("turbine")
    rows = []
    for name, r in t.iterrows():
        s = float(r.static_misalignment_deg) if r.significant else 0.0
        row = dict(turbine=name, train_deg=float(r.static_misalignment_deg),
                   train_ci=f"[{r.ci_low_deg:+.2f}, {r.ci_high_deg:+.2f}]",
                   significant=bool(r.significant), correction_deg=-s,
                   gain_if_estimate_holds_pct=100 * (1 / _cos(s, power_exponent) - 1))
        if test is not None and name in set(test.turbine):
            q = test.set_index("turbine").loc[name]
            s2 = float(q.static_misalignment_deg)
            row.update(test_deg=s2, test_ci=f"[{q.ci_low_deg:+.2f}, {q.ci_high_deg:+.2f}]",
                       gain_in_test_period_pct=100 * (_cos(s2 - s, power_exponent)
                                                      / _cos(s2, power_exponent) - 1))
        rows.append(row)
    out = pd.DataFrame(rows)
    farm = dict(turbine="farm", correction_deg=np.nan, significant=bool(out.significant.any()),
                gain_if_estimate_holds_pct=float(out.gain_if_estimate_holds_pct.mean()))
    if "gain_in_test_period_pct" in out:
        farm["gain_in_test_period_pct"] = float(out.gain_in_test_period_pct.mean())
    return pd.concat([out, pd.DataFrame([farm])], ignore_index=True)


def correction_markdown(table: pd.DataFrame) -> list[str]:
    cols = [c for c in ("turbine", "train_deg", "train_ci", "significant", "correction_deg",
                        "gain_if_estimate_holds_pct", "test_deg", "test_ci",
                        "gain_in_test_period_pct") if c in table]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in table[cols].itertuples(index=False):
        lines.append("| " + " | ".join(
            ("" if pd.isna(x) else f"{x:+.2f}") if isinstance(x, float) else str(x)
            for x in r) + " |")
    return lines
