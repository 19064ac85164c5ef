"""The statistics behind every published curve, band, table cell and verdict: a trailing moving
average, means with Student-t intervals over seeds, Wilson intervals of rates (and Newcombe's of
their difference), the seed-cluster bootstrap of a rate, Welch differences with their p-value,
power-based resolvable difference and equivalence (TOST) reading, and Holm's family-wise
adjustment. Seeds, not episodes, are the independent units of a trained policy."""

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
ALPHA, POWER = 0.05, 0.80  # what "resolvable" means: two-sided 5 % test, 80 % power


def wilson_interval(successes, n, z=Z975):
    """Wilson score interval (low, high) of a rate: `successes` of `n` independent trials, at
    the two-sided level of normal quantile `z` (1.96: 95 %).

    Unlike the normal approximation it stays inside [0, 1] and has non-zero width at 0 or n
    successes (Wilson 1927; Brown, Cai & DasGupta 2001)."""
    k, trials = np.asarray(successes, float), np.asarray(n, float)
    if np.any(trials < 1) or np.any(k < 0) or np.any(k > trials) or not np.all(np.isfinite(k)):
        raise ValueError(f"wilson_ci95: need 0 <= successes <= n and n >= 1, got successes={successes!r}, n={n!r}")
    n = trials
    p, z2 = k / n, z**2
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z * np.sqrt(p * (1 - p) / n + z2 / (4 * n**2)) / (1 + z2 / n)
    return centre - half, centre + half


def wilson_ci95(successes, n):
    """95 % Wilson score interval (low, high): wilson_interval at z = 1.96."""
    return wilson_interval(successes, n)


def newcombe_diff(k1, n1, k2, n2, level=0.95):
    """k1/n1 - k2/n2 and its hybrid score interval (Newcombe 1998, method 10) for two
    independent rates: (diff, low, high), built from each rate's Wilson interval."""
    from scipy import stats

    z = float(stats.norm.ppf(0.5 + level / 2))
    p1, p2 = k1 / n1, k2 / n2
    (l1, u1), (l2, u2) = wilson_interval(k1, n1, z), wilson_interval(k2, n2, z)
    d = p1 - p2
    return (float(d), float(d - math.sqrt((p1 - l1) ** 2 + (u2 - p2) ** 2)),
            float(d + math.sqrt((u1 - p1) ** 2 + (p2 - l2) ** 2)))


def cluster_bootstrap_rate(hits, trials, n_resamples=10_000, seed=0, level=0.95):
    """Percentile interval (low, high) of a pooled rate sum(hits) / sum(trials) when whole
    seeds (clusters: one trained policy's episodes) are resampled with replacement. `hits`,
    `trials`: per-seed counts. Deterministic (numpy default_rng(seed)); vectorised over resamples."""
    k, n = np.asarray(hits, float), np.asarray(trials, float)
    if k.ndim != 1 or k.shape != n.shape or k.size < 2 or np.any(n < 1) or np.any(k < 0) or np.any(k > n):
        raise ValueError(f"cluster_bootstrap_rate: need per-seed counts of >= 2 seeds, 0 <= hits <= trials, "
                         f"got hits={np.asarray(hits).tolist()}, trials={np.asarray(trials).tolist()}")
    idx = np.random.default_rng(seed).integers(0, k.size, size=(n_resamples, k.size))
    rates = k[idx].sum(1) / n[idx].sum(1)
    low, high = np.quantile(rates, [(1 - level) / 2, (1 + level) / 2])
    return float(low), float(high)


