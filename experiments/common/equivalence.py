"""Amendment 14's words for a comparison of two arms of seeds (results/study/protocol.md): a
difference is claimed only when a Welch test says so, equivalence only when two one-sided tests
(TOST) say so at a margin declared before the runs, and a goal rate at a floor claims nothing.

The tests are scipy's Welch t-tests (`scipy.stats.ttest_ind(equal_var=False)`), one-sided for
TOST; the p-values are Holm-adjusted over the whole family (experiments.common.stats.holm)."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats as scipy_stats

from experiments.common.stats import holm

GOAL_RATE_MARGIN = 0.05  # a goal fraction: 5 percentage points
RETURN_MARGIN_OF_SCALE = 0.05  # a return: 5 % of the cell's scale (best planner's return - random policy's)
ALPHA = 0.05

DIFFERENT, EQUIVALENT, BOTH, UNDETERMINED, FLOOR = (
    "different", "equivalent within +-{m:g}", "different, within +-{m:g}", "undetermined",
    "no claim: both arms at {v:g} in every seed")


def _samples(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.ndim != 1 or b.ndim != 1 or a.size < 2 or b.size < 2:
        raise ValueError(f"need two 1-D samples of >= 2 seeds, got shapes {a.shape} and {b.shape}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError(f"samples must be finite, got {a.tolist()} and {b.tolist()}")
    return a, b


def tost_p(a, b, margin: float) -> float:
    """The TOST p-value of |mean(a) - mean(b)| < margin (Welch): the larger of the one-sided p of
    H0 "diff <= -margin" and of H0 "diff >= margin". Below alpha the 1 - 2 alpha interval lies
    inside the margin. Two arms without spread give 1 (nothing to judge from, as amendment 10)."""
    a, b = _samples(a, b)
    if not (isinstance(margin, (int, float)) and math.isfinite(margin) and margin > 0):
        raise ValueError(f"margin must be a positive finite number, got {margin!r}")
    if a.var() == 0 and b.var() == 0:
        return 1.0
    above = scipy_stats.ttest_ind(a + margin, b, equal_var=False, alternative="greater").pvalue
    below = scipy_stats.ttest_ind(a - margin, b, equal_var=False, alternative="less").pvalue
    return float(max(above, below))


def floor_value(a, b):
    """The value both arms' goal fractions take in every seed when it is 0 or 1 (a floor or a
    ceiling, where no goal-rate difference can show), else None."""
    values = np.unique(np.concatenate(_samples(a, b)))
    return float(values[0]) if values.size == 1 and values[0] in (0.0, 1.0) else None


def claim(different_p: float, equivalent_p: float, floor=None, alpha=ALPHA) -> str:
    """What a read-out claims from its Holm-adjusted Welch and TOST p-values: "no claim" (a floor),
    "different", "equivalent", "undetermined", or "different, within" (both tests pass)."""
    if floor is not None:
        return "no claim"
    different, equivalent = different_p < alpha, equivalent_p < alpha
    if different:
        return "different, within" if equivalent else "different"
    return "equivalent" if equivalent else "undetermined"


def words(different_p: float, equivalent_p: float, margin: float, floor=None, alpha=ALPHA) -> str:
    """The read-out's words: its claim, with the margin or the floor's value."""
    said = claim(different_p, equivalent_p, floor, alpha)
    template = {"no claim": FLOOR, "different, within": BOTH, "different": DIFFERENT, "equivalent": EQUIVALENT,
                "undetermined": UNDETERMINED}[said]
    return template.format(m=margin, v=floor)


def padded_holm(p_values, family_size: int):
    """Holm over a declared family of which only `p_values` are read so far: the read-outs still
    pending count as p = 1, so every adjusted p is what it will be at most once they are read."""
    if family_size < len(p_values):
        raise ValueError(f"padded_holm: {len(p_values)} read-outs exceed the declared family of {family_size}")
    return holm(list(p_values) + [1.0] * (family_size - len(p_values)))[:len(p_values)]


def read_family(readouts: list, family_size: int = None) -> list:
    """Each read-out dict (its `a`, `b`, `margin` (None: no scale, so no equivalence can be shown),
    `welch_p`, and `goal_rate` True for a goal fraction) with `tost_p`, both Holm-adjusted p-values
    over the whole family (`family_size`: the declared one, pending read-outs counted as p = 1), its
    floor and its words. Floors stay in the family: its size is fixed before the runs (amendment 14 (d))."""
    size = len(readouts) if family_size is None else family_size
    tost = [tost_p(r["a"], r["b"], r["margin"]) if r["margin"] is not None else 1.0 for r in readouts]
    welch_holm, tost_holm = padded_holm([r["welch_p"] for r in readouts], size), padded_holm(tost, size)
    out = []
    for r, t, wh, th in zip(readouts, tost, welch_holm, tost_holm):
        floor = floor_value(r["a"], r["b"]) if r.get("goal_rate") else None
        said = words(float(wh), float(th), r["margin"], floor) if r["margin"] is not None else (
            DIFFERENT if wh < ALPHA else "undetermined (no scale for a margin)")
        out.append({**r, "tost_p": t, "welch_p_holm": float(wh), "tost_p_holm": float(th), "floor": floor,
                    "words": FLOOR.format(v=floor) if floor is not None else said, "family_size": size})
    return out
