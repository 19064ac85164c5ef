"""Engines benchmark (issue 16, point 6): the same numbers on either engine. The committed
results run on MuJoCo C (`backend="c"`); the env's default is MJX (the GPU path). Here the
paper's own pipeline runs once on each, so a reader can see whether the headline numbers depend
on which engine stepped the robot.

    python -m experiments.bench.engines            # full: every scenario, the paper's sizes
    python -m experiments.bench.engines --quick    # smoke test: goal only, 2 seeds, 5 updates

1. Table 1's planner rows: DWA and Ego-graph, calibrated preset, each scenario, on Table 1's
   episodes (seeds 0-5 x 17, keys PRNGKey(10000 + seed): table1.evaluate_planners), each row
   through table1.table_row. Success and goal-reached rates with 95 % Wilson intervals, steps.
   Verdict per row: MJX's rate lies inside C's 95 % interval.
2. Fig. 2's goal-reaching curves of PPO and HTRON (calibrated preset, sigma 0.25, seeds 0-5,
   120 updates): Fig. 2's own specs (settings.run_spec) with only the backend replaced, trained
   as one joint program per backend (experiments.sweeps.joint, checkpointed, resumable). Final
   return (mean of each seed's last 20 episodes), mean and 95 % t-interval over seeds, and the
   goal fraction of those episodes with the 95 % Wilson interval of the pooled episodes (a rate,
   treated as Table 1 treats rates: a t-interval over seeds that all score 0 has zero width, so
   one MJX episode at the goal would fail it; the first full run, at 484b78f, did exactly that);
   verdict: MJX's number lies inside C's interval. The C curves are Fig. 2's own (same specs; a
   joint program is bit-identical per spec).

Writes <out>/engines.json (provenance manifest with every number) and engines.png.

Cost on 2 CPU cores, from niced probes at 36380da while another job kept the load at 5-8
(this process got ~0.7 of a core): planners for 102 episodes, both planners, compiles included,
C ~50 s (goal) / ~150 s (obstacles, lidar) / ~50 s (terrain), MJX ~200 / ~370 / ~210 s;
training (6 seeds x PPO + HTRON, 120 updates) C ~100 s (34 s compile, 5.4 s per 10 updates),
MJX ~480 s (89 s compile, 32 s per 10 updates). Full run ~27 min measured that way: tight for
`make bench-engines`' 30 min timeout on a loaded box, roughly half on an idle one. --quick:
214-246 s measured (compiles dominate).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time

import numpy as np

from experiments.common import provenance  # noqa: F401  (records the commit at process start)
from experiments.common.stats import mean_ci95, smooth, wilson_ci95
from experiments.sweeps.runner import per_episode

BACKENDS = ("c", "mjx")
CURVE_METHODS = ("ppo", "htron")
CURVE_SCENARIO = "goal"
PRESET = "calibrated"
LAST = 20  # training episodes behind a final number (as fig2_fig3.summary_rows)
WINDOW = 5  # moving average of the plotted curves (as Fig. 2)
QUICK = dict(scenarios=("goal",), seeds=(0, 1), episodes_per_seed=3, num_updates=5, chunk_updates=5)
OUT_DIR = os.path.join("results", "engines")
QUICK_OUT_DIR = os.path.join("results", "quick", "engines")


def parse_args(argv=None):
    p = argparse.ArgumentParser(prog="python -m experiments.bench.engines", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="goal scene, 2 seeds, 5 updates, 6 planner episodes")
    p.add_argument("--out", default=None, help=f"output folder (default {OUT_DIR}, {QUICK_OUT_DIR} with --quick)")
    args = p.parse_args(argv)
    args.out = args.out or (QUICK_OUT_DIR if args.quick else OUT_DIR)
    return args


def sizes_of(quick):
    """Run sizes: Table 1's and Fig. 2's (settings.FULL; updates None: run_spec's own), or QUICK."""
    from experiments.paper.settings import FULL, SCENARIOS

    if quick:
        return QUICK
    return dict(scenarios=SCENARIOS, seeds=FULL["seeds"], episodes_per_seed=FULL["eval_episodes_per_seed"],
                num_updates=None, chunk_updates=None)


# ---------------------------------------------------------------- verdicts (pure, tested)

def inside(value, low, high):
    """Whether `value` lies in [low, high]; None when any of them is undefined (NaN, None)."""
    if any(v is None or math.isnan(v) for v in (value, low, high)):
        return None
    return bool(low <= value <= high)


def planner_agreement(rows, metrics=("success_rate", "reached_goal")):
    """Per (scenario, planner) with both backends: C's rate and 95 % interval, MJX's rate, and
    whether MJX's lies inside C's, per metric; `agrees` when every metric's does."""
    by = {(r["scenario"], r["method"], r["backend"]): r for r in rows}
    out = []
    for (scenario, method, backend), c in by.items():
        mjx = by.get((scenario, method, "mjx"))
        if backend != "c" or mjx is None:
            continue
        row = dict(scenario=scenario, method=method)
        for k in metrics:
            low, high = c[f"{k}_ci95_low_pct"], c[f"{k}_ci95_high_pct"]
            row.update({f"{k}_c_pct": c[f"{k}_pct"], f"{k}_c_ci95_pct": [low, high], f"{k}_mjx_pct": mjx[f"{k}_pct"],
                        f"{k}_mjx_inside_c": inside(mjx[f"{k}_pct"], low, high)})
        verdicts = [row[f"{k}_mjx_inside_c"] for k in metrics]
        row["agrees"] = None if None in verdicts else all(verdicts)
        out.append(row)
    return out


def curve_summary(returns, reached, last=LAST):
    """Final numbers of one method on one backend from its training episodes [seeds, episodes]:
    each seed's mean return and goal fraction over its last `last` episodes, then mean and 95 %
    t half-width over seeds (NaN half-width with one seed); the goal fraction also as a pooled rate
    over every seed's last episodes, with its 95 % Wilson interval (goal_fraction_wilson95)."""
    returns, reached = np.asarray(returns, float), np.asarray(reached, float)
    if returns.ndim != 2 or returns.shape != reached.shape or returns.size == 0:
        raise ValueError(f"curve_summary: need returns and reached [seeds, episodes] of one shape, "
                         f"got {returns.shape} and {reached.shape}")
    n = min(last, returns.shape[1])
    out = {"seeds": int(returns.shape[0]), "last_episodes": int(n)}
    for name, per_seed in (("final_return", returns[:, -n:].mean(1)), ("goal_fraction", (reached[:, -n:] > 0.5).mean(1))):
        mean, half = mean_ci95(per_seed)
        out.update({name: float(mean), f"{name}_ci95": float(half), f"{name}_per_seed": [round(float(v), 4) for v in per_seed]})
    hits = int((reached[:, -n:] > 0.5).sum())
    out.update(goal_episodes=int(reached[:, -n:].size), goal_hits=hits,
               goal_fraction_wilson95=[float(v) for v in wilson_ci95(hits, reached[:, -n:].size)])
    return out


def curve_agreement(summaries):
    """{method: {key_mjx_inside_c: bool or None, ..., agrees}} from {method: {backend: curve_summary}}:
    the final return inside C's t-interval over seeds, the goal fraction inside C's Wilson interval."""
    out = {}
    for method, by_backend in summaries.items():
        c, mjx = by_backend["c"], by_backend["mjx"]
        verdicts = {"final_return_mjx_inside_c": inside(mjx["final_return"], c["final_return"] - c["final_return_ci95"],
                                                        c["final_return"] + c["final_return_ci95"]),
                    "goal_fraction_mjx_inside_c": inside(mjx["goal_fraction"], *c["goal_fraction_wilson95"])}
        out[method] = {**verdicts, "agrees": None if None in verdicts.values() else all(verdicts.values())}
    return out


# ---------------------------------------------------------------- part 1: planners

def planner_rows(sizes):
    """Table 1's planner rows on each backend, plus the goal-reached rate and the mean episode
    length; `eval_wall_s` is both planners' evaluation on that env, compiles included."""
    import envs
    from experiments.paper.table1 import evaluate_planners, rate_cells, table_row

    rows = []
    for scenario in sizes["scenarios"]:
        for backend in BACKENDS:
            env = envs.make(f"htron_{scenario}", preset=PRESET, backend=backend)
            t0 = time.perf_counter()
            metrics = evaluate_planners(env, sizes["seeds"], sizes["episodes_per_seed"])
            wall = round(time.perf_counter() - t0, 1)
            if not metrics:
                raise RuntimeError("engines: htron_jax.planners is missing; the planner rows need it")
            for name, m in metrics.items():
                rows.append(table_row(scenario, name, m, backend=backend,
                                      **rate_cells("reached_goal", np.asarray(m["reached_goal"]) > 0.5),
                                      mean_episode_steps=round(float(np.mean(m["length"])), 1), eval_wall_s=wall))
            print(f"planners {scenario}/{backend}: {wall:.0f} s " + ", ".join(
                f"{r['method']} {r['success_rate_pct']:.1f} %" for r in rows[-len(metrics):]), flush=True)
    return rows


# ---------------------------------------------------------------- part 2: learning curves

def with_backend(spec, backend):
    """`spec` with only its env's backend replaced."""
    overrides = dict(spec.env_overrides)
    if "backend" not in overrides:
        raise ValueError(f"with_backend: spec {spec.method}/{spec.scenario} names no backend")
    return dataclasses.replace(spec, env_overrides=tuple((k, backend if k == "backend" else v)
                                                         for k, v in spec.env_overrides))


def curve_specs(backend, sizes):
    """Fig. 2's calibrated goal specs of CURVE_METHODS on `backend` (quick: fewer seeds and updates)."""
    from experiments.paper.settings import run_spec, sigma_for

    specs = []
    for method in CURVE_METHODS:
        spec = with_backend(run_spec(method, CURVE_SCENARIO, sigma_for(method, "fig2"), False, PRESET), backend)
        if sizes["num_updates"] is not None:
            spec = dataclasses.replace(spec, seeds=tuple(sizes["seeds"]), num_updates=sizes["num_updates"],
                                       chunk_updates=sizes["chunk_updates"])
        specs.append(spec)
    return specs


def train_curves(sizes):
    """{backend: [SweepResult per CURVE_METHODS]}: one joint program per backend, one at a time."""
    from experiments.paper.settings import checkpoint_dir
    from experiments.sweeps.joint import joint_task
    from experiments.sweeps.thread_pool import run_in_threads

    groups = {b: curve_specs(b, sizes) for b in BACKENDS}
    tasks = [joint_task(f"{CURVE_SCENARIO}/{b}", specs, checkpoint_dir(), len(specs[0].seeds) * len(specs))
             for b, specs in groups.items()]
    return dict(zip(groups, run_in_threads(tasks, 1)))


def curve_results(trained):
    """(summaries {method: {backend: curve_summary}}, curves {method: {backend: mean, ci95}})."""
    summaries, curves = {}, {}
    for backend, results in trained.items():
        for r in results:
            method, ret = r.spec.method, per_episode(r, "return")
            summaries.setdefault(method, {})[backend] = {
                **curve_summary(ret, per_episode(r, "reached_goal")),
                "train_wall_s": round(r.wall_time_s, 1), "resumed_updates": r.resumed_from, "run_key": r.spec.key()}
            mean, half = mean_ci95(smooth(ret, WINDOW))
            curves.setdefault(method, {})[backend] = {"mean": np.round(mean, 3).tolist(), "ci95": np.round(half, 3).tolist()}
    return summaries, curves


# ---------------------------------------------------------------- output

def print_report(rows, planner_verdicts, summaries, curve_verdicts):
    print("\nplanners (success %, reached goal %, [C's 95 % Wilson interval]):")
    by = {(r["scenario"], r["method"], r["backend"]): r for r in rows}
    for v in planner_verdicts:
        c, mjx = by[(v["scenario"], v["method"], "c")], by[(v["scenario"], v["method"], "mjx")]
        print(f"  {v['scenario']:<9} {v['method']:<9} success C {c['success_rate_pct']:5.1f} "
              f"[{c['success_rate_ci95_low_pct']:.1f}, {c['success_rate_ci95_high_pct']:.1f}] MJX {mjx['success_rate_pct']:5.1f}"
              f" | reached C {c['reached_goal_pct']:5.1f} MJX {mjx['reached_goal_pct']:5.1f} | steps C "
              f"{c['avg_trajectory_length_steps']} MJX {mjx['avg_trajectory_length_steps']} | agrees: {v['agrees']}")
    print(f"curves ({CURVE_SCENARIO}, last {LAST} episodes per seed; return: mean ± 95 % t half-width over seeds; "
          "goal: pooled rate [95 % Wilson]):")
    for method, by_backend in summaries.items():
        cells = " | ".join(f"{b}: return {s['final_return']:.2f} ± {s['final_return_ci95']:.2f}, goal "
                           f"{s['goal_fraction']:.3f} [{s['goal_fraction_wilson95'][0]:.3f}, "
                           f"{s['goal_fraction_wilson95'][1]:.3f}], {s['train_wall_s']:.0f} s"
                           for b, s in by_backend.items())
        print(f"  {method:<6} {cells} | agrees: {curve_verdicts[method]['agrees']}")


def main(argv=None):
    args = parse_args(argv)  # before the imports below (jax, matplotlib): --help stays instant
    from experiments.bench.engines_plot import plot
    from experiments.common.provenance import atomic_write_json, manifest

    sizes = sizes_of(args.quick)
    t0 = time.perf_counter()
    path = os.path.join(args.out, "engines.json")
    config = {"mode": "quick" if args.quick else "full", "preset": PRESET, "backends": BACKENDS,
              "planners": {"scenarios": sizes["scenarios"], "seeds": sizes["seeds"],
                           "episodes_per_seed": sizes["episodes_per_seed"],
                           "episodes": "Table 1's: seed s on the resets of PRNGKey(10000 + s) (table1.eval_key)",
                           "rows": "table1.table_row per (scenario, planner, backend), plus reached_goal_* and "
                                   "mean_episode_steps",
                           "verdict": "MJX's success (and reached-goal) rate inside C's 95 % Wilson interval"},
              "curves": {"scenario": CURVE_SCENARIO, "methods": CURVE_METHODS, "last_episodes": LAST,
                         "smoothing_window": WINDOW, "specs": {f"{s.method}/{b}": s.as_dict() for b in BACKENDS
                                                               for s in curve_specs(b, sizes)},
                         "verdict": "MJX's mean over seeds inside C's mean ± 95 % t half-width"}}
    done = {"load_before": list(os.getloadavg())}

    def write(complete):  # after the planners too: a run stopped in training keeps them
        atomic_write_json(path, manifest(config=config, seeds=sizes["seeds"], wall_time_s=time.perf_counter() - t0,
                                         complete=complete, load_after=list(os.getloadavg()), **done,
                                         outputs=["engines.json", "engines.png"]))

    rows = planner_rows(sizes)
    done.update(planners_wall_s=round(time.perf_counter() - t0, 1), planner_rows=rows,
                planner_agreement=planner_agreement(rows))
    write(complete=False)
    summaries, curves = curve_results(train_curves(sizes))
    done.update(curve_summary=summaries, curve_agreement=curve_agreement(summaries), curves=curves)
    write(complete=True)
    plot(rows, curves, summaries, done["curve_agreement"], os.path.join(args.out, "engines.png"))
    print_report(rows, done["planner_agreement"], summaries, done["curve_agreement"])
    print(f"wrote {path}, engines.png in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
