"""The verdict in RL's reporting standard (amendment 14 (f)), beside the Welch/Holm read-outs:
each run's last-20 return normalised per cell (0 a random policy, 1 the better planner:
experiments/verdict/scales.py), the interquartile mean per method per cell and over the five
120-episode cells with stratified-bootstrap 95 % intervals, the probability that HTRON improves
on each other method over those cells, and the performance profiles as one figure. The
statistics are rliable's (experiments/common/rl_report.py)."""

from __future__ import annotations

import numpy as np

from experiments.common import rl_report
from experiments.common.provenance import atomic_savefig
from htron_jax import registry

READ = "1x"  # the five 120-episode cells: Fig. 2's three scenes and the two other readings
TAUS = np.linspace(-0.5, 1.5, 81)  # normalised scores the profiles are drawn over


def score_table(rows, scales: dict):
    """({method: scores [seeds, cells]}, cells used, cells left out for want of a scale) over the
    120-episode cells: the methods every used cell trained, each run's return normalised."""
    cells = list(dict.fromkeys(r["cell"] for r in rows if r["read"] == READ and r["cell"] != "budget"))
    used = [c for c in cells if scales.get(c) is not None]
    left_out = [c for c in cells if c not in used]
    by = {}
    for r in rows:
        if r["cell"] in used and r["read"] == READ:
            by.setdefault(r["method"], {}).setdefault(r["cell"], {})[r["seed"]] = r["final_return"]
    scores = {}
    for method, per_cell in by.items():
        if set(per_cell) != set(used):
            continue  # not trained in every cell (a method whose cells are pending)
        seeds = sorted(per_cell[used[0]])
        scores[method] = np.stack([
            rl_report.normalised([per_cell[c][s] for s in seeds], scales[c]["random_return"],
                                 scales[c]["planner_return"], c) for c in used], axis=1)
    return scores, used, left_out


def report_rows(rows, scales: dict, reps: int = rl_report.REPS) -> list:
    """One row per (statistic, method[, other]): IQM per cell and aggregated, P(HTRON > other)
    (`reps` bootstrap resamples: amendment 14 (f)'s 10,000 unless a test asks for fewer)."""
    scores, used, left_out = score_table(rows, scales)
    out = []
    if not scores:
        return out
    for cell_index, cell in enumerate(used):
        for method, (v, low, high) in rl_report.iqm({m: s[:, [cell_index]] for m, s in scores.items()}, reps).items():
            out.append(dict(statistic="IQM", cell=cell, method=method, other="", value=v, low=low, high=high))
    for method, (v, low, high) in rl_report.iqm(scores, reps).items():
        out.append(dict(statistic="IQM", cell="all " + str(len(used)), method=method, other="", value=v, low=low,
                        high=high))
    if "htron" in scores:
        others = [m for m in scores if m != "htron"]
        for other, (v, low, high) in rl_report.probability_of_improvement(scores, "htron", others, reps).items():
            out.append(dict(statistic="P(improvement)", cell="all " + str(len(used)), method="htron", other=other,
                            value=v, low=low, high=high))
    for row in out:
        row["cells_left_out"] = " ".join(left_out)
    return out


def markdown(report) -> str:
    if not report:
        return "No RL report: no 120-episode cell has a scale (the planners do no better than random).\n"
    left = report[0]["cells_left_out"]
    lines = ["Normalised return (0: a random policy, 1: the better planner, per cell), interquartile mean over seeds "
             "[95 % stratified-bootstrap interval, 10,000 resamples] (rliable; amendment 14 (f))."
             + (f" Left out for want of a scale: {left}." if left else ""), ""]
    cells = list(dict.fromkeys(r["cell"] for r in report if r["statistic"] == "IQM"))
    methods = list(dict.fromkeys(r["method"] for r in report if r["statistic"] == "IQM"))
    lines += ["| method | " + " | ".join(cells) + " |", "|---|" + "---|" * len(cells)]
    iqm = {(r["cell"], r["method"]): r for r in report if r["statistic"] == "IQM"}
    for m in methods:
        lines.append(f"| {registry.get(m).short_label} | " + " | ".join(
            f"{iqm[(c, m)]['value']:.2f} [{iqm[(c, m)]['low']:.2f}, {iqm[(c, m)]['high']:.2f}]" for c in cells) + " |")
    poi = [r for r in report if r["statistic"] == "P(improvement)"]
    if poi:
        lines += ["", f"Probability that HTRON improves on each method over the {cells[-1][4:]} cells "
                  "[95 % interval] (0.5: neither):", "", "| other | P(HTRON > other) |", "|---|---|"]
        lines += [f"| {registry.get(r['other']).short_label} | {r['value']:.2f} [{r['low']:.2f}, {r['high']:.2f}] |"
                  for r in poi]
    return "\n".join(lines) + "\n"


def plot_profiles(rows, scales, path):
    """Performance profiles of every method: the fraction of runs above each normalised score."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scores, used, _ = score_table(rows, scales)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    if scores:
        profiles, intervals = rl_report.performance_profiles(scores, TAUS)
        for method in scores:
            entry = registry.get(method)
            ax.plot(TAUS, profiles[method], color=entry.color, lw=2.2 if method == "htron" else 1.4, label=entry.short_label)
            ax.fill_between(TAUS, intervals[method][0], intervals[method][1], color=entry.color, alpha=0.15, lw=0)
    ax.set_xlabel("normalised return (0: random policy, 1: best planner)")
    ax.set_ylabel("fraction of runs above")
    ax.set_title(f"Performance profiles over {len(used)} cells x seeds (rliable; amendment 14 (f))", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)
