"""End-to-end checks of the training API on tiny pure-JAX envs (and one real Brax env)."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from toy_envs import CountdownEnv, PointGoalEnv

import envs
from htron_jax import (
    METHODS,
    HTRONConfig,
    NumpyPolicy,
    export_policy,
    make_config,
    make_evaluate,
    make_train,
    make_trainer,
    project_inf_norm,
)
from htron_jax.config import check_action_bound
from htron_jax.networks import make_policy_network, make_value_network

TINY_LENGTH = 5  # episode length of the tiny runs (the toy envs define none, so it is passed)


def tiny_config(method, **overrides):
    """A config small enough to compile and run in a few seconds."""
    sizes = dict(episodes_per_update=1 if method == "htron" else 2, num_updates=4, hidden_sizes=(8,))
    if method.startswith("ppo"):
        sizes.update(num_minibatches=2, update_epochs=2)
    if method.startswith("trpo"):
        sizes.update(value_steps=2, cg_iters=3, backtrack_iters=3)
    sizes.update(overrides)
    return make_config(method, **sizes)


def run_jit(trainer, state, num_updates):
    return jax.jit(trainer.run, static_argnums=1)(state, num_updates)


# ----------------------------------------------------------------------------- learning


@pytest.mark.parametrize(
    "method", ["htron", "ppo", pytest.param("reinforce", marks=pytest.mark.slow), pytest.param("trpo", marks=pytest.mark.slow)]
)
def test_short_training_improves_the_return_on_the_point_goal_env(method):
    env = PointGoalEnv()
    overrides = dict(num_minibatches=2) if method == "ppo" else {}
    config = make_config(method, episodes_per_update=8, num_updates=150, **overrides)
    _, metrics = jax.jit(make_train(env, config, episode_length=10))(jax.random.PRNGKey(0), 0.25)
    np.testing.assert_array_equal(metrics["return"], metrics["success"])  # sparse reward: return == success
    success = np.asarray(metrics["success"]).mean(axis=1)
    first, last = success[:20].mean(), success[-20:].mean()
    assert first < 0.5, first  # the initial policy does not solve the task ...
    assert last > 0.85 and last > first + 0.4, (first, last)  # ... the trained one does
    if method == "trpo":
        assert np.all(np.asarray(metrics["train/kl"]) <= config.max_kl * (1 + 1e-5))


@pytest.mark.parametrize("method, overrides", [
    ("reinforce", dict(learning_rate=3e-3)),
    ("trpo", dict(value_steps=5, cg_iters=5, backtrack_iters=5)),
])
def test_reinforce_and_trpo_learn_the_point_goal_env_in_seconds(method, overrides):
    """The fast form of the learning check above (60 updates, ~10 s): from no success in the
    first 10 updates to >= 80 % in the last 10."""
    config = make_config(method, episodes_per_update=8, num_updates=60, **overrides)
    _, metrics = jax.jit(make_train(PointGoalEnv(), config, episode_length=10))(jax.random.PRNGKey(0), 0.25)
    success = np.asarray(metrics["success"]).mean(axis=1)
    first, last = success[:10].mean(), success[-10:].mean()
    assert first < 0.1 and last >= 0.8, (first, last)


def test_paper_defaults():
    """One trajectory of 300 steps per update, Cauchy for HTRON, Gaussian baselines (Sec. 4)."""
    assert all(make_config(m).episodes_per_update == 1 for m in METHODS)
    distributions = {method: make_config(method).distribution for method in METHODS}
    assert distributions == {
        "htron": "cauchy", "reinforce": "gaussian", "ppo": "gaussian", "trpo": "gaussian",
        "ppo_cauchy": "cauchy", "trpo_cauchy": "cauchy", "sac": "gaussian",  # SAC's: tanh-squashed
    }
    assert all(make_config(method).action_bound == 1.0 for method in METHODS)


# ----------------------------------------------------------------------------- determinism, chunking, vmap

# Compiling dominates these tests, so each tiny trainer and its jitted 3-update run are built once and shared.
_SHARED = {}


def shared_trainer(method):
    """(trainer, jitted run of 3 updates) for tiny_config(method); built once per module."""
    if method not in _SHARED:
        trainer = make_trainer(PointGoalEnv(), tiny_config(method), episode_length=TINY_LENGTH)
        _SHARED[method] = trainer, jax.jit(functools.partial(trainer.run, num_updates=3))
    return _SHARED[method]


CHUNK_METHODS = [
    "htron",
    "ppo_cauchy",
    pytest.param("trpo_cauchy", marks=pytest.mark.slow),
    pytest.param("reinforce", marks=pytest.mark.slow),
]


@pytest.mark.parametrize("method", CHUNK_METHODS)
def test_chunked_run_is_bit_identical_to_one_run_and_deterministic(method):
    """Two independently built trainers, same seed: 6 updates at once == 3 + 3 updates, bitwise."""
    trainer_a = make_trainer(PointGoalEnv(), tiny_config(method), episode_length=TINY_LENGTH)
    whole_state, whole_metrics = run_jit(trainer_a, trainer_a.init(jax.random.PRNGKey(3), 0.25), 6)
    trainer_b, run_3 = shared_trainer(method)
    state, metrics_1 = run_3(trainer_b.init(jax.random.PRNGKey(3), 0.25))
    state, metrics_2 = run_3(state)
    chunked_metrics = jax.tree_util.tree_map(lambda a, b: np.concatenate([a, b]), metrics_1, metrics_2)
    jax.tree_util.tree_map(np.testing.assert_array_equal, whole_state, state)
    jax.tree_util.tree_map(np.testing.assert_array_equal, whole_metrics, chunked_metrics)
    assert int(state.update_step) == 6
    # metrics contract: every array is [num_updates, episodes_per_update], the env's episode metrics included
    assert {"return", "length", "reward/goal", "success", "steps_to_goal"} <= set(whole_metrics)
    for key, value in whole_metrics.items():
        assert value.shape == (6, trainer_b.config.episodes_per_update) and np.all(np.isfinite(value)), (key, value.shape)
    # a different seed gives different numbers (the rng is really used)
    other_state, _ = run_3(trainer_b.init(jax.random.PRNGKey(4), 0.25))
    kernel = lambda s: s.params["policy"]["params"]["out"]["kernel"]  # noqa: E731
    assert not np.array_equal(kernel(other_state), kernel(state))


def test_vmap_over_seeds_sigmas_and_learning_rates_in_one_jit():
    """sigma (a train_state leaf) and learning_rate (a config leaf) are traced: one program for the sweep."""
    env, config = CountdownEnv(episode_steps=4), tiny_config("htron", num_updates=3)  # dense reward

    def train(rng, sigma, learning_rate):
        return make_train(env, config.replace(learning_rate=learning_rate), episode_length=TINY_LENGTH)(rng, sigma)

    seeds = jax.random.split(jax.random.PRNGKey(0), 2)
    sigmas, learning_rates = jnp.array([0.25, 0.5]), jnp.array([1e-3, 1e-2])
    sweep = jax.jit(
        jax.vmap(jax.vmap(jax.vmap(train, in_axes=(None, None, 0)), in_axes=(None, 0, None)), in_axes=(0, None, None))
    )
    params, metrics = sweep(seeds, sigmas, learning_rates)
    assert metrics["return"].shape == (2, 2, 2, 3, 1)  # [seed, sigma, learning rate, update, env]
    single = jax.jit(train)
    for i, j, k in [(0, 0, 0), (1, 1, 0), (0, 1, 1)]:  # each cell equals the unbatched run
        single_result = single(seeds[i], sigmas[j], learning_rates[k])
        close = lambda a, b: np.testing.assert_allclose(a[i, j, k], b, rtol=1e-4, atol=1e-6)  # noqa: E731
        jax.tree_util.tree_map(close, (params, metrics), single_result)
    kernel = params["policy"]["params"]["out"]["kernel"]
    assert not np.allclose(kernel[0, 0, 0], kernel[1, 0, 0])  # the seed,
    assert not np.allclose(kernel[0, 0, 0], kernel[0, 1, 0])  # sigma
    assert not np.allclose(kernel[0, 0, 0], kernel[0, 0, 1])  # and the learning rate change the result


# ----------------------------------------------------------------------------- robustness


@pytest.mark.parametrize("method", ["htron", "ppo_cauchy", "trpo_cauchy"])
def test_training_is_nan_free_under_extreme_cauchy_samples(method):
    trainer, run_3 = shared_trainer(method)
    state, metrics = run_3(trainer.init(jax.random.PRNGKey(0), 1e6))  # raw samples up to ~1e13
    state, metrics = run_3(state)
    for leaf in jax.tree_util.tree_leaves((state.params, state.opt_state)):
        assert np.all(np.isfinite(leaf))
    for key, value in metrics.items():
        assert np.all(np.isfinite(value)), key


@pytest.mark.parametrize("method", ["reinforce", "ppo", "trpo"])
def test_distribution_option_cauchy_is_the_distribution_that_acts(method):
    """With distribution='cauchy' the acting policy's log-prob is the Cauchy density of its raw
    sample (scipy), not the Gaussian's, and its samples have Cauchy tails."""
    from scipy import stats

    trainer = make_trainer(PointGoalEnv(), tiny_config(method, distribution="cauchy"), episode_length=TINY_LENGTH)
    state = trainer.init(jax.random.PRNGKey(0), 0.5)
    env_states = jax.vmap(PointGoalEnv().reset)(jax.random.split(jax.random.PRNGKey(1), 4000))
    action, log_prob, _ = trainer.algorithm.act(state)(jax.random.PRNGKey(2), env_states)
    mean = trainer.policy_network.apply(state.params["policy"], env_states.obs)
    expected = stats.cauchy.logpdf(np.asarray(action), np.asarray(mean), 0.5).sum(-1)
    np.testing.assert_allclose(np.asarray(log_prob), expected, rtol=1e-4, atol=1e-4)
    far = np.mean(np.abs(np.asarray(action - mean)) > 5.0)  # Cauchy(0.5): P(|x| > 5) = 0.063; Gaussian: ~0
    assert 0.05 < far < 0.08, far


