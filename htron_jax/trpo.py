"""TRPO (Schulman et al. 2015), a paper baseline.

Maximise the importance-weighted surrogate L(theta) = E[pi_theta / pi_old * A] subject to
mean KL(pi_old || pi_theta) <= max_kl:
  * natural gradient x = F^-1 g by conjugate gradient on Fisher-vector products, F v being the
    Hessian of the mean KL at theta_old times v (forward-over-reverse: jvp of grad KL), with a
    fixed-iteration CG (jax's cg stops on a tolerance and can divide 0 / 0);
  * step sqrt(2 max_kl / x^T F x) x, then a backtracking line search that keeps the largest
    fraction with KL <= max_kl and a surrogate improvement.
Both loops have a fixed iteration count (all backtracking candidates are evaluated and one is
selected with jnp.where), so vmapped seeds cost the same. The KL is closed form for both
distributions. The value network (same torso) is fitted by Adam on the GAE targets; the rollout, value
network and GAE are the shared skeleton (actor_critic.py).
"""

import jax
import jax.numpy as jnp
import optax
from flax import struct
from jax.flatten_util import ravel_pytree

from htron_jax.actor_critic import ActorCriticConfig, Batch, PolicyUpdate, make_actor_critic, value_loss, value_of
from htron_jax.advantages import masked_mean, masked_normalize
from htron_jax.config import check_interval, check_non_negative, check_positive, check_positive_int
from htron_jax.train_state import Algorithm, FixedScaleTrainState


class TRPOConfig(ActorCriticConfig):
    """TRPO hyperparameters (Spinning Up / Schulman et al. defaults; the paper gives none).

    learning_rate is the Adam step size of the VALUE network (the policy step is set by max_kl).
    """

    max_kl: float = 0.01  # trust region: mean KL(pi_old || pi_new) <= max_kl
    cg_damping: float = 0.1  # F + damping * I, keeps CG well conditioned
    backtrack_ratio: float = 0.8  # candidate step fractions 1, r, r^2, ...
    cg_iters: int = struct.field(pytree_node=False, default=10)
    backtrack_iters: int = struct.field(pytree_node=False, default=10)
    value_steps: int = struct.field(pytree_node=False, default=20)  # full-batch Adam steps per update

    def check_method_fields(self, episode_length):
        super().check_method_fields(episode_length)
        check_positive("max_kl", self.max_kl)
        check_non_negative("cg_damping", self.cg_damping)
        check_interval("backtrack_ratio", self.backtrack_ratio, 0.0, 1.0)
        check_positive_int("cg_iters", self.cg_iters)
        check_positive_int("backtrack_iters", self.backtrack_iters)
        check_positive_int("value_steps", self.value_steps)


def _tree_axpy(a, x, y):
    """a * x + y for pytrees."""
    return jax.tree_util.tree_map(lambda xi, yi: a * xi + yi, x, y)


def make_objectives(policy_apply, distribution, old_params, sigma, batch: Batch):
    """(surrogate, mean_kl) as functions of the policy parameters."""
    old_mean = jax.lax.stop_gradient(policy_apply(old_params, batch.obs))

    def surrogate(params):
        log_prob = distribution.log_prob(batch.action, policy_apply(params, batch.obs), sigma)
        return masked_mean(jnp.exp(log_prob - batch.old_log_prob) * batch.advantage, batch.mask)

    def mean_kl(params):
        kl = distribution.kl(old_mean, sigma, policy_apply(params, batch.obs), sigma)
        return masked_mean(kl, batch.mask)

    return surrogate, mean_kl


def conjugate_gradient(matvec, b, num_iters: int):
    """Solve A x = b for symmetric positive-definite A with exactly `num_iters` CG iterations.

    jax.scipy.sparse.linalg.cg stops on a tolerance (a while_loop) and divides 0 / 0 once the
    residual underflows; this version always runs num_iters steps, so vmapped seeds cost the
    same, and freezes x when a step would divide by zero. Vectors are flat arrays.
    """

    def body(_, carry):
        x, r, p, rs = carry
        ap = matvec(p)
        p_ap = jnp.vdot(p, ap)
        alpha = jnp.where(p_ap > 0, rs / jnp.where(p_ap > 0, p_ap, 1.0), 0.0)
        x, r = x + alpha * p, r - alpha * ap
        rs_new = jnp.vdot(r, r)
        beta = jnp.where(rs > 0, rs_new / jnp.where(rs > 0, rs, 1.0), 0.0)
        return x, r, r + beta * p, rs_new

    x0 = jnp.zeros_like(b)
    x, *_ = jax.lax.fori_loop(0, num_iters, body, (x0, b, b, jnp.vdot(b, b)))
    return x


