"""Reinforce (Williams 1992), the paper's light-tailed baseline.

Gaussian policy (Cauchy via `distribution='cauchy'`), no baseline, discounted
returns-to-go; the optimiser is the same clipped Adam as HTRON (Eq. 8), so the only
differences from HTRON are the policy's tail and Eq. (7)'s random geometric horizon.
"""

import jax
import jax.numpy as jnp
import optax
from flax import struct

from htron_jax import config_checks
from htron_jax.distributions import get_distribution
from htron_jax.htron import clipped_adam
from htron_jax.networks import DEFAULT_HIDDEN_SIZES, make_policy_network
from htron_jax.rollout import check_env, collect_episodes, episode_metrics, make_policy_fn
from htron_jax.train_state import Algorithm, TrainState, fresh_train_state


@struct.dataclass
class ReinforceConfig:
    """Reinforce hyperparameters; optimiser settings and defaults match HTRONConfig."""

    learning_rate: float = 1e-3
    gamma: float = 0.99
    grad_clip: float = 1.0  # phi: per-coordinate clip, as HTRON
    action_bound: float = 1.0  # delta
    adam_b1: float = 0.9
    adam_b2: float = 0.999
    adam_eps: float = 1e-8
    num_envs: int = struct.field(pytree_node=False, default=1)
    episode_length: int = struct.field(pytree_node=False, default=300)
    num_updates: int = struct.field(pytree_node=False, default=100)
    hidden_sizes: tuple = struct.field(pytree_node=False, default=DEFAULT_HIDDEN_SIZES)
    distribution: str = struct.field(pytree_node=False, default="gaussian")

    def validate(self):
        config_checks.check_common(self)
        config_checks.check_positive("grad_clip", self.grad_clip)
        config_checks.check_adam(self)
        return self


def reinforce_surrogate(log_probs, rewards, gamma):
    """A loss whose gradient is MINUS the Reinforce estimate, averaged over trajectories.

    grad J = sum_t gamma^t G_t grad log pi(a_t | s_t),  G_t = sum_{t' >= t} gamma^(t' - t) r_t'
           = sum_t grad log pi(a_t | s_t) * sum_{t' >= t} gamma^t' r_t'
    (the gamma^t factor keeps it unbiased for the discounted objective). Inputs are
    [T, num_envs] with rewards already 0 after the episode ended.
    """
    t = jnp.arange(rewards.shape[0], dtype=jnp.float32)[:, None]
    discounted_reward_to_go = jax.lax.cumsum(jnp.power(gamma, t) * rewards, axis=0, reverse=True)
    per_trajectory = jnp.sum(log_probs * jax.lax.stop_gradient(discounted_reward_to_go), axis=0)
    return -jnp.mean(per_trajectory)


def make_algorithm(env, config: ReinforceConfig) -> Algorithm:
    config.validate()
    obs_size, action_size = check_env(env)
    distribution = get_distribution(config.distribution)
    policy = make_policy_network(action_size, config.hidden_sizes)
    num_envs, episode_length = config.num_envs, config.episode_length

    def optimizer():
        return clipped_adam(config.learning_rate, config.grad_clip, config.adam_b1, config.adam_b2, config.adam_eps)

    def init(rng, sigma):
        rng, init_rng = jax.random.split(rng)
        params = {"policy": policy.init(init_rng, jnp.zeros((1, obs_size)))}
        return fresh_train_state(params, optimizer(), sigma, rng)

    def update(state: TrainState):
        rng, rollout_rng = jax.random.split(state.rng)
        policy_fn = make_policy_fn(policy, distribution, state.params["policy"], state.sigma)
        transitions, final_env_state = collect_episodes(
            env, policy_fn, rollout_rng, num_envs, episode_length, config.action_bound
        )

        def loss_fn(params):
            mean = policy.apply(params["policy"], transitions.obs)
            log_probs = distribution.log_prob(transitions.action, mean, state.sigma)
            return reinforce_surrogate(log_probs, transitions.reward, config.gamma)

        loss, grads = jax.value_and_grad(loss_fn)(state.params)
        updates, opt_state = optimizer().update(grads, state.opt_state, state.params)
        params = optax.apply_updates(state.params, updates)

        metrics = episode_metrics(transitions, final_env_state)
        metrics["train/surrogate"] = jnp.full((num_envs,), loss)
        new_state = state.replace(params=params, opt_state=opt_state, rng=rng, update_step=state.update_step + 1)
        return new_state, metrics

    return Algorithm(init=init, update=update, policy_network=policy)
