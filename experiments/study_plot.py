"""The study's figure: one panel per metric, the readings along x, methods as colours."""

from __future__ import annotations

METHODS = ("htron", "reinforce", "ppo", "trpo", "ppo_cauchy", "trpo_cauchy")


def plot_learning(rows, chosen, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from experiments.provenance import atomic_savefig
    from experiments.paper import COLORS, LABELS

    labels = [r[0] for r in chosen]
    keys = (("frac_halfway", "episodes reaching the halfway bump"), ("frac_goal", "episodes reaching the goal"),
            ("final_return", "final return (last 20 episodes)"))
    fig, axes = plt.subplots(len(keys), 1, figsize=(15, 10), sharex=True)
    width = 0.8 / len(METHODS)
    for ax, (key, title) in zip(axes, keys):
        for j, method in enumerate(METHODS):
            xs, ys, es = [], [], []
            for i, reading in enumerate(labels):
                row = next((r for r in rows if r["reading"] == reading and r["method"] == method), None)
                if row:
                    xs.append(i + (j - 2.5) * width)
                    ys.append(row[key])
                    es.append(row[key + "_ci95"])
            ax.bar(xs, ys, width, yerr=es, color=COLORS[method], label=LABELS[method], capsize=2)
        ax.set_ylabel(title, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(ncol=6, fontsize=8, loc="upper left")
    axes[-1].set_xticks(range(len(labels)), labels, rotation=15)
    fig.suptitle("Interpretation study, goal scenario: the protocol's readings of what the paper leaves open "
                 "(120 episodes, sigma 0.25, seeds 100-105, mean and 95% CI over seeds)")
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)
