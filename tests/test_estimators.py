"""Gradient estimators and update rules against analytic values and literal formulas.

Eq. (7) (HTRON) and Reinforce are checked for unbiasedness on a state-free H-step bandit with a
sparse reward, whose discounted-return gradient is known in closed form.
"""

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest
from jax.flatten_util import ravel_pytree
from scipy import stats

from htron_jax.actor_critic import Batch
from htron_jax.advantages import generalized_advantages, masked_mean
from htron_jax.distributions import get_distribution
from htron_jax.htron import horizon_weights, htron_surrogate, sample_horizon
from htron_jax.networks import make_policy_network
from htron_jax.policy_gradient import clipped_adam, reward_to_go_surrogate, standardise_per_episode
from htron_jax.ppo import ppo_clipped_surrogate
from htron_jax.reinforce import reinforce_surrogate
from htron_jax.rollout import Transition
from htron_jax.trpo import TRPOConfig, make_objectives, natural_gradient, trpo_step

SCIPY = {"gaussian": stats.norm, "cauchy": stats.cauchy}

# ----------------------------------------------------------------------------- unbiasedness

# Bandit: H steps, no state, 1-D action a_t ~ D(theta, sigma), sparse reward r_t = 1{|a_t - c| <= w}.
# J(theta) = sum_{t<H} gamma^t P(|a - c| <= w), so dJ/dtheta = (1 - gamma^H) / (1 - gamma) * dP/dtheta,
# and for a location family dP/dtheta = pdf(c - w) - pdf(c + w).
THETA, SIGMA, CENTRE, HALF_WIDTH, GAMMA = 0.2, 0.25, 0.8, 0.3, 0.6
NUM_TRAJECTORIES = 100_000
Z_CI = 4.5  # |MC mean - analytic| < 4.5 standard errors: false alarm probability ~ 7e-6


def analytic_gradient(name, horizon_length):
    law = SCIPY[name](loc=THETA, scale=SIGMA)
    d_prob = law.pdf(CENTRE - HALF_WIDTH) - law.pdf(CENTRE + HALF_WIDTH)
    return (1 - GAMMA**horizon_length) / (1 - GAMMA) * d_prob


def bandit_batch(name, horizon_length, seed):
    dist = get_distribution(name)
    actions = dist.sample(jax.random.PRNGKey(seed), jnp.full((NUM_TRAJECTORIES, horizon_length, 1), THETA), SIGMA)
    rewards = (jnp.abs(actions[..., 0] - CENTRE) <= HALF_WIDTH).astype(jnp.float32)
    return dist, actions, rewards


def per_trajectory_estimates(dist, actions, rewards, surrogate):
    """grad_theta of MINUS the surrogate for each trajectory (the estimate of +grad J)."""

    def estimate(action, reward, extra):
        def loss(theta):
            log_probs = dist.log_prob(action, jnp.full_like(action, theta), SIGMA)[:, None]  # [H, 1]
            return surrogate(log_probs, reward[:, None], extra)

        return -jax.grad(loss)(jnp.float32(THETA))

    return estimate


def assert_unbiased(estimates, expected):
    estimates = np.asarray(estimates, np.float64)
    mean, standard_error = estimates.mean(), estimates.std(ddof=1) / np.sqrt(estimates.size)
    assert abs(mean - expected) < Z_CI * standard_error, (mean, expected, standard_error)
    return mean, standard_error


@pytest.mark.parametrize("name", ["cauchy", "gaussian"])
@pytest.mark.parametrize("horizon_length", [1, 6])
def test_htron_eq7_is_unbiased_on_a_bandit(name, horizon_length):
    dist, actions, rewards = bandit_batch(name, horizon_length, seed=0)
    horizons = sample_horizon(jax.random.PRNGKey(1), GAMMA, NUM_TRAJECTORIES, horizon_length)
    weights = jnp.transpose(horizon_weights(horizons, GAMMA, horizon_length))  # [M, H]
    estimate = per_trajectory_estimates(dist, actions, rewards, lambda lp, r, w: htron_surrogate(lp, r, w[:, None]))
    assert_unbiased(jax.jit(jax.vmap(estimate))(actions, rewards, weights), analytic_gradient(name, horizon_length))


