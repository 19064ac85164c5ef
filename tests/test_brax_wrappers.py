"""The envs under Brax's own wrappers (training.wrap, EvalWrapper) and Brax's own PPO.

Brax's EpisodeWrapper owns the time limit (`truncation = 1 - done` at it), its AutoResetWrapper
swaps back only `pipeline_state` and `obs` when an episode ends, and its wrappers sum
`state.metrics` over steps. So the env must leave the time limit to the wrapper, reset its own
per-episode counters when a new episode starts, keep metric keys that wrappers add, and define
metrics whose sums mean something. The strongest check: with a fixed action, a deterministic
env and auto-reset to the same first state, every episode after an auto-reset must repeat the
first one exactly, whatever the wrapper's episode length is.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.envs.base import Wrapper
from brax.envs.wrappers import training as brax_training

import envs
from envs.brax_training import RESET_KEY, wrap_fresh_layouts

EPISODE = 30  # control steps; the goal is ~1.6 m ahead, reached around step 15-20
N_EPISODES = 3
SMALL = {
    "htron_goal": {},
    "htron_obstacles": dict(n_beams=72, n_trees=0, n_walls=0),  # nothing to hit: a fixed cadence
    "htron_terrain": {},
}


def small_env(name):
    start = envs.NavConfig(scenario=name.removeprefix("htron_")).start
    goal = (start[0] + 2.6, start[1])
    return envs.make(name, backend="c", episode_length=EPISODE, goal_xy=goal, start_yaw=0.0, **SMALL[name])


@pytest.fixture(scope="module", params=sorted(SMALL))
def wrapped_run(request):
    """Reset + EPISODE * N_EPISODES steps of two envs under brax's training.wrap, action (0.8, 0)."""
    env = small_env(request.param)
    wrapped = brax_training.wrap(env, episode_length=EPISODE, action_repeat=1)
    action = jnp.tile(jnp.array([0.8, 0.0]), (2, 1))

    def run(rng):
        state = wrapped.reset(jax.random.split(rng, 2))

        def body(s, _):
            s = wrapped.step(s, action)
            return s, s

        return state, jax.lax.scan(body, state, None, EPISODE * N_EPISODES)[1]

    first, traj = jax.jit(run)(jax.random.PRNGKey(3))
    return request.param, env, first, traj


def test_pytree_structure_is_stable_under_the_wrappers(wrapped_run):
    _, _, first, traj = wrapped_run
    one_step = jax.tree.map(lambda x: x[0], traj)
    assert jax.tree.structure(first) == jax.tree.structure(one_step)


def test_time_limit_is_a_truncation_and_counters_restart(wrapped_run):
    """Every end here is the wrapper's time limit: done and truncation 1 on the same steps; the
    first step of every later episode shows the counters of the first episode's first step."""
    _, _, _, traj = wrapped_run
    done = np.asarray(traj.done)[:, 0]
    expected = np.zeros(EPISODE * N_EPISODES)
    expected[EPISODE - 1 :: EPISODE] = 1
    np.testing.assert_array_equal(done, expected)
    np.testing.assert_array_equal(np.asarray(traj.info["truncation"])[:, 0], expected)
    step = np.asarray(traj.info["step"])[:, 0]
    np.testing.assert_array_equal(step, np.tile(np.arange(1, EPISODE + 1), N_EPISODES))
    starts = np.arange(N_EPISODES) * EPISODE
    for key in ("elevation_sq", "reached_goal", "reached_halfway", "counted_success", "failed", "prev_d_goal"):
        v = np.asarray(traj.info[key])[starts, 0]
        np.testing.assert_allclose(v, v[0], atol=1e-6, err_msg=key)


def counters_under_wrap(env, wrap, length, steps, n_envs=1, seed=3):
    """A jitted run of `steps` steps of `wrap(env, episode_length=length)`, action (0.8, 0)."""
    wrapped = wrap(env, episode_length=length, action_repeat=1)

    def run(rng):
        state = wrapped.reset(jax.random.split(rng, n_envs))
        body = lambda s, _: (wrapped.step(s, jnp.tile(jnp.array([0.8, 0.0]), (n_envs, 1))),) * 2  # noqa: E731
        return jax.lax.scan(body, state, None, steps)[1]

    return jax.jit(run)(jax.random.PRNGKey(seed))


