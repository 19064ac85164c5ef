"""Engines benchmark: the same numbers on either engine? The committed results run on MuJoCo C
(`backend="c"`); the env's default is MJX (the GPU path). Here the paper's own pipeline runs once
on each, and an equivalence test per row (engines_equivalence.py; margins fixed in protocol
amendment 10) says whether the headline numbers depend on which engine stepped the robot.

    python -m experiments.bench.engines                  # full: every scenario, the paper's sizes
    python -m experiments.bench.engines --quick          # smoke test: goal only, 2 seeds, 5 updates
    python -m experiments.bench.engines --readout-only   # re-read engines.json's numbers, run nothing

1. Table 1's planner rows: DWA and Ego-graph, calibrated preset, each scenario, on Table 1's
   episodes (seeds 0-5 x 17, keys PRNGKey(10000 + seed): table1.evaluate_planners), each row
   through table1.table_row. Success and goal-reached rates with 95 % Wilson intervals, steps,
   and each episode's outcome per seed (for a paired or clustered read-out).
2. Fig. 2's goal-reaching curves of PPO and HTRON (calibrated preset, sigma 0.25, seeds 0-5,
   120 updates): Fig. 2's own specs (settings.run_spec) with only the backend replaced, trained
   as one joint program per backend (experiments.sweeps.joint, checkpointed, resumable). Final
   return and goal fraction per seed (mean of its last 20 episodes), mean and 95 % t-interval
   over seeds; the goal fraction also as a pooled rate with its 95 % Wilson interval and a 95 %
   cluster-bootstrap interval over seeds (a trained policy's episodes are not independent).
   The C curves are Fig. 2's own (same specs; a joint program is bit-identical per spec).

Writes <out>/engines.json (provenance manifest with every number) and engines.png. The old
"MJX inside C's interval" check stays in planner_agreement / curve_agreement as a description
only: it is neither a test of difference nor of equivalence.

Cost on 2 CPU cores, from niced probes while another job kept the load at 5-8 (this process got
~0.7 of a core): planners for 102 episodes, both planners, compiles included, C ~50 s (goal) /
~150 s (obstacles, lidar) / ~50 s (terrain), MJX ~200 / ~370 / ~210 s; training (6 seeds x PPO
+ HTRON, 120 updates) C ~100 s (34 s compile, 5.4 s per 10 updates), MJX ~480 s (89 s compile,
32 s per 10 updates). Full run ~27 min measured that way: tight for `make bench-engines`' 30 min
timeout on a loaded box, roughly half on an idle one. --quick: 214-246 s measured.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time

import numpy as np

import envs
from experiments.bench.engines_equivalence import (MARGINS, PLANNER_RATES, curve_equivalence, engine_pairs,
                                                  planner_equivalence, verdict_of)
from experiments.common.provenance import (add_allow_dirty_argument, atomic_write_json, device_description, manifest,
                                           refuse_dirty_tree)
from experiments.common.stats import cluster_bootstrap_rate, mean_ci95, smooth, wilson_ci95
from experiments.paper.settings import FULL, SCENARIOS, checkpoint_dir, run_spec, sigma_for
from experiments.paper.table1 import evaluate_planners, rate_cells, table_row
from experiments.sweeps.joint import joint_task
from experiments.sweeps.runner import per_episode
from experiments.sweeps.thread_pool import run_in_threads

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
    p.add_argument("--readout-only", action="store_true",
                   help="run nothing: recompute the equivalence read-outs of <out>/engines.json's numbers")
    args = add_allow_dirty_argument(p).parse_args(argv)
    args.out = args.out or (QUICK_OUT_DIR if args.quick else OUT_DIR)
    return args


def sizes_of(quick):
    """Run sizes: Table 1's and Fig. 2's (settings.FULL; updates None: run_spec's own), or QUICK."""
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
    out = []
    for scenario, method, c, mjx in engine_pairs(rows):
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
    over every seed's last episodes, with its 95 % Wilson interval (goal_fraction_wilson95) and
    its 95 % cluster-bootstrap interval over seeds (goal_fraction_cluster95; None with one seed)."""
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
               goal_fraction_wilson95=[float(v) for v in wilson_ci95(hits, reached[:, -n:].size)],
               goal_fraction_cluster95=cluster95((reached[:, -n:] > 0.5).sum(1), n))
    return out


def cluster95(hits_per_seed, episodes_per_seed):
    """The 95 % cluster-bootstrap interval over seeds of a pooled rate (None with one seed)."""
    hits = np.asarray(hits_per_seed)
    if hits.size < 2:
        return None
    return list(cluster_bootstrap_rate(hits, np.full(hits.size, episodes_per_seed)))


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
                                      mean_episode_steps=round(float(np.mean(m["length"])), 1), eval_wall_s=wall,
                                      **{f"{k}_per_episode": (np.asarray(m[k]) > 0.5).astype(int).tolist()
                                         for k in ("success", "reached_goal")}))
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

def print_report(planner_verdicts, curve_verdicts):
    print("\nplanners, MJX minus C in percentage points [90 % Newcombe interval]; margin +-5 points:")
    for v in planner_verdicts:
        cells = " | ".join(f"{k} {v[f'{k}_mjx_minus_c_pp']:+.1f} [{v[f'{k}_ci90_pp'][0]:+.1f}, {v[f'{k}_ci90_pp'][1]:+.1f}] "
                           f"{v[f'{k}_verdict']}" + (f" (needs {v[f'{k}_seeds_for_margin']} seeds)"
                                                     if v[f"{k}_seeds_for_margin"] else "") for k in PLANNER_RATES)
        print(f"  {v['scenario']:<9} {v['method']:<9} {cells}")
    print(f"curves ({CURVE_SCENARIO}, last {LAST} episodes per seed), MJX minus C [90 % Welch interval over seeds]:")
    for method, v in curve_verdicts.items():
        cells = " | ".join(f"{k} {v[f'{k}_mjx_minus_c']:+.2f} [{v[f'{k}_ci90'][0]:+.2f}, {v[f'{k}_ci90'][1]:+.2f}] "
                           f"(margin {v[f'{k}_margin']:.2f}) {v[f'{k}_verdict']}"
                           + (f" (needs {v[f'{k}_seeds_for_margin']} seeds)" if v[f"{k}_seeds_for_margin"] else "")
                           for k in ("final_return", "goal_fraction"))
        print(f"  {method:<6} {cells}")


def equivalence_readouts(done, episodes_per_seed):
    """engines.json's equivalence sections from its planner rows and curve summaries."""
    planners = planner_equivalence(done["planner_rows"], episodes_per_seed)
    for row in planners:
        row["verdict"] = verdict_of(row, PLANNER_RATES)
    out = {"equivalence_margins": MARGINS, "planner_equivalence": planners}
    if "curve_summary" in done:
        curves = curve_equivalence(done["curve_summary"])
        for row in curves.values():
            row["verdict"] = verdict_of(row, ("final_return", "goal_fraction"))
        out["curve_equivalence"] = curves
    return out


def readout_only(path):
    """Recompute the equivalence sections (and the goal fraction's cluster interval) of the
    committed `path` from its own numbers; the run's record stays, the read-out's is added."""
    import json

    from experiments.bench.engines_plot import plot  # matplotlib: only when a plot is drawn (see main)

    t0 = time.perf_counter()
    with open(path) as f:
        done = json.load(f)
    for by_backend in done.get("curve_summary", {}).values():
        for s in by_backend.values():
            hits = np.rint(np.asarray(s["goal_fraction_per_seed"]) * s["last_episodes"]).astype(int)
            s["goal_fraction_cluster95"] = cluster95(hits, s["last_episodes"])
    done.update(equivalence_readouts(done, done["config"]["planners"]["episodes_per_seed"]))
    done["readout"] = manifest(config={"readout_only": True, "ran": f"nothing: re-read {os.path.basename(path)}'s "
                                       "numbers (its run: the fields above)", "inputs": [path]},
                               seeds=done["seeds"], wall_time_s=time.perf_counter() - t0,
                               device=device_description(with_jax=False),
                               outputs=["engines.json: equivalence_margins, planner_equivalence, curve_equivalence, "
                                        "curve_summary.*.*.goal_fraction_cluster95", "engines.png"])
    atomic_write_json(path, done)
    plot(done["planner_rows"], done["curves"], done["curve_summary"], done["curve_equivalence"],
         os.path.join(os.path.dirname(path), "engines.png"))
    print_report(done["planner_equivalence"], done["curve_equivalence"])


def main(argv=None):
    args = parse_args(argv)  # before engines_plot's import (matplotlib, kept lazy): --help stays quick
    refuse_dirty_tree(args.allow_dirty, args.out)
    if args.readout_only:
        return readout_only(os.path.join(args.out, "engines.json"))
    from experiments.bench.engines_plot import plot

    sizes = sizes_of(args.quick)
    t0 = time.perf_counter()
    path = os.path.join(args.out, "engines.json")
    config = {"mode": "quick" if args.quick else "full", "preset": PRESET, "backends": BACKENDS,
              "planners": {"scenarios": sizes["scenarios"], "seeds": sizes["seeds"],
                           "episodes_per_seed": sizes["episodes_per_seed"],
                           "episodes": "Table 1's: seed s on the resets of PRNGKey(10000 + s) (table1.eval_key)",
                           "rows": "table1.table_row per (scenario, planner, backend), plus reached_goal_* and "
                                   "mean_episode_steps",
                           "agreement": "planner_agreement: MJX's rate inside C's 95 % Wilson interval "
                                        "(a description, not a test)", "verdict": "planner_equivalence"},
              "curves": {"scenario": CURVE_SCENARIO, "methods": CURVE_METHODS, "last_episodes": LAST,
                         "smoothing_window": WINDOW, "specs": {f"{s.method}/{b}": s.as_dict() for b in BACKENDS
                                                               for s in curve_specs(b, sizes)},
                         "agreement": "curve_agreement: MJX's mean inside C's mean ± 95 % t half-width "
                                      "(a description, not a test)", "verdict": "curve_equivalence"}}
    done = {"load_before": list(os.getloadavg())}

    def write(complete):  # after the planners too: a run stopped in training keeps them
        atomic_write_json(path, manifest(config=config, seeds=sizes["seeds"], wall_time_s=time.perf_counter() - t0,
                                         complete=complete, load_after=list(os.getloadavg()), **done,
                                         outputs=["engines.json", "engines.png"]))

    rows = planner_rows(sizes)
    done.update(planners_wall_s=round(time.perf_counter() - t0, 1), planner_rows=rows,
                planner_agreement=planner_agreement(rows))
    done.update(equivalence_readouts(done, sizes["episodes_per_seed"]))
    write(complete=False)
    summaries, curves = curve_results(train_curves(sizes))
    done.update(curve_summary=summaries, curve_agreement=curve_agreement(summaries), curves=curves)
    done.update(equivalence_readouts(done, sizes["episodes_per_seed"]))
    write(complete=True)
    plot(rows, curves, summaries, done["curve_equivalence"], os.path.join(args.out, "engines.png"))
    print_report(done["planner_equivalence"], done["curve_equivalence"])
    print(f"wrote {path}, engines.png in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