def test_htron_unbiasedness_test_detects_the_wrong_geometric_parametrisation():
    """Negative control: counting TRIALS (support {1, 2, ...}) instead of failures biases Eq. (7)."""
    horizon_length = 6
    dist, actions, rewards = bandit_batch("cauchy", horizon_length, seed=0)
    horizons = sample_horizon(jax.random.PRNGKey(1), GAMMA, NUM_TRAJECTORIES, horizon_length) + 1
    weights = jnp.transpose(horizon_weights(horizons, GAMMA, horizon_length))
    estimate = per_trajectory_estimates(dist, actions, rewards, lambda lp, r, w: htron_surrogate(lp, r, w[:, None]))
    with pytest.raises(AssertionError):
        assert_unbiased(jax.jit(jax.vmap(estimate))(actions, rewards, weights), analytic_gradient("cauchy", horizon_length))


@pytest.mark.parametrize("name", ["gaussian", "cauchy"])
def test_reinforce_is_unbiased_on_a_bandit(name):
    horizon_length = 6
    dist, actions, rewards = bandit_batch(name, horizon_length, seed=2)
    estimate = per_trajectory_estimates(dist, actions, rewards, lambda lp, r, _: reinforce_surrogate(lp, r, GAMMA))
    dummy = jnp.zeros((NUM_TRAJECTORIES,))
    assert_unbiased(jax.jit(jax.vmap(estimate))(actions, rewards, dummy), analytic_gradient(name, horizon_length))


# ----------------------------------------------------------------------------- Eq. (7) as written


def test_htron_surrogate_gradient_equals_the_literal_double_sum_of_eq7():
    """sum_{t<=T_k} gamma^(t/2) r_t sum_{tau<=t} grad log pi_tau, with explicit loops."""
    rng = np.random.default_rng(0)
    T, N, gamma = 7, 3, 0.9
    scores = rng.normal(size=(T, N))  # d log pi(a_tau | s_tau) / d theta_tau: one parameter per (tau, n)
    rewards = rng.normal(size=(T, N)) * (rng.uniform(size=(T, N)) < 0.5)
    horizons = np.array([0, 3, 6])
    expected = np.zeros((T, N))
    for n in range(N):
        for t in range(horizons[n] + 1):
            for tau in range(t + 1):
                expected[tau, n] += gamma ** (t / 2) * rewards[t, n] * scores[tau, n]
    expected /= N  # htron_surrogate averages over trajectories
    weights = horizon_weights(jnp.asarray(horizons), gamma, T)

    def loss(theta):  # log pi_tau = theta_tau * score_tau, so d/dtheta_tau = score_tau
        return htron_surrogate(theta * jnp.asarray(scores, jnp.float32), jnp.asarray(rewards, jnp.float32), weights)

    np.testing.assert_allclose(-jax.grad(loss)(jnp.ones((T, N))), expected, rtol=1e-5, atol=1e-6)


def test_per_episode_normalisation_standardises_each_episodes_coefficients_over_its_steps():
    """The ablation (return_normalisation='per_episode'): each grad log pi_tau is multiplied by
    its episode's weighted reward-to-go standardised over the counted steps (numpy by hand);
    uncounted steps get 0, and a constant reward-to-go gives zeros, not NaN."""
    rng = np.random.default_rng(1)
    T, N, gamma = 6, 3, 0.9
    scores = rng.normal(size=(T, N))
    rewards = rng.normal(size=(T, N))
    rewards[:, 2] = 0.0  # a constant (all-zero) reward-to-go
    mask = np.ones((T, N))
    mask[4:, 0] = 0.0  # episode 0 counts only its first 4 steps
    weights = horizon_weights(jnp.asarray([5, 5, 5]), gamma, T)
    expected = np.zeros((T, N))
    for n in range(N):
        rtg = np.array([sum(gamma ** (t / 2) * rewards[t, n] for t in range(tau, T)) for tau in range(T)])
        keep = mask[:, n] > 0
        z = np.zeros(T)
        z[keep] = (rtg[keep] - rtg[keep].mean()) / (rtg[keep].std() + 1e-8)
        expected[:, n] = z * scores[:, n] / N

    def loss(theta):
        return reward_to_go_surrogate(theta * jnp.asarray(scores, jnp.float32), jnp.asarray(rewards, jnp.float32),
                                      weights, normalise_mask=jnp.asarray(mask, jnp.float32))

    grad = -jax.grad(loss)(jnp.ones((T, N)))
    np.testing.assert_allclose(grad, expected, rtol=1e-4, atol=1e-5)
    assert np.all(np.isfinite(grad)) and np.all(np.asarray(grad)[:, 2] == 0.0) and np.all(np.asarray(grad)[4:, 0] == 0.0)
    z = standardise_per_episode(jnp.asarray(rng.normal(size=(T, N)), jnp.float32), jnp.ones((T, N)))
    np.testing.assert_allclose(np.asarray(z).mean(0), 0.0, atol=1e-6)
    np.testing.assert_allclose(np.asarray(z).std(0), 1.0, rtol=1e-5)


