"""PPO with the clipped surrogate (Schulman et al. 2017), a paper baseline.

Gaussian policy by default; `distribution='cauchy'` is the paper's "PPO (with Cauchy)". The
policy scale is fixed (sigma in the train state), as for every method in the paper, so there
is no entropy bonus: the entropy of a fixed-scale policy does not depend on the parameters.

Per update: collect `num_envs` episodes (the shared rollout), GAE advantages from a value
network with the same torso, then `update_epochs` passes of `num_minibatches` shuffled
minibatches over the valid steps, with per-minibatch advantage normalisation, a value loss
and global-norm gradient clipping, one Adam over policy and value parameters.
"""

import jax
import jax.numpy as jnp
import optax
from flax import struct

from htron_jax import config_checks
from htron_jax.advantages import generalized_advantages, masked_mean, masked_normalize
from htron_jax.distributions import get_distribution
from htron_jax.networks import DEFAULT_HIDDEN_SIZES, make_policy_network, make_value_network
from htron_jax.rollout import check_env, collect_episodes, episode_metrics, make_policy_fn
from htron_jax.train_state import Algorithm, TrainState, fresh_train_state


@struct.dataclass
class PPOConfig:
    """PPO hyperparameters (common PPO defaults; the paper gives none)."""

    learning_rate: float = 3e-4  # Adam, policy and value together
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_eps: float = 0.2  # ratio clip range [1 - eps, 1 + eps]
    vf_coef: float = 0.5  # weight of the value loss
    max_grad_norm: float = 0.5  # global-norm gradient clip
    action_bound: float = 1.0  # delta: actions projected onto ||a||_inf <= delta
    adam_eps: float = 1e-5
    num_envs: int = struct.field(pytree_node=False, default=1)  # episodes per update
    episode_length: int = struct.field(pytree_node=False, default=300)
    num_updates: int = struct.field(pytree_node=False, default=100)
    update_epochs: int = struct.field(pytree_node=False, default=10)
    num_minibatches: int = struct.field(pytree_node=False, default=4)  # must divide num_envs * episode_length
    normalize_advantages: bool = struct.field(pytree_node=False, default=True)
    hidden_sizes: tuple = struct.field(pytree_node=False, default=DEFAULT_HIDDEN_SIZES)
    distribution: str = struct.field(pytree_node=False, default="gaussian")

    def validate(self):
        config_checks.check_common(self)
        config_checks.check_interval("gae_lambda", self.gae_lambda, 0.0, 1.0, low_open=False, high_open=False)
        config_checks.check_interval("clip_eps", self.clip_eps, 0.0, 1.0)
        config_checks.check_non_negative("vf_coef", self.vf_coef)
        config_checks.check_positive("max_grad_norm", self.max_grad_norm)
        config_checks.check_positive("adam_eps", self.adam_eps)
        config_checks.check_positive_int("update_epochs", self.update_epochs)
        config_checks.check_positive_int("num_minibatches", self.num_minibatches)
        batch = self.num_envs * self.episode_length
        if batch % self.num_minibatches:
            raise ValueError(
                f"num_minibatches must divide num_envs * episode_length = {batch}, got {self.num_minibatches}"
            )
        return self


def ppo_clipped_surrogate(log_probs, old_log_probs, advantages, mask, clip_eps):
    """L^CLIP as a loss to minimise: -mean(min(rho A, clip(rho, 1-eps, 1+eps) A)), rho = pi / pi_old.

    Where the clipped term is the smaller one (rho > 1+eps with A > 0, or rho < 1-eps with
    A < 0) the gradient is exactly zero: the update stops pushing the ratio further.
    """
    ratio = jnp.exp(log_probs - old_log_probs)
    unclipped = ratio * advantages
    clipped = jnp.clip(ratio, 1.0 - clip_eps, 1.0 + clip_eps) * advantages
    return -masked_mean(jnp.minimum(unclipped, clipped), mask)


def value_loss(values, targets, mask):
    return 0.5 * masked_mean(jnp.square(values - targets), mask)


