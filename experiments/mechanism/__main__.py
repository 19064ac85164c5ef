"""CLI of the mechanism measurement: `python -m experiments.mechanism [--quick] [--episodes N] [--out DIR]`
(see the package docstring)."""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import envs
from experiments import mechanism as protocol
from experiments.common.backend import add_backend_argument
from experiments.common.cli import output_folder
from experiments.common.provenance import (add_allow_dirty_argument, atomic_write_csv, atomic_write_json, manifest,
                                           refuse_dirty_tree)
from experiments.common.reproduced import report
from experiments.mechanism.measure import initial_groups, measure
from experiments.mechanism.summary import group_rows, plot
from experiments.paper.table1 import eval_key

# A smoke test: every scenario, 2 inits x 8 episodes of 50 steps per head and sigma.
QUICK = dict(init_seeds=(0, 1), episodes=16, episode_length=50)
TITLE = "INITIAL POLICY, BEFORE LEARNING ({preset} preset): Cauchy (HTRON) vs Gaussian (Reinforce) heads"


def parse_args(argv=None):
    p = argparse.ArgumentParser(prog="python -m experiments.mechanism", description=(
        "Mechanism: what a Cauchy head changes over a Gaussian one BEFORE any learning. The calibrated "
        "preset's initial networks (8 init seeds) explore each scenario; writes exploration.csv, exploration.png "
        "and mechanism.json (progress towards the goal, halfway/goal rates with Wilson intervals, actions at "
        "the bound)."))
    p.add_argument("--quick", action="store_true",
                   help="a smoke test (2 inits x 8 episodes of 50 steps) under results/quick/mechanism")
    p.add_argument("--episodes", type=int, default=None,
                   help=f"episodes per (scenario, head, sigma), split evenly over the init seeds and rounded up "
                        f"(default {protocol.EPISODES}; {QUICK['episodes']} with --quick)")
    p.add_argument("--out", default=None,
                   help="output folder (default results/mechanism, or results/quick/mechanism with --quick)")
    args = add_allow_dirty_argument(add_backend_argument(p)).parse_args(argv)
    if args.episodes is not None and args.episodes < 1:
        p.error(f"--episodes must be >= 1, got {args.episodes}")
    return args


def main(argv=None):
    args = parse_args(argv)
    seeds = QUICK["init_seeds"] if args.quick else protocol.INIT_SEEDS
    episodes = args.episodes or (QUICK["episodes"] if args.quick else protocol.EPISODES)
    per_seed = math.ceil(episodes / len(seeds))
    env_options = {"backend": args.backend, **({"episode_length": QUICK["episode_length"]} if args.quick else {})}
    folder = output_folder(args, "mechanism")
    refuse_dirty_tree(args.allow_dirty, folder)
    os.makedirs(folder, exist_ok=True)

    t0, rows, fractions, timings, lengths = time.time(), [], {}, {}, {}
    for scenario in protocol.SCENARIOS:
        t = time.time()
        env = envs.make(f"htron_{scenario}", preset=protocol.PRESET, **env_options)
        groups = initial_groups(env, protocol.SIGMAS, protocol.HEADS, protocol.PRESET)
        data = measure(env, groups, seeds, per_seed)
        rows += group_rows(scenario, groups, data)
        fractions[scenario] = {(h, s): data["progress_best_m"][:, g] / data["d0"][:, g]
                               for g, (h, _, s, _) in enumerate(groups)}
        timings[scenario], lengths[scenario] = round(time.time() - t, 1), groups[0][3].episode_length
        print(f"{scenario}: {len(groups)} groups x {len(seeds)} inits x {per_seed} episodes x "
              f"{lengths[scenario]} steps in {timings[scenario]} s", file=sys.stderr, flush=True)
    wall = time.time() - t0

    atomic_write_csv(os.path.join(folder, "exploration.csv"), rows)
    n = len(seeds) * per_seed
    title = (TITLE.format(preset=protocol.PRESET) + f"\n{n} episodes per bar ({len(seeds)} init seeds x {per_seed}), "
             f"{lengths['goal']}-step episodes, actions sampled as in training")
    plot(rows, fractions, title, os.path.join(folder, "exploration.png"))
    atomic_write_json(os.path.join(folder, "mechanism.json"), manifest(
        config={"target": "mechanism", "quick": args.quick, "what": "initial policy, before learning",
                "preset": protocol.PRESET, "scenarios": list(protocol.SCENARIOS),
                "env": "envs.make(f'htron_{scenario}', preset, **env_options)", "env_options": env_options,
                "episode_length": lengths,
                "heads": {h: f"make_config({m!r}, **ALGO_PRESETS[{protocol.PRESET!r}][{m!r}])"
                          for h, m in protocol.HEADS.items()},
                "sigmas": list(protocol.SIGMAS),
                "networks": f"{len(seeds)} init seeds: trainer.init(PRNGKey(seed), sigma), the initial network of "
                            "training seed `seed`; both heads' configs build the same network from a seed",
                "episodes_per_init": per_seed, "episodes_per_cell": n,
                "episode_keys": "init seed s: the resets and step keys of experiments.paper.table1.eval_key(s) = "
                                "PRNGKey(10000 + s), the same for every head and sigma",
                "eval_keys": {str(s): [int(x) for x in eval_key(s)] for s in seeds},
                "actions": "sampled by the trainers' act (training's sampling), projected to ||a||_inf <= "
                           "config.action_bound by the rollout; at_bound_*: |raw a_i| >= 1 over the valid steps",
                "progress": "progress_best = d0 - min_t d_goal (start included), progress_final = d0 - final d_goal; "
                            "_m in metres, _frac over d0; *_mean_ci95_inits: 95% t half-width of the mean over inits",
                "rates": "pooled over inits x episodes with 95% Wilson intervals (_lo, _hi); _init_min/_max: the "
                         "per-init extremes",
                "timings_s": timings},
        seeds=seeds, wall_time_s=wall, outputs=["exploration.csv", "exploration.png"], results=rows))
    print(f"wrote {folder}/exploration.csv, exploration.png, mechanism.json ({wall:.0f} s)")
    for r in rows:
        print(f"{r['scenario']:>9} {r['head']:>8} sigma={r['sigma']:<4g} best={r['progress_best_m_mean']:.2f} m "
              f"(p90 {r['progress_best_m_p90']:.2f}, max {r['progress_best_m_max']:.2f}) "
              f"final={r['progress_final_m_mean']:.2f} m  halfway={r['reached_halfway']:.3f} "
              f"[{r['reached_halfway_lo']:.3f}, {r['reached_halfway_hi']:.3f}]  goal={r['reached_goal']:.3f} "
              f"[{r['reached_goal_lo']:.3f}, {r['reached_goal_hi']:.3f}]  at_bound lin={r['at_bound_linear']:.3f} "
              f"ang={r['at_bound_angular']:.3f}")
    report(folder, manifest="mechanism.json")


if __name__ == "__main__":
    main()
