"""The study's figure: one panel per metric, the readings along x, methods as colours."""

from __future__ import annotations

from experiments.common.provenance import atomic_savefig
from experiments.paper import settings as paper  # its method tables: read at each access
from experiments.study.rules import R3_MIN_GOAL_FRACTION

METHODS = ("htron", "reinforce", "ppo", "trpo", "ppo_cauchy", "trpo_cauchy")


def plot_learning(rows, chosen, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [r[0] for r in chosen]
    keys = (("frac_halfway", "% of episodes reaching\nthe halfway bump", 100), ("frac_goal", "% of episodes\nreaching the goal", 100),
            ("final_return", "final return\n(last 20 episodes)", 1))
    fig, axes = plt.subplots(len(keys), 1, figsize=(max(15, 1.25 * len(labels)), 10), sharex=True)
    width = 0.8 / len(METHODS)
    for ax, (key, title, scale) in zip(axes, keys):
        for j, method in enumerate(METHODS):
            xs, ys, es = [], [], []
            for i, reading in enumerate(labels):
                row = next((r for r in rows if r["reading"] == reading and r["method"] == method), None)
                if row:
                    xs.append(i + (j - 2.5) * width)
                    ys.append(scale * float(row[key]))
                    es.append(scale * float(row[key + "_ci95"]))
            lower = [min(e, y) for y, e in zip(ys, es)] if scale != 1 else es  # a fraction's interval stops at 0
            ax.bar(xs, ys, width, yerr=[lower, es], color=paper.COLORS[method], label=paper.LABELS[method], capsize=2)
        ax.set_ylabel(title, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
        if scale != 1:
            ax.set_ylim(bottom=0)
    axes[0].legend(ncol=6, fontsize=8, loc="upper left")
    axes[-1].set_xticks(range(len(labels)), labels, rotation=25, ha="right")
    fig.suptitle("Interpretation study, goal scenario: the protocol's readings of what the paper leaves open "
                 "(120 episodes, sigma 0.25, seeds 100-105, mean and 95% CI over seeds)")
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)


def plot_learnability(r3, path):
    """R3: PPO at 10x the budget, the goal fraction of its final policies per learning rate."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(max(6, 2.5 * len(r3)), 4))
    lrs = sorted({lr for v in r3.values() for lr in v["eval_goal_fraction_by_learning_rate"]}, key=float)
    width = 0.8 / max(len(lrs), 1)
    for j, lr in enumerate(lrs):
        ys = [100 * v["eval_goal_fraction_by_learning_rate"].get(lr, float("nan")) for v in r3.values()]
        bars = ax.bar([i + (j - (len(lrs) - 1) / 2) * width for i in range(len(r3))], ys, width, label=f"lr {float(lr):g}")
        ax.bar_label(bars, fmt="%.0f", fontsize=7)
    ax.axhline(100 * R3_MIN_GOAL_FRACTION, color="k", ls="--", lw=1, label="R3 threshold")
    ax.set_xticks(range(len(r3)), list(r3), rotation=15, ha="right")
    ax.set_ylabel("% of evaluation episodes\nreaching the goal")
    ax.set_ylim(0, 100)
    ax.set_title("R3: PPO at 10x the budget (1200 episodes), seeds 100-102", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)


def plot_planners(rows, path):
    """R1/R2: one panel per (scenario, planner axis), the axis' values along x (literal first),
    DWA and Ego-graph success as bars, the paper's Table 1 rows as dashed lines of their colour."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = list(dict.fromkeys((r["scenario"], r["axis"]) for r in rows))
    ncols = min(4, len(panels))
    nrows = -(-len(panels) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.4 * ncols + 1, 3.6 * nrows), sharey=True, squeeze=False)
    for ax in axes.flat[len(panels):]:
        ax.axis("off")
    for ax, (scenario, axis) in zip(axes.flat, panels):
        mine = [r for r in rows if (r["scenario"], r["axis"]) == (scenario, axis)]
        values = list(dict.fromkeys(r["value"] for r in mine))
        for j, planner in enumerate(("dwa", "ego_graph")):
            by = {r["value"]: r for r in mine if r["planner"] == planner}
            xs = [i + (j - 0.5) * 0.4 for i in range(len(values))]
            bars = ax.bar(xs, [float(by[v]["success_pct"]) for v in values], 0.4, color=paper.COLORS[planner],
                          label=paper.LABELS[planner] if ax is axes.flat[0] else None)
            steps = [by[v]["steps_to_goal"] for v in values]
            ax.bar_label(bars, [("" if s in ("nan", "") else f"{float(s):.0f}") for s in steps], fontsize=6)
            ax.axhline(float(mine[[r["planner"] for r in mine].index(planner)]["paper_success_pct"]),
                       color=paper.COLORS[planner], ls="--", lw=1)
        ax.set_xticks(range(len(values)), values, rotation=30, ha="right", fontsize=7)
        ax.set_title(f"{scenario}: {axis}", fontsize=8)
        ax.grid(axis="y", alpha=0.3)
    for row in axes:
        row[0].set_ylabel("success %\n(bar labels: steps to goal)", fontsize=8)
    axes[0][0].set_ylim(0, 110)
    fig.legend(loc="upper right", fontsize=8, title="dashed: paper", title_fontsize=7)
    fig.suptitle("Interpretation study, planners (R1/R2): 102 episodes per bar, literal value first", fontsize=9)
    fig.tight_layout(rect=(0, 0, 0.93, 1))
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)