@pytest.mark.parametrize("length", [12, 45])  # shorter and longer than the env's own EPISODE = 30
def test_wrapper_episode_length_other_than_the_envs(length):
    """Whatever the wrapper's length, each of its episodes is the first one again: the env
    neither ends at its own episode_length nor carries counters into the next episode."""
    traj = counters_under_wrap(small_env("htron_goal"), brax_training.wrap, length, 2 * length)
    ends = np.array([length - 1, 2 * length - 1])
    expected = np.zeros(2 * length)
    expected[ends] = 1
    np.testing.assert_array_equal(np.asarray(traj.done)[:, 0], expected)
    np.testing.assert_array_equal(np.asarray(traj.info["truncation"])[:, 0], expected)
    np.testing.assert_array_equal(np.asarray(traj.info["step"])[:, 0], np.tile(np.arange(1, length + 1), 2))
    ep = {k: np.asarray(v)[ends, 0] for k, v in traj.info["episode_metrics"].items()}
    reached = 1.0 if length == 45 else 0.0  # the goal is reached around step 15-20
    for key in ("reached_goal", "success"):
        np.testing.assert_array_equal(ep[key], reached, err_msg=key)
    for key in ("steps_to_goal", "elevation_cost", "goal_progress", "sum_reward"):
        np.testing.assert_allclose(ep[key][1], ep[key][0], rtol=1e-5, atol=1e-6, err_msg=key)
    obs = np.asarray(traj.obs)[:, 0].reshape(2, length, -1)
    np.testing.assert_allclose(obs[1], obs[0], atol=1e-5)


def test_brax_auto_reset_repeats_layouts_and_fresh_wrapper_draws_new_ones():
    """Brax's AutoResetWrapper restores the first layout; wrap_fresh_layouts gives each new
    episode exactly `env.reset` of the next key of its env's chain (layout and counters)."""
    env = envs.make("htron_goal", preset="calibrated", backend="c", episode_length=EPISODE)
    assert env.config.randomize_start_goal
    length, steps = 4, 12
    ends = np.arange(length - 1, steps, length)
    brax_goals = np.asarray(counters_under_wrap(env, brax_training.wrap, length, steps, 2).info["goal"])
    np.testing.assert_array_equal(brax_goals, np.broadcast_to(brax_goals[:1], brax_goals.shape))
    traj = counters_under_wrap(env, wrap_fresh_layouts, length, steps, 2)
    np.testing.assert_array_equal(np.asarray(traj.info["truncation"])[ends], 1.0)
    chain = jax.random.split(jax.random.split(jax.random.PRNGKey(3), 2)[1])[1]  # env 1's key chain
    reset = jax.jit(env.reset)  # one compile instead of op-by-op resets
    for t in range(steps):
        reset_key, chain = jax.random.split(chain)
        if t in ends:
            expect = reset(reset_key)
            np.testing.assert_allclose(np.asarray(traj.obs)[t, 1], np.asarray(expect.obs), atol=1e-6)
            np.testing.assert_allclose(np.asarray(traj.info["goal"])[t, 1], np.asarray(expect.info["goal"]), atol=1e-5)
            np.testing.assert_array_equal(np.asarray(traj.info["step"])[t, 1], 0)
    goals = np.asarray(traj.info["goal"])[np.r_[0, ends + 1][:-1], 1]
    assert len({tuple(g) for g in goals}) == len(goals), goals  # a new layout each episode
    np.testing.assert_array_equal(np.asarray(traj.info[RESET_KEY]).shape, (steps, 2, 2))


def test_every_episode_after_an_auto_reset_repeats_the_first(wrapped_run):
    """Same first state, same action, deterministic physics: identical episodes. A counter that
    leaked over an auto-reset (step, elevation, reached flags, previous d_goal) breaks this; the
    observed previous action cannot leak (each step overwrites it before observing), and the
    hold never latches at (0.8, 0): the next test drives it."""
    _, _, _, traj = wrapped_run
    obs = np.asarray(traj.obs)[:, 0].reshape(N_EPISODES, EPISODE, -1)
    reward = np.asarray(traj.reward)[:, 0].reshape(N_EPISODES, EPISODE)
    for k in range(1, N_EPISODES):
        np.testing.assert_allclose(obs[k], obs[0], atol=1e-5)
        np.testing.assert_allclose(reward[k], reward[0], atol=1e-5)