def natural_gradient(mean_kl, params, grad, cg_iters: int, cg_damping):
    """x ~= (F + damping I)^-1 grad, F = Hessian of the mean KL at params (= the Fisher matrix).

    F v is a forward-over-reverse Hessian-vector product: jvp of grad KL along v.
    Returns (x, fisher_vector_product), both on parameter pytrees.
    """

    def fisher_vector_product(v):
        hvp = jax.jvp(jax.grad(mean_kl), (params,), (v,))[1]
        return _tree_axpy(cg_damping, v, hvp)

    flat_grad, unravel = ravel_pytree(grad)
    flat_fvp = lambda v: ravel_pytree(fisher_vector_product(unravel(v)))[0]  # noqa: E731
    return unravel(conjugate_gradient(flat_fvp, flat_grad, cg_iters)), fisher_vector_product


def trpo_step(policy_apply, distribution, params, sigma, batch: Batch, config: TRPOConfig):
    """One trust-region policy step; returns (new_params, diagnostics)."""
    surrogate, mean_kl = make_objectives(policy_apply, distribution, params, sigma, batch)
    surrogate_old, grad = jax.value_and_grad(surrogate)(params)
    x, fvp = natural_gradient(mean_kl, params, grad, config.cg_iters, config.cg_damping)
    x_f_x = optax.tree_utils.tree_vdot(x, fvp(x))
    step_size = jnp.sqrt(2.0 * config.max_kl / jnp.maximum(x_f_x, 1e-12))
    full_step = jax.tree_util.tree_map(lambda v: step_size * v, x)

    fractions = jnp.power(config.backtrack_ratio, jnp.arange(config.backtrack_iters, dtype=jnp.float32))

    def evaluate(fraction):
        candidate = _tree_axpy(fraction, full_step, params)
        return mean_kl(candidate), surrogate(candidate) - surrogate_old

    kls, improvements = jax.vmap(evaluate)(fractions)
    accept = (kls <= config.max_kl) & (improvements > 0) & jnp.isfinite(kls) & jnp.isfinite(improvements)
    first = jnp.argmax(accept)  # largest accepted fraction (fractions decrease)
    found = jnp.any(accept)
    # select, not multiply by 0: a non-finite full step must not leak into the kept parameters
    new_params = jax.tree_util.tree_map(
        lambda p, s: jnp.where(found, p + fractions[first] * s, p), params, full_step
    )
    diagnostics = {
        "train/kl": jnp.where(found, kls[first], 0.0),
        "train/step_fraction": jnp.where(found, fractions[first], 0.0),
        "train/surrogate_improvement": jnp.where(found, improvements[first], 0.0),
    }
    return new_params, diagnostics


def trpo_update(config: TRPOConfig, nets) -> PolicyUpdate:
    """A trust-region policy step on the whole batch, then `value_steps` full-batch Adam steps on V."""
    value_optimizer = optax.adam(config.learning_rate, eps=config.adam_eps)

    def step(state: FixedScaleTrainState, batch: Batch, rng):
        del rng  # deterministic given the batch
        policy_batch = batch.replace(advantage=masked_normalize(batch.advantage, batch.mask))
        policy_params, diagnostics = trpo_step(
            nets.policy.apply, nets.distribution, state.params["policy"], state.sigma, policy_batch, config
        )

        def value_step(carry, _):
            value_params, opt_state = carry
            loss_of = lambda p: value_loss(value_of(nets.value, p, batch.obs), batch.target, batch.mask)  # noqa: E731
            loss, grads = jax.value_and_grad(loss_of)(value_params)
            updates, opt_state = value_optimizer.update(grads, opt_state, value_params)
            return (optax.apply_updates(value_params, updates), opt_state), loss

        (value_params, opt_state), value_losses = jax.lax.scan(
            value_step, (state.params["value"], state.opt_state), None, length=config.value_steps
        )
        diagnostics["train/value_loss"] = value_losses[-1]
        return {"policy": policy_params, "value": value_params}, opt_state, diagnostics

    return PolicyUpdate(optimizer=value_optimizer, step=step, uses_rng=False, optimized="value")


def make_algorithm(env, config: TRPOConfig, episode_length: int) -> Algorithm:
    return make_actor_critic(env, config, episode_length, lambda nets, batch_size: trpo_update(config, nets))
