"""The verdict's read-outs (protocol amendments 8, 10, 13 and 14), from per-episode training
metrics to the differences and their words.

Per seed: the mean return and the goal-reaching fraction (`success`) of the LAST episodes
before each read. Per (cell, read), amendment 14 (b)'s comparisons: HTRON minus the best
Gaussian baseline (of Reinforce, PPO and TRPO, the one with the highest mean return on the
held-out tuning seeds, so the baseline is not picked on the seeds it is compared on), HTRON
minus Reinforce, HTRON minus each method that is not the paper's (`htron_jax.registry`; SAC,
amendment 13), and the like-for-like heavy-tail pairs PPO (Cauchy) minus PPO and TRPO (Cauchy)
minus TRPO. Each is a difference of seed means with a 95 % Welch interval and the smallest
difference the seeds resolve (80 % power, two-sided 5 %); its words ("different", "equivalent
within +-m", "undetermined", or no claim at a goal-rate floor) come from the Welch and TOST
p-values Holm-adjusted over the declared family (experiments/common/equivalence.py).
"""

from __future__ import annotations

import json
import os

import numpy as np

from experiments.common.provenance import REPO_ROOT, atomic_savefig
from experiments.common.rows import load_rows, rows_of_text
from experiments.common.equivalence import GOAL_RATE_MARGIN, RETURN_MARGIN_OF_SCALE, claim, read_family
from experiments.common.stats import ALPHA, welch_diff_ci95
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


HEAVY_TAIL_PAIRS = (("ppo_cauchy", "ppo"), ("trpo_cauchy", "trpo"))  # amendment 14 (b): like for like


def comparisons(by: dict, ranking) -> list:
    """The declared comparisons of one (cell, read), whose methods are `by`'s: (label, method,
    other) with other None where the cell has not trained it yet (a method added by amendment,
    pending). Amendment 14 (b): HTRON minus the best Gaussian, minus Reinforce and minus each
    added method; PPO (Cauchy) minus PPO; TRPO (Cauchy) minus TRPO where the cell trains TRPO."""
    rows = [row for rows in by.values() for row in rows]
    out = [("htron - best gaussian", "htron", best_gaussian(rows, ranking)), ("htron - reinforce", "htron", "reinforce")]
    out += [(f"htron - {m}", "htron", m if m in by else None) for m in registry.names(in_paper=False)]
    out += [(f"{a} - {b}", a, b) for a, b in HEAVY_TAIL_PAIRS if a in by and b in by]
    return out


def differences(rows, ranking, scales=None) -> list:
    """One row per (cell, read, comparison, metric) read so far: the first method minus the
    other, Welch 95 %, and amendment 14's words (experiments.common.equivalence): Holm-adjusted
    Welch and TOST p-values over the declared family (pending read-outs count as p = 1), a goal
    rate margin of 5 points and a return margin of 5 % of the cell's scale (`scales`: {cell:
    planner - random return, or None}; without it no return equivalence can be shown)."""
    groups = {}
    for row in rows:
        groups.setdefault((row["cell"], row["read"]), []).append(row)
    out, declared = [], 0
    for (cell, read), group in groups.items():
        by = _by_method(group)
        if "htron" not in by:
            raise ValueError(f"differences: cell {cell} read {read} has no HTRON rows")
        same_seed = best_gaussian(group)
        scale = (scales or {}).get(cell)
        for comparison, method, other in comparisons(by, ranking):
            declared += len(METRICS)
            if other is None:
                continue
            for key, name in METRICS:
                a = [r[key] for r in by[method]]
                b = [r[key] for r in by[other]]
                w = welch_diff_ci95(a, b)
                margin = GOAL_RATE_MARGIN if key == "goal_fraction" else (
                    RETURN_MARGIN_OF_SCALE * scale if scale else None)
                out.append(dict(cell=cell, reading=group[0]["reading"], read=read, comparison=comparison,
                                method=method, baseline=other, metric=name, method_mean=float(np.mean(a)),
                                baseline_mean=float(np.mean(b)), n_method=len(a), n_baseline=len(b), **w,
                                excludes_zero=bool(w["low"] > 0 or w["high"] < 0),
                                same_seed_baseline=same_seed if comparison.endswith("gaussian") else other,
                                a=a, b=b, welch_p=w["p_value"], goal_rate=key == "goal_fraction", margin=margin))
    family = read_family(out, declared)
    for d in family:
        for k in ("a", "b", "welch_p", "goal_rate"):
            d.pop(k)
        d["holm_p"] = d.pop("welch_p_holm")
        d.update(holm_rejects=bool(d["holm_p"] < ALPHA), read_outs_so_far=len(family), shown_words=shown_words(d),
                 label=_label(d["comparison"], d["method"], d["baseline"]))
    return family


