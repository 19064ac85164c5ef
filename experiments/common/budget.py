"""The gradient steps a run takes: the trade every table reports beside a method's result,
since equal env steps (the paper's 120 episodes x 300 steps) buy very different amounts of
learning. One gradient step = one optimizer update of the method's networks:
- Reinforce and HTRON: one per update (Eq. (7)'s estimate, one Adam step);
- PPO: update_epochs x num_minibatches per update (one Adam step on policy and value each);
- TRPO: one trust-region policy step plus value_steps Adam steps on V per update;
- SAC: grad_steps_per_env_step x the update's env steps once the buffer holds min_replay, read
  from each run's own counter (`train/grad_steps`), each step updating actor, critics and alpha.
  Its runs differ: a seed whose episodes end early (a flip, a crash) fills the buffer later."""

from __future__ import annotations

import numpy as np

GRAD_STEPS_KEY = "train/grad_steps"


def gradient_steps(result) -> int:
    """Gradient steps per run of a SweepResult: the same for every run of the on-policy methods,
    the mean over runs (rounded) for a method that counts its own."""
    from htron_jax.ppo import PPOConfig
    from htron_jax.train import make_config
    from htron_jax.trpo import TRPOConfig

    if GRAD_STEPS_KEY in result.metrics:  # a method that counts its own (SAC)
        counts = np.asarray(result.metrics[GRAD_STEPS_KEY], float).reshape(len(result.spec.runs()), -1)[:, -1]
        return int(round(counts.mean()))
    config = make_config(result.spec.method, num_updates=result.spec.num_updates, **dict(result.spec.algo_overrides))
    if isinstance(config, PPOConfig):
        per_update = config.update_epochs * config.num_minibatches
    elif isinstance(config, TRPOConfig):
        per_update = 1 + config.value_steps
    else:
        per_update = 1
    return result.spec.num_updates * per_update
