"""The sigma test's read-outs and its decision rule (protocol amendment 13), from per-episode
training metrics. Per seed: mean return and goal fraction of the last 20 training episodes. Per
sigma and metric: HTRON minus Reinforce and HTRON minus PPO, each a difference of seed means
with a 95 % Welch interval, Holm-adjusted over the 16 read-outs of this family.

The hypothesis (the nav envs sit at the delta = 1 corner, where heavy tails help least) is
supported if HTRON minus Reinforce in last-20 return is positive with Holm p < 0.05 at the
smallest sigma AND larger there than at the largest sigma; otherwise it is not supported.
"""

from __future__ import annotations

import numpy as np

from experiments.common.provenance import atomic_savefig
from experiments.common.stats import holm, mean_ci95, welch_diff_ci95
from experiments.paper import settings as paper  # its method tables: read at each access

SIGMAS = (0.02, 0.05, 0.1, 0.25)
METHODS = ("htron", "reinforce", "ppo")  # PPO: the best Gaussian baseline of amendment 10
COMPARISONS = (("htron - reinforce", "reinforce"), ("htron - ppo", "ppo"))
METRICS = (("final_return", "return"), ("goal_fraction", "goal rate"))
DECISION_P = 0.05


PER_SEED_TYPES = dict(sigma=float, seed=int, final_return=float, goal_fraction=float)


def per_seed_rows(results, last: int) -> list:
    """One row per (sigma, method, seed): the mean of each run's `last` training episodes."""
    rows = []
    for r in results:
        shape = (len(r.spec.seeds), len(r.spec.sigmas), -1)  # [seeds, sigmas, training episodes]
        ret, goal = (np.asarray(r.metrics[k], float).reshape(shape) for k in ("return", "success"))
        if ret.shape[-1] < last:
            raise ValueError(f"sigma test: {r.spec.method} has {ret.shape[-1]} episodes, the read needs {last}")
        for j, sigma in enumerate(r.spec.sigmas):
            for i, seed in enumerate(r.spec.seeds):
                rows.append(dict(sigma=float(sigma), method=r.spec.method, seed=int(seed),
                                 final_return=float(ret[i, j, -last:].mean()),
                                 goal_fraction=float(goal[i, j, -last:].mean())))
    return rows


def differences(rows) -> list:
    """One row per (sigma, comparison, metric), Holm-adjusted over all of them."""
    out = []
    for sigma in sorted({r["sigma"] for r in rows}):
        by = {m: [r for r in sorted(rows, key=lambda r: r["seed"]) if r["sigma"] == sigma and r["method"] == m]
              for m in METHODS}
        missing = [m for m, v in by.items() if not v]
        if missing:
            raise ValueError(f"sigma test: sigma {sigma} has no rows of {missing}")
        for comparison, other in COMPARISONS:
            for key, name in METRICS:
                a, b = [r[key] for r in by["htron"]], [r[key] for r in by[other]]
                w = welch_diff_ci95(a, b)
                out.append(dict(sigma=sigma, comparison=comparison, metric=name, htron_mean=float(np.mean(a)),
                                other_mean=float(np.mean(b)), n=len(a), **w,
                                excludes_zero=bool(w["low"] > 0 or w["high"] < 0)))
    for d, p in zip(out, holm([d["p_value"] for d in out])):
        d.update(holm_p=float(p), family_size=len(out))
    return out


def decision(diffs) -> dict:
    """The amendment's rule on HTRON minus Reinforce in last-20 return."""
    line = {d["sigma"]: d for d in diffs if d["comparison"] == "htron - reinforce" and d["metric"] == "return"}
    small, large = line[min(line)], line[max(line)]
    positive = small["diff"] > 0 and small["holm_p"] < DECISION_P
    grows = small["diff"] > large["diff"]
    return {"rule": f"HTRON - Reinforce (last-20 return) at sigma {min(line):g} > 0 with Holm p < {DECISION_P}, "
                    f"and larger than at sigma {max(line):g}",
            "smallest_sigma": min(line), "largest_sigma": max(line),
            "diff_at_smallest": small["diff"], "holm_p_at_smallest": small["holm_p"],
            "diff_at_largest": large["diff"], "positive_and_significant": bool(positive),
            "larger_than_at_largest": bool(grows), "supported": bool(positive and grows)}


def markdown(diffs, verdict) -> str:
    lines = ["HTRON minus the other method at each sigma (goal scene, calibrated preset): difference of seed means "
             "[95 % Welch interval] (resolves: the smallest true difference a 5 % two-sided test detects with 80 % "
             f"power); Holm p over all {len(diffs)} read-outs.", "",
             "| sigma | comparison | return: HTRON - other [95 % CI] (resolves) | Holm p | "
             "goal rate: HTRON - other [95 % CI] (resolves) | Holm p |", "|---|---|---|---|---|---|"]
    rows = {}
    for d in diffs:
        rows.setdefault((d["sigma"], d["comparison"]), {})[d["metric"]] = d

    def fmt(d, scale, digits):
        return (f"{scale * d['diff']:+.{digits}f} [{scale * d['low']:+.{digits}f}, {scale * d['high']:+.{digits}f}] "
                f"({scale * d['resolvable']:.{digits}f})")

    for (sigma, comparison), m in rows.items():
        lines.append(f"| {sigma:g} | {comparison} | {fmt(m['return'], 1, 1)} | {m['return']['holm_p']:.2g} | "
                     f"{fmt(m['goal rate'], 100, 1)} pp | {m['goal rate']['holm_p']:.2g} |")
    lines += ["", f"Decision rule: {verdict['rule']}. HTRON - Reinforce is {verdict['diff_at_smallest']:+.1f} "
                  f"(Holm p {verdict['holm_p_at_smallest']:.2g}) at sigma {verdict['smallest_sigma']:g} and "
                  f"{verdict['diff_at_largest']:+.1f} at sigma {verdict['largest_sigma']:g}: the hypothesis is "
                  f"**{'supported' if verdict['supported'] else 'not supported'}**."]
    return "\n".join(lines) + "\n"


def plot(rows, path):
    """Mean last-20 return and goal rate against sigma, per method, with 95 % t-intervals over seeds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    sigmas = sorted({r["sigma"] for r in rows})
    for ax, (key, name), scale in zip(axes, METRICS, (1, 100)):
        for m in METHODS:
            stats = [mean_ci95(np.array([r[key] for r in rows if r["method"] == m and r["sigma"] == s])) for s in sigmas]
            mean = np.array([scale * s[0] for s in stats])
            half = np.array([scale * s[1] for s in stats])
            ax.errorbar(sigmas, mean, yerr=half, marker="o", capsize=3, color=paper.COLORS[m], label=paper.LABELS[m])
        ax.set_xscale("log")
        ax.set_xticks(sigmas, [f"{x:g}" for x in sigmas])
        ax.minorticks_off()
        ax.set_xlabel("policy scale sigma")
        ax.set_ylabel(f"last-20 {name}" + (" (%)" if scale == 100 else ""))
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    n = len({r["seed"] for r in rows})
    fig.suptitle(f"The sigma test: goal scene, calibrated preset, {n} seeds (95 % t-intervals over seeds)", fontsize=10)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)