def make_algorithm(env, config: PPOConfig) -> Algorithm:
    config.validate()
    obs_size, action_size = check_env(env)
    distribution = get_distribution(config.distribution)
    policy = make_policy_network(action_size, config.hidden_sizes)
    value = make_value_network(config.hidden_sizes)
    num_envs, episode_length = config.num_envs, config.episode_length
    batch_size = num_envs * episode_length
    minibatch_size = batch_size // config.num_minibatches

    def optimizer():
        return optax.chain(
            optax.clip_by_global_norm(config.max_grad_norm),
            optax.adam(config.learning_rate, eps=config.adam_eps),
        )

    def init(rng, sigma):
        rng, policy_rng, value_rng = jax.random.split(rng, 3)
        dummy_obs = jnp.zeros((1, obs_size))
        params = {"policy": policy.init(policy_rng, dummy_obs), "value": value.init(value_rng, dummy_obs)}
        return fresh_train_state(params, optimizer(), sigma, rng)

    def loss_fn(params, sigma, minibatch):
        obs, action, old_log_prob, advantage, target, mask = minibatch
        if config.normalize_advantages:
            advantage = masked_normalize(advantage, mask)
        mean = policy.apply(params["policy"], obs)
        log_prob = distribution.log_prob(action, mean, sigma)
        policy_loss = ppo_clipped_surrogate(log_prob, old_log_prob, advantage, mask, config.clip_eps)
        v_loss = value_loss(value.apply(params["value"], obs)[..., 0], target, mask)
        log_ratio = log_prob - old_log_prob
        diagnostics = {
            "train/policy_loss": policy_loss,
            "train/value_loss": v_loss,
            "train/approx_kl": masked_mean(jnp.expm1(log_ratio) - log_ratio, mask),  # k3 estimator
            "train/clip_fraction": masked_mean((jnp.abs(jnp.exp(log_ratio) - 1.0) > config.clip_eps) * 1.0, mask),
        }
        return policy_loss + config.vf_coef * v_loss, diagnostics

    def update(state: TrainState):
        rng, rollout_rng, shuffle_rng = jax.random.split(state.rng, 3)
        policy_fn = make_policy_fn(
            policy, distribution, state.params["policy"], state.sigma, value, state.params["value"]
        )
        transitions, final_env_state = collect_episodes(
            env, policy_fn, rollout_rng, num_envs, episode_length, config.action_bound
        )
        last_value = value.apply(state.params["value"], final_env_state.obs)[..., 0]
        advantages, targets = generalized_advantages(transitions, last_value, config.gamma, config.gae_lambda)
        batch = (
            transitions.obs,
            transitions.action,
            transitions.log_prob,
            advantages,
            targets,
            transitions.valid,
        )
        batch = jax.tree_util.tree_map(lambda x: x.reshape((batch_size,) + x.shape[2:]), batch)

        def epoch(carry, rng):
            def minibatch_step(carry, minibatch):
                params, opt_state = carry
                grads, diagnostics = jax.grad(loss_fn, has_aux=True)(params, state.sigma, minibatch)
                updates, opt_state = optimizer().update(grads, opt_state, params)
                return (optax.apply_updates(params, updates), opt_state), diagnostics

            order = jax.random.permutation(rng, batch_size)
            minibatches = jax.tree_util.tree_map(
                lambda x: x[order].reshape((config.num_minibatches, minibatch_size) + x.shape[1:]), batch
            )
            return jax.lax.scan(minibatch_step, carry, minibatches)

        (params, opt_state), diagnostics = jax.lax.scan(
            epoch, (state.params, state.opt_state), jax.random.split(shuffle_rng, config.update_epochs)
        )

        metrics = episode_metrics(transitions, final_env_state)
        metrics.update({k: jnp.full((num_envs,), v.mean()) for k, v in diagnostics.items()})
        new_state = state.replace(params=params, opt_state=opt_state, rng=rng, update_step=state.update_step + 1)
        return new_state, metrics

    return Algorithm(init=init, update=update, policy_network=policy)