def test_the_hold_restarts_with_each_episode_after_an_auto_reset():
    """Stand still, drive, stand still: each episode under brax's wrap ends holding the pose it
    stopped at. The next episode starts standing still at the reset pose, so it must latch that
    pose afresh and repeat the first episode exactly (a latched pose carried over an auto-reset
    steers the robot back towards where the last episode stopped)."""
    env = small_env("htron_goal")
    length, rest, move = 12, env.rest_action(), jnp.array([0.8, 0.3])
    schedule = jnp.stack([rest] * 3 + [move] * 5 + [rest] * 4)
    wrapped = brax_training.wrap(env, episode_length=length, action_repeat=1)

    def run(rng):
        body = lambda s, a: (wrapped.step(s, a[None]),) * 2  # noqa: E731
        return jax.lax.scan(body, wrapped.reset(rng[None]), jnp.concatenate([schedule, schedule]))[1]

    traj = jax.jit(run)(jax.random.PRNGKey(3))
    holding = np.asarray(traj.info["holding"])[:, 0].reshape(2, length)
    np.testing.assert_array_equal(holding[0, :-1], [1, 1, 1, 0, 0, 0, 0, 0, 1, 1, 1])  # latched, released, latched
    qpos = np.asarray(traj.pipeline_state.qpos)[:, 0].reshape(2, length, -1)
    assert np.linalg.norm(qpos[0, -2, :2] - qpos[0, 0, :2]) > 0.2  # it stopped away from the start
    np.testing.assert_allclose(qpos[1, :-1], qpos[0, :-1], atol=1e-5)  # the last step shows the next reset
    obs = np.asarray(traj.obs)[:, 0].reshape(2, length, -1)
    np.testing.assert_allclose(obs[1], obs[0], atol=1e-5)
    for key in ("holding", "hold_pose"):
        np.testing.assert_allclose(np.asarray(traj.info[key])[length:, 0], np.asarray(traj.info[key])[:length, 0],
                                   atol=1e-5, err_msg=key)


def test_summed_metrics_are_the_episode_numbers(wrapped_run):
    """EpisodeWrapper's `episode_metrics` at each done step: the documented episode values."""
    _, env, _, traj = wrapped_run
    ends = np.flatnonzero(np.asarray(traj.done)[:, 0])
    ep = {k: np.asarray(v)[ends, 0] for k, v in traj.info["episode_metrics"].items()}
    np.testing.assert_array_equal(ep["length"], EPISODE)
    np.testing.assert_array_equal(ep["reached_goal"], 1.0)  # once per episode, not a count of steps
    np.testing.assert_array_equal(ep["reached_halfway"], 1.0)
    np.testing.assert_array_equal(ep["success"], 1.0)
    np.testing.assert_array_equal(ep["collisions"], 0.0)
    assert np.all((ep["steps_to_goal"] >= 10) & (ep["steps_to_goal"] <= 25)), ep["steps_to_goal"]
    np.testing.assert_allclose(ep["steps_to_goal"], ep["steps_to_goal"][0])
    # The same episode without any wrapper (the last wrapped step already shows the reset state,
    # so the raw trajectory comes from the bare env): its summed metrics and the raw geometry.
    rng0 = jax.random.split(jax.random.PRNGKey(3), 2)[0]

    def bare(rng):
        s0 = env.reset(rng)
        return s0, jax.lax.scan(lambda s, _: (env.step(s, jnp.array([0.8, 0.0])),) * 2, s0, None, EPISODE)[1]

    s0, raw = jax.jit(bare)(rng0)
    for key, value in raw.metrics.items():
        np.testing.assert_allclose(ep[key][0], np.asarray(value).sum(), rtol=1e-5, atol=1e-6, err_msg=key)
    z = np.r_[float(s0.pipeline_state.qpos[2]), np.asarray(raw.pipeline_state.qpos)[:, 2]]
    np.testing.assert_allclose(ep["elevation_cost"][0], np.linalg.norm(np.diff(z)), rtol=1e-4, atol=1e-5)
    d_final = np.linalg.norm(np.asarray(raw.pipeline_state.qpos)[-1, :2] - np.asarray(s0.info["goal"]))
    np.testing.assert_allclose(ep["goal_progress"][0], float(s0.info["d0"]) - d_final, atol=1e-4)
    np.testing.assert_allclose(ep["sum_reward"][0], np.asarray(raw.reward).sum(), rtol=1e-5)


