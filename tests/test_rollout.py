"""The one rollout every method, planner and evaluation shares (htron_jax/rollout.py): ended
episodes freeze, metrics follow the contract, and NaN from stepping an ended env never leaks."""

import jax
import jax.numpy as jnp
import numpy as np
from toy_envs import CountdownEnv

from htron_jax import CAUCHY, collect_episodes, episode_metrics
from htron_jax.advantages import generalized_advantages
from htron_jax.rollout import from_obs, from_planner, make_policy_fn, run_episodes


def test_rollout_freezes_ended_episodes_and_reports_metrics_by_contract():
    env = CountdownEnv(episode_steps=3, action_size=2)
    zero_policy = type("ZeroPolicy", (), {"apply": staticmethod(lambda _, obs: jnp.zeros(obs.shape[:-1] + (2,)))})
    policy_fn = make_policy_fn(zero_policy, CAUCHY, None, 100.0)  # huge sigma: most samples leave the box
    rollout = jax.jit(lambda rng: collect_episodes(env, policy_fn, rng, 4, 5, 0.5))
    transitions, final_state = rollout(jax.random.PRNGKey(0))
    np.testing.assert_array_equal(transitions.valid[:, 0], [1, 1, 1, 0, 0])
    np.testing.assert_array_equal(transitions.done[:, 0], [0, 0, 1, 0, 0])
    np.testing.assert_array_equal(transitions.reward[:, 0], [3, 3, 3, 0, 0])
    np.testing.assert_array_equal(final_state.info["counter"], [3, 3, 3, 3])  # frozen after done
    assert np.all(np.isfinite(transitions.obs)) and np.all(np.isfinite(transitions.log_prob))  # NaN steps unused
    metrics = episode_metrics(transitions)
    np.testing.assert_array_equal(metrics["return"], [9, 9, 9, 9])
    np.testing.assert_array_equal(metrics["length"], [3, 3, 3, 3])
    np.testing.assert_array_equal(metrics["reward/one"], [3, 3, 3, 3])  # every metric: summed over valid steps
    np.testing.assert_array_equal(metrics["reward/two"], [6, 6, 6, 6])
    np.testing.assert_array_equal(metrics["tick"], [3, 3, 3, 3])
    # the env receives the projected action; the transition keeps the raw sample and its log-prob
    assert np.max(np.abs(final_state.info["last_action"])) <= 0.5
    assert np.max(np.abs(transitions.action)) > 0.5
    expected_log_prob = CAUCHY.log_prob(transitions.action, jnp.zeros_like(transitions.action), 100.0)
    np.testing.assert_allclose(transitions.log_prob, expected_log_prob, rtol=1e-6)


def test_planners_and_policies_share_one_rollout():
    """A planner (one unbatched state -> action) and the equivalent policy give identical transitions."""
    from htron_jax.planners import evaluate_planner  # the planners are optional: only where a test runs them

    env = CountdownEnv(episode_steps=3, action_size=2)
    action = jnp.array([0.5, -2.0])  # out of the box: both go through the same projection
    planner = lambda state: action  # noqa: E731
    policy = lambda rng, state: (jnp.tile(action, (4, 1)), jnp.zeros(4), jnp.zeros(4))  # noqa: E731
    rollout = lambda act: collect_episodes(env, act, jax.random.PRNGKey(0), 4, 5, 1.0)  # noqa: E731
    by_planner, by_policy = jax.jit(lambda: (rollout(from_planner(planner)), rollout(policy)))()
    jax.tree_util.tree_map(np.testing.assert_array_equal, by_planner, by_policy)
    np.testing.assert_array_equal(by_planner[1].info["last_action"], np.tile([0.5, -1.0], (4, 1)))
    metrics = jax.jit(lambda rng: evaluate_planner(env, planner, rng, 4, 5))(jax.random.PRNGKey(0))
    jax.tree_util.tree_map(np.testing.assert_array_equal, metrics, episode_metrics(by_policy[0]))


