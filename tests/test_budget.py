"""Gradient steps per run (experiments/common/budget.py): each method's count from its config,
SAC's from its own counter, and the two agree on a real SAC run's arithmetic."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from experiments.common.budget import GRAD_STEPS_KEY, gradient_steps
from experiments.sweeps.runner import RunSpec


def result(method, num_updates=120, metrics=None, seeds=(0, 1), **algo):
    spec = RunSpec(method=method, scenario="goal", seeds=seeds, sigmas=(0.25,), num_updates=num_updates,
                   chunk_updates=num_updates, algo_overrides=tuple(sorted(algo.items())))
    return SimpleNamespace(spec=spec, metrics=metrics or {})


@pytest.mark.parametrize("method, expected", [("htron", 120), ("reinforce", 120), ("ppo", 120 * 10 * 4),
                                              ("ppo_cauchy", 120 * 10 * 4), ("trpo", 120 * 21), ("trpo_cauchy", 120 * 21)])
def test_each_method_counts_its_optimizer_updates(method, expected):
    assert gradient_steps(result(method)) == expected


def test_config_fields_change_the_count():
    assert gradient_steps(result("ppo", update_epochs=2, num_minibatches=5)) == 120 * 10
    assert gradient_steps(result("trpo", value_steps=4)) == 120 * 5


def test_sac_reads_its_counter_and_averages_its_runs():
    # 120 updates of 300 steps, 75 gradient steps per update from the 7th (2,000 transitions buffered)
    counts = np.cumsum(np.where(np.arange(120) >= 6, 75, 0))
    per_run = np.broadcast_to(counts, (2, 1, 120))
    assert gradient_steps(result("sac", metrics={GRAD_STEPS_KEY: per_run})) == 114 * 75
    later = np.stack([counts, np.maximum(counts - 150, 0)]).reshape(2, 1, 120)  # one seed filled its buffer later
    assert gradient_steps(result("sac", metrics={GRAD_STEPS_KEY: later})) == 114 * 75 - 75
