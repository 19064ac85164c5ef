"""The one cost model of a training program, and the order programs run in (longest first).

Every scheduler of training programs (the reproduction's figure programs,
experiments/paper/train_all.py; the sweep CLI's cells and the verdict's, ablation's and sigma
test's joint programs, experiments/sweeps/programs.py) orders its programs here. A program's
cost is the sum over its specs of

    scenario factor (SCENARIO_COST) x the method's registry `cost` x runs (seeds x sigmas x float
    grid) x updates x episodes per update x steps per episode,

that is the env steps it trains, weighted by how expensive a step of that scenario (the lidar
makes obstacles the slowest) and an update of that method (SAC's replay updates: its registry
`cost`, in units of one of the paper's methods) are. Only the order depends on it: programs are
independent, so the order changes wall time (the longest first, so that programs running side
by side end together), never a number; which specs train together is decided by each caller.
"""

from __future__ import annotations

import envs
from htron_jax import registry
from htron_jax.train import make_config

# Relative cost of a step of a scenario's program (measured on 2 cores): the lidar makes obstacles
# the slowest. Also how many programs train_all splits a scenario's methods into (parts_of).
SCENARIO_COST = {"obstacles": 1.6, "goal": 1.0, "terrain": 1.0}


def scenario_cost(scenario: str) -> float:
    return SCENARIO_COST.get(scenario, 1.0)


def episodes_per_update(specs) -> int:
    """Training episodes one update of a program collects over all its runs (its progress bar's unit)."""
    return sum(len(s.runs()) * make_config(s.method, **dict(s.algo_overrides)).episodes_per_update for s in specs)


def spec_cost(spec) -> float:
    """One spec's relative training time (the module docstring's model)."""
    steps = envs.NavConfig(scenario=spec.scenario, **dict(spec.env_overrides)).episode_length
    return (scenario_cost(spec.scenario) * registry.get(spec.method).cost * spec.num_updates
            * episodes_per_update([spec]) * steps)


def program_cost(specs) -> float:
    """A program's relative training time: the sum of its specs' (spec_cost)."""
    return sum(spec_cost(s) for s in specs)


def longest_first(programs, specs_of=None):
    """`programs` by program_cost, the most first, ties in their given order (a stable sort): a dict
    {name: specs} comes back as a dict in that order, any other iterable as a list;
    `specs_of(program)` gives a list item's specs (default: the item is its specs)."""
    if isinstance(programs, dict):
        return {k: programs[k] for k in sorted(programs, key=lambda k: -program_cost(programs[k]))}
    specs_of = specs_of or (lambda program: program)
    return sorted(programs, key=lambda p: -program_cost(specs_of(p)))
