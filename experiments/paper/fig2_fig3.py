"""Fig. 2 (every method at sigma 0.25) and Fig. 3 (the Gaussian baselines at sigma 0.5):
training curves per scenario, mean and 95% CI over seeds, plus the per-episode CSV and a
summary of the last episodes."""

from __future__ import annotations

import csv
import io
import os
import time

import numpy as np

from experiments.common.budget import gradient_steps
from experiments.common.provenance import atomic_savefig, atomic_write_csv, atomic_write_json, atomic_write_text, manifest
from experiments.common.stats import mean_ci95, smooth
from experiments.common.which_method import which_method
from experiments.paper.policies import FILE as POLICIES
from experiments.paper.policies import save as save_policies
from experiments.paper.settings import SCENARIO_TITLES, SCENARIOS, env_config, out_dir, settings, sigma_for, target_name
from experiments.paper.train_all import default_jobs, train_all
from experiments.sweeps.runner import per_episode
from htron_jax import registry
from htron_jax.train import make_config

CURVE_KEYS = ("return", "length", "success", "reached_goal", "steps_to_goal", "elevation_cost", "collisions", "flips")


def curves_csv(results, figure):
    """One row per (run, seed, sigma, training episode): every curve behind the figure."""
    buf = io.StringIO()
    w = csv.writer(buf)
    extra = sorted({k for r in results.values() for k in r.metrics if k.startswith("reward/")})
    w.writerow(["figure", "scenario", "method", "sigma", "seed", "episode", *CURVE_KEYS, *extra])
    for (method, scenario), r in results.items():
        for i, seed in enumerate(r.spec.seeds):
            for j, sigma in enumerate(r.spec.sigmas):
                per = {k: r.metrics[k][i, j].reshape(-1) for k in (*CURVE_KEYS, *extra) if k in r.metrics}
                for e in range(len(per["return"])):
                    w.writerow([figure, scenario, method, sigma, seed, e + 1,
                                *[f"{per[k][e]:.6g}" if k in per else "" for k in (*CURVE_KEYS, *extra)]])
    return buf.getvalue()


def methods_of(results):
    """The methods of `results`, in their order."""
    return list(dict.fromkeys(m for m, _ in results))


def episode_lengths(results):
    """Control steps per training episode, per scenario, from the env configs trained on."""
    return {sc: env_config(r.spec).episode_length for (_, sc), r in results.items()}


def plot_curves(results, figure, path, window=5, preset="literal"):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lengths = episode_lengths(results)
    scenarios = [sc for sc in SCENARIOS if any(k[1] == sc for k in results)]
    fig, axes = plt.subplots(1, len(scenarios), figsize=(16 if len(scenarios) > 1 else 8, 4.6), squeeze=False)
    axes = axes[0]
    for ax, scenario in zip(axes, scenarios):
        for method in methods_of(results):
            if (method, scenario) not in results:
                continue
            r = results[(method, scenario)]
            ret = per_episode(r, "return")  # [seeds, episodes]
            mean, half = mean_ci95(smooth(ret, window))
            ep = np.arange(1, ret.shape[1] + 1)
            entry = registry.get(method)
            label = f"{entry.label} (σ={'learned' if entry.learns_its_scale else f'{r.spec.sigmas[0]:g}'})"
            lw = 2.4 if method == "htron" else 1.4  # the paper's method, drawn bolder
            ax.plot(ep, mean, color=entry.color, lw=lw, label=label)
            ax.fill_between(ep, mean - half, mean + half, color=entry.color, alpha=0.15, lw=0)
        ax.set_title(SCENARIO_TITLES[scenario])
        if scenario in lengths:
            ax.set_xlabel(f"training episode ({lengths[scenario]} steps each)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(f"episode return (moving avg {window})")
    axes[-1].legend(loc="best", fontsize=8)
    n = len(next(iter(results.values())).spec.seeds)
    name = {"fig2": "Fig. 2 reproduction", "fig3": "Fig. 3 reproduction", "budget": "Fig. 2 at 10x budget"}[figure]
    fig.suptitle(f"{name} ({preset} preset): mean and 95% CI over {n} seeds", fontsize=10 if len(scenarios) == 1 else 12)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)


