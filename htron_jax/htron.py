"""HTRON: Heavy-Tailed Reinforce for Outdoor Navigation (Algorithm 1 of the paper).

Per update k:
  1. collect one trajectory with the Cauchy policy (Eq. 6), actions projected onto
     ||a||_inf <= delta before the env sees them (rollout.collect_episodes);
  2. estimate the policy gradient with Eq. (7), a random geometric horizon T_k making it
     unbiased for the discounted objective, and clip it per coordinate, ||g||_inf <= phi;
  3. take an Adam step (Eq. 8) in the ascent direction.
With `episodes_per_update` > 1 the Eq. (7) estimates of the trajectories are averaged.
Steps 1 and 3 are the shared skeleton (policy_gradient.py); this module is Eq. (7)'s weights.
"""

import jax
import jax.numpy as jnp
from flax import struct

from htron_jax.policy_gradient import PolicyGradientConfig, make_policy_gradient, reward_to_go_surrogate
from htron_jax.train_state import Algorithm


class HTRONConfig(PolicyGradientConfig):
    """HTRON hyperparameters (see PolicyGradientConfig); the policy is Cauchy, 'gaussian' = ablation."""

    distribution: str = struct.field(pytree_node=False, default="cauchy")


def sample_horizon(rng, gamma, num_episodes: int, episode_length: int):
    """T_k ~ Geom(1 - gamma^(1/2)), one per trajectory, capped at episode_length - 1.

    T_k counts FAILURES before the first success, support {0, 1, 2, ...}, so
    P(T_k >= t) = gamma^(t/2) and E[T_k + 1] = 1 / (1 - sqrt(gamma)) terms are summed in Eq. (7).
    That tail probability is what makes Eq. (7) unbiased: E[1{t <= T_k}] gamma^(t/2) = gamma^t.
    Capping at the last step of the episode leaves it unbiased for the episode_length-step
    discounted return (P(min(T_k, L-1) >= t) = gamma^(t/2) for every t <= L-1).
    """
    trials = jax.random.geometric(rng, 1.0 - jnp.sqrt(gamma), (num_episodes,))  # support {1, 2, ...}
    return jnp.minimum(trials - 1, episode_length - 1)


def horizon_weights(horizon, gamma, episode_length: int):
    """w_t = gamma^(t/2) * 1{t <= T_k}, shape [episode_length, num_episodes]."""
    t = jnp.arange(episode_length, dtype=jnp.float32)[:, None]
    return jnp.where(t <= horizon[None, :], jnp.power(gamma, t / 2.0), 0.0)


# Eq. (7)
def htron_surrogate(log_probs, rewards, weights):
    """A loss whose gradient is MINUS the Eq. (7) estimate, averaged over trajectories.

    Eq. (7): sum_{t <= T_k} gamma^(t/2) r_t sum_{tau <= t} grad log pi(a_tau | s_tau)
    with w_t = gamma^(t/2) 1{t <= T_k} (horizon_weights times the valid mask): the weighted
    reward-to-go surrogate. All inputs are [T, num_episodes].
    """
    return reward_to_go_surrogate(log_probs, rewards, weights)


def make_algorithm(env, config: HTRONConfig, episode_length: int) -> Algorithm:
    def step_weights(rng, transitions):
        horizon = sample_horizon(rng, config.gamma, config.episodes_per_update, episode_length)
        weights = horizon_weights(horizon, config.gamma, episode_length) * transitions.valid
        return weights, {"train/horizon": horizon.astype(jnp.float32)}

    return make_policy_gradient(env, config, episode_length, step_weights, weights_use_rng=True)
