"""The user's table (protocol amendment 13): per scene and budget, the method a user should
pick, its goal rate with a 95 % interval, and HTRON's beside it.

The rule: the highest mean goal fraction of the last 20 training episodes over seeds; ties go
to the highest mean last-20 return. The goal rate's interval resamples whole seeds (a trained
policy's episodes are alike), as Table 1's "over seeds" interval does. The rule reads every
method's rows the same way, HTRON's included; it picks nothing for the study.
"""

from __future__ import annotations

import numpy as np

from experiments.common.stats import cluster_bootstrap_rate


def _rate(rows, last):
    """Pooled goal rate of rows (one per seed, `last` episodes each) and its seed-bootstrap interval."""
    hits = np.array([round(r["goal_fraction"] * last) for r in rows], float)
    trials = np.full(hits.shape, float(last))
    low, high = cluster_bootstrap_rate(hits, trials) if len(rows) > 1 else (float("nan"), float("nan"))
    return float(hits.sum() / trials.sum()), low, high


def which_method(rows, last: int, keys=("scenario", "budget")) -> list:
    """One row per `keys` value of `rows` (per-seed rows: method, seed, goal_fraction, final_return): the best method by
    the rule above, its goal rate [95 % interval] and mean return, and HTRON's."""
    groups = {}
    for row in rows:
        groups.setdefault(tuple(row[k] for k in keys), {}).setdefault(row["method"], []).append(row)
    out = []
    for group, by in groups.items():
        score = {m: (np.mean([r["goal_fraction"] for r in v]), np.mean([r["final_return"] for r in v]))
                 for m, v in by.items()}
        best = max(score, key=lambda m: score[m])  # goal fraction first, then return; ties keep the first
        seeds = {len(v) for v in by.values()}
        if len(seeds) != 1:
            raise ValueError(f"which_method: {dict(zip(keys, group))} has methods with different seed counts "
                             f"{ {m: len(v) for m, v in by.items()} }")
        row = dict(zip(keys, group), seeds=seeds.pop(), methods=" ".join(by), best=best)
        for name, method in (("best", best), ("htron", "htron")):
            if method not in by:
                raise ValueError(f"which_method: {dict(zip(keys, group))} has no {method!r} rows")
            rate, low, high = _rate(by[method], last)
            row.update({f"{name}_goal_rate": rate, f"{name}_goal_low": low, f"{name}_goal_high": high,
                        f"{name}_return": float(score[method][1])})
        out.append(row)
    return out
