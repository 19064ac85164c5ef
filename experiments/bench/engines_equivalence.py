"""Do MuJoCo C and MJX give the same numbers? An equivalence test per row (protocol amendment
10): MJX minus C with its 90 % interval (two one-sided tests at 5 %) against a margin fixed
before the read-out, and its 95 % interval for "different". Also how many seeds would let a
row pass its margin with 80 % power if the engines were identical.

Planner rows: the planners do not learn, so their episodes are independent trials; the interval
is Newcombe's for two independent rates (conservative: both engines run the same episodes).
Where the run recorded each episode's outcome on both engines, the paired reading decides:
|MJX - C| is at most the rate of episodes whose outcome differs, so its one-sided 95 % Wilson
bound below the margin shows equivalence; McNemar's exact test shows a difference.
Learned rows: intervals over seeds (Welch on each seed's value), since one trained policy's
episodes are not independent trials.
"""

from __future__ import annotations

import math

import numpy as np

from experiments.common.stats import equivalence, newcombe_diff, seeds_for_equivalence, welch_diff_ci95, wilson_interval

RATE_MARGIN_PP = 5.0  # percentage points, for every rate
RETURN_MARGIN_FRACTION = 0.10  # of C's mean, for a return
PLANNER_RATES = ("success_rate", "reached_goal")
MARGINS = {"rate": f"+-{RATE_MARGIN_PP:g} percentage points", "return": f"+-{100 * RETURN_MARGIN_FRACTION:g} % of C's mean",
           "test": "TOST: the 90 % interval of MJX minus C inside the margin (5 % per side); 'different' when the "
                   "95 % interval excludes 0; else 'undetermined' (also for a zero-width interval)",
           "declared_in": "results/study/protocol.md (amendment 10)"}


def engine_pairs(rows):
    """(scenario, method, C's row, MJX's row) for every planner row run on both engines, in order."""
    by = {(r["scenario"], r["method"], r["backend"]): r for r in rows}
    return [(scenario, method, c, by[(scenario, method, "mjx")]) for (scenario, method, backend), c in by.items()
            if backend == "c" and (scenario, method, "mjx") in by]


def planner_equivalence(rows, episodes_per_seed):
    """Per (scenario, planner) with both engines, per rate: MJX minus C in percentage points
    with Newcombe's 90 % and 95 % intervals, the verdict, and (when it is not "equivalent") the
    seeds (of `episodes_per_seed` episodes) per engine that the margin needs."""
    out = []
    for scenario, method, c, mjx in engine_pairs(rows):
        row = dict(scenario=scenario, method=method, episodes_per_engine=c["episodes"])
        for k in PLANNER_RATES:
            hits = [round(r[f"{k}_pct"] * r["episodes"] / 100) for r in (mjx, c)]
            d, lo90, hi90 = newcombe_diff(hits[0], mjx["episodes"], hits[1], c["episodes"], level=0.90)
            _, lo95, hi95 = newcombe_diff(hits[0], mjx["episodes"], hits[1], c["episodes"], level=0.95)
            verdict = equivalence(lo90, hi90, lo95, hi95, RATE_MARGIN_PP / 100)
            row.update({f"{k}_mjx_minus_c_pp": round(100 * d, 2), f"{k}_ci90_pp": [round(100 * lo90, 2), round(100 * hi90, 2)],
                        f"{k}_ci95_pp": [round(100 * lo95, 2), round(100 * hi95, 2)], f"{k}_verdict": verdict,
                        f"{k}_seeds_for_margin": None if verdict == "equivalent within margin" else
                        _planner_seeds(hits[0] / mjx["episodes"], hits[1] / c["episodes"], episodes_per_seed)})
            if f"{k}_per_episode" in c and f"{k}_per_episode" in mjx:
                row[f"{k}_verdict_unpaired"] = verdict
                row.update(paired_reading(mjx[f"{k}_per_episode"], c[f"{k}_per_episode"], k))
        out.append(row)
    return out


