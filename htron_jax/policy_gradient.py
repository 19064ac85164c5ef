"""The REINFORCE-family skeleton shared by HTRON and Reinforce.

Both estimate the policy gradient as sum_tau grad log pi(a_tau | s_tau) * sum_{t >= tau} w_t r_t
(a reward-to-go with per-step weights w_t), clip it per coordinate and take an Adam step; they
differ only in the weights:
  * HTRON (Eq. 7):   w_t = gamma^(t/2) 1{t <= T_k}, T_k a random geometric horizon;
  * Reinforce:       w_t = gamma^t.
A method is its config plus `step_weights(rng, transitions) -> (weights [T, n], diagnostics)`.

`return_normalisation='per_episode'` is an ABLATION, not the paper's method (make reproduce-ablation):
each episode's weighted rewards-to-go are standardised over its own steps, the baseline that
common REINFORCE implementations use; the default 'none' is Eq. (7) / Williams as written.
"""

from typing import Callable

import jax
import jax.numpy as jnp
import optax
from flax import struct

from htron_jax.config import AlgorithmConfig, check_choice, check_interval, check_positive
from htron_jax.distributions import get_distribution
from htron_jax.networks import make_policy_network
from htron_jax.policies import fixed_scale_policy
from htron_jax.rollout import check_env, make_policy_fn
from htron_jax.train_state import Algorithm, FixedScaleTrainState, assemble_algorithm, fresh_train_state

RETURN_NORMALISATIONS = ("none", "per_episode")
NORMALISATION_EPS = 1e-8  # added to the std, so a constant reward-to-go gives zeros, not NaN


class PolicyGradientConfig(AlgorithmConfig):
    """HTRON / Reinforce hyperparameters. The paper gives no numbers except sigma (0.25, passed
    to init) and 300-step episodes; the rest are common defaults."""

    grad_clip: float = 1.0  # phi: per-coordinate clip ||grad J||_inf <= phi
    adam_b1: float = 0.9  # beta_1
    adam_b2: float = 0.999  # beta_2
    adam_eps: float = 1e-8  # epsilon
    # ablation only (module docstring): 'per_episode' standardises each episode's rewards-to-go
    return_normalisation: str = struct.field(pytree_node=False, default="none")

    def check_method_fields(self, episode_length):
        check_choice("return_normalisation", self.return_normalisation, RETURN_NORMALISATIONS)
        check_positive("grad_clip", self.grad_clip)
        check_interval("adam_b1", self.adam_b1, 0.0, 1.0, low_open=False)
        check_interval("adam_b2", self.adam_b2, 0.0, 1.0, low_open=False)
        check_positive("adam_eps", self.adam_eps)


def reward_to_go_surrogate(log_probs, rewards, weights, normalise_mask=None):
    """A loss whose gradient is MINUS the weighted-reward-to-go estimate, averaged over trajectories.

    sum_t w_t r_t sum_{tau <= t} grad log pi(a_tau | s_tau)
      = sum_tau grad log pi(a_tau | s_tau) * sum_{t >= tau} w_t r_t      (swap the sums)
    so it is the log-probs times a reverse cumulative sum. log_probs and rewards are [T, n],
    weights broadcast to them; log_probs carry the gradient, the other two are data.
    With `normalise_mask` ([T, n], 1 on the steps that count) the reward-to-go is first
    standardised per episode over those steps (the ablation of the module docstring).
    """
    weighted_reward_to_go = jax.lax.cumsum(weights * rewards, axis=0, reverse=True)
    if normalise_mask is not None:
        weighted_reward_to_go = standardise_per_episode(weighted_reward_to_go, normalise_mask)
    per_trajectory = jnp.sum(log_probs * jax.lax.stop_gradient(weighted_reward_to_go), axis=0)
    return -jnp.mean(per_trajectory)


def standardise_per_episode(values, mask):
    """(values - mean) / (std + eps) per column over the steps where mask > 0, 0 elsewhere.

    values, mask: [T, n]. The mean and (population) std are each episode's own; an episode with
    no counted step gives zeros. Selects, not products, keep a NaN out of masked steps.
    """
    keep = mask > 0
    count = jnp.maximum(jnp.sum(keep, axis=0), 1)
    mean = jnp.sum(jnp.where(keep, values, 0.0), axis=0) / count
    centred = jnp.where(keep, values - mean, 0.0)
    std = jnp.sqrt(jnp.sum(centred ** 2, axis=0) / count)
    return centred / (std + NORMALISATION_EPS)


# Eq. (8) with Algorithm 1 step 3's clip
def clipped_adam(learning_rate, grad_clip, b1, b2, eps):
    """Clip each gradient coordinate to [-phi, phi], then Adam.

    optax minimises, so the surrogate above is the NEGATED objective: this is ascent on J.
    optax.adam is the bias-corrected Adam of Kingma & Ba (as in the PyTorch Adam the paper used);
    Eq. (8) is written without the bias correction.
    """
    return optax.chain(optax.clip(grad_clip), optax.adam(learning_rate, b1=b1, b2=b2, eps=eps))


def make_policy_gradient(env, config: PolicyGradientConfig, episode_length: int, step_weights: Callable,
                         weights_use_rng: bool) -> Algorithm:
    """An Algorithm: roll out, weight the steps, one clipped-Adam step on the surrogate.

    step_weights(rng or None, transitions) -> (weights broadcastable to [T, n], diagnostics).
    """
    obs_size, action_size = check_env(env)
    distribution = get_distribution(config.distribution)
    policy = make_policy_network(action_size, config.hidden_sizes, config.network_init)
    optimizer = clipped_adam(config.learning_rate, config.grad_clip, config.adam_b1, config.adam_b2, config.adam_eps)

    def init(rng, sigma):
        rng, init_rng = jax.random.split(rng)
        params = {"policy": policy.init(init_rng, jnp.zeros((1, obs_size)))}
        return fresh_train_state(params, optimizer, sigma, rng)

    def act(state: FixedScaleTrainState):
        return make_policy_fn(policy, distribution, state.params["policy"], state.sigma)

    def learn_step(state: FixedScaleTrainState, transitions, final_env_state, rng):
        del final_env_state  # Monte-Carlo returns: no bootstrap
        weights, diagnostics = step_weights(rng, transitions)
        normalise_mask = None
        if config.return_normalisation == "per_episode":  # the steps the estimate sums: running and weighted
            normalise_mask = transitions.valid * (jnp.broadcast_to(weights, transitions.valid.shape) > 0)

        def loss_fn(params):
            mean = policy.apply(params["policy"], transitions.obs)
            log_probs = distribution.log_prob(transitions.action, mean, state.sigma)
            return reward_to_go_surrogate(log_probs, transitions.reward, weights, normalise_mask)

        loss, grads = jax.value_and_grad(loss_fn)(state.params)
        updates, opt_state = optimizer.update(grads, state.opt_state, state.params)
        params = optax.apply_updates(state.params, updates)
        diagnostics["train/surrogate"] = loss
        diagnostics["train/grad_inf_norm"] = optax.tree_utils.tree_max(jax.tree_util.tree_map(jnp.abs, grads))  # before the phi clip
        return state.replace(params=params, opt_state=opt_state), diagnostics

    return assemble_algorithm(env, init, policy, act, learn_step, config.episodes_per_update, episode_length,
                              config.action_bound, weights_use_rng, *fixed_scale_policy(policy, distribution))