def which_method_rows(rows, last: int = LAST) -> list:
    """The user's table (amendment 13) from the per-seed rows: per scene, the best method of its
    Fig. 2 cell at 1x, and of the budget cell at 10x (goal reaching, the only scene run at 10x)."""
    picked = [dict(r, budget="1x") for r in rows if r["cell"].startswith("fig2/")]
    picked += [dict(r, budget="10x") for r in rows if r["cell"] == "budget" and r["read"] == "10x"]
    return which_method(picked, last)


def load_per_seed(path: str) -> list:
    """per_seed.csv's rows, typed as per_seed_rows writes them."""
    return load_rows(path, PER_SEED_TYPES)


def per_seed_of_text(text: str, source: str) -> list:
    """load_per_seed on per_seed.csv's text before it is written (the assembled slices)."""
    return rows_of_text(text, PER_SEED_TYPES, source)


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


def _label(comparison, method, baseline):
    """A comparison as a reader says it: "HTRON - Gaussian (ppo)", "PPO (Cauchy) - PPO"."""
    if comparison.endswith("gaussian"):
        return f"HTRON - best Gaussian ({registry.get(baseline).short_label})"
    return f"{registry.get(method).short_label} - {registry.get(baseline).short_label}"


def markdown(diffs) -> str:
    """The differences as a table (return and goal rate side by side) with amendment 14's words,
    under a caption that says what its intervals, margins and p-values are."""
    n = len(diffs)
    size = diffs[0]["family_size"] if diffs else 0
    lines = [f"First method minus the other: difference of seed means [95 % Welch t-interval over seeds] "
             f"(resolves: the smallest true difference a 5 % two-sided Welch test detects with 80 % power). "
             f"Words (amendment 14): \"different\" when the Welch p, Holm-adjusted over the declared family of "
             f"{size} read-outs ({n} read so far; the others count as p = 1), is below 0.05; \"equivalent within "
             "+-m\" when the TOST p, adjusted alike, is below 0.05 (m: 5 goal-rate points; 5 % of the cell's "
             "planner-minus-random return); \"undetermined\" otherwise; no claim where both arms' goal rate is "
             "0 (or 1) in every seed. The best Gaussian is chosen on the held-out tuning seeds 100-105.", "",
             "| cell | read | comparison | return: difference [95 % CI] (resolves) | return: words | "
             "goal rate: difference [95 % CI] (resolves) | goal rate: words |", "|---|---|---|---|---|---|---|"]
    rows = {}
    for d in diffs:
        rows.setdefault((d["cell"], d["read"], d["comparison"], d["method"], d["baseline"]), {})[d["metric"]] = d
    for (cell, read, comparison, method, baseline), m in rows.items():
        def fmt(d, scale, digits):
            return (f"{scale * d['diff']:+.{digits}f} [{scale * d['low']:+.{digits}f}, {scale * d['high']:+.{digits}f}]"
                    f" ({scale * d['resolvable']:.{digits}f})")

        lines.append(f"| {cell} | {read} | {m['return']['label']} | {fmt(m['return'], 1, 1)} | "
                     f"{m['return']['shown_words']} | {fmt(m['goal rate'], 100, 1)} pp | {m['goal rate']['shown_words']} |")
    return "\n".join(lines) + "\n"