@pytest.mark.parametrize(
    "method,overrides,message",
    [
        ("htron", dict(gamma=1.5), r"gamma must be in \(0.0, 1.0\), got 1.5"),
        ("htron", dict(grad_clip=0.0), r"grad_clip must be a finite number > 0, got 0.0"),
        ("reinforce", dict(learning_rate=-1e-3), r"learning_rate must be a finite number > 0, got -0.001"),
        ("htron", dict(learning_rate=1e39), r"learning_rate must be a finite number > 0, got 1e\+39"),  # inf in float32
        ("htron", dict(episodes_per_update=2**31), r"episodes_per_update must be <= 2147483647 \(an int32\)"),
        ("htron", dict(hidden_sizes=(8, 2**31)), r"hidden_sizes must hold widths <= 2147483647"),
        ("htron", dict(episodes_per_update=0), r"episodes_per_update must be an integer >= 1, got 0"),
        ("htron", dict(num_envs=2), r"unknown config field\(s\) \['num_envs'\]"),
        ("htron", dict(episode_length=300), r"episode_length is not a config field: the rollout length is the env's"),
        ("htron", dict(hidden_sizes=[64, 64]), r"hidden_sizes must be a tuple of integers >= 1, got \[64, 64\]"),
        ("ppo", dict(distribution="laplace"), r"distribution must be one of \['cauchy', 'gaussian'\], got 'laplace'"),
        ("ppo", dict(clip_eps=1.5), r"clip_eps must be in \(0.0, 1.0\), got 1.5"),
        ("trpo", dict(max_kl=float("nan")), r"max_kl must be a finite number > 0, got nan"),
        ("trpo", dict(backtrack_ratio=1.0), r"backtrack_ratio must be in \(0.0, 1.0\), got 1.0"),
        ("htron", dict(gama=0.9), r"unknown config field\(s\) \['gama'\] for method 'htron'"),
        ("reinforce", dict(return_normalisation="batch"),
         r"return_normalisation must be one of \['none', 'per_episode'\], got 'batch'"),
    ],
)
def test_bad_config_raises_a_clear_error(method, overrides, message):
    with pytest.raises(ValueError, match=message):
        make_config(method, **overrides)


