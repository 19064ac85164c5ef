"""The study's tuning stage (`results/study/protocol.md`, "Tuning"): every method the same.

In the chosen reading, each of the six methods trains with learning rate in {1/3, 1, 3} x its
own default (vmapped in one program per method), 120 episodes, seeds 100-105, goal scenario.
Per method the learning rate whose last 20 training episodes reach the goal most often (mean
over seeds) is kept; ties go to the highest mean last-20 return. The rule reads each method's
own rows only, so HTRON's rows choose HTRON's learning rate and nothing else.

Amendment 14 (a): a choice at the grid's lowest (highest) rate adds the next rate on that side
(the edge / 3, or x 3) and the same rule chooses again over the enlarged grid, until the choice
is interior or two rates were added on that side (1/27 to 27 x the default); a choice still at
the edge is kept and reported "at the bound". Adding a rate trains only that rate: each rate is
a run of its own in the vmapped program, so the other rates' episodes do not move.

`tune-added` runs the same rule, grid size and seeds for the methods that are not the paper's
(SAC; protocol amendment 13) into tuning_added.json/.md, leaving the six methods' tuning as it was
selected (amendment 12 keeps it).
"""

from __future__ import annotations

import json
import math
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
GRID_FACTOR = 3  # the grid's factor between neighbouring rates
MAX_ADDED_PER_SIDE = 2  # amendment 14 (a): the grid reaches at most 1/27 to 27 x the default
LAST = 20  # training episodes at the end of each run that the rule reads


def lr_at(method, power: int) -> float:
    """The grid's rate GRID_FACTOR**power x the method's default, to 4 significant digits."""
    return float(f"{GRID_FACTOR ** power * registry.get(method).config.learning_rate:.4g}")


def lr_grid(method):
    return [lr_at(method, p) for p in (-1, 0, 1)]


def next_power(powers, best_power):
    """Amendment 14 (a): the grid power to add after a choice at `best_power`, or None when the
    choice is interior or the added rates on its side reached MAX_ADDED_PER_SIDE."""
    low, high = min(powers), max(powers)
    if best_power == low and low > -1 - MAX_ADDED_PER_SIDE:
        return low - 1
    if best_power == high and high < 1 + MAX_ADDED_PER_SIDE:
        return high + 1
    return None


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


def seed_list(seeds: str) -> list:
    """The seeds of a study's "first-last" range."""
    first, _, last = seeds.partition("-")
    return list(range(int(first), int(last or first) + 1))


def _grid_command(settings, label, env_args, algo_args, out, methods, rates):
    argv = ["--methods", *methods, "--scenarios", "goal", "--preset", "literal", "--seeds", settings["seeds"],
            "--sigmas", "0.25", "--updates", str(settings["updates"]), "--out", out,
            "--algo", "learning_rate=" + ",".join(map(str, rates)), *algo_args]
    return argv + (["--env", *env_args] if env_args else []) + backend_argv(settings["backend"])


def stage_tune(settings, reading, jobs=None, methods=None, stem="tuning"):
    """Tune `methods` (default: the study's six) in `reading` = (label, env args, algo args),
    extending each grid under amendment 14 (a); writes <stem>.json/.md, its runs under <stem>/
    and manifest_<stem>.json."""
    methods = tuple(methods or METHODS)
    t0, root = time.time(), settings["root"]
    label, env_args, algo_args = reading
    powers = {m: [-1, 0, 1] for m in methods}
    rows = {m: [] for m in methods}
    todo = dict(powers)  # method -> the grid powers still to train
    chosen, folders = {}, []
    while todo:
        by_rates = {}  # methods with the same rates to train share one sweep command (and joint programs)
        for method, new in todo.items():
            by_rates.setdefault(tuple(lr_at(method, p) for p in new), []).append(method)
        argvs = []
        for rates, group in by_rates.items():
            out = os.path.join(root, stem, slug(label), "lr_" + "_".join(f"{lr:g}" for lr in rates))
            argvs.append(_grid_command(settings, label, env_args, algo_args, out, group, rates))
            print(f"== tuning {' '.join(group)}: learning rates {list(rates)}", flush=True)
        outs = run_commands(argvs, os.path.join(root, stem, "checkpoints"), jobs)  # a round's grids at once
        folders += outs
        for out, group in zip(outs, by_rates.values()):
            episodes = read_csv(os.path.join(out, "episodes.csv"))
            for method in group:
                rows[method] += [r for r in episodes if r["method"] == method]
        todo = {}
        for method in [m for m in methods if m not in chosen]:
            best, means = choose_learning_rate(rows[method])
            best_power = next(p for p in powers[method] if math.isclose(lr_at(method, p), best, rel_tol=1e-6))
            added = next_power(powers[method], best_power)
            if added is not None:
                powers[method] = sorted(powers[method] + [added])
                todo[method] = [added]
                print(f"== tuning {method}: {best:g} is at the grid's edge; adding {lr_at(method, added):g} "
                      "(amendment 14 (a))", flush=True)
                continue
            chosen[method] = {"learning_rate": best, "by_learning_rate": {str(k): v for k, v in sorted(means.items())},
                              "grid": sorted(means),
                              "added": [lr_at(method, p) for p in powers[method] if p not in (-1, 0, 1)],
                              "at_bound": best_power in (min(powers[method]), max(powers[method]))}
    lines = [f"# Tuning in the chosen reading: {label}", "",
             "Learning rate in {1/3, 1, 3} x each method's default; kept: the highest mean "
             f"fraction of the last {LAST} training episodes reaching the goal (ties: last-{LAST} return). "
             "A choice at the grid's edge adds the next rate on that side (x 3 or / 3) and chooses again, "
             "at most twice per side (amendment 14 (a)).", ""]
    for method in methods:
        c = chosen[method]
        note = (" (at the bound)" if c["at_bound"] else "") + (
            f" (grid extended by {', '.join(f'{lr:g}' for lr in c['added'])})" if c["added"] else "")
        lines.append(f"- {method}: **{c['learning_rate']:g}**{note}: " + ", ".join(
            f"{float(lr):g}: goal {g:.3f}, return {r:.1f}" for lr, (g, r) in c["by_learning_rate"].items()))
    atomic_write_json(os.path.join(root, f"{stem}.json"), {"reading": label, "methods": chosen})
    atomic_write_text(os.path.join(root, f"{stem}.md"), "\n".join(lines) + "\n")
    write_manifest(root, "tune" if stem == "tuning" else stem,
                   {"reading": label, "env": env_args, "algo": algo_args, "methods": list(methods),
                    "factors": list(LR_FACTORS), "grid_factor": GRID_FACTOR, "max_added_per_side": MAX_ADDED_PER_SIDE,
                    "last_episodes": LAST, "folders": [os.path.relpath(f, root) for f in folders]},
                   seed_list(settings["seeds"]), t0, [f"{stem}.json", f"{stem}.md", f"{stem}/*/"])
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


