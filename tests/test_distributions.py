"""Distributions (Eq. 6), the inf-norm projection and the networks, against scipy and closed forms."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate, stats

from htron_jax.distributions import CAUCHY, get_distribution
from htron_jax.rollout import project_inf_norm
from htron_jax.networks import make_policy_network, make_value_network

SCIPY = {"gaussian": stats.norm, "cauchy": stats.cauchy}
BOTH = pytest.mark.parametrize("name", ["gaussian", "cauchy"])


@BOTH
def test_log_prob_matches_scipy_summed_over_action_dims(name):
    rng = np.random.default_rng(0)
    mean = rng.normal(size=(5, 3)).astype(np.float32)
    action = (mean + rng.standard_cauchy(size=(5, 3))).astype(np.float32)
    sigma = 0.25
    ours = get_distribution(name).log_prob(jnp.asarray(action), jnp.asarray(mean), sigma)
    expected = SCIPY[name].logpdf(action, loc=mean, scale=sigma).sum(axis=-1)
    assert ours.shape == (5,)
    np.testing.assert_allclose(ours, expected, rtol=1e-5, atol=1e-5)


def test_cauchy_log_prob_is_eq6():
    # Eq. (6) written out: 1 / (sigma pi (1 + ((a - mu) / sigma)^2))
    a, mu, sigma = 1.3, -0.4, 0.5
    density = 1.0 / (sigma * np.pi * (1.0 + ((a - mu) / sigma) ** 2))
    np.testing.assert_allclose(np.exp(CAUCHY.log_prob(jnp.array([a]), jnp.array([mu]), sigma)), density, rtol=1e-6)


@BOTH
@pytest.mark.parametrize("sigma", [0.05, 0.25, 3.0])
def test_entropy_matches_scipy(name, sigma):
    mean = jnp.zeros((4, 2))
    ours = get_distribution(name).entropy(mean, sigma)
    np.testing.assert_allclose(ours, np.full(4, 2 * SCIPY[name](scale=sigma).entropy()), rtol=1e-6)


def _numerical_kl(p, q):
    value, _ = integrate.quad(lambda x: p.pdf(x) * (p.logpdf(x) - q.logpdf(x)), -np.inf, np.inf, limit=500)
    return value


@BOTH
@pytest.mark.parametrize("m1,s1,m2,s2", [(0.0, 0.25, 0.0, 0.25), (0.3, 0.25, -0.2, 0.25), (0.0, 0.5, 1.0, 0.2), (-1.0, 2.0, 0.5, 0.7)])
def test_kl_matches_numerical_integration(name, m1, s1, m2, s2):
    ours = get_distribution(name).kl(jnp.array([m1]), s1, jnp.array([m2]), s2)
    expected = _numerical_kl(SCIPY[name](m1, s1), SCIPY[name](m2, s2))
    np.testing.assert_allclose(ours, expected, rtol=1e-4, atol=1e-6)


@BOTH
def test_kl_sums_over_dims_and_is_zero_on_equal_arguments(name):
    dist = get_distribution(name)
    m1, m2 = jnp.array([[0.1, -0.3]]), jnp.array([[0.4, 0.2]])
    total = dist.kl(m1, 0.25, m2, 0.25)
    per_dim = [dist.kl(m1[:, i : i + 1], 0.25, m2[:, i : i + 1], 0.25) for i in range(2)]
    np.testing.assert_allclose(total, per_dim[0] + per_dim[1], rtol=1e-6)
    np.testing.assert_allclose(dist.kl(m1, 0.25, m1, 0.25), 0.0, atol=1e-7)


@BOTH
def test_samples_follow_the_distribution(name):
    mean, sigma = 0.7, 0.25
    samples = get_distribution(name).sample(jax.random.PRNGKey(0), jnp.full((20000, 1), mean), sigma)
    result = stats.kstest(np.asarray(samples[:, 0]), SCIPY[name](mean, sigma).cdf)
    assert result.pvalue > 1e-3, result


def test_sigma_is_a_traced_vmappable_argument():
    mean, action = jnp.zeros((3, 2)), jnp.ones((3, 2))
    sigmas = jnp.array([0.25, 0.5])
    batched = jax.jit(jax.vmap(CAUCHY.log_prob, in_axes=(None, None, 0)))(action, mean, sigmas)
    for i, s in enumerate([0.25, 0.5]):
        np.testing.assert_allclose(batched[i], stats.cauchy.logpdf(1.0, scale=s) * 2, rtol=1e-6)


def test_unknown_distribution_raises():
    with pytest.raises(ValueError, match="distribution must be one of .* got 'laplace'"):
        get_distribution("laplace")


def test_cauchy_log_prob_gradient_finite_for_extreme_samples():
    grad = jax.grad(lambda m: CAUCHY.log_prob(jnp.array([1e30]), m, 0.25).sum())(jnp.array([0.0]))
    assert np.all(np.isfinite(grad))
    huge_sigma_sample = CAUCHY.sample(jax.random.PRNGKey(1), jnp.zeros((1000, 2)), 1e8)
    logp = CAUCHY.log_prob(huge_sigma_sample, jnp.zeros((1000, 2)), 1e8)
    assert np.all(np.isfinite(huge_sigma_sample)) and np.all(np.isfinite(logp))


# ----------------------------------------------------------------------------- projection


def test_projection_clips_each_coordinate_and_maps_nan_to_zero():
    a = jnp.array([-3.0, -0.5, 0.0, 0.7, 2.0, jnp.nan, jnp.inf, -jnp.inf])
    np.testing.assert_array_equal(project_inf_norm(a, 1.0), np.float32([-1.0, -0.5, 0.0, 0.7, 1.0, 0.0, 1.0, -1.0]))
    np.testing.assert_array_equal(project_inf_norm(a, 0.5), np.float32([-0.5, -0.5, 0.0, 0.5, 0.5, 0.0, 0.5, -0.5]))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    # XLA on CPU flushes float32 subnormals to zero, so they are left out
    st.lists(st.floats(-1e6, 1e6, allow_nan=False, allow_subnormal=False, width=32), min_size=1, max_size=4),
    st.floats(0.125, 5.0, width=32),
    st.integers(0, 2**31 - 1),
)
def test_projection_is_the_nearest_point_of_the_inf_norm_ball(a, delta, seed):
    a = np.asarray(a, np.float32)
    p = np.asarray(project_inf_norm(jnp.asarray(a), np.float32(delta)))
    assert np.max(np.abs(p)) <= np.float32(delta)
    np.testing.assert_array_equal(np.asarray(project_inf_norm(jnp.asarray(p), np.float32(delta))), p)  # idempotent
    if np.max(np.abs(a)) <= np.float32(delta):
        np.testing.assert_array_equal(p, a)
    # no point of the ball is closer (Euclidean) to a than its projection
    others = np.random.default_rng(seed).uniform(-delta, delta, size=(256, a.size)).astype(np.float32)
    assert np.linalg.norm(a - p) <= np.min(np.linalg.norm(a - others, axis=1)) * (1 + 1e-6) + 1e-6


# ----------------------------------------------------------------------------- networks


def test_policy_and_value_network_shapes_and_near_zero_initial_mean():
    policy, value = make_policy_network(2, (64, 64)), make_value_network((64, 64))
    obs = jax.random.normal(jax.random.PRNGKey(0), (7, 5))
    policy_params = policy.init(jax.random.PRNGKey(1), obs)
    mean = policy.apply(policy_params, obs)
    assert mean.shape == (7, 2)
    assert np.max(np.abs(mean)) < 0.1  # output gain 0.01: start at the centre of the action box
    assert value.apply(value.init(jax.random.PRNGKey(2), obs), obs).shape == (7, 1)
    assert set(policy_params["params"]) == {"hidden_0", "hidden_1", "out"}
    assert "sigma" not in str(jax.tree_util.tree_structure(policy_params))  # sigma is not a parameter
