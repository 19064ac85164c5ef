"""The physics benchmark's figure: one panel per criterion, worst case per start set, one bar
per candidate, the target as a dashed line (a reader scans for bars above the line)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from experiments.common.provenance import atomic_savefig  # noqa: E402


def _per_set(motion, pick):
    return {label: float(np.max(pick(m))) for label, m in motion.items()}


PANELS = [  # title, target key, value per start set
    ("1. MJX vs C end-point gap (m)", "end_gap_m",
     lambda m: [m["agreement_mjx_vs_c"][c]["end_gap_m"] for c in m["commands"]]),
    ("1. MJX vs C yaw-change gap (%)", "yaw_gap_pct",
     lambda m: [m["agreement_mjx_vs_c"][c]["yaw_gap_pct"] for c in m["commands"]]),
    ("2. C vs reference, worst of yaw/path (%)", "convergence_pct",
     lambda m: [[m["convergence"]["c"][c]["yaw_gap_pct"], m["convergence"]["c"][c]["path_err_pct"]] for c in m["commands"]]),
    ("2. MJX vs reference, worst of yaw/path (%)", "convergence_pct",
     lambda m: [[m["convergence"]["mjx"][c]["yaw_gap_pct"], m["convergence"]["mjx"][c]["path_err_pct"]] for c in m["commands"]]),
    ("3. parking creep 10 s, worst backend (m)", "creep_m", lambda m: [m["creep_m"]["c"], m["creep_m"]["mjx"]]),
]


def plot(results, targets, path):
    names = list(results)
    labels = list(next(iter(results.values()))["motion"])
    fig, axes = plt.subplots(2, 3, figsize=(16, 8.5))
    width = 0.8 / len(names)
    for ax, (title, key, pick) in zip(axes.flat, PANELS):
        for i, n in enumerate(names):
            vals = _per_set(results[n]["motion"], pick)
            ax.bar(np.arange(len(labels)) + i * width, [vals[lb] for lb in labels], width, label=n)
        ax.axhline(targets[key], color="k", ls="--", lw=1)
        ax.set_title(title, fontsize=10)
        ax.set_xticks(np.arange(len(labels)) + 0.4 - width / 2, labels, rotation=45, ha="right", fontsize=8)
        ax.set_yscale("symlog", linthresh=targets[key])
    axes[0, 0].legend(fontsize=8)
    ax = axes.flat[-1]
    ax.axis("off")
    lines = ["worst case / target met?"]
    for n in names:
        s = results[n]["summary"]
        lines.append(f"{n}: C {s['c_steps_per_s']:.0f} steps/s (x{s.get('c_cost_ratio_vs_legacy')} of robot v1), "
                     f"MJX/C {s['mjx_over_c']}")
        lines.append("   " + ", ".join(f"{k}: {'yes' if v else 'NO'}" for k, v in s["meets"].items()))
        lines.append(f"   gap {s['end_gap_m']} m / {s['yaw_gap_pct']} %, conv C {s['convergence_c_pct']} % "
                     f"MJX {s['convergence_mjx_pct']} %, creep {s['creep_c_m']} / {s['creep_mjx_m']} m")
    ax.text(0, 1, "\n".join(lines), va="top", family="monospace", fontsize=7, wrap=True)
    fig.suptitle("Physics benchmark: worst case over commands per start set; dashed = target")
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)
