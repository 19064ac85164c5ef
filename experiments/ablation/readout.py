"""The ablation's read-outs (protocol amendments 9 and 10): per seed, per variant, and each
variant minus the paper's variant.

Per (method, variant, read, seed): the mean return and goal fraction (`success`) of the LAST
episodes before the read, and whether the seed reached the goal in any training episode up to
it. Per (method, variant, read): the variant minus the paper variant of the same method, the
difference of seed means with a 95 % Welch interval, the smallest difference the seeds resolve
(80 % power, two-sided 5 %), the Welch p-value and its Holm adjustment over every such read-out.
"""

from __future__ import annotations

import csv
import os

import numpy as np

from experiments.ablation.cells import REFERENCE
from experiments.common.provenance import atomic_savefig
from experiments.common.rows import BOOL, load_rows
from experiments.common.stats import ALPHA, holm, mean_ci95, smooth, welch_diff_ci95
from experiments.sweeps.runner import per_episode

METRICS = (("final_return", "return"), ("goal_fraction", "goal rate"))
BUDGET_CURVES = os.path.join("results", "calibrated", "budget", "curves.csv")  # Fig. 2's 10x cell, 6 seeds
PER_SEED_TYPES = dict(episodes=int, seed=int, final_return=float, goal_fraction=float, goal_episodes=int,
                      reached_goal=BOOL.__getitem__)


def reference_check(runs, results, path: str = BUDGET_CURVES) -> dict:
    """The paper variant's spec is the committed 10x budget cell's (same seeds, sizes and
    overrides), so its returns must be that run's: every episode's return, written as its CSV
    writes it ('.6g'), against `path`. A mismatch means the estimator's default path moved
    (htron_jax/ changed its numbers). None when `path` is absent or holds none of these runs."""
    if not os.path.exists(path):
        return {"path": path, "identical": None, "note": "file absent: nothing compared"}
    with open(path, newline="") as f:
        committed = {(row["method"], int(row["seed"]), int(row["episode"])): row["return"] for row in csv.DictReader(f)}
    compared, mismatches = {}, {}
    for run, r in zip(runs, results):
        if run.variant != REFERENCE:
            continue
        ret = per_episode(r, "return")
        for i, seed in enumerate(r.spec.seeds):
            for e in range(ret.shape[1]):
                want = committed.get((run.method, seed, e + 1))
                if want is None:
                    continue
                compared[run.method] = compared.get(run.method, 0) + 1
                mismatches[run.method] = mismatches.get(run.method, 0) + (f"{ret[i, e]:.6g}" != want)
    if not compared:
        return {"path": path, "identical": None, "note": "no episode of these runs in the file"}
    return {"path": path, "episodes_compared": compared, "mismatches": mismatches,
            "identical": all(v == 0 for v in mismatches.values())}


def per_seed_rows(runs, results, reads, last: int) -> list:
    """One row per (read, run, seed); `results` are the SweepResults of `runs`, in order."""
    rows = []
    for run, r in zip(runs, results):
        ret, goal = per_episode(r, "return"), per_episode(r, "success")
        for label, end in reads:
            if end > ret.shape[1] or end < last:
                raise ValueError(f"{run.method}/{run.variant}: read {label} at episode {end} needs "
                                 f"{last}..{ret.shape[1]} episodes")
            for i, seed in enumerate(r.spec.seeds):
                rows.append(dict(method=run.method, variant=run.variant, read=label, episodes=end, seed=seed,
                                 final_return=float(ret[i, end - last:end].mean()),
                                 goal_fraction=float(goal[i, end - last:end].mean()),
                                 reached_goal=bool(goal[i, :end].max() > 0),
                                 goal_episodes=int(goal[i, :end].sum())))
    return rows


def load_per_seed(path: str) -> list:
    """per_seed.csv's rows, typed as per_seed_rows writes them."""
    return load_rows(path, PER_SEED_TYPES)


def _group(rows):
    out = {}
    for row in rows:
        out.setdefault((row["method"], row["read"], row["variant"]), []).append(row)
    return {k: sorted(v, key=lambda r: r["seed"]) for k, v in out.items()}


