"""Paired statistics for comparing strategies on the same samples (numpy/scipy only).

Strategies evaluated on the same inflow seeds or the same SCADA samples are paired: compare
their differences, not their marginal distributions. 10-min SCADA samples are correlated in
time, so intervals resample whole blocks (calendar days) rather than samples.
"""

from __future__ import annotations

import numpy as np


def paired_summary(diff, confidence: float = 0.95) -> dict:
    """Mean of paired differences (one per seed, say) with a Student-t interval, the paired
    t-test p-value and the Wilcoxon signed-rank p-value (NaN where undefined)."""
    from scipy import stats         # (kept out of the package's start-up)

    d = np.asarray(diff, float)
    d = d[np.isfinite(d)]
    out = dict(n=int(d.size), mean=float(d.mean()) if d.size else np.nan,
               sd=float(d.std(ddof=1)) if d.size > 1 else np.nan, ci_low=np.nan,
               ci_high=np.nan, t_pvalue=np.nan, wilcoxon_pvalue=np.nan)
    if d.size > 1:
        se = out["sd"] / np.sqrt(d.size)
        half = stats.t.ppf(0.5 + confidence / 2, d.size - 1) * se
        out.update(ci_low=out["mean"] - half, ci_high=out["mean"] + half)
        if se > 0:
            out["t_pvalue"] = float(stats.ttest_1samp(d, 0.0).pvalue)
        if np.any(d != 0):
            out["wilcoxon_pvalue"] = float(stats.wilcoxon(d).pvalue)
    return out


def block_bootstrap(diff, blocks, n_boot: int = 2000, seed: int = 0,
                    confidence: float = 0.95, scale: float = 1.0) -> dict:
    """Block bootstrap of the mean paired difference: whole blocks (e.g. calendar days) are
    resampled with replacement, so within-block correlation is kept. Returns the mean, the
    percentile interval and a two-sided sign-flip p-value over block sums (the randomisation
    test of 'no difference'), all multiplied by ``scale``."""
    d = np.asarray(diff, float)
    b = np.asarray(blocks)
    if d.shape != b.shape:
        raise ValueError(f"diff and blocks must have one shape, got {d.shape} and {b.shape}")
    labels, inv = np.unique(b, return_inverse=True)
    k = labels.size
    sums = np.bincount(inv, weights=d, minlength=k)
    counts = np.bincount(inv, minlength=k).astype(float)
    rng = np.random.default_rng(seed)
    pick = rng.integers(0, k, size=(n_boot, k))
    means = sums[pick].sum(1) / counts[pick].sum(1)
    lo, hi = np.quantile(means, [0.5 - confidence / 2, 0.5 + confidence / 2])
    flips = rng.choice([-1.0, 1.0], size=(n_boot, k))
    null = np.abs((flips * sums).sum(1))
    p = (1 + np.sum(null >= abs(sums.sum()) - 1e-12)) / (n_boot + 1)
    return dict(mean=scale * d.mean(), ci_low=scale * lo, ci_high=scale * hi, pvalue=float(p),
                n_blocks=int(k))
