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
distributions. The value network (same torso) is fitted by Adam on the GAE targets.
"""

import jax
import jax.numpy as jnp
import optax
from flax import struct
from jax.flatten_util import ravel_pytree

from htron_jax import config_checks
from htron_jax.advantages import generalized_advantages, masked_mean, masked_normalize
from htron_jax.distributions import get_distribution
from htron_jax.networks import DEFAULT_HIDDEN_SIZES, make_policy_network, make_value_network
from htron_jax.rollout import check_env, collect_episodes, episode_metrics, make_policy_fn
from htron_jax.train_state import Algorithm, TrainState


@struct.dataclass
class TRPOConfig:
    """TRPO hyperparameters (Spinning Up / Schulman et al. defaults; the paper gives none)."""

    learning_rate: float = 1e-3  # Adam step size of the VALUE network (the policy step is set by max_kl)
    gamma: float = 0.99
    gae_lambda: float = 0.95
    max_kl: float = 0.01  # trust region: mean KL(pi_old || pi_new) <= max_kl
    cg_damping: float = 0.1  # F + damping * I, keeps CG well conditioned
    backtrack_ratio: float = 0.8  # candidate step fractions 1, r, r^2, ...
    action_bound: float = 1.0  # delta
    adam_eps: float = 1e-8
    num_envs: int = struct.field(pytree_node=False, default=1)
    episode_length: int = struct.field(pytree_node=False, default=300)
    num_updates: int = struct.field(pytree_node=False, default=100)
    cg_iters: int = struct.field(pytree_node=False, default=10)
    backtrack_iters: int = struct.field(pytree_node=False, default=10)
    value_steps: int = struct.field(pytree_node=False, default=20)  # full-batch Adam steps per update
    hidden_sizes: tuple = struct.field(pytree_node=False, default=DEFAULT_HIDDEN_SIZES)
    distribution: str = struct.field(pytree_node=False, default="gaussian")

    def validate(self):
        config_checks.check_common(self)
        config_checks.check_interval("gae_lambda", self.gae_lambda, 0.0, 1.0, low_open=False, high_open=False)
        config_checks.check_positive("max_kl", self.max_kl)
        config_checks.check_non_negative("cg_damping", self.cg_damping)
        config_checks.check_interval("backtrack_ratio", self.backtrack_ratio, 0.0, 1.0)
        config_checks.check_positive("adam_eps", self.adam_eps)
        config_checks.check_positive_int("cg_iters", self.cg_iters)
        config_checks.check_positive_int("backtrack_iters", self.backtrack_iters)
        config_checks.check_positive_int("value_steps", self.value_steps)
        return self


class PolicyBatch(struct.PyTreeNode):
    """What a TRPO policy step needs from the rollout (arrays [batch, ...])."""

    obs: jax.Array
    action: jax.Array
    old_log_prob: jax.Array
    advantage: jax.Array
    mask: jax.Array


def _tree_axpy(a, x, y):
    """a * x + y for pytrees."""
    return jax.tree_util.tree_map(lambda xi, yi: a * xi + yi, x, y)


def make_objectives(policy_apply, distribution, old_params, sigma, batch: PolicyBatch):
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


def trpo_step(policy_apply, distribution, params, sigma, batch: PolicyBatch, config: TRPOConfig):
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


def make_algorithm(env, config: TRPOConfig) -> Algorithm:
    config.validate()
    obs_size, action_size = check_env(env)
    distribution = get_distribution(config.distribution)
    policy = make_policy_network(action_size, config.hidden_sizes)
    value = make_value_network(config.hidden_sizes)
    num_envs, episode_length = config.num_envs, config.episode_length
    batch_size = num_envs * episode_length

    def value_optimizer():
        return optax.adam(config.learning_rate, eps=config.adam_eps)

    def init(rng, sigma):
        rng, policy_rng, value_rng = jax.random.split(rng, 3)
        dummy_obs = jnp.zeros((1, obs_size))
        params = {"policy": policy.init(policy_rng, dummy_obs), "value": value.init(value_rng, dummy_obs)}
        return TrainState(
            params=params,
            opt_state=value_optimizer().init(params["value"]),
            sigma=jnp.asarray(sigma, jnp.float32),
            rng=rng,
            update_step=jnp.zeros((), jnp.int32),
        )

    def update(state: TrainState):
        rng, rollout_rng = jax.random.split(state.rng)
        policy_fn = make_policy_fn(
            policy, distribution, state.params["policy"], state.sigma, value, state.params["value"]
        )
        transitions, final_env_state = collect_episodes(
            env, policy_fn, rollout_rng, num_envs, episode_length, config.action_bound
        )
        last_value = value.apply(state.params["value"], final_env_state.obs)[..., 0]
        advantages, targets = generalized_advantages(transitions, last_value, config.gamma, config.gae_lambda)
        flat = lambda x: x.reshape((batch_size,) + x.shape[2:])  # noqa: E731
        mask = flat(transitions.valid)
        batch = PolicyBatch(
            obs=flat(transitions.obs),
            action=flat(transitions.action),
            old_log_prob=flat(transitions.log_prob),
            advantage=masked_normalize(flat(advantages), mask),
            mask=mask,
        )
        policy_params, diagnostics = trpo_step(
            policy.apply, distribution, state.params["policy"], state.sigma, batch, config
        )

        value_targets = flat(targets)

        def value_loss(value_params):
            return 0.5 * masked_mean(jnp.square(value.apply(value_params, batch.obs)[..., 0] - value_targets), mask)

        def value_step(carry, _):
            value_params, opt_state = carry
            loss, grads = jax.value_and_grad(value_loss)(value_params)
            updates, opt_state = value_optimizer().update(grads, opt_state, value_params)
            return (optax.apply_updates(value_params, updates), opt_state), loss

        (value_params, opt_state), value_losses = jax.lax.scan(
            value_step, (state.params["value"], state.opt_state), None, length=config.value_steps
        )
        diagnostics["train/value_loss"] = value_losses[-1]

        metrics = episode_metrics(transitions, final_env_state)
        metrics.update({k: jnp.full((num_envs,), v) for k, v in diagnostics.items()})
        new_state = state.replace(
            params={"policy": policy_params, "value": value_params},
            opt_state=opt_state,
            rng=rng,
            update_step=state.update_step + 1,
        )
        return new_state, metrics

    return Algorithm(init=init, update=update, policy_network=policy)