def _made_today(root, stage, quick) -> bool:
    """Whether the study stage's manifest (manifest_<stage>.json) is today's: fresh in the results
    index (a --quick smoke run: present). A stage still pending its re-make is not taken yet."""
    from experiments.common import results_index

    path = os.path.join(root, f"manifest_{stage}.json")
    if quick or not os.path.exists(path):
        return quick
    with open(path) as f:
        return results_index.status(json.load(f), results_index.today()) == "fresh"


def calibrated_choices(quick=False, backend="c") -> tuple:
    """(reading, env half {scenario: NavConfig overrides}, algorithm half {method: config fields})
    of the calibrated preset as the study chose them: selection.json's planner axes and reading,
    and each method's kept learning rate from tuning.json and tuning_added.json (amendment 14 (a)).
    Only stages that today's code made are taken; a stage pending its re-make keeps the preset's
    current values, so the preset never mixes a new choice with a stale one of the same half."""
    from envs.config import NavConfig
    from envs.presets import read_calibrated
    from experiments.sweeps import grid
    from htron_jax.train import make_config

    root = protocol.settings(quick, backend)["root"]
    env, algo = read_calibrated(), {m: dict(f) for m, f in registry.read_tuned().get("calibrated", {}).items()}
    with open(os.path.join(root, "selection.json")) as f:
        selection = json.load(f)
    label = selection["reading"]
    if label is None:
        raise ValueError(f"take-choices: {root}/selection.json chose no reading, so there is no calibrated preset")
    _, env_args, algo_args, _ = next(r for r in protocol.readings(quick) if r[0] == label)
    if _made_today(root, "select", quick):
        env_fields = {k: v for k, v in grid.field_types(NavConfig).items() if k != "scenario"}
        reading = {k: v[0] for k, v in grid.parse_assignments(env_args, env_fields, "--env")}
        env = {scenario: {**axes, **reading} for scenario, axes in selection["planner_axes"].items()}
    for stem, stage, methods in (("tuning", "tune", registry.names(in_paper=True)),
                                 ("tuning_added", "tuning_added", registry.names(in_paper=False))):
        if not _made_today(root, stage, quick):
            continue
        with open(os.path.join(root, f"{stem}.json")) as f:
            tuning = json.load(f)
        if tuning["reading"] != label:
            raise ValueError(f"take-choices: {root}/{stem}.json tuned reading {tuning['reading']!r}, "
                             f"selection.json chose {label!r}: re-run its tuning")
        missing = [m for m in methods if m not in tuning["methods"]]
        if missing:
            raise ValueError(f"take-choices: no tuning for {missing} in {root}/{stem}.json")
        for method in methods:
            fields = grid.field_types(make_config(method))
            algo[method] = {**{k: v[0] for k, v in grid.parse_assignments(algo_args, fields, "--algo")},
                            "learning_rate": tuning["methods"][method]["learning_rate"]}
    return label, env, {m: algo[m] for m in registry.names() if m in algo}


def take_choices(quick=False, backend="c", env_path=None, algo_path=None, dry_run=False) -> tuple:
    """The calibrated preset takes the study's choices: envs/calibrated.json (the env half) and
    htron_jax/tuned.json (the algorithm half) rewritten from calibrated_choices (data: no
    training-code digest moves). Returns (reading, env, algo); `dry_run`: without writing."""
    from envs.presets import CALIBRATED_PATH

    env_path, algo_path = env_path or CALIBRATED_PATH, algo_path or registry.TUNED_PATH
    label, env, algo = calibrated_choices(quick, backend)
    if dry_run:
        return label, env, algo
    with open(env_path, encoding="utf-8") as f:
        env_about = json.load(f)["about"]
    with open(algo_path, encoding="utf-8") as f:
        algo_about = json.load(f)["about"]
    atomic_write_text(env_path, json.dumps({"about": env_about, "reading": label, "scenarios": env}, indent=2) + "\n")
    atomic_write_text(algo_path, json.dumps({"about": algo_about, "calibrated": algo}, indent=2) + "\n")
    print(f"calibrated preset: reading {label!r}; " + ", ".join(f"{m} {c['learning_rate']:g}" for m, c in algo.items()))
    return label, env, algo


def choices_taken(quick=False, backend="c") -> bool:
    """Whether envs/calibrated.json and htron_jax/tuned.json hold the study's choices now (those
    of the stages today's code made)."""
    from envs.presets import read_calibrated

    _, env, algo = calibrated_choices(quick, backend)
    return read_calibrated() == env and registry.read_tuned().get("calibrated") == algo