def test_bad_config_built_directly_is_rejected_by_make_trainer_and_unknown_method():
    with pytest.raises(ValueError, match=r"gamma must be in \(0.0, 1.0\), got 1.5"):
        make_trainer(PointGoalEnv(), HTRONConfig(gamma=1.5), episode_length=TINY_LENGTH)
    with pytest.raises(ValueError, match=r"method must be one of .* got 'a2c'"):
        make_config("a2c")


def test_episode_length_comes_from_the_env_or_one_explicit_argument():
    env_with_length = PointGoalEnv()
    env_with_length.episode_length = 300  # as an HTRON env's config.episode_length, or Brax's EpisodeWrapper
    assert make_trainer(env_with_length, tiny_config("htron")).episode_length == 300
    assert make_trainer(env_with_length, tiny_config("htron"), episode_length=300).episode_length == 300
    with pytest.raises(ValueError, match=r"episode_length=7 disagrees with the env's episode_length=300"):
        make_trainer(env_with_length, tiny_config("htron"), episode_length=7)
    with pytest.raises(ValueError, match=r"the episode length is unknown: PointGoalEnv defines no episode_length"):
        make_trainer(PointGoalEnv(), tiny_config("htron"))
    with pytest.raises(ValueError, match=r"episode_length must be an integer >= 1, got 2.5"):
        make_trainer(PointGoalEnv(), tiny_config("htron"), episode_length=2.5)
    # the PPO minibatch split is checked where the episode length is known: at trainer-build time
    with pytest.raises(ValueError, match=r"num_minibatches must divide episodes_per_update \* episode_length = 300, got 7"):
        make_trainer(env_with_length, make_config("ppo", num_minibatches=7))


