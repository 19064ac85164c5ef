"""Read-outs of the initial-policy episodes: one row per (scenario, head, sigma), and the figure.

Rates pool every episode of every init seed (the Wilson interval treats them as independent,
which understates the width if the networks differ); the per-init extremes and the mean's
t-interval over init seeds show how much one network's quirks move the numbers.
"""

from __future__ import annotations

import numpy as np

from experiments.common.provenance import atomic_savefig
from experiments.common.stats import mean_ci95, wilson_ci95
from experiments.mechanism.measure import COORDINATES

STATS = ("mean", "median", "p90", "max")


def distribution_stats(prefix, x):
    """{prefix_mean, prefix_median, prefix_p90, prefix_max} of the values `x` (any shape)."""
    x = np.asarray(x, float).ravel()
    values = (x.mean(), np.median(x), np.percentile(x, 90), x.max())
    return {f"{prefix}_{s}": round(float(v), 4) for s, v in zip(STATS, values)}


def rate_cells(prefix, hits):
    """{prefix, prefix_lo, prefix_hi, prefix_init_min, prefix_init_max} of boolean outcomes
    `hits` [inits, episodes]: the pooled rate, its 95% Wilson interval and the per-init extremes."""
    hits = np.asarray(hits, bool)
    lo, hi = wilson_ci95(int(hits.sum()), hits.size)
    per_init = hits.mean(axis=1)
    return {prefix: round(float(hits.mean()), 4), f"{prefix}_lo": round(float(lo), 4),
            f"{prefix}_hi": round(float(hi), 4), f"{prefix}_init_min": round(float(per_init.min()), 4),
            f"{prefix}_init_max": round(float(per_init.max()), 4)}


def bound_fractions(at_bound, at_high, steps):
    """{at_bound_<coord>, at_plus_bound_<coord>}: of all valid steps (`steps` [...]), the fraction
    whose coordinate is at the bound (`at_bound` [..., coord] counts), and at +bound."""
    total = float(np.sum(steps))
    at = np.asarray(at_bound, float).reshape(-1, len(COORDINATES)).sum(0) / total
    high = np.asarray(at_high, float).reshape(-1, len(COORDINATES)).sum(0) / total
    return {**{f"at_bound_{c}": round(float(v), 4) for c, v in zip(COORDINATES, at)},
            **{f"at_plus_bound_{c}": round(float(v), 4) for c, v in zip(COORDINATES, high)}}


def progress_cells(data):
    """Progress statistics of one group: `data` {read-out: [inits, episodes]} (see measure)."""
    d0 = np.asarray(data["d0"], float)
    out = {}
    for which in ("best", "final"):
        metres = np.asarray(data[f"progress_{which}_m"], float)
        out.update(distribution_stats(f"progress_{which}_m", metres))
        out[f"progress_{which}_m_mean_ci95_inits"] = round(float(mean_ci95(metres.mean(axis=1))[1]), 4)
        out.update(distribution_stats(f"progress_{which}_frac", metres / d0))
    return out


def group_rows(scenario, groups, data):
    """One row per group from `measure`'s {read-out: [inits, groups, episodes, ...]}."""
    rows = []
    for g, (head, method, sigma, _) in enumerate(groups):
        one = {k: np.asarray(v)[:, g] for k, v in data.items()}
        inits, episodes = one["d0"].shape
        rows.append({
            "scenario": scenario, "head": head, "method_config": method, "sigma": sigma, "inits": inits,
            "episodes": inits * episodes, "d0_mean_m": round(float(one["d0"].mean()), 3),
            **progress_cells(one),
            **distribution_stats("return", one["return"]),  # the episode return the learners start from
            "return_mean_ci95_inits": round(float(mean_ci95(np.asarray(one["return"], float).mean(axis=1))[1]), 4),
            **rate_cells("reached_halfway", one["reached_halfway"]),
            **rate_cells("reached_goal", one["reached_goal"]),
            **rate_cells("ended_early", one["ended_early"]),
            **bound_fractions(one["at_bound"], one["at_high"], one["steps"]),
        })
    return rows


def survival(x, grid):
    """P(X >= g) for each g of `grid`, from the samples `x`."""
    x = np.sort(np.asarray(x, float).ravel())
    return 1.0 - np.searchsorted(x, grid, side="left") / x.size


def _label(head, sigma):
    return f"{head}, sigma={sigma:g}"


def plot(rows, fractions, title, path):
    """Per scenario: halfway / goal rates with Wilson whiskers (top), and the survival curve of
    the progress d0 - min d_goal as a fraction of d0 (bottom, log scale). `fractions`
    {scenario: {(head, sigma): per-episode fractions}}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    fig, axes = plt.subplots(2, len(scenarios), figsize=(5.2 * len(scenarios), 8.5), squeeze=False)
    colors = {"cauchy": "tab:red", "gaussian": "tab:blue"}
    grid = np.linspace(0.0, 1.0, 201)
    for col, scenario in enumerate(scenarios):
        cells = [r for r in rows if r["scenario"] == scenario]
        top, bottom = axes[0, col], axes[1, col]
        width = 0.8 / len(cells)
        for i, r in enumerate(cells):
            x = np.arange(2) + (i - (len(cells) - 1) / 2) * width
            y = np.array([r["reached_halfway"], r["reached_goal"]])
            err = np.array([y - [r["reached_halfway_lo"], r["reached_goal_lo"]],
                            [r["reached_halfway_hi"], r["reached_goal_hi"]] - y])
            alpha = 0.5 if r["sigma"] == min(c["sigma"] for c in cells) else 0.95
            top.bar(x, y, width, yerr=err, capsize=3, color=colors[r["head"]], ecolor=colors[r["head"]],
                    alpha=alpha, label=_label(r["head"], r["sigma"]))
            tail = survival(fractions[scenario][(r["head"], r["sigma"])], grid)
            bottom.step(grid, np.where(tail > 0, tail, np.nan), where="post",
                        color=colors[r["head"]], alpha=alpha, linestyle="--" if alpha < 0.9 else "-",
                        label=_label(r["head"], r["sigma"]))
        top.set_xticks(range(2), ["halfway bump (d <= d0/2)", "goal (d <= 1 m)"])
        top.set_ylim(0, max(0.05, 1.15 * max(max(r["reached_halfway_hi"], r["reached_goal_hi"]) for r in cells)))
        top.set_title(f"{scenario}: {cells[0]['episodes']} episodes, {cells[0]['inits']} inits")
        top.set_ylabel("fraction of episodes (95% Wilson)")
        bottom.axvline(0.5, color="gray", linestyle=":", linewidth=1)
        bottom.set_yscale("log")
        bottom.set_xlabel("progress (d0 - min d_goal) / d0")
        bottom.set_ylabel("fraction of episodes with at least this progress")
        bottom.grid(alpha=0.3)
        top.grid(alpha=0.3, axis="y")
    axes[0, 0].legend(fontsize=8)
    axes[1, 0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)
