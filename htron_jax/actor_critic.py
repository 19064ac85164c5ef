"""The actor-critic skeleton shared by PPO and TRPO.

Both roll out with a policy and a value network of the same torso, bootstrap from V of the
final observation, estimate GAE advantages and value targets, and flatten the valid and
invalid steps into one [episodes_per_update * episode_length] batch; they differ only in the
policy step (PPO: clipped-surrogate minibatch epochs; TRPO: a natural-gradient trust-region
step plus value regression). A method is its config plus a `PolicyUpdate`.
"""

from typing import Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp
import optax
from flax import struct

from htron_jax.advantages import generalized_advantages, masked_mean
from htron_jax.config import AlgorithmConfig, check_interval, check_positive
from htron_jax.distributions import Distribution, get_distribution
from htron_jax.networks import make_policy_network, make_value_network
from htron_jax.policies import fixed_scale_policy
from htron_jax.rollout import check_env, make_policy_fn
from htron_jax.train_state import Algorithm, FixedScaleTrainState, assemble_algorithm, fresh_train_state


class ActorCriticConfig(AlgorithmConfig):
    """Fields PPO and TRPO share; each adds its policy-step hyperparameters."""

    gae_lambda: float = 0.95
    adam_eps: float = 1e-8

    def check_method_fields(self, episode_length):
        check_interval("gae_lambda", self.gae_lambda, 0.0, 1.0, low_open=False, high_open=False)
        check_positive("adam_eps", self.adam_eps)


class Batch(struct.PyTreeNode):
    """What a policy step learns from: the rollout flattened to [batch, ...]."""

    obs: jax.Array
    action: jax.Array  # raw samples (the log-probs are of these)
    old_log_prob: jax.Array  # log pi_old(action | obs), from the rollout
    advantage: jax.Array  # GAE, not normalised
    mask: jax.Array  # 1 for valid steps
    target: Optional[jax.Array] = None  # value targets (advantage + V)


class Networks(NamedTuple):
    policy: object  # flax module: obs -> action mean
    value: object  # flax module: obs -> [..., 1]
    distribution: Distribution


class PolicyUpdate(NamedTuple):
    """A method's learning step. `step(train_state, batch, rng or None) -> (params, opt_state, diagnostics)`
    with diagnostics per-update scalars."""

    optimizer: optax.GradientTransformation
    step: Callable
    uses_rng: bool
    optimized: Optional[str] = None  # the params key the optimiser updates ('value' for TRPO), None = all


def value_loss(values, targets, mask):
    """0.5 * mean squared error of V against the GAE targets over valid steps."""
    return 0.5 * masked_mean(jnp.square(values - targets), mask)


def value_of(value_network, value_params, obs):
    return value_network.apply(value_params, obs)[..., 0]


def make_actor_critic(env, config: ActorCriticConfig, episode_length: int, make_policy_update: Callable) -> Algorithm:
    """An Algorithm from `make_policy_update(networks, batch_size) -> PolicyUpdate`."""
    obs_size, action_size = check_env(env)
    nets = Networks(
        make_policy_network(action_size, config.hidden_sizes, config.network_init),
        make_value_network(config.hidden_sizes, config.network_init),
        get_distribution(config.distribution),
    )
    batch_size = config.episodes_per_update * episode_length
    policy_update = make_policy_update(nets, batch_size)

    def init(rng, sigma):
        rng, policy_rng, value_rng = jax.random.split(rng, 3)
        dummy_obs = jnp.zeros((1, obs_size))
        params = {"policy": nets.policy.init(policy_rng, dummy_obs), "value": nets.value.init(value_rng, dummy_obs)}
        return fresh_train_state(params, policy_update.optimizer, sigma, rng, policy_update.optimized)

    def act(state: FixedScaleTrainState):
        return make_policy_fn(
            nets.policy, nets.distribution, state.params["policy"], state.sigma, nets.value, state.params["value"]
        )

    def learn_step(state: FixedScaleTrainState, transitions, final_env_state, rng):
        last_value = value_of(nets.value, state.params["value"], final_env_state.obs)
        advantages, targets = generalized_advantages(transitions, last_value, config.gamma, config.gae_lambda)
        batch = Batch(obs=transitions.obs, action=transitions.action, old_log_prob=transitions.log_prob,
                      advantage=advantages, mask=transitions.valid, target=targets)
        batch = jax.tree_util.tree_map(lambda x: x.reshape((batch_size,) + x.shape[2:]), batch)
        params, opt_state, diagnostics = policy_update.step(state, batch, rng)
        return state.replace(params=params, opt_state=opt_state), diagnostics

    return assemble_algorithm(env, init, nets.policy, act, learn_step, config.episodes_per_update, episode_length,
                              config.action_bound, policy_update.uses_rng, *fixed_scale_policy(nets.policy,
                                                                                               nets.distribution))