def summary_rows(results, last=20):
    """Per run: mean return of each seed's last `last` episodes (mean, CI over seeds), success rate,
    and what the result cost: env steps and gradient steps per run (experiments.common.budget),
    and the training seconds of the program it ran in (shared with its program's other methods)."""
    rows = []
    for (method, scenario), r in results.items():
        ret, succ = per_episode(r, "return"), per_episode(r, "success")
        tail = ret[:, -last:].mean(1)
        m, h = mean_ci95(tail[:, None])
        rows.append(dict(scenario=scenario, method=method,
                         sigma="learned" if registry.get(method).learns_its_scale else r.spec.sigmas[0],
                         final_return_mean=float(m[0]), final_return_ci95=float(h[0]),
                         final_success_rate=float(succ[:, -last:].mean()),
                         env_steps_per_run=int(round(per_episode(r, "length").sum(1).mean())),  # mean over seeds
                         gradient_steps_per_run=gradient_steps(r),
                         joint_program_train_s=round(r.wall_time_s, 1)))
    return rows


def seed_rows(results, last: int, **labels) -> list:
    """Per (method, seed) of SweepResults: last-`last` goal fraction and return, plus `labels`."""
    rows = []
    for r in results:
        ret, goal = per_episode(r, "return"), per_episode(r, "success")
        for i, seed in enumerate(r.spec.seeds):
            rows.append(dict(labels, method=r.spec.method, seed=int(seed), final_return=float(ret[i, -last:].mean()),
                             goal_fraction=float(goal[i, -last:].mean())))
    return rows


def print_table(rows):
    keys = list(rows[0])
    print(" | ".join(keys))
    for r in rows:
        print(" | ".join(f"{r[k]:.3g}" if isinstance(r[k], float) else str(r[k]) for k in keys))


def program_seconds(results):
    """Training seconds per scenario: a joint program's time is shared by all its methods, so each
    program (a scenario's methods may run in several) is counted once."""
    seen, out = set(), {}
    for (_, scenario), r in results.items():
        key = (scenario, r.spec.sigmas, r.wall_time_s)  # a program's methods share its wall time
        if key not in seen:
            seen.add(key)
            out[scenario] = round(out.get(scenario, 0.0) + r.wall_time_s, 2)
    return out


def figure_curves(figure, quick, jobs=None, preset="literal", backend="c", with_added=False):
    """Train (or resume) the figure's sweeps (`with_added`: the added methods too, see
    settings.target_name); write curves.csv, summary.csv, the PNG and the manifest."""
    t0 = time.time()
    jobs = jobs or default_jobs()
    engine = []  # how its programs ran, for the manifest
    results = train_all(figure, quick, jobs=jobs, preset=preset, backend=backend, engine_fn=engine.append,
                        with_added=with_added)
    folder = out_dir(target_name(figure, with_added), quick, preset, backend)
    atomic_write_text(os.path.join(folder, "curves.csv"), curves_csv(results, figure))
    rows = summary_rows(results)
    atomic_write_csv(os.path.join(folder, "summary.csv"), rows)
    plot_curves(results, figure, os.path.join(folder, f"{figure}.png"), preset=preset)
    outputs = ["curves.csv", "summary.csv", f"{figure}.png"]
    if figure == "fig2":  # the user's table at the paper's budget, 6 seeds (its 20-seed form: the verdict's)
        rows_by_seed = [row for sc in SCENARIOS for row in seed_rows(
            [r for (_, s), r in results.items() if s == sc], 20, scenario=sc, budget="1x")]
        atomic_write_csv(os.path.join(folder, "which_method.csv"), which_method(rows_by_seed, 20))
        save_policies(folder, results)  # Table 1 and Fig. 4 evaluate them on any machine (experiments/paper/policies.py)
        outputs += ["which_method.csv", POLICIES]
    s = settings(quick)
    spec = next(iter(results.values())).spec
    atomic_write_json(os.path.join(folder, "manifest.json"), manifest(
        config={"figure": figure, "with_added": with_added, "quick": quick, "preset": preset, "backend": backend, "jobs": jobs, "methods": methods_of(results),
                "scenarios": sorted({sc for _, sc in results}),
                "sigmas": {m: sigma_for(m, figure) for m in methods_of(results)}, "num_updates": spec.num_updates,
                "episodes_per_update": {m: make_config(m, **dict(r.spec.algo_overrides)).episodes_per_update
                                        for (m, _), r in results.items()},
                "episode_length": episode_lengths(results),
                "env_overrides": dict(spec.env_overrides),
                "run_keys": {f"{m}/{sc}": r.spec.key() for (m, sc), r in results.items()}},
        seeds=s["seeds"], wall_time_s=time.time() - t0,
        engine=engine,
        train_wall_time_s=program_seconds(results),
        resumed_updates={f"{m}/{sc}": r.resumed_from for (m, sc), r in results.items()},
        outputs=outputs))
    print_table(rows)
    print(f"wrote {folder}/ in {time.time() - t0:.0f} s")
    return results