def paired_reading(mjx_outcomes, c_outcomes, key):
    """The paired verdict of one rate from both engines' per-episode outcomes (same episodes)."""
    from scipy import stats

    m, c = np.asarray(mjx_outcomes).ravel(), np.asarray(c_outcomes).ravel()
    if m.shape != c.shape:
        raise ValueError(f"paired_reading: {key}: the engines ran {m.size} and {c.size} episodes, not the same ones")
    up, down = int(np.sum((m == 1) & (c == 0))), int(np.sum((m == 0) & (c == 1)))
    bound = float(wilson_interval(up + down, m.size, z=stats.norm.ppf(0.95))[1])  # one-sided 95 %
    p = float(stats.binomtest(up, up + down).pvalue) if up + down else 1.0
    verdict = ("equivalent within margin" if bound < RATE_MARGIN_PP / 100 else
               "different" if p < 0.05 else "undetermined")
    return {f"{key}_discordant_episodes": [up, down], f"{key}_discordance_upper95_pp": round(100 * bound, 2),
            f"{key}_mcnemar_p": p, f"{key}_verdict": verdict}


def _planner_seeds(p_mjx, p_c, episodes_per_seed):
    """Seeds per engine for an episode-level TOST at the rate margin (true difference 0, each
    episode a Bernoulli trial at the observed rate)."""
    sd_m, sd_c = math.sqrt(p_mjx * (1 - p_mjx)), math.sqrt(p_c * (1 - p_c))
    if sd_m == sd_c == 0:
        return None
    return math.ceil(seeds_for_equivalence(sd_m, sd_c, RATE_MARGIN_PP / 100) / episodes_per_seed)


def curve_equivalence(summaries):
    """Per learned method, from {method: {backend: curve_summary}}: for the final return (margin
    10 % of C's mean) and the goal fraction (margin 5 points), MJX minus C with Welch 90 % and
    95 % intervals over seeds, the verdict, and the seeds per engine the margin needs."""
    out = {}
    for method, by_backend in summaries.items():
        c, mjx = by_backend["c"], by_backend["mjx"]
        row = {}
        for key, margin, scale in (("final_return", RETURN_MARGIN_FRACTION * abs(c["final_return"]), 1.0),
                                   ("goal_fraction", RATE_MARGIN_PP / 100, 100.0)):
            a, b = np.asarray(mjx[f"{key}_per_seed"], float), np.asarray(c[f"{key}_per_seed"], float)
            w90, w95 = welch_diff_ci95(a, b, level=0.90), welch_diff_ci95(a, b)
            verdict = equivalence(w90["low"], w90["high"], w95["low"], w95["high"], margin)
            sd_a, sd_b = float(a.std(ddof=1)), float(b.std(ddof=1))
            row.update({f"{key}_mjx_minus_c": round(scale * w95["diff"], 4), f"{key}_margin": round(scale * margin, 4),
                        f"{key}_ci90": [round(scale * w90["low"], 4), round(scale * w90["high"], 4)],
                        f"{key}_ci95": [round(scale * w95["low"], 4), round(scale * w95["high"], 4)],
                        f"{key}_p_value": w95["p_value"], f"{key}_verdict": verdict,
                        f"{key}_seed_sd": [round(scale * sd_a, 4), round(scale * sd_b, 4)],
                        f"{key}_seeds_for_margin": None if verdict == "equivalent within margin" or sd_a == sd_b == 0
                        else seeds_for_equivalence(sd_a, sd_b, margin)})
        row["units"] = {"final_return": "return", "goal_fraction": "percentage points"}
        out[method] = row
    return out


def verdict_of(row, keys) -> str:
    """One word for a row over its metrics: 'equivalent within margin' if every metric is,
    'different' if any is, else 'undetermined'."""
    verdicts = [row[f"{k}_verdict"] for k in keys]
    if all(v == "equivalent within margin" for v in verdicts):
        return "equivalent within margin"
    return "different" if "different" in verdicts else "undetermined"
