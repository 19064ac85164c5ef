"""The verdict's read-outs (protocol amendments 8 and 10), from per-episode training metrics to
the differences.

Per seed: the mean return and the goal-reaching fraction (`success`) of the LAST episodes
before each read. Per (cell, read): (a) HTRON minus the best Gaussian baseline (of Reinforce,
PPO and TRPO, the one with the highest mean return on the held-out tuning seeds, so the
baseline is not picked on the seeds it is compared on), (b) HTRON minus Reinforce and (c), where
the cell trained it, HTRON minus each method that is not the paper's (`htron_jax.registry`;
SAC, amendment 13), each the difference of seed means with a 95 % Welch interval, the smallest
difference the seeds resolve (80 % power, two-sided 5 %), the Welch p-value and its Holm
adjustment over every read-out.
"""

from __future__ import annotations

import json
import os

import numpy as np

from experiments.common.provenance import REPO_ROOT, atomic_savefig
from experiments.common.rows import load_rows
from experiments.common.stats import ALPHA, holm, welch_diff_ci95
from experiments.common.which_method import which_method
from experiments.sweeps.runner import per_episode
from htron_jax import registry

LAST = 20
GAUSSIAN = ("reinforce", "ppo", "trpo")
METRICS = (("final_return", "return"), ("goal_fraction", "goal rate"))
TUNING = os.path.join("results", "study", "tuning.json")  # seeds 100-105: never reported, never read here
PER_SEED_TYPES = dict(episodes=int, seed=int, final_return=float, goal_fraction=float)


def per_seed_rows(cell, results, last: int = LAST) -> list:
    """One row per (read, method, seed) of a cell's SweepResults (`results`, in spec order),
    each the mean of the `last` episodes before the read (LAST; fewer only in a smoke test)."""
    rows = []
    for r in results:
        ret, goal = per_episode(r, "return"), per_episode(r, "success")
        for label, end in cell.reads:
            if end > ret.shape[1] or end < last:
                raise ValueError(f"{cell.name}: read {label} at episode {end} needs {last}..{ret.shape[1]} episodes")
            for i, seed in enumerate(r.spec.seeds):
                rows.append(dict(cell=cell.name, reading=cell.reading, scenario=cell.scenario, read=label,
                                 episodes=end, method=r.spec.method, seed=seed,
                                 final_return=float(ret[i, end - last:end].mean()),
                                 goal_fraction=float(goal[i, end - last:end].mean())))
    return rows


def _by_method(rows):
    out = {}
    for row in rows:
        out.setdefault(row["method"], []).append(row)
    return {m: sorted(v, key=lambda r: r["seed"]) for m, v in out.items()}


def held_out_ranking(tuning: dict) -> tuple:
    """GAUSSIAN ordered by mean last-20 return on the tuning seeds, each at its kept learning
    rate (`tuning`: results/study/tuning.json's contents), best first (amendment 10)."""
    def kept_return(method):
        m = tuning["methods"].get(method)
        if m is None:
            raise ValueError(f"held_out_ranking: the tuning runs have no {method!r}; re-run `make study`")
        for lr, (_, ret) in m["by_learning_rate"].items():
            if float(lr) == float(m["learning_rate"]):
                return ret
        raise ValueError(f"held_out_ranking: {method}'s kept learning rate {m['learning_rate']} has no tuning run")

    return tuple(sorted(GAUSSIAN, key=kept_return, reverse=True))


def load_ranking(path: str = TUNING) -> tuple:
    with open(os.path.join(REPO_ROOT, path)) as f:  # the committed study's, from any working directory
        return held_out_ranking(json.load(f))


def best_gaussian(rows, ranking=None) -> str:
    """The best Gaussian baseline among `rows` (one cell and read): the first of `ranking` (the
    held-out one) trained there; with no ranking, the highest mean final return in `rows`
    themselves (the same-seed choice, reported beside the held-out one)."""
    by = _by_method(rows)
    present = [m for m in GAUSSIAN if m in by]
    if not present:
        raise ValueError(f"best_gaussian: no Gaussian baseline among {sorted(by)}")
    if ranking is not None:
        return next(m for m in ranking if m in by)
    return max(present, key=lambda m: np.mean([r["final_return"] for r in by[m]]))


def differences(rows, ranking) -> list:
    """One row per (cell, read, comparison, metric): HTRON minus the other method, Welch 95 %,
    with Holm's adjustment of the p-values over every row (the verdict's family)."""
    groups = {}
    for row in rows:
        groups.setdefault((row["cell"], row["read"]), []).append(row)
    out = []
    for (cell, read), group in groups.items():
        by = _by_method(group)
        if "htron" not in by:
            raise ValueError(f"differences: cell {cell} read {read} has no HTRON rows")
        best, same_seed = best_gaussian(group, ranking), best_gaussian(group)
        others = [("htron - best gaussian", best), ("htron - reinforce", "reinforce")]
        others += [(f"htron - {m}", m) for m in registry.names(in_paper=False) if m in by]
        for comparison, other in others:
            for key, name in METRICS:
                a = [r[key] for r in by["htron"]]
                b = [r[key] for r in by[other]]
                w = welch_diff_ci95(a, b)
                out.append(dict(cell=cell, reading=group[0]["reading"], read=read, comparison=comparison,
                                baseline=other, metric=name, htron_mean=float(np.mean(a)),
                                baseline_mean=float(np.mean(b)), n_htron=len(a), n_baseline=len(b), **w,
                                excludes_zero=bool(w["low"] > 0 or w["high"] < 0),
                                same_seed_baseline=same_seed if comparison.endswith("gaussian") else other))
    for d, p in zip(out, holm([d["p_value"] for d in out])):
        d.update(holm_p=float(p), holm_rejects=bool(p <= ALPHA), family_size=len(out))
    return out