def shown_words(d) -> str:
    """A read-out's words as the tables print them: a goal-rate margin in percentage points
    ("equivalent within +-5 pp"), a return margin in return units."""
    if not d["margin"]:
        return d["words"]
    shown = f"+-{100 * d['margin']:.3g} pp" if d["metric"] == "goal rate" else f"+-{d['margin']:.3g}"
    return d["words"].replace(f"+-{d['margin']:g}", shown)


WORD_KINDS = ("first higher", "first lower", "equivalent", "undetermined", "no claim")


def _kind(d) -> str:
    """Which of WORD_KINDS a read-out's claim is (a difference inside the margin is a difference)."""
    said = claim(d["holm_p"], d["tost_p_holm"], d["floor"])
    if said.startswith("different"):
        return "first higher" if d["diff"] > 0 else "first lower"
    return said


def word_counts(diffs) -> list:
    """The verdict in words: per comparison and metric, in how many (cell, read)s its words say the
    first method is higher, lower, equivalent, undetermined or nothing (a floor), and where; the
    `summary` is what the headline prints ("lower 7, undetermined 1 (of 8)")."""
    groups = {}
    for d in diffs:
        groups.setdefault((d["comparison"], d["metric"]), []).append(d)
    out = []
    for (comparison, metric), group in groups.items():
        where = {k: [f"{d['cell']} {d['read']}" for d in group if _kind(d) == k] for k in WORD_KINDS}
        baselines = list(dict.fromkeys(d["baseline"] for d in group))  # the best Gaussian may differ by cell
        label = _label(comparison, group[0]["method"], baselines[0]) if len(baselines) == 1 else (
            "HTRON - best Gaussian (" + ", ".join(registry.get(b).short_label for b in baselines) + ")")
        said = ", ".join(f"{k.replace('first ', '')} {len(v)}" for k, v in where.items() if v)
        out.append(dict(comparison=comparison, label=label, method=group[0]["method"], baselines=" ".join(baselines),
                        metric=metric, read_outs=len(group), summary=f"{said} (of {len(group)})",
                        **{k.replace(" ", "_"): len(v) for k, v in where.items()},
                        **{k.replace(" ", "_") + "_in": "; ".join(v) for k, v in where.items()}))
    return out


def plot(diffs, path):
    """A forest plot: each comparison's difference and 95 % interval, return and goal rate."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(dict.fromkeys((d["cell"], d["read"], d["comparison"], d["method"], d["baseline"]) for d in diffs))
    fig, axes = plt.subplots(1, 2, figsize=(13, 0.38 * len(labels) + 1.6), sharey=True)
    for ax, (_, metric), scale in zip(axes, METRICS, (1, 100)):
        for y, key in enumerate(labels):
            d = next(x for x in diffs if (x["cell"], x["read"], x["comparison"], x["method"], x["baseline"]) == key
                     and x["metric"] == metric)
            color = registry.get(d["baseline"]).color if d["method"] == "htron" else "tab:gray"
            ax.errorbar(scale * d["diff"], y, xerr=[[scale * (d["diff"] - d["low"])], [scale * (d["high"] - d["diff"])]],
                        fmt="o", color=color, capsize=3)
        ax.axvline(0, color="black", lw=0.8)
        ax.set_xlabel(f"first minus other, {metric}" + (" (percentage points)" if scale == 100 else ""))
        ax.grid(alpha=0.3)
    axes[0].set_yticks(range(len(labels)))
    axes[0].set_yticklabels([f"{c} {r}: {_label(k, m, b)}" for c, r, k, m, b in labels], fontsize=8)
    axes[0].invert_yaxis()
    n = max(d["n_method"] for d in diffs)
    fig.suptitle(f"The verdict at {n} seeds: HTRON minus the best Gaussian baseline (chosen on held-out seeds), minus "
                 "Reinforce and minus each added method (the other's colour); Cauchy minus Gaussian pairs (grey); "
                 "differences of seed means, 95 % Welch intervals", fontsize=9)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)
