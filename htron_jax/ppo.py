"""PPO with the clipped surrogate (Schulman et al. 2017), a paper baseline.

Gaussian policy by default; `distribution='cauchy'` is the paper's "PPO (with Cauchy)". The
policy scale is fixed (sigma in the train state), as for every method in the paper, so there
is no entropy bonus: the entropy of a fixed-scale policy does not depend on the parameters.

Per update (the rollout, value network and GAE are the shared skeleton, actor_critic.py):
collect `episodes_per_update` episodes, GAE advantages, then `update_epochs` passes of `num_minibatches` shuffled
minibatches over the valid steps, with per-minibatch advantage normalisation, a value loss
and global-norm gradient clipping, one Adam over policy and value parameters.
"""

import jax
import jax.numpy as jnp
import optax
from flax import struct

from htron_jax.actor_critic import ActorCriticConfig, Batch, PolicyUpdate, make_actor_critic, value_loss, value_of
from htron_jax.advantages import masked_mean, masked_normalize
from htron_jax.config import check_interval, check_non_negative, check_positive, check_positive_int
from htron_jax.train_state import Algorithm, FixedScaleTrainState


class PPOConfig(ActorCriticConfig):
    """PPO hyperparameters (common PPO defaults; the paper gives none)."""

    learning_rate: float = 3e-4  # Adam, policy and value together
    clip_eps: float = 0.2  # ratio clip range [1 - eps, 1 + eps]
    vf_coef: float = 0.5  # weight of the value loss
    max_grad_norm: float = 0.5  # global-norm gradient clip
    adam_eps: float = 1e-5
    update_epochs: int = struct.field(pytree_node=False, default=10)
    num_minibatches: int = struct.field(pytree_node=False, default=4)  # must divide episodes_per_update * episode_length
    normalize_advantages: bool = struct.field(pytree_node=False, default=True)

    def check_method_fields(self, episode_length):
        super().check_method_fields(episode_length)
        check_interval("clip_eps", self.clip_eps, 0.0, 1.0)
        check_non_negative("vf_coef", self.vf_coef)
        check_positive("max_grad_norm", self.max_grad_norm)
        check_positive_int("update_epochs", self.update_epochs)
        check_positive_int("num_minibatches", self.num_minibatches)
        if episode_length is not None and (self.episodes_per_update * episode_length) % self.num_minibatches:
            raise ValueError(
                "num_minibatches must divide episodes_per_update * episode_length = "
                f"{self.episodes_per_update * episode_length}, got {self.num_minibatches}"
            )


def ppo_clipped_surrogate(log_probs, old_log_probs, advantages, mask, clip_eps):
    """L^CLIP as a loss to minimise: -mean(min(rho A, clip(rho, 1-eps, 1+eps) A)), rho = pi / pi_old.

    Where the clipped term is the smaller one (rho > 1+eps with A > 0, or rho < 1-eps with
    A < 0) the gradient is exactly zero: the update stops pushing the ratio further.
    """
    ratio = jnp.exp(log_probs - old_log_probs)
    unclipped = ratio * advantages
    clipped = jnp.clip(ratio, 1.0 - clip_eps, 1.0 + clip_eps) * advantages
    return -masked_mean(jnp.minimum(unclipped, clipped), mask)


def ppo_update(config: PPOConfig, nets, batch_size: int) -> PolicyUpdate:
    """`update_epochs` passes of `num_minibatches` shuffled minibatches, one Adam over both networks."""
    minibatch_size = batch_size // config.num_minibatches
    optimizer = optax.chain(
        optax.clip_by_global_norm(config.max_grad_norm), optax.adam(config.learning_rate, eps=config.adam_eps)
    )

    def loss_fn(params, sigma, minibatch: Batch):
        advantage, mask = minibatch.advantage, minibatch.mask
        if config.normalize_advantages:
            advantage = masked_normalize(advantage, mask)
        log_prob = nets.distribution.log_prob(minibatch.action, nets.policy.apply(params["policy"], minibatch.obs), sigma)
        policy_loss = ppo_clipped_surrogate(log_prob, minibatch.old_log_prob, advantage, mask, config.clip_eps)
        v_loss = value_loss(value_of(nets.value, params["value"], minibatch.obs), minibatch.target, mask)
        log_ratio = log_prob - minibatch.old_log_prob
        diagnostics = {
            "train/policy_loss": policy_loss,
            "train/value_loss": v_loss,
            "train/approx_kl": masked_mean(jnp.expm1(log_ratio) - log_ratio, mask),  # k3 estimator
            "train/clip_fraction": masked_mean((jnp.abs(jnp.exp(log_ratio) - 1.0) > config.clip_eps) * 1.0, mask),
        }
        return policy_loss + config.vf_coef * v_loss, diagnostics

    def step(state: FixedScaleTrainState, batch: Batch, rng):
        def epoch(carry, rng):
            def minibatch_step(carry, minibatch):
                params, opt_state = carry
                grads, diagnostics = jax.grad(loss_fn, has_aux=True)(params, state.sigma, minibatch)
                updates, opt_state = optimizer.update(grads, opt_state, params)
                return (optax.apply_updates(params, updates), opt_state), diagnostics

            order = jax.random.permutation(rng, batch_size)
            minibatches = jax.tree_util.tree_map(
                lambda x: x[order].reshape((config.num_minibatches, minibatch_size) + x.shape[1:]), batch
            )
            return jax.lax.scan(minibatch_step, carry, minibatches)

        (params, opt_state), diagnostics = jax.lax.scan(
            epoch, (state.params, state.opt_state), jax.random.split(rng, config.update_epochs)
        )
        return params, opt_state, {k: v.mean() for k, v in diagnostics.items()}

    return PolicyUpdate(optimizer=optimizer, step=step, uses_rng=True)


def make_algorithm(env, config: PPOConfig, episode_length: int) -> Algorithm:
    return make_actor_critic(env, config, episode_length, lambda nets, batch_size: ppo_update(config, nets, batch_size))