def which_method_rows(rows, last: int = LAST) -> list:
    """The user's table (amendment 13) from the per-seed rows: per scene, the best method of its
    Fig. 2 cell at 1x, and of the budget cell at 10x (goal reaching, the only scene run at 10x)."""
    picked = [dict(r, budget="1x") for r in rows if r["cell"].startswith("fig2/")]
    picked += [dict(r, budget="10x") for r in rows if r["cell"] == "budget" and r["read"] == "10x"]
    return which_method(picked, last)


def load_per_seed(path: str) -> list:
    """per_seed.csv's rows, typed as per_seed_rows writes them."""
    return load_rows(path, PER_SEED_TYPES)


def prefix_check(budget_results, short_results, episodes: int) -> dict:
    """Amendment 8's check that the first `episodes` of a long run are the short run: per method
    in both, the largest |return difference| over seeds and those episodes (0.0 = identical)."""
    short = {r.spec.method: r for r in short_results}
    out = {}
    for r in budget_results:
        if r.spec.method not in short:
            continue
        s = short[r.spec.method]
        if tuple(s.spec.seeds) != tuple(r.spec.seeds):
            raise ValueError(f"prefix_check: {r.spec.method} seeds differ ({s.spec.seeds} vs {r.spec.seeds})")
        a, b = per_episode(r, "return")[:, :episodes], per_episode(s, "return")[:, :episodes]
        out[r.spec.method] = float(np.max(np.abs(a - b)))
    return {"episodes": episodes, "max_abs_return_difference": out,
            "identical": bool(out) and all(v == 0.0 for v in out.values())}


def markdown(diffs) -> str:
    """The differences as a table (return and goal rate side by side), under a caption that
    says what its intervals, "resolves" and Holm's p are."""
    n = len(diffs)
    lines = [f"HTRON minus the other method: difference of seed means [95 % Welch t-interval over seeds, per "
             f"read-out] (resolves: the smallest true difference a 5 % two-sided Welch test detects with 80 % "
             f"power); Holm p: the Welch p-value adjusted over all {n} read-outs (family-wise 5 %: * when <= 0.05). "
             "The best Gaussian is chosen on the held-out tuning seeds 100-105.", "",
             "| cell | read | comparison | return: HTRON - other [95 % CI] (resolves) | Holm p | "
             "goal rate: HTRON - other [95 % CI] (resolves) | Holm p |", "|---|---|---|---|---|---|---|"]
    rows = {}
    for d in diffs:
        rows.setdefault((d["cell"], d["read"], d["comparison"], d["baseline"]), {})[d["metric"]] = d
    for (cell, read, comparison, baseline), m in rows.items():
        def fmt(d, scale, digits):
            return (f"{scale * d['diff']:+.{digits}f} [{scale * d['low']:+.{digits}f}, {scale * d['high']:+.{digits}f}]"
                    f" ({scale * d['resolvable']:.{digits}f})")
        def holm_p(d):
            return f"{d['holm_p']:.2g}" + (" *" if d["holm_rejects"] else "")
        lines.append(f"| {cell} | {read} | {comparison.replace('gaussian', f'Gaussian ({baseline})')} | "
                     f"{fmt(m['return'], 1, 1)} | {holm_p(m['return'])} | {fmt(m['goal rate'], 100, 1)} pp | "
                     f"{holm_p(m['goal rate'])} |")
    return "\n".join(lines) + "\n"


def plot(diffs, path):
    """A forest plot: each comparison's difference and 95 % interval, return and goal rate."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(dict.fromkeys((d["cell"], d["read"], d["comparison"], d["baseline"]) for d in diffs))
    fig, axes = plt.subplots(1, 2, figsize=(13, 0.38 * len(labels) + 1.6), sharey=True)
    for ax, (_, metric), scale in zip(axes, METRICS, (1, 100)):
        for y, key in enumerate(labels):
            d = next(x for x in diffs if (x["cell"], x["read"], x["comparison"], x["baseline"]) == key
                     and x["metric"] == metric)
            color = {"htron - reinforce": "tab:red", "htron - sac": "tab:cyan"}.get(d["comparison"], "tab:blue")
            ax.errorbar(scale * d["diff"], y, xerr=[[scale * (d["diff"] - d["low"])], [scale * (d["high"] - d["diff"])]],
                        fmt="o", color=color, capsize=3)
        ax.axvline(0, color="black", lw=0.8)
        ax.set_xlabel(f"HTRON minus other, {metric}" + (" (percentage points)" if scale == 100 else ""))
        ax.grid(alpha=0.3)
    axes[0].set_yticks(range(len(labels)))
    axes[0].set_yticklabels([f"{c} {r}: HTRON - {'best Gaussian, ' if k.endswith('gaussian') else ''}{b}"
                             for c, r, k, b in labels], fontsize=8)
    axes[0].invert_yaxis()
    n = max(d["n_htron"] for d in diffs)
    fig.suptitle(f"The verdict at {n} seeds: HTRON minus the best Gaussian baseline (blue; chosen on held-out "
                 "seeds), minus Reinforce (red) and minus SAC (cyan), differences of seed means, 95 % Welch intervals", fontsize=10)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)
