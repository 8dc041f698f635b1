"""A small markdown table writer shared by the reports (numpy/pandas only)."""

from __future__ import annotations

import pandas as pd


def md_table(df: pd.DataFrame, floatfmt: str = "{:.2f}") -> str:
    """``df`` as a GitHub markdown table, floats formatted with ``floatfmt``."""
    cols = list(df.columns)
    lines = ["| " + " | ".join(map(str, cols)) + " |", "|" + "---|" * len(cols)]
    for row in df.itertuples(index=False):
        lines.append("| " + " | ".join(floatfmt.format(x) if isinstance(x, float) else str(x)
                                       for x in row) + " |")
    return "\n".join(lines)