# ----------------------------------------------------------------------------- export


def test_numpy_export_matches_the_jax_policy(tmp_path):
    config = tiny_config("htron", action_bound=0.7, hidden_sizes=(16, 8))
    trainer = make_trainer(PointGoalEnv(), config, episode_length=TINY_LENGTH)
    state = trainer.init(jax.random.PRNGKey(0), 0.25)
    params = jax.tree_util.tree_map(lambda x: x, state.params)  # a copy to edit
    # a larger output layer pushes the mean out of the box for some states: the projection is exercised
    params["policy"]["params"]["out"] = jax.tree_util.tree_map(lambda x: 300.0 * x, params["policy"]["params"]["out"])
    policy_params = trainer.algorithm.policy_params(state.replace(params=params))
    obs = np.random.default_rng(0).normal(scale=3.0, size=(200, 2)).astype(np.float32)
    act = trainer.algorithm.make_policy(policy_params, deterministic=True)
    expected = np.asarray(project_inf_norm(act(jnp.asarray(obs), None), 0.7))
    assert 0.1 < np.mean(np.abs(expected) == np.float32(0.7)) < 0.9
    exported = export_policy(trainer.algorithm, policy_params)
    np.testing.assert_allclose(exported.act(obs), expected, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(exported.act(obs[0]), expected[0], rtol=1e-5, atol=1e-5)  # unbatched
    exported.save(tmp_path / "policy.npz")
    np.testing.assert_array_equal(NumpyPolicy.load(tmp_path / "policy.npz").act(obs), exported.act(obs))


class ActionReportingEnv(CountdownEnv):
    """CountdownEnv whose metric `action0` is the first coordinate of the action it received."""

    def step(self, state, action):
        out = super().step(state, action)
        return out.replace(metrics=dict(out.metrics, action0=action[0]))

    def reset(self, rng):
        out = super().reset(rng)
        return out.replace(metrics=dict(out.metrics, action0=jnp.zeros(())))


def test_deterministic_evaluation_uses_the_projected_mean():
    """A policy whose mean is (5, -5) everywhere, evaluated with action_bound 0.5: the env
    receives exactly (0.5, -0.5) every step (the mean, projected), not 5 nor a sample."""
    env = ActionReportingEnv(episode_steps=4)
    trainer = make_trainer(env, tiny_config("htron", action_bound=0.5), episode_length=4)
    params = trainer.init(jax.random.PRNGKey(0), 0.25).params["policy"]
    layers = sorted(params["params"])
    params = jax.tree.map(jnp.zeros_like, params)
    params["params"][layers[-1]]["bias"] = jnp.array([5.0, -5.0])
    evaluate = jax.jit(make_evaluate(env, trainer.policy_network, 0.5, num_episodes=3, episode_length=4))
    metrics = evaluate(params, jax.random.PRNGKey(1))
    np.testing.assert_array_equal(metrics["action0"], 4 * 0.5)  # 4 steps of the projected 0.5


def test_action_bound_above_the_envs_own_bound_is_an_error_naming_both():
    nav = envs.make("htron_goal", backend="c")
    with pytest.raises(ValueError, match=r"action_bound=2.0 exceeds the env's own action bound HtronNavEnv.action_bound=1.0"):
        make_trainer(nav, make_config("htron", action_bound=2.0))
    make_trainer(nav, make_config("htron", action_bound=1.0))  # at the bound: fine

    class WideEnv(PointGoalEnv):
        action_bound = 5.0  # an env declaring a larger bound of its own

    make_trainer(WideEnv(), tiny_config("htron", action_bound=2.0), episode_length=TINY_LENGTH)
    with pytest.raises(ValueError, match=r"action_bound=\[1. 6.\] exceeds .*WideEnv.action_bound=5.0"):
        check_action_bound(WideEnv(), np.array([1.0, 6.0]))  # a swept grid of bounds
    make_trainer(PointGoalEnv(), tiny_config("htron", action_bound=2.0), episode_length=TINY_LENGTH)  # no bound declared


# ----------------------------------------------------------------------------- any Brax env


@pytest.mark.slow  # ~13 s, mostly compiling Brax's physics step
def test_runs_on_a_standard_brax_env():
    from brax import envs

    env = envs.get_environment("inverted_pendulum", backend="generalized")
    config = make_config("htron", episodes_per_update=2, num_updates=2)
    _, metrics = jax.jit(make_train(env, config, episode_length=20))(jax.random.PRNGKey(0))
    assert metrics["return"].shape == (2, 2)
    assert np.all(metrics["length"] >= 1) and np.all(metrics["length"] <= 20)
    np.testing.assert_array_equal(metrics["return"], metrics["length"])  # reward 1 per step, done step included


def test_vmapped_init_uses_no_lapack():
    """Batched QR (orthogonal init under vmap) deadlocked XLA's 2-thread CPU pool: keep
    network initialisation free of linear-algebra kernels."""
    obs = jnp.zeros((724,))
    for net in (make_policy_network(2), make_value_network()):
        jaxpr = str(jax.make_jaxpr(jax.vmap(lambda k, n=net: n.init(k, obs)))(jax.random.split(jax.random.PRNGKey(0), 6)))
        import re

        found = re.findall(r"\b(qr|householder_product|geqrf|cholesky|eigh|svd|lu)\b", jaxpr)
        assert not found, found


def test_pytorch_init_matches_nn_linear_default():
    """network_init='pytorch': every kernel and bias ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in)) (PyTorch's
    nn.Linear default), so the initial mean is clearly non-zero; 'scaled' keeps it ~0."""
    obs = jax.random.normal(jax.random.PRNGKey(1), (256, 4)) * jnp.array([20.0, 1.0, 0.5, 0.5])
    net = make_policy_network(2, (64, 64), network_init="pytorch")
    params = net.init(jax.random.PRNGKey(0), obs)["params"]
    for name, fan_in in (("hidden_0", 4), ("hidden_1", 64), ("out", 64)):
        for leaf in ("kernel", "bias"):
            w = np.asarray(params[name][leaf])
            bound = 1.0 / np.sqrt(fan_in)
            assert np.all(np.abs(w) <= bound), (name, leaf)
            if w.size >= 64:  # enough draws for the uniform's spread and std
                assert np.abs(w).max() > 0.9 * bound, (name, leaf)
                assert abs(w.std() - bound / np.sqrt(3)) < 0.25 * bound / np.sqrt(3), (name, leaf)
    mean_torch = np.asarray(net.apply({"params": params}, obs))
    scaled = make_policy_network(2, (64, 64))
    mean_scaled = np.asarray(scaled.apply(scaled.init(jax.random.PRNGKey(0), obs), obs))
    assert np.abs(mean_torch).mean() > 10 * np.abs(mean_scaled).mean()
    with pytest.raises(ValueError, match="network_init must be one of \\['lecun_uniform', 'pytorch', 'scaled'\\], got 'xavier'"):
        make_config("htron", network_init="xavier")
