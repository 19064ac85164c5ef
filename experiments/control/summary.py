"""Read-outs of the grid: per-seed rows, per-cell rates with 95% Wilson intervals, the figure."""

from __future__ import annotations

import numpy as np

from experiments.common.provenance import atomic_savefig
from experiments.common.stats import wilson_ci95
from htron_jax import registry


def seed_rows(method, metrics, sigmas, deltas, seeds, paper_budget, last):
    """One row per (sigma, delta, seed): did it ever reach each goal, when first, and its last-`last` rates."""
    rows = []
    for i, sigma in enumerate(sigmas):
        for j, delta in enumerate(deltas):
            for k, seed in enumerate(seeds):
                glob, loc = metrics["reached_global"][i, j, k] > 0, metrics["reached_local"][i, j, k] > 0
                rows.append({
                    "method": method, "sigma": sigma, "delta": delta, "seed": seed,
                    "ever_global": int(glob.any()), "ever_global_by_paper_budget": int(glob[:paper_budget].any()),
                    "first_global_episode": int(np.argmax(glob)) + 1 if glob.any() else "",
                    "ever_local": int(loc.any()),
                    "last_global_episodes": int(glob[-last:].sum()), "last_local_episodes": int(loc[-last:].sum()),
                    "last_mean_return": round(float(metrics["return"][i, j, k, -last:].mean()), 3),
                })
    return rows


def _rate(prefix, k, n):
    lo, hi = wilson_ci95(k, n)
    rate = np.asarray(k, float) / np.asarray(n, float)
    return {prefix: round(float(rate), 4), f"{prefix}_lo": round(float(lo), 4), f"{prefix}_hi": round(float(hi), 4)}


def cell_rows(rows, last):
    """One row per (method, sigma, delta) from `seed_rows`: rates over seeds (ever reached) and
    over seeds x last episodes (pooled; the Wilson interval treats those episodes as independent,
    which understates the width when seeds differ)."""
    cells = {}
    for r in rows:
        cells.setdefault((r["method"], r["sigma"], r["delta"]), []).append(r)
    out = []
    for (method, sigma, delta), group in cells.items():
        n = len(group)
        total = lambda key: sum(r[key] for r in group)  # noqa: E731
        out.append({
            "method": method, "sigma": sigma, "delta": delta, "seeds": n,
            **_rate("ever_global", total("ever_global"), n),
            **_rate("ever_global_by_paper_budget", total("ever_global_by_paper_budget"), n),
            **_rate("last_global_rate", total("last_global_episodes"), n * last),
            **_rate("ever_local", total("ever_local"), n),
            **_rate("last_local_rate", total("last_local_episodes"), n * last),
            "last_mean_return": round(float(np.mean([r["last_mean_return"] for r in group])), 3),
        })
    return out


def plot(cells, title, path):
    """Two panels against delta (log axis): ever reaching the global goal, and the last-episode rate."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 5), sharey=True)
    styles = {m: (registry.get(m).color, line) for m, line in zip(("htron", "reinforce"), ("-", "--"))}
    sigmas = sorted({c["sigma"] for c in cells})
    for ax, key, label in zip(axes, ("ever_global", "last_global_rate"),
                              ("seeds that ever reach the global goal", "global-goal rate, last 20 episodes")):
        for method, (color, line) in styles.items():
            for n, sigma in enumerate(sigmas):
                group = sorted((c for c in cells if c["method"] == method and c["sigma"] == sigma),
                               key=lambda c: c["delta"])
                if not group:
                    continue
                x = np.array([c["delta"] for c in group]) * (1 + 0.04 * (n - 1) + (0.015 if method == "htron" else 0))
                y = np.array([c[key] for c in group])
                err = np.array([[c[key] - c[f"{key}_lo"] for c in group], [c[f"{key}_hi"] - c[key] for c in group]])
                ax.errorbar(x, y, yerr=err, color=color, linestyle=line, marker="os^"[n % 3], capsize=3,
                            alpha=0.45 + 0.55 * (n + 1) / len(sigmas), label=f"{method}, sigma={sigma:g}")
        ax.set_xscale("log")
        ax.set_xlabel("delta (action bound, ||a||_inf <= delta)")
        ax.set_title(label)
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("fraction (95% Wilson interval)")
    axes[1].legend(fontsize=8, loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)