def test_horizon_weights_are_sqrt_gamma_powers_up_to_the_horizon():
    weights = horizon_weights(jnp.array([0, 2, 4]), 0.81, 5)
    expected = np.array([[0.9**t if t <= h else 0.0 for h in (0, 2, 4)] for t in range(5)])
    np.testing.assert_allclose(weights, expected, rtol=1e-6)


# ----------------------------------------------------------------------------- geometric horizon


def test_geometric_horizon_counts_failures_with_sqrt_gamma_tail():
    """T_k ~ Geom(p = 1 - sqrt(gamma)) on {0, 1, ...}: P(T_k >= t) = gamma^(t/2), E[T_k + 1] = 1/(1 - sqrt(gamma))."""
    gamma, n = 0.9, 400_000
    horizons = np.asarray(sample_horizon(jax.random.PRNGKey(0), gamma, n, 100_000))  # cap never binds
    p = 1 - np.sqrt(gamma)
    assert horizons.min() == 0
    mean_terms = horizons.mean() + 1
    standard_error = np.sqrt(1 - p) / p / np.sqrt(n)
    assert abs(mean_terms - 1 / (1 - np.sqrt(gamma))) < Z_CI * standard_error
    for t in (1, 5, 20, 60):
        tail = (horizons >= t).mean()
        expected = gamma ** (t / 2)
        assert abs(tail - expected) < Z_CI * np.sqrt(expected * (1 - expected) / n), (t, tail, expected)


def test_geometric_horizon_cap_at_episode_length():
    """min(T_k, L - 1): E[min(T_k, L-1) + 1] = sum_{t<L} gamma^(t/2) = (1 - gamma^(L/2)) / (1 - sqrt(gamma))."""
    gamma, length, n = 0.9, 10, 400_000
    horizons = np.asarray(sample_horizon(jax.random.PRNGKey(1), gamma, n, length))
    assert horizons.max() == length - 1
    expected = (1 - gamma ** (length / 2)) / (1 - np.sqrt(gamma))
    assert abs(horizons.mean() + 1 - expected) < Z_CI * horizons.std() / np.sqrt(n)
    np.testing.assert_allclose((horizons == length - 1).mean(), gamma ** ((length - 1) / 2), atol=5e-3)


# ----------------------------------------------------------------------------- clipped Adam (Eq. 8)


def test_clipped_adam_clips_each_coordinate_before_adam():
    """Two steps of the optimiser equal hand-written Adam on clip(g, -phi, phi)."""
    lr, phi, b1, b2, eps = 0.1, 1.0, 0.9, 0.999, 1e-8
    grads = [np.array([5.0, -0.3, -7.0, 0.5]), np.array([0.2, 4.0, -0.1, -3.0])]
    opt = clipped_adam(lr, phi, b1, b2, eps)
    params = jnp.zeros(4)
    state = opt.init(params)
    m = v = np.zeros(4)
    expected = np.zeros(4)
    for k, g in enumerate(grads, start=1):
        updates, state = opt.update(jnp.asarray(g, jnp.float32), state, params)
        params = optax.apply_updates(params, updates)
        c = np.clip(g, -phi, phi)
        m, v = b1 * m + (1 - b1) * c, b2 * v + (1 - b2) * c**2
        expected = expected - lr * (m / (1 - b1**k)) / (np.sqrt(v / (1 - b2**k)) + eps)
    np.testing.assert_allclose(params, expected, rtol=1e-5)