def resolvable_difference(se, dof, alpha=ALPHA, power=POWER):
    """The smallest true difference a two-sided Welch t-test at `alpha` detects with `power`,
    taking the standard error `se` and `dof` as the truth: delta with P(|T| > t(1 - alpha/2,
    dof)) = power, T noncentral t (dof, delta / se). About (t(1 - alpha/2) + t(power)) se."""
    from scipy import optimize, stats

    if not (se >= 0 and dof > 0 and 0 < alpha < 1 and alpha < power < 1):
        raise ValueError(f"resolvable_difference: need se >= 0, dof > 0, 0 < alpha < power < 1, "
                         f"got se={se!r}, dof={dof!r}, alpha={alpha!r}, power={power!r}")
    if se == 0:
        return 0.0
    crit = stats.t.ppf(1 - alpha / 2, dof)

    def shortfall(nc):
        return stats.nct.sf(crit, dof, nc) + np.nan_to_num(stats.nct.cdf(-crit, dof, nc)) - power

    return float(optimize.brentq(shortfall, 0.0, crit + 6.0, xtol=1e-10) * se)


def holm(p_values):
    """Holm-Bonferroni adjusted p-values (Holm 1979), in the input order: a read-out rejects
    at family-wise level alpha when its adjusted p <= alpha."""
    p = np.asarray(p_values, float)
    if p.ndim != 1 or np.any(~np.isfinite(p)) or np.any((p < 0) | (p > 1)):
        raise ValueError(f"holm: need a 1-D list of p-values in [0, 1], got {np.asarray(p_values).tolist()}")
    order = np.argsort(p, kind="stable")
    stepped = np.maximum.accumulate((p.size - np.arange(p.size)) * p[order])
    out = np.empty_like(p)
    out[order] = np.minimum(stepped, 1.0)
    return out


def welch_diff_ci95(a, b, level=0.95):
    """mean(a) - mean(b) with its Welch t-interval (95 % unless `level`), for two independent
    samples of seeds (unequal variances; Welch 1947, Satterthwaite degrees of freedom), as a
    dict: diff, low, high, se (of the difference), dof, p_value (two-sided, H0: no difference)
    and `resolvable` (resolvable_difference: 80 % power at two-sided 5 %). Two constant samples
    have se 0: the interval is the point itself, dof is n_a + n_b - 2, and p is 1 if they are
    equal, 0 if not (no spread to estimate, nothing undefined)."""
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
    half = float(stats.t.ppf(0.5 + level / 2, dof) * se)
    p = (1.0 if diff == 0 else 0.0) if se == 0 else float(2 * stats.t.sf(abs(diff) / se, dof))
    return {"diff": diff, "low": diff - half, "high": diff + half, "se": se, "dof": float(dof), "p_value": p,
            "resolvable": resolvable_difference(se, dof)}


def equivalence(low90, high90, low95, high95, margin):
    """The engines' reading of a difference (protocol amendment 10): "equivalent within margin"
    when the 90 % interval (TOST at 5 % per side) lies inside +-margin, else "different" when
    the 95 % interval excludes 0, else "undetermined" (a zero-width interval too)."""
    if not margin > 0:
        raise ValueError(f"equivalence: margin must be > 0, got {margin!r}")
    if high90 - low90 <= 0:
        return "undetermined"
    if -margin < low90 and high90 < margin:
        return "equivalent within margin"
    return "different" if low95 > 0 or high95 < 0 else "undetermined"


def seeds_for_equivalence(sd_a, sd_b, margin, power=0.80, alpha=ALPHA, most=20_000):
    """Seeds per arm at which a Welch TOST at `alpha` passes `margin` with `power` if the true
    difference is 0 and the per-seed SDs are `sd_a`, `sd_b`: the smallest n with
    (t(1 - alpha) + t(1 - (1 - power) / 2)) sqrt((sd_a^2 + sd_b^2) / n) <= margin, dof 2n - 2."""
    from scipy import stats

    if not margin > 0:
        raise ValueError(f"seeds_for_equivalence: margin must be > 0, got {margin!r}")
    n = np.arange(2, most + 1)
    dof = 2 * n - 2
    ok = (stats.t.ppf(1 - alpha, dof) + stats.t.ppf(1 - (1 - power) / 2, dof)) * np.sqrt((sd_a**2 + sd_b**2) / n) <= margin
    if not ok.any():
        raise ValueError(f"seeds_for_equivalence: more than {most} seeds per arm (sd {sd_a}, {sd_b}, margin {margin})")
    return int(n[np.argmax(ok)])
