"""The statistics behind every published curve, band and Table 1 cell: a trailing moving
average, the mean with its 95% Student-t confidence half-width over seeds, and the 95% Wilson
score interval of a rate."""

from __future__ import annotations

import math

import numpy as np


def smooth(x, window: int):
    """Trailing moving average along the last axis (window 1: none); the first `window - 1`
    points average what there is so far, so the curve keeps its length."""
    if isinstance(window, bool) or not isinstance(window, int) or window < 1:
        raise ValueError(f"smooth: window must be a positive integer, got {window!r}")
    if window == 1:
        return x
    c = np.cumsum(np.pad(x, [(0, 0)] * (x.ndim - 1) + [(window, 0)]), axis=-1)
    n = np.minimum(np.arange(1, x.shape[-1] + 1), window)
    return (c[..., window:] - c[..., :-window]) / n


def mean_ci95(x):
    """Mean and 95% confidence half-width (Student t, n - 1 dof) over axis 0. One sample says
    nothing about the spread: its half-width is NaN (unknown), never 0."""
    from scipy import stats

    n = x.shape[0]
    if n == 0:
        raise ValueError(f"mean_ci95: need at least one sample along axis 0, got shape {x.shape}")
    mean = x.mean(0)
    if n < 2:
        return mean, np.full(np.shape(mean), np.nan)
    half = stats.t.ppf(0.975, n - 1) * x.std(0, ddof=1) / math.sqrt(n)
    return mean, half


Z975 = 1.959963984540054  # standard normal 97.5% quantile


def wilson_ci95(successes, n):
    """95% Wilson score interval (low, high) of a rate: `successes` of `n` independent trials.

    Unlike the normal approximation it stays inside [0, 1] and has non-zero width at 0 or n
    successes (Wilson 1927; Brown, Cai & DasGupta 2001)."""
    k, trials = np.asarray(successes, float), np.asarray(n, float)
    if np.any(trials < 1) or np.any(k < 0) or np.any(k > trials) or not np.all(np.isfinite(k)):
        raise ValueError(f"wilson_ci95: need 0 <= successes <= n and n >= 1, got successes={successes!r}, n={n!r}")
    n = trials
    p, z2 = k / n, Z975**2
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z975 * np.sqrt(p * (1 - p) / n + z2 / (4 * n**2)) / (1 + z2 / n)
    return centre - half, centre + half


def welch_diff_ci95(a, b):
    """mean(a) - mean(b) with its 95% Welch t-interval, for two independent samples of seeds
    (unequal variances; Welch 1947, Satterthwaite degrees of freedom), as a dict: diff, low,
    high, se (the standard error of the difference), dof, and `resolvable` = 2.8 se, the
    smallest true difference these sample sizes detect at 80% power and 5% two-sided
    (z 1.96 + 0.84; protocol amendment 8). Two constant samples have se 0: the interval is the
    point itself and dof is n_a + n_b - 2 (no spread to estimate, nothing undefined)."""
    from scipy import stats

    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.ndim != 1 or b.ndim != 1 or a.size < 2 or b.size < 2:
        raise ValueError(f"welch_diff_ci95: need two 1-D samples of >= 2 values, got shapes {a.shape} and {b.shape}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError(f"welch_diff_ci95: samples must be finite, got {a.tolist()} and {b.tolist()}")
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    se = math.sqrt(va + vb)
    diff = float(a.mean() - b.mean())
    if se == 0.0:
        dof = float(a.size + b.size - 2)
    else:
        dof = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    half = float(stats.t.ppf(0.975, dof) * se)
    return {"diff": diff, "low": diff - half, "high": diff + half, "se": se, "dof": float(dof),
            "resolvable": 2.8 * se}
