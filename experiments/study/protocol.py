"""What the study of `results/study/protocol.md` varies, and its sizes: the planner-only axes,
the learning readings (label, --env, --algo, methods) in the protocol's order, full and --quick
settings, and the small CSV/manifest helpers every stage shares (cli, planners, tune)."""

from __future__ import annotations

import csv
import json
import math
import os
import time

import numpy as np

from envs.config import DEFAULT_GOAL, DEFAULT_START
from experiments.common.backend import backend_folder
from experiments.common.provenance import atomic_write_csv, atomic_write_json, manifest

STUDY_SEEDS = "100-105"
LEARNABILITY_SEEDS = "100-102"
GAUSSIAN = ("reinforce", "ppo", "trpo")
METHODS = ("htron", "reinforce", "ppo", "trpo", "ppo_cauchy", "trpo_cauchy")

_S, _G = np.array(DEFAULT_START["goal"]), np.array(DEFAULT_GOAL["goal"])
FACING = float(math.atan2(*(_G - _S)[::-1]))  # start yaw facing the default goal


def along(d):
    """A goal `d` metres from the default start, on the default bearing."""
    u = (_G - _S) / np.linalg.norm(_G - _S)
    return tuple(float(round(c, 4)) for c in _S + d * u)


# scenario -> [(axis, [(label, env overrides), ...])], literal first (protocol table order)
RANDOM_LAYOUT = ("layout", [("fixed", {}), ("random", {"randomize_start_goal": True})])  # amendment 2
PLANNER_AXES = {
    "goal": [("start heading", [("sideways", {}), ("facing", {"start_yaw": FACING})]),
             ("goal distance", [("20.1 m", {}), ("10 m", {"goal_xy": along(10)}), ("5 m", {"goal_xy": along(5)})]),
             RANDOM_LAYOUT],
    "obstacles": [("obstacle density", [("20 trees 6 walls", {}), ("10 trees 3 walls", dict(n_trees=10, n_walls=3)),
                                        ("5 trees 2 walls", dict(n_trees=5, n_walls=2)),
                                        ("30 trees 9 walls", dict(n_trees=30, n_walls=9))]), RANDOM_LAYOUT],
    "terrain": [("terrain bumps", [(str(n), {} if n == 40 else {"terrain_bumps": n}) for n in (40, 80, 120, 160)]),
                RANDOM_LAYOUT],
}
# (label, --env assignments, --algo assignments, methods); literal first, then the protocol's order
READINGS = [
    ("literal", [], [], METHODS),
    ("init pytorch", [], ["network_init=pytorch"], METHODS),
    ("d_goal obs / d0", ["goal_distance_obs=d0"], [], METHODS),
    ("sigma_g 0.1 d0", ["sigma_goal=0.1"], [], METHODS),
    ("sigma_g 0.1 m", ["sigma_goal=0.1", "sigma_goal_units=m"], [], METHODS),
    ("start facing goal", [f"start_yaw={FACING:.6f}"], [], METHODS),
    ("phi 10", [], ["grad_clip=10"], ("htron", "reinforce")),
    ("lr 1e-2", [], ["learning_rate=1e-2"], METHODS),
    # amendment 2 (results/study/protocol.md)
    ("init pytorch + facing", [f"start_yaw={FACING:.6f}"], ["network_init=pytorch"], METHODS),
    ("random layouts", ["randomize_start_goal=true"], [], METHODS),
    # amendment 3
    ("forward linear command", ["linear_command=forward"], [], METHODS),
    ("forward + random layouts", ["linear_command=forward", "randomize_start_goal=true"], [], METHODS),
    # amendment 4: pairs on top of the one reading that passed R4
    ("forward + random + init pytorch", ["linear_command=forward", "randomize_start_goal=true"],
     ["network_init=pytorch"], METHODS),
    ("forward + random + d_goal / d0", ["linear_command=forward", "randomize_start_goal=true",
                                        "goal_distance_obs=d0"], [], METHODS),
    ("forward + random + sigma_g 0.1 d0", ["linear_command=forward", "randomize_start_goal=true",
                                           "sigma_goal=0.1"], [], METHODS),
]


def settings(quick, backend="c"):
    """Full sizes, or --quick: the first two values of each axis, tiny budgets (a smoke test);
    off the C engine under results/[quick/]<backend>/study."""
    if quick:
        s = dict(root=os.path.join("results", "quick", "study"), planner_episodes=4, updates=4, seeds="100-101",
                 learn_updates=8, learn_seeds="100", eval_episodes=2, axis_values=2, readings=2)
    else:
        s = dict(root=os.path.join("results", "study"), planner_episodes=102, updates=120, seeds=STUDY_SEEDS,
                 learn_updates=1200, learn_seeds=LEARNABILITY_SEEDS, eval_episodes=20, axis_values=None,
                 readings=None)
    return dict(s, root=backend_folder(s["root"], backend), backend=backend)


def readings(quick):
    return READINGS[: settings(quick)["readings"]]


def planner_axes(quick):
    n = settings(quick)["axis_values"]
    return {sc: [(axis, values[:n]) for axis, values in axes[:1 if quick else None]] for sc, axes in PLANNER_AXES.items()}


def slug(label):
    return "".join(c if c.isalnum() else "_" for c in label).strip("_")


def write_csv(rows, path):
    atomic_write_csv(path, rows)


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def made_by_todays_code(folder, files=("manifest.json",)) -> bool:
    """`folder` holds `files` and a manifest that today's training code made, from a clean tree
    under the portable compile (a --quick smoke run: today's training code only), so a stage
    loads it instead of training it again; anything older is re-made."""
    from experiments.common import results_index  # stdlib and git only

    if not all(os.path.exists(os.path.join(folder, f)) for f in ("manifest.json", *files)):
        return False
    with open(os.path.join(folder, "manifest.json")) as f:
        m = json.load(f)
    code = results_index.today()
    if f"{os.sep}quick{os.sep}" in os.path.join(os.sep, folder):
        return results_index.training_code(m) == code
    return results_index.status(m, code) == "fresh"


def write_manifest(folder, stage, config, seeds, t0, outputs):
    atomic_write_json(os.path.join(folder, f"manifest_{stage}.json"), manifest(
        config={"stage": stage, "protocol": "results/study/protocol.md", **config}, seeds=seeds,
        wall_time_s=time.time() - t0, outputs=outputs))
