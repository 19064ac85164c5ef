"""Fixed-scale action distributions (Gaussian and Cauchy, Eq. 6).

The action projection onto ||a||_inf <= delta is env-side: `rollout.project_inf_norm`.

Every policy in this package is `pi(a|s) = D(a; mean(s), sigma)` applied independently to each
action dimension, where `mean(s)` is the policy network output and `sigma` is a FIXED scale
(the paper trains every method with sigma = 0.25, and 0.5 in Fig. 3). Nothing here is learnt:
these are closed-form densities, so `log_prob`, `entropy` and `kl` return one number per batch
element, summed over the last (action) axis.

A `Distribution` is a NamedTuple of pure functions, so an algorithm picks one by name at trace
time (`get_distribution(config.distribution)`) and `sigma` stays a traced array that can be
vmapped over.
"""

from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

LOG_2PI = np.float32(np.log(2.0 * np.pi))  # numpy, not jnp: importing htron_jax must not start JAX's backend


class Distribution(NamedTuple):
    """Pure functions of a fixed-scale, per-dimension distribution."""

    name: str
    sample: Callable  # (rng, mean, sigma) -> action with mean's shape
    log_prob: Callable  # (action, mean, sigma) -> [...] summed over the action axis
    entropy: Callable  # (mean, sigma) -> [...] summed over the action axis
    kl: Callable  # (mean_p, sigma_p, mean_q, sigma_q) -> KL(p || q), summed over the action axis


# ----------------------------------------------------------------------------- Gaussian


def gaussian_sample(rng, mean, sigma):
    return mean + sigma * jax.random.normal(rng, jnp.shape(mean), jnp.result_type(mean))


def gaussian_log_prob(action, mean, sigma):
    z = (action - mean) / sigma
    per_dim = -0.5 * jnp.square(z) - jnp.log(sigma) - 0.5 * LOG_2PI
    return jnp.sum(per_dim, axis=-1)


def gaussian_entropy(mean, sigma):
    per_dim = jnp.broadcast_to(0.5 + 0.5 * LOG_2PI + jnp.log(sigma), jnp.shape(mean))
    return jnp.sum(per_dim, axis=-1)


def gaussian_kl(mean_p, sigma_p, mean_q, sigma_q):
    """KL(N(mean_p, sigma_p^2) || N(mean_q, sigma_q^2)), closed form."""
    per_dim = (
        jnp.log(sigma_q / sigma_p)
        + (jnp.square(sigma_p) + jnp.square(mean_p - mean_q)) / (2.0 * jnp.square(sigma_q))
        - 0.5
    )
    return jnp.sum(per_dim, axis=-1)


# ----------------------------------------------------------------------------- Cauchy


def cauchy_sample(rng, mean, sigma):
    # jax.random.cauchy draws tan(pi (u - 1/2)) with u >= float32 eps, so samples are finite
    # (|z| < ~3e7); they can still be huge, which is why actions are projected before env.step.
    return mean + sigma * jax.random.cauchy(rng, jnp.shape(mean), jnp.result_type(mean))


# Eq. (6): pi(a|s) = 1 / (sigma * pi * (1 + ((a - mean) / sigma)^2))
def cauchy_log_prob(action, mean, sigma):
    z = (action - mean) / sigma
    # log1p(z^2) is inf for |z| > ~1e19 in float32 but its gradient 2z / (1 + z^2) is then 0, not NaN.
    per_dim = -jnp.log(jnp.pi * sigma) - jnp.log1p(jnp.square(z))
    return jnp.sum(per_dim, axis=-1)


def cauchy_entropy(mean, sigma):
    per_dim = jnp.broadcast_to(jnp.log(4.0 * jnp.pi * sigma), jnp.shape(mean))
    return jnp.sum(per_dim, axis=-1)


def cauchy_kl(mean_p, sigma_p, mean_q, sigma_q):
    """KL(Cauchy(mean_p, sigma_p) || Cauchy(mean_q, sigma_q)), closed form (it is symmetric).

    log(((sigma_p + sigma_q)^2 + (mean_p - mean_q)^2) / (4 sigma_p sigma_q)), Chyzak & Nielsen 2019.
    """
    per_dim = jnp.log(
        (jnp.square(sigma_p + sigma_q) + jnp.square(mean_p - mean_q)) / (4.0 * sigma_p * sigma_q)
    )
    return jnp.sum(per_dim, axis=-1)


GAUSSIAN = Distribution("gaussian", gaussian_sample, gaussian_log_prob, gaussian_entropy, gaussian_kl)
CAUCHY = Distribution("cauchy", cauchy_sample, cauchy_log_prob, cauchy_entropy, cauchy_kl)
DISTRIBUTIONS = {d.name: d for d in (GAUSSIAN, CAUCHY)}


def get_distribution(name: str) -> Distribution:
    if name not in DISTRIBUTIONS:
        raise ValueError(f"distribution must be one of {sorted(DISTRIBUTIONS)}, got {name!r}")
    return DISTRIBUTIONS[name]