def test_eval_wrapper_keys_are_kept_and_summed():
    env = small_env("htron_goal")
    wrapped = brax_training.EvalWrapper(brax_training.wrap(env, episode_length=EPISODE, action_repeat=1))

    def run(rng):
        state = wrapped.reset(jax.random.split(rng, 2))
        return jax.lax.scan(lambda s, _: (wrapped.step(s, jnp.tile(jnp.array([0.8, 0.0]), (2, 1))), None),
                            state, None, EPISODE)[0]

    final = jax.jit(run)(jax.random.PRNGKey(0))
    assert "reward" in final.metrics  # added by EvalWrapper, kept by the env's step
    summed = final.info["eval_metrics"].episode_metrics
    np.testing.assert_array_equal(np.asarray(summed["success"]), 1.0)
    np.testing.assert_array_equal(np.asarray(summed["reached_goal"]), 1.0)


def test_brax_compat_restores_device_put_replicated():
    import envs.brax_compat  # noqa: F401 (imported by `import envs` already)

    x = {"a": jnp.arange(3.0)}
    y = jax.device_put_replicated(x, jax.local_devices())
    assert y["a"].shape == (len(jax.local_devices()), 3)
    np.testing.assert_array_equal(np.asarray(y["a"][0]), [0.0, 1.0, 2.0])


class RecordGoals(Wrapper):
    """Records the goal of every env after each step of a batch of `n_envs` (a host callback)."""

    def __init__(self, env, n_envs, seen):
        super().__init__(env)
        self.n_envs, self.seen = n_envs, seen

    def step(self, state, action):
        state = self.env.step(state, action)
        goal = state.info["goal"]
        if goal.shape[0] == self.n_envs:  # the training envs, not Brax's evaluation envs
            jax.debug.callback(lambda g: self.seen.append(np.asarray(g)), goal)
        return state


def test_brax_ppo_updates_its_params_on_htron_goal_with_fresh_layouts():
    """`import envs` + brax.training's PPO, as a user's script would write it, tiny budget, with
    `wrap_env_fn=wrap_fresh_layouts`: its policy and value params move away from the initial
    ones (Brax's `policy_params_fn` sees them at step 0), its observation normaliser saw the
    env's observations, and each training env gets a new layout at each of its episode ends:
    80 steps of 20-step episodes per env (8 training steps of 2 unrolls of 5) are 1 + 4 layouts."""
    from brax.training.agents.ppo import train as brax_ppo

    env = envs.make("htron_goal", preset="calibrated", backend="c", episode_length=20)
    progress, goals = [], []
    settings = dict(environment=env, episode_length=20, num_envs=4, batch_size=4, num_minibatches=2,
                    unroll_length=5, num_updates_per_batch=1, num_evals=2, num_eval_envs=2, seed=0,
                    normalize_observations=True,
                    wrap_env_fn=lambda e, **kw: RecordGoals(wrap_fresh_layouts(e, **kw), 4, goals))
    seen = []  # (step, params) at every policy_params_fn call; the first is before any update
    _, params, _ = brax_ppo.train(num_timesteps=320, progress_fn=lambda step, m: progress.append((step, m)),
                                  policy_params_fn=lambda step, _, p: seen.append((step, jax.tree.map(np.asarray, p))),
                                  **settings)
    assert seen[0][0] == 0
    init_params = seen[0][1]
    assert len(progress) == 2 and progress[-1][0] >= 320
    for net in (1, 2):  # (normaliser, policy, value)
        moved = jax.tree.map(lambda a, b: float(np.max(np.abs(np.asarray(a) - np.asarray(b)))), params[net],
                             init_params[net])
        assert max(jax.tree.leaves(moved)) > 1e-6, (net, moved)
    d_goal_mean = float(np.asarray(params[0].mean)[0])
    assert 10.0 <= d_goal_mean <= 30.0, d_goal_mean  # d_goal (m) of calibrated layouts, 15-25 m at reset
    for key in ("eval/episode_reward", "eval/episode_success", "eval/episode_reached_goal"):
        assert np.isfinite(float(progress[-1][1][key])), key
    goals = np.stack(goals)  # [training steps, env, 2], in any order (the callbacks are unordered)
    assert goals.shape == (80, 4, 2), goals.shape
    for i in range(4):
        assert len({tuple(g) for g in goals[:, i]}) == 1 + 80 // 20, i  # a fresh layout per episode
    assert len({tuple(g) for g in goals.reshape(-1, 2)}) == 4 * 5  # and no two envs share one
