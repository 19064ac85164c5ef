"""Advantage estimation and masked statistics shared by the actor-critic baselines (PPO, TRPO)."""

import jax
import jax.numpy as jnp

from htron_jax.rollout import Transition


def masked_mean(x, mask):
    """Mean of x over entries with mask == 1 (0 if there are none)."""
    return jnp.sum(x * mask) / jnp.maximum(jnp.sum(mask), 1.0)


def masked_normalize(x, mask, eps=1e-8):
    """(x - mean) / std over the masked entries; masked-out entries are returned as 0."""
    mean = masked_mean(x, mask)
    std = jnp.sqrt(masked_mean(jnp.square(x - mean), mask))
    return jnp.where(mask > 0, (x - mean) / (std + eps), 0.0)


def generalized_advantages(transitions: Transition, last_value, gamma, gae_lambda):
    """GAE(gamma, lambda) (Schulman et al. 2016) as a reverse lax.scan over time.

    delta_t = r_t + gamma * V(s_{t+1}) * (1 - terminal_t) - V(s_t)
    A_t     = delta_t + gamma * lambda * (1 - done_t) * A_{t+1}
    A terminal state (done and not truncated) is not bootstrapped; a time-limit truncation, and
    the end of the fixed-length rollout, bootstrap from V of the last observation. Because the
    rollout freezes an ended episode, V(s_{t+1}) of the last valid step is the value of the
    frozen final observation, which is the next row's `value`.
    Returns (advantages, value targets), both [T, num_episodes]; rows with valid == 0 are meaningless.
    """
    next_values = jnp.concatenate([transitions.value[1:], last_value[None]], axis=0)
    terminal = transitions.done * (1.0 - transitions.truncated)

    def backward(next_advantage, step):
        reward, value, next_value, done, term = step
        delta = reward + gamma * next_value * (1.0 - term) - value
        advantage = delta + gamma * gae_lambda * (1.0 - done) * next_advantage
        return advantage, advantage

    _, advantages = jax.lax.scan(
        backward,
        jnp.zeros_like(last_value),
        (transitions.reward, transitions.value, next_values, transitions.done, terminal),
        reverse=True,
    )
    return advantages, advantages + transitions.value
