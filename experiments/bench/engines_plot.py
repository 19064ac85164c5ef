"""The engines benchmark's figure: planner rates per backend with their 95 % Wilson bars, then
one panel per learning method with C's and MJX's curves, mean and 95 % band over seeds, titled
with the row's equivalence verdict (engines_equivalence.py)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from experiments.common.provenance import atomic_savefig  # noqa: E402
from experiments.paper.settings import LABELS  # noqa: E402

COLORS = {"c": "tab:blue", "mjx": "tab:orange"}
NAMES = {"c": "MuJoCo C", "mjx": "MJX"}
RATES = (("success_rate", "o", "success"), ("reached_goal", "s", "reached goal"))


def _planner_panel(ax, rows):
    cells = list(dict.fromkeys((r["scenario"], r["method"]) for r in rows))
    by = {(r["scenario"], r["method"], r["backend"]): r for r in rows}
    offsets = np.linspace(-0.3, 0.3, len(RATES) * len(COLORS))
    for i, ((key, marker, what), backend) in enumerate((rate, b) for rate in RATES for b in COLORS):
        got = [(x, by[(*cell, backend)]) for x, cell in enumerate(cells) if (*cell, backend) in by]
        if not got:
            continue
        x = np.array([g[0] for g in got]) + offsets[i]
        pct = np.array([r[f"{key}_pct"] for _, r in got])
        err = np.array([[p - r[f"{key}_ci95_low_pct"], r[f"{key}_ci95_high_pct"] - p] for p, (_, r) in zip(pct, got)]).T
        ax.errorbar(x, pct, yerr=err, fmt=marker, color=COLORS[backend], capsize=3, ms=5,
                    mfc=COLORS[backend] if marker == "o" else "none", label=f"{NAMES[backend]}, {what}")
    ax.set_xticks(range(len(cells)), [f"{sc}\n{LABELS[m]}" for sc, m in cells], fontsize=8)
    ax.set_ylabel("rate (%) with 95 % Wilson interval")
    ax.set_ylim(-3, 103)
    ax.set_title("Table 1 planners, calibrated preset")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7, loc="lower left")


def _curve_panel(ax, method, by_backend, summary, verdict):
    for backend, curve in by_backend.items():
        mean, half = np.asarray(curve["mean"], float), np.asarray(curve["ci95"], float)
        ep = np.arange(1, mean.size + 1)
        s = summary[backend]
        ax.plot(ep, mean, color=COLORS[backend], lw=1.8, label=f"{NAMES[backend]}: final {s['final_return']:.1f}, "
                                                                 f"goal {s['goal_fraction']:.2f}")
        ax.fill_between(ep, mean - np.nan_to_num(half), mean + np.nan_to_num(half), color=COLORS[backend], alpha=0.2, lw=0)
    ax.set_title(f"{LABELS[method]}, goal reaching: {verdict['verdict']}", fontsize=10)
    ax.set_xlabel("training episode")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")


def plot(rows, curves, summaries, curve_verdicts, path):
    fig, axes = plt.subplots(1, 1 + len(curves), figsize=(6 + 5 * len(curves), 4.6), squeeze=False)
    axes = axes[0]
    _planner_panel(axes[0], rows)
    for ax, (method, by_backend) in zip(axes[1:], curves.items()):
        _curve_panel(ax, method, by_backend, summaries[method], curve_verdicts[method])
    if len(axes) > 1:
        axes[1].set_ylabel("episode return (moving avg 5)")
    fig.suptitle("The same numbers on either engine? MuJoCo C vs MJX; mean and 95 % CI over seeds; "
                 "verdicts: TOST at +-5 points (rates), +-10 % of C (returns)", fontsize=11)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)
