"""htron-jax: HTRON (CoRL 2022, heavy-tailed Reinforce) and its baselines in pure JAX.

Algorithms: htron, reinforce, ppo, trpo (and ppo_cauchy, trpo_cauchy), all on one shared
rollout and one network architecture, built by name:

    from htron_jax import make_config, make_trainer, make_train
    train = make_train(env, make_config('htron', num_updates=100))
    params, metrics = jax.jit(jax.vmap(train))(jax.random.split(rng, 6))
"""

from htron_jax.distributions import CAUCHY, GAUSSIAN, Distribution, get_distribution, project_inf_norm
from htron_jax.export import NumpyPolicy, export_policy
from htron_jax.htron import HTRONConfig
from htron_jax.networks import make_policy_network, make_value_network
from htron_jax.ppo import PPOConfig
from htron_jax.reinforce import ReinforceConfig
from htron_jax.rollout import Transition, collect_episodes, episode_metrics
from htron_jax.train import (
    DEFAULT_SIGMA,
    METHODS,
    Trainer,
    evaluate_action_fn,
    make_config,
    make_evaluate,
    make_train,
    make_trainer,
)
from htron_jax.train_state import TrainState
from htron_jax.trpo import TRPOConfig

__all__ = [
    "CAUCHY",
    "DEFAULT_SIGMA",
    "Distribution",
    "GAUSSIAN",
    "HTRONConfig",
    "METHODS",
    "NumpyPolicy",
    "PPOConfig",
    "ReinforceConfig",
    "TRPOConfig",
    "TrainState",
    "Trainer",
    "Transition",
    "collect_episodes",
    "episode_metrics",
    "evaluate_action_fn",
    "export_policy",
    "get_distribution",
    "make_config",
    "make_evaluate",
    "make_policy_network",
    "make_train",
    "make_trainer",
    "make_value_network",
    "project_inf_norm",
]
