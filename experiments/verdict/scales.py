"""Each verdict cell's return scale (amendment 14 (f)): a random policy's mean return and the
better planner's, on Table 1's evaluation episodes of the cell's env (17 per seed from the keys
of seeds 0-5: 102 episodes). The return's equivalence margin (amendment 14 (c)) and the
normalised score of the RL report are in these units: 0 a random policy, 1 the best planner.

The random policy's actions are uniform in the action box [-1, 1]^2 at every step.
"""

from __future__ import annotations

import jax
import numpy as np

from experiments.paper.settings import PLANNERS, scenario_env
from experiments.paper.table1 import evaluate_planners, evaluation_metrics, per_seed
from htron_jax.rollout import from_policy

EVAL_SEEDS = (0, 1, 2, 3, 4, 5)
EPISODES_PER_SEED = 17
QUICK_EPISODES_PER_SEED = 2  # a smoke test


def random_policy(action_size: int):
    """A policy of the contract whose actions are uniform in [-1, 1]^action_size."""
    def act(obs, rng):
        return jax.random.uniform(rng, (obs.shape[0], action_size), minval=-1.0, maxval=1.0)

    return act


def cell_scale(env, episodes_per_seed: int = EPISODES_PER_SEED) -> dict:
    """{random_return, <planner>_return..., planner_return, scale}: mean returns over the episodes;
    scale = planner_return - random_return (None when the planners do no better than random)."""
    act = from_policy(random_policy(env.action_size))
    rand = per_seed(lambda rng: evaluation_metrics(env, act, rng, episodes_per_seed, env.config.episode_length, 1.0),
                    EVAL_SEEDS)
    out = {"random_return": float(np.mean(rand["return"]))}
    planners = evaluate_planners(env, EVAL_SEEDS, episodes_per_seed)
    for name in PLANNERS:
        if name in planners:
            out[f"{name}_return"] = float(np.mean(planners[name]["return"]))
    best = max((out[f"{n}_return"] for n in PLANNERS if f"{n}_return" in out), default=float("nan"))
    out["planner_return"] = best
    out["scale"] = best - out["random_return"] if best > out["random_return"] else None
    out["episodes"] = len(EVAL_SEEDS) * episodes_per_seed
    return out


def cell_scales(cells, quick: bool = False) -> list:
    """One row per cell: its scale (cells on the same env share one evaluation)."""
    rows, by_env = [], {}
    for cell in cells:
        key = (cell.scenario, cell.specs[0].env_overrides)
        if key not in by_env:
            env = scenario_env([s for s in cell.specs])
            by_env[key] = cell_scale(env, QUICK_EPISODES_PER_SEED if quick else EPISODES_PER_SEED)
        rows.append({"cell": cell.name, **by_env[key]})
    return rows
