"""htron-jax: HTRON (CoRL 2022, heavy-tailed Reinforce) and its baselines in pure JAX.

Algorithms: htron, reinforce, ppo, trpo (and ppo_cauchy, trpo_cauchy), and the off-policy sac,
all on one shared rollout (which the planners use too) and one network module, built by name:

    from htron_jax import make_config, make_trainer, make_train
    train = make_train(env, make_config('htron', num_updates=100))   # episode length: the env's
    params, metrics = jax.jit(jax.vmap(train))(jax.random.split(rng, 6))
"""

from htron_jax.config import AlgorithmConfig
from htron_jax.distributions import CAUCHY, GAUSSIAN, Distribution, get_distribution
from htron_jax.export import NumpyPolicy, export_policy
from htron_jax.htron import HTRONConfig
from htron_jax.networks import make_policy_network, make_value_network
from htron_jax.ppo import PPOConfig
from htron_jax.reinforce import ReinforceConfig
from htron_jax.sac import SACConfig
from htron_jax.rollout import (
    Transition,
    collect_episodes,
    episode_metrics,
    from_action_fn,
    from_obs,
    from_planner,
    make_policy_fn,
    project_inf_norm,
    run_episodes,
    trajectories,
)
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
    "AlgorithmConfig",
    "CAUCHY",
    "DEFAULT_SIGMA",
    "Distribution",
    "GAUSSIAN",
    "HTRONConfig",
    "METHODS",
    "NumpyPolicy",
    "PPOConfig",
    "ReinforceConfig",
    "SACConfig",
    "TRPOConfig",
    "TrainState",
    "Trainer",
    "Transition",
    "collect_episodes",
    "episode_metrics",
    "evaluate_action_fn",
    "export_policy",
    "from_action_fn",
    "from_obs",
    "from_planner",
    "get_distribution",
    "make_config",
    "make_evaluate",
    "make_policy_fn",
    "make_policy_network",
    "make_train",
    "make_trainer",
    "make_value_network",
    "project_inf_norm",
    "run_episodes",
    "trajectories",
]
