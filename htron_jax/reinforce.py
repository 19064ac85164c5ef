"""Reinforce (Williams 1992), the paper's light-tailed baseline.

Gaussian policy (Cauchy via `distribution='cauchy'`), no baseline, discounted
returns-to-go; the optimiser is the same clipped Adam as HTRON (Eq. 8) and the skeleton is
the same (policy_gradient.py), so the only differences from HTRON are the policy's tail and
Eq. (7)'s random geometric horizon.
"""

import jax.numpy as jnp

from htron_jax.policy_gradient import PolicyGradientConfig, make_policy_gradient, reward_to_go_surrogate
from htron_jax.train_state import Algorithm


class ReinforceConfig(PolicyGradientConfig):
    """Reinforce hyperparameters; optimiser settings and defaults match HTRONConfig."""


def discount_weights(gamma, episode_length: int):
    """w_t = gamma^t, shape [episode_length, 1]: it keeps the estimate unbiased for the discounted objective."""
    t = jnp.arange(episode_length, dtype=jnp.float32)[:, None]
    return jnp.power(gamma, t)


def reinforce_surrogate(log_probs, rewards, gamma):
    """A loss whose gradient is MINUS the Reinforce estimate, averaged over trajectories.

    grad J = sum_t gamma^t G_t grad log pi(a_t | s_t),  G_t = sum_{t' >= t} gamma^(t' - t) r_t'
           = sum_t grad log pi(a_t | s_t) * sum_{t' >= t} gamma^t' r_t'
    Inputs are [T, num_episodes] with rewards already 0 after the episode ended.
    """
    return reward_to_go_surrogate(log_probs, rewards, discount_weights(gamma, rewards.shape[0]))


def make_algorithm(env, config: ReinforceConfig, episode_length: int) -> Algorithm:
    def step_weights(rng, transitions):
        del rng, transitions
        return discount_weights(config.gamma, episode_length), {}

    return make_policy_gradient(env, config, episode_length, step_weights, weights_use_rng=False)