def summary(rows) -> list:
    """One row per (method, read, variant): seed means with 95 % t half-widths, seeds that ever
    reached the goal, and the variant minus the paper variant (Welch) in return and goal rate,
    with p-values Holm-adjusted over every variant's read-outs (None in the paper variant's own
    row: every row has the same fields, for the CSV)."""
    groups, out = _group(rows), []
    for (method, read, variant), group in groups.items():
        ref = groups.get((method, read, REFERENCE))
        if ref is None:
            raise ValueError(f"summary: {method} at {read} has no {REFERENCE!r} variant to compare with")
        row = dict(method=method, read=read, episodes=group[0]["episodes"], variant=variant, n_seeds=len(group),
                   seeds_reaching_goal=sum(r["reached_goal"] for r in group),
                   goal_episodes=sum(r["goal_episodes"] for r in group))
        for key, name in METRICS:
            values = np.array([r[key] for r in group])
            mean, half = mean_ci95(values)
            row[f"{key}_mean"], row[f"{key}_ci95"] = float(mean), float(half)
            w = welch_diff_ci95(values, [r[key] for r in ref]) if variant != REFERENCE else {}
            row.update({f"{key}_minus_paper": w.get("diff"), f"{key}_minus_paper_low": w.get("low"),
                        f"{key}_minus_paper_high": w.get("high"), f"{key}_resolvable": w.get("resolvable"),
                        f"{key}_minus_paper_p": w.get("p_value")})
        out.append(row)
    cells = [(row, key) for row in out for key, _ in METRICS if row["variant"] != REFERENCE]
    adjusted = holm([row[f"{key}_minus_paper_p"] for row, key in cells]) if cells else []
    for row in out:
        for key, _ in METRICS:
            row[f"{key}_minus_paper_holm_p"] = row[f"{key}_minus_paper_holm_rejects"] = None
    for (row, key), p in zip(cells, adjusted):
        row[f"{key}_minus_paper_holm_p"], row[f"{key}_minus_paper_holm_rejects"] = float(p), bool(p <= ALPHA)
    for row in out:
        row["family_size"] = len(cells)
    return out


def markdown(table) -> str:
    """The summary as a table under a caption: return and goal rate, and the difference from the
    paper variant with its resolvable difference and Holm-adjusted p."""
    n = table[0]["family_size"] if table else 0
    lines = ["Seed means ± 95 % t half-width over seeds; minus paper: difference of seed means [95 % Welch "
             "t-interval] (resolves: the smallest true difference a 5 % two-sided Welch test detects with 80 % "
             f"power; Holm p: the Welch p-value adjusted over all {n} variant read-outs, * when <= 0.05).", "",
             "| method | read | variant | return | minus paper [95 % CI] (resolves; Holm p) | goal rate | "
             "minus paper [95 % CI] (resolves; Holm p) | seeds ever at goal |", "|---|---|---|---|---|---|---|---|"]
    for r in table:
        pp = "" if r["variant"] == REFERENCE else " pp"

        def diff(key, scale, digits):
            if r["variant"] == REFERENCE:
                return "(reference)"
            star = " *" if r[f"{key}_minus_paper_holm_rejects"] else ""
            return (f"{scale * r[f'{key}_minus_paper']:+.{digits}f} [{scale * r[f'{key}_minus_paper_low']:+.{digits}f}, "
                    f"{scale * r[f'{key}_minus_paper_high']:+.{digits}f}] ({scale * r[f'{key}_resolvable']:.{digits}f}; "
                    f"{r[f'{key}_minus_paper_holm_p']:.2g}{star})")
        lines.append(f"| {r['method']} | {r['read']} | {r['variant']} | {r['final_return_mean']:.1f} "
                     f"± {r['final_return_ci95']:.1f} | {diff('final_return', 1, 1)} | "
                     f"{100 * r['goal_fraction_mean']:.1f} % | {diff('goal_fraction', 100, 1)}{pp} | "
                     f"{r['seeds_reaching_goal']}/{r['n_seeds']} |")
    return "\n".join(lines) + "\n"


def plot(runs, results, last: int, path, title: str):
    """Training curves: the mean over seeds of the `last`-episode moving return and goal rate,
    one line per variant, a panel per (method, metric)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = list(dict.fromkeys(run.method for run in runs))
    fig, axes = plt.subplots(len(methods), 2, figsize=(12, 3.6 * len(methods)), squeeze=False)
    for run, r in zip(runs, results):
        row = methods.index(run.method)
        for col, (key, scale, label) in enumerate((("return", 1, "return"), ("success", 100, "goal rate (%)"))):
            curve = scale * smooth(per_episode(r, key), last).mean(0)
            axes[row, col].plot(np.arange(1, curve.size + 1), curve, label=run.variant,
                                lw=2.0 if run.variant == REFERENCE else 1.2)
            axes[row, col].set_title(f"{run.method}: {label}, mean of {len(r.spec.seeds)} seeds "
                                     f"(moving {last}-episode window)", fontsize=9)
            axes[row, col].set_xlabel("training episode")
            axes[row, col].grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)