# ----------------------------------------------------------------------------- GAE


def naive_gae(rewards, values, dones, truncated, last_value, gamma, lam):
    T, N = rewards.shape
    adv = np.zeros((T, N))
    for n in range(N):
        running = 0.0
        for t in reversed(range(T)):
            next_value = values[t + 1, n] if t + 1 < T else last_value[n]
            bootstrap = 0.0 if (dones[t, n] and not truncated[t, n]) else 1.0
            delta = rewards[t, n] + gamma * next_value * bootstrap - values[t, n]
            running = delta + gamma * lam * (0.0 if dones[t, n] else 1.0) * running
            adv[t, n] = running
    return adv


def test_gae_matches_loops_with_terminal_truncated_and_open_episodes():
    T = 6
    rewards = np.array([[1, 0, 2], [0, 1, 0], [3, 0, 0], [0, 0, 0], [0, 0, 0], [1, 0, 0]], np.float32)
    values = np.random.default_rng(0).normal(size=(T, 3)).astype(np.float32)
    dones = np.zeros((T, 3), np.float32)
    truncated = np.zeros((T, 3), np.float32)
    valid = np.ones((T, 3), np.float32)
    dones[2, 1] = 1  # env 1: terminal at t=2, then frozen (invalid) rows
    valid[3:, 1] = 0
    rewards[3:, 1] = 0
    dones[1, 2], truncated[1, 2] = 1, 1  # env 2: time-limit truncation at t=1 (bootstraps)
    valid[2:, 2] = 0
    rewards[2:, 2] = 0  # env 0: never ends, bootstraps from last_value
    last_value = np.array([0.5, -1.0, 2.0], np.float32)
    transitions = Transition(
        obs=None, action=None, reward=jnp.asarray(rewards), done=jnp.asarray(dones), truncated=jnp.asarray(truncated),
        valid=jnp.asarray(valid), log_prob=None, value=jnp.asarray(values), metrics={},
    )
    adv, targets = generalized_advantages(transitions, jnp.asarray(last_value), 0.9, 0.8)
    expected = naive_gae(rewards, values, dones, truncated, last_value, 0.9, 0.8)
    np.testing.assert_allclose(np.asarray(adv) * valid, expected * valid, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(targets, np.asarray(adv) + values, rtol=1e-6)
    # with lambda = 1 and no truncation the advantage of a terminated episode is return - V
    adv1, _ = generalized_advantages(transitions, jnp.asarray(last_value), 1.0, 1.0)
    np.testing.assert_allclose(adv1[0, 1], rewards[:3, 1].sum() - values[0, 1], rtol=1e-5)


# ----------------------------------------------------------------------------- PPO clip


def test_ppo_clip_gradient_is_zero_outside_the_clip_range():
    eps = 0.2
    old = jnp.zeros(6)
    # ratios:         0.5   1.1   1.5  |  0.5   0.9   1.5
    ratios = jnp.array([0.5, 1.1, 1.5, 0.5, 0.9, 1.5])
    advantages = jnp.array([1.0, 1.0, 1.0, -1.0, -1.0, -1.0])
    grad = jax.grad(lambda lp: ppo_clipped_surrogate(lp, old, advantages, jnp.ones(6), eps))(jnp.log(ratios))
    # d loss / d log_prob = -A * ratio / n where the unclipped term is the minimum, 0 where clipped.
    expected = -np.array([1 * 0.5, 1 * 1.1, 0.0, 0.0, -1 * 0.9, -1 * 1.5]) / 6
    np.testing.assert_allclose(grad, expected, rtol=1e-6, atol=1e-8)


def test_ppo_surrogate_ignores_masked_steps():
    lp, old, adv = jnp.array([0.1, 5.0]), jnp.zeros(2), jnp.array([1.0, 100.0])
    masked = ppo_clipped_surrogate(lp, old, adv, jnp.array([1.0, 0.0]), 0.2)
    np.testing.assert_allclose(masked, -np.exp(0.1), rtol=1e-6)


# ----------------------------------------------------------------------------- TRPO


def trpo_problem(name, hidden_sizes=(16,), obs_size=3, action_size=2, batch=64, seed=0):
    dist = get_distribution(name)
    policy = make_policy_network(action_size, hidden_sizes)
    keys = jax.random.split(jax.random.PRNGKey(seed), 5)
    obs = jax.random.normal(keys[0], (batch, obs_size))
    params = policy.init(keys[1], obs)
    # a bigger output layer than the default 0.01 gain, so the policy depends on the state
    params = jax.tree_util.tree_map(lambda x: x * 30.0 if x.ndim == 2 and x.shape[-1] == action_size else x, params)
    sigma = 0.25
    actions = dist.sample(keys[2], policy.apply(params, obs), sigma)
    batch_data = Batch(
        obs=obs,
        action=actions,
        old_log_prob=dist.log_prob(actions, policy.apply(params, obs), sigma),
        advantage=jax.random.normal(keys[3], (batch,)),
        mask=(jax.random.uniform(keys[4], (batch,)) < 0.8).astype(jnp.float32),
    )
    return dist, policy, params, sigma, batch_data


_JITTED_STEPS = {}


def jitted_trpo_step(name, policy, sigma, max_kl):
    """trpo_step(params, batch), compiled once per (distribution, max_kl) and shared by the tests."""
    if (name, max_kl) not in _JITTED_STEPS:
        config, dist = TRPOConfig(max_kl=max_kl), get_distribution(name)
        _JITTED_STEPS[name, max_kl] = jax.jit(lambda p, b: trpo_step(policy.apply, dist, p, sigma, b, config))
    return _JITTED_STEPS[name, max_kl]


@pytest.mark.parametrize("name,max_kl", [("gaussian", 1e-3), ("cauchy", 0.05)])
def test_trpo_step_respects_its_kl_bound_and_improves_the_surrogate(name, max_kl):
    dist, policy, params, sigma, batch = trpo_problem(name)
    new_params, info = jitted_trpo_step(name, policy, sigma, max_kl)(params, batch)
    # KL measured independently of the line search, from the two parameter sets
    old_mean, new_mean = policy.apply(params, batch.obs), policy.apply(new_params, batch.obs)
    kl = float(masked_mean(dist.kl(old_mean, sigma, new_mean, sigma), batch.mask))
    assert kl <= max_kl * (1 + 1e-5)
    assert kl > 0.2 * max_kl  # a real step: the natural-gradient step targets KL ~= max_kl
    np.testing.assert_allclose(info["train/kl"], kl, rtol=1e-4)
    surrogate, _ = make_objectives(policy.apply, dist, params, sigma, batch)
    assert float(surrogate(new_params)) > float(surrogate(params))


def test_trpo_rejects_every_candidate_when_the_surrogate_cannot_improve():
    dist, policy, params, sigma, batch = trpo_problem("gaussian")
    batch = batch.replace(advantage=jnp.zeros_like(batch.advantage))  # zero gradient
    new_params, info = jitted_trpo_step("gaussian", policy, sigma, 1e-3)(params, batch)
    assert float(info["train/step_fraction"]) == 0.0
    jax.tree_util.tree_map(np.testing.assert_array_equal, new_params, params)


@pytest.mark.parametrize("name", ["cauchy", pytest.param("gaussian", marks=pytest.mark.slow)])
def test_conjugate_gradient_matches_explicit_fisher_solve(name):
    dist, policy, params, sigma, batch = trpo_problem(name, hidden_sizes=(4,), obs_size=2, action_size=1)
    surrogate, mean_kl = make_objectives(policy.apply, dist, params, sigma, batch)
    grad = jax.grad(surrogate)(params)
    damping = 0.1
    x = jax.jit(lambda g: natural_gradient(mean_kl, params, g, cg_iters=40, cg_damping=damping)[0])(grad)
    flat_params, unravel = ravel_pytree(params)
    fisher = jax.jit(jax.hessian(lambda f: mean_kl(unravel(f))))(flat_params)
    expected = np.linalg.solve(np.asarray(fisher, np.float64) + damping * np.eye(flat_params.size), ravel_pytree(grad)[0])
    np.testing.assert_allclose(ravel_pytree(x)[0], expected, rtol=2e-3, atol=1e-5 * np.abs(expected).max())