def test_nan_from_stepping_an_ended_episode_never_reaches_a_metric_or_record():
    """CountdownEnv returns NaN everywhere once stepped after its end: policy and planner paths."""
    from htron_jax.planners import evaluate_planner

    env = CountdownEnv(episode_steps=2, action_size=2)
    planner_metrics = jax.jit(lambda rng: evaluate_planner(env, lambda s: jnp.ones(2), rng, 3, 6))(jax.random.PRNGKey(0))
    states = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(1), 3))
    policy = from_obs(lambda rng, obs: (jnp.ones((3, 2)), jnp.zeros(3), jnp.zeros(3)))
    transitions, final_state = jax.jit(
        lambda: run_episodes(env, policy, jax.random.PRNGKey(2), states, 6, record=lambda s: s.info["counter"])
    )()
    for metrics in (planner_metrics, episode_metrics(transitions)):
        assert all(np.all(np.isfinite(v)) for v in metrics.values()), metrics
        np.testing.assert_array_equal(metrics["return"], [6, 6, 6])
        np.testing.assert_array_equal(metrics["tick"], [2, 2, 2])
    for leaf in jax.tree_util.tree_leaves((transitions, final_state)):
        assert np.all(np.isfinite(leaf))
    # the per-step record (Fig. 4's hook) sees the state after each step, frozen once ended
    np.testing.assert_array_equal(transitions.record[:, 0], [1, 2, 2, 2, 2, 2])
    np.testing.assert_array_equal(transitions.valid[:, 0], [1, 1, 0, 0, 0, 0])


class TimesOutAfter3(CountdownEnv):
    """CountdownEnv whose end is a time limit: `info['truncation']` 1 on it, as Brax's wrapper sets."""

    def reset(self, rng):
        state = super().reset(rng)
        return state.replace(info={**state.info, "truncation": state.done})

    def step(self, state, action):
        state = super().step(state, action)
        return state.replace(info={**state.info, "truncation": state.done})


def test_the_rollouts_time_limit_is_a_truncation_that_gae_bootstraps():
    """The rollout ends a running episode at its last step as a time-out (done 1, truncated 1),
    an env's end as a terminal (truncated 0, also on the last step), and an end the env marks
    `info['truncation'] = 1` (as Brax's EpisodeWrapper does) as a time-out. GAE (PPO, TRPO) then
    bootstraps V of the next observation at a time-out and not at a terminal: here V = 10."""
    V, gamma, lam = 10.0, 0.9, 0.5
    act = lambda rng, state: (jnp.zeros((1, 2)), jnp.zeros(1), jnp.full((1,), V))  # noqa: E731
    ends_after_3 = CountdownEnv(episode_steps=3, action_size=2)
    cases = {  # name: (env, rollout length, expected done, expected truncated)
        "time-out": (ends_after_3, 2, [0, 1], [0, 1]),
        "terminal on the last step": (ends_after_3, 3, [0, 0, 1], [0, 0, 0]),
        "terminal": (ends_after_3, 4, [0, 0, 1, 0], [0, 0, 0, 0]),
        "env's time limit": (TimesOutAfter3(episode_steps=3, action_size=2), 4, [0, 0, 1, 0], [0, 0, 1, 0]),
        "env's time limit on the last step": (TimesOutAfter3(episode_steps=3, action_size=2), 3, [0, 0, 1], [0, 0, 1]),
    }
    for name, (env, length, done, truncated) in cases.items():
        states = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(0), 1))
        transitions, _ = jax.jit(lambda s: run_episodes(env, act, jax.random.PRNGKey(1), s, length))(states)
        np.testing.assert_array_equal(transitions.done[:, 0], done, err_msg=name)
        np.testing.assert_array_equal(transitions.truncated[:, 0], truncated, err_msg=name)
        advantages, _ = generalized_advantages(transitions, jnp.full((1,), V), gamma, lam)
        end = int(np.argmax(done))
        bootstrap = gamma * V if truncated[end] else 0.0  # reward 3 on every running step
        np.testing.assert_allclose(advantages[end, 0], 3.0 + bootstrap - V, rtol=1e-6, err_msg=name)
        np.testing.assert_allclose(advantages[end - 1, 0], 3.0 + gamma * V - V + gamma * lam * (3.0 + bootstrap - V),
                                   rtol=1e-6, err_msg=name)
