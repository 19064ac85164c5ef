"""CLI of the positive control: `python -m experiments.control [--quick]` (see the package docstring)."""

from __future__ import annotations

import argparse
import os
import sys
import time

import envs
from experiments import control as protocol
from experiments.common.provenance import (add_allow_dirty_argument, atomic_write_csv, atomic_write_json, manifest,
                                           refuse_dirty_tree)
from experiments.common.reproduced import report
from experiments.control.summary import cell_rows, plot, seed_rows
from experiments.control.train import train_grid

QUICK = dict(seeds=(0, 1, 2, 3), num_updates=40, chunk_updates=20, sigmas=(0.25,), deltas=(1.0, 20.0))


def parse_args(argv=None):
    p = argparse.ArgumentParser(prog="python -m experiments.control", description=(
        "Positive control: HTRON vs Gaussian Reinforce on the Pathological Mountain Car "
        "(Bedi et al., arXiv 2106.08414) over a delta x sigma grid, 20 seeds. Writes cells.csv, seeds.csv, "
        "control.png and manifest.json."))
    p.add_argument("--quick", action="store_true",
                   help="a smoke test (4 seeds, 40 updates, 2 cells) under results/quick/control")
    p.add_argument("--out", default=None, help="output folder (default results/control[/start_LOW_HIGH], or "
                                                "results/quick/control with --quick)")
    p.add_argument("--start", nargs=2, type=float, default=(0.0, 0.0), metavar=("LOW", "HIGH"),
                   help="start distribution s0 ~ U[LOW, HIGH] (the paper does not state it; "
                        "default 0 0, the valley floor)")
    return add_allow_dirty_argument(p).parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    from tqdm import tqdm

    settings = QUICK if args.quick else dict(seeds=protocol.SEEDS, num_updates=protocol.NUM_UPDATES,
                                            chunk_updates=protocol.CHUNK_UPDATES, sigmas=protocol.SIGMAS,
                                            deltas=protocol.DELTAS)
    default_start = tuple(args.start) == (0.0, 0.0)
    parts = ["results"] + (["quick"] if args.quick else []) + ["control"]
    parts += [] if default_start else [f"start_{args.start[0]:g}_{args.start[1]:g}"]
    folder = args.out or os.path.join(*parts)
    refuse_dirty_tree(args.allow_dirty, folder)
    os.makedirs(folder, exist_ok=True)
    # the env honours every delta of the grid
    env_options = dict(action_bound=max(settings["deltas"]), start_low=args.start[0], start_high=args.start[1])
    env = envs.make("pathological_mountain_car", **env_options)
    t0 = time.time()
    rows = []
    with tqdm(total=len(protocol.METHODS) * settings["num_updates"], unit="update", desc="control",
              file=sys.stderr) as bar:
        for method in protocol.METHODS:
            metrics = train_grid(env, method, settings["seeds"], settings["sigmas"], settings["deltas"],
                                 settings["num_updates"], settings["chunk_updates"], progress=bar.update)
            rows += seed_rows(method, metrics, settings["sigmas"], settings["deltas"], settings["seeds"],
                              protocol.PAPER_BUDGET, protocol.LAST_EPISODES)
    cells = cell_rows(rows, protocol.LAST_EPISODES)
    wall = time.time() - t0
    atomic_write_csv(os.path.join(folder, "seeds.csv"), rows)
    atomic_write_csv(os.path.join(folder, "cells.csv"), cells)
    plot(cells, f"Pathological Mountain Car, s0 ~ U[{args.start[0]:g}, {args.start[1]:g}]: HTRON (Cauchy) vs Reinforce "
                f"(Gaussian), {len(settings['seeds'])} seeds, {settings['num_updates']} episodes",
         os.path.join(folder, "control.png"))
    atomic_write_json(os.path.join(folder, "manifest.json"), manifest(
        config={"target": "control", "quick": args.quick, "env": "pathological_mountain_car",
                "env_options": {**env_options, "episode_length": env.episode_length},
                "methods": list(protocol.METHODS), "algo": "make_config(method) defaults, action_bound=delta",
                "sigmas": list(settings["sigmas"]), "deltas": list(settings["deltas"]),
                "num_updates": settings["num_updates"], "paper_budget": protocol.PAPER_BUDGET,
                "last_episodes": protocol.LAST_EPISODES, "intervals": "95% Wilson"},
        seeds=settings["seeds"], wall_time_s=wall, outputs=["cells.csv", "seeds.csv", "control.png"]))
    print(f"wrote {folder}/cells.csv, seeds.csv, control.png, manifest.json ({wall:.0f} s)")
    for c in cells:
        print(f"{c['method']:>9} sigma={c['sigma']:<5g} delta={c['delta']:<4g} ever_global={c['ever_global']:.2f} "
              f"[{c['ever_global_lo']:.2f}, {c['ever_global_hi']:.2f}]  last20_global={c['last_global_rate']:.2f} "
              f"[{c['last_global_rate_lo']:.2f}, {c['last_global_rate_hi']:.2f}]  ever_local={c['ever_local']:.2f}  "
              f"last20_local={c['last_local_rate']:.2f}")
    report(folder)


if __name__ == "__main__":
    main()
