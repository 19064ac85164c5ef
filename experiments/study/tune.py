"""The study's tuning stage (`results/study/protocol.md`, "Tuning"): every method the same.

In the chosen reading, each of the six methods trains with learning rate in {1/3, 1, 3} x its
own default (vmapped in one program per method), 120 episodes, seeds 100-105, goal scenario.
Per method the learning rate whose last 20 training episodes reach the goal most often (mean
over seeds) is kept; ties go to the highest mean last-20 return. The rule reads each method's
own rows only, so HTRON's rows choose HTRON's learning rate and nothing else.

`tune-added` runs the same rule, grid size and seeds for the methods that are not the paper's
(SAC; protocol amendment 13) into tuning_added.json/.md, leaving the six methods' tuning as it was
selected (amendment 12 keeps it).
"""

from __future__ import annotations

import json
import os
import time

import numpy as np

from experiments.common.backend import backend_argv
from experiments.common.provenance import atomic_write_json, atomic_write_text
from experiments.study import protocol
from experiments.study.protocol import METHODS, read_csv, slug, write_manifest
from experiments.sweeps.many import run_commands
from htron_jax import registry

LR_FACTORS = (1 / 3, 1.0, 3.0)
LAST = 20  # training episodes at the end of each run that the rule reads


def lr_grid(method):
    base = registry.get(method).config.learning_rate
    return [float(f"{f * base:.4g}") for f in LR_FACTORS]


def choose_learning_rate(rows, last=LAST):
    """rows: one method's episode rows (seed, learning_rate, episode, reached_goal, return).
    Returns (best learning rate, {lr: (mean last-`last` goal fraction, mean last-`last` return)})."""
    runs = {}
    for r in rows:
        runs.setdefault((float(r["learning_rate"]), int(r["seed"])), []).append(
            (int(r["episode"]), float(r["reached_goal"]) > 0, float(r["return"])))
    scores = {}
    for (lr, _), eps in sorted(runs.items()):
        eps = sorted(eps)[-last:]
        scores.setdefault(lr, []).append((np.mean([e[1] for e in eps]), np.mean([e[2] for e in eps])))
    means = {lr: tuple(float(x) for x in np.mean(v, axis=0)) for lr, v in scores.items()}
    best = max(means, key=lambda lr: means[lr])  # goal fraction first, then return
    return best, means


def stage_tune(settings, reading, jobs=None, methods=None, stem="tuning"):
    """Tune `methods` (default: the study's six) in `reading` = (label, env args, algo args);
    writes <stem>.json/.md, its runs under <stem>/ and manifest_<stem>.json."""
    methods = tuple(methods or METHODS)

    t0, root = time.time(), settings["root"]
    label, env_args, algo_args = reading
    chosen, lines = {}, [f"# Tuning in the chosen reading: {label}", "",
                         "Learning rate in {1/3, 1, 3} x each method's default; kept: the highest mean "
                         f"fraction of the last {LAST} training episodes reaching the goal (ties: last-{LAST} return).", ""]
    by_grid = {}  # methods with the same default share one sweep command (and joint programs)
    for method in methods:
        by_grid.setdefault(tuple(lr_grid(method)), []).append(method)
    argvs = []
    for grid, methods in by_grid.items():
        out = os.path.join(root, stem, slug(label), "lr_" + "_".join(f"{lr:g}" for lr in grid))
        argv = ["--methods", *methods, "--scenarios", "goal", "--preset", "literal", "--seeds", settings["seeds"],
                "--sigmas", "0.25",
                "--updates", str(settings["updates"]), "--out", out,
                "--algo", "learning_rate=" + ",".join(map(str, grid)), *algo_args]
        argvs.append(argv + (["--env", *env_args] if env_args else []) + backend_argv(settings["backend"]))
        print(f"== tuning {' '.join(methods)}: learning rates {list(grid)}", flush=True)
    outs = run_commands(argvs, os.path.join(root, stem, "checkpoints"), jobs)  # all grids' programs at once
    for out, methods in zip(outs, by_grid.values()):
        episodes = read_csv(os.path.join(out, "episodes.csv"))
        for method in methods:
            best, means = choose_learning_rate([r for r in episodes if r["method"] == method])
            chosen[method] = {"learning_rate": best, "by_learning_rate": {str(k): v for k, v in means.items()}}
    for method in methods:
        lines.append(f"- {method}: **{chosen[method]['learning_rate']:g}** " + ", ".join(
            f"{float(lr):g}: goal {g:.3f}, return {r:.1f}" for lr, (g, r) in chosen[method]["by_learning_rate"].items()))
    atomic_write_json(os.path.join(root, f"{stem}.json"), {"reading": label, "methods": chosen})
    atomic_write_text(os.path.join(root, f"{stem}.md"), "\n".join(lines) + "\n")
    write_manifest(root, "tune" if stem == "tuning" else stem, {"reading": label, "env": env_args, "algo": algo_args,
                                                                "methods": list(methods), "factors": list(LR_FACTORS),
                                                                "last_episodes": LAST},
                   list(range(100, 106)), t0, [f"{stem}.json", f"{stem}.md", f"{stem}/*/"])
    print("\n".join(lines))
    return json.loads(json.dumps(chosen))


def stage_tune_chosen(quick, jobs=None, backend="c", added=False):
    """The protocol's tuning, in the reading `select` chose; nothing when it chose none. `added`:
    the methods that are not the paper's (htron_jax.registry) instead."""
    s = protocol.settings(quick, backend)
    with open(os.path.join(s["root"], "selection.json")) as f:
        label = json.load(f)["reading"]
    if label is None:
        print("tune: no reading was chosen (selection.md), so nothing is tuned")
        return None
    _, env_args, algo_args, _ = next(r for r in protocol.readings(quick) if r[0] == label)
    if added:
        return stage_tune(s, (label, env_args, algo_args), jobs, registry.names(in_paper=False), "tuning_added")
    return stage_tune(s, (label, env_args, algo_args), jobs)
