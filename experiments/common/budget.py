"""The gradient steps a run takes: the trade every table reports beside a method's result,
since equal env steps (the paper's 120 episodes x 300 steps) buy very different amounts of
learning. One gradient step = one optimizer update of the method's networks; each method's
count per update is its registry entry's `gradient_steps_per_update` (htron_jax/registry.py):
- Reinforce and HTRON: one per update (Eq. (7)'s estimate, one Adam step);
- PPO: update_epochs x num_minibatches per update (one Adam step on policy and value each);
- TRPO: one trust-region policy step plus value_steps Adam steps on V per update;
- a method that counts its own (SAC) reads each run's counter (`train/grad_steps`): its runs
  differ, since a seed whose episodes end early (a flip, a crash) fills SAC's buffer later."""

from __future__ import annotations

import numpy as np

from envs.config import NavConfig
from htron_jax import registry
from htron_jax.train import make_config

GRAD_STEPS_KEY = "train/grad_steps"


def gradient_steps(result) -> int:
    """Gradient steps per run of a SweepResult: the same for every run of a method that counts
    them from its config, the mean over runs (rounded) for a method that counts its own."""
    spec = result.spec
    config = make_config(spec.method, num_updates=spec.num_updates, **dict(spec.algo_overrides))
    episode_length = NavConfig(scenario=spec.scenario, **dict(spec.env_overrides)).validate().episode_length
    per_update = registry.get(spec.method).gradient_steps_per_update(config, episode_length)
    if per_update is None:  # the method counts its own
        counts = np.asarray(result.metrics[GRAD_STEPS_KEY], float).reshape(len(spec.runs()), -1)[:, -1]
        return int(round(counts.mean()))
    return spec.num_updates * per_update
