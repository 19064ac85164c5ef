"""API conformance of every registered env (MJX backend, the default): jit, vmap, shapes, no NaN."""

from __future__ import annotations

import brax.envs
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
import envs.terrain

EPISODE = 12


def leaf_types(tree):
    return jax.tree.map(lambda x: (x.dtype, x.shape, getattr(x, "weak_type", False)), tree)


# Every registered env on its default engine (MJX) is the slow check; the fast one compiles MJX
# once (goal) and the other scenes on C: their lidar and terrain code is the engines' shared JAX.
ENGINE_CASES = [pytest.param(name, backend, marks=[pytest.mark.slow] if (backend == "mjx") != (name == "htron_goal") else [])
                for name in sorted(envs.ENV_NAMES) for backend in ("mjx", "c")]


@pytest.mark.parametrize("name, backend", ENGINE_CASES)
def test_registered_env_runs_jitted_and_vmapped(compiled_env, name, backend):
    ce = compiled_env(name, episode_length=EPISODE, **({} if backend == "mjx" else {"backend": backend}))
    assert ce.env.config.backend == backend  # mjx: what envs.make gives by default
    env = ce.env
    assert env.action_size == 2
    expected_obs = {"htron_goal": 4, "htron_obstacles": 4 + 720, "htron_terrain": 6}[name]
    assert env.observation_size == expected_obs

    # Actions include NaN, inf and huge Cauchy-like samples: the state must stay finite.
    raw = jnp.array([[1.0, 0.2], [jnp.nan, 0.5], [jnp.inf, -jnp.inf], [1e30, -1e30]] * 3, jnp.float32)
    final, traj = ce.rollout(jax.random.PRNGKey(1), raw[:EPISODE])
    assert traj.obs.shape == (EPISODE, expected_obs)
    for leaf in jax.tree.leaves((traj.obs, traj.reward, traj.metrics, traj.pipeline_state.qpos)):
        assert np.all(np.isfinite(np.asarray(leaf))), name
    # The time limit is the wrapper's (tests/test_brax_wrappers.py): alone, the env runs on.
    np.testing.assert_array_equal(np.asarray(traj.done), 0.0)
    assert int(final.info["step"]) == EPISODE
    # The applied command (the observation's previous action): NaN -> 0, +-inf and huge -> +-1.
    applied = np.clip(np.nan_to_num(np.asarray(raw[:EPISODE]), nan=0.0, posinf=1.0, neginf=-1.0), -1.0, 1.0)
    np.testing.assert_array_equal(np.asarray(traj.info["prev_action"]), applied)

    # reset and step return identical pytree types (dtype, shape, weak type): jit(step) then
    # compiles once and scan carries work. eval_shape traces without compiling.
    s0 = jax.eval_shape(env.reset, jax.random.PRNGKey(2))
    s1 = jax.eval_shape(env.step, s0, jax.ShapeDtypeStruct((2,), jnp.float32))
    assert jax.tree.structure(s0) == jax.tree.structure(s1)
    assert leaf_types(s0) == leaf_types(s1)

    # vmap over episodes.
    batched = jax.eval_shape(jax.vmap(env.reset), jax.random.split(jax.random.PRNGKey(3), 2))
    assert batched.obs.shape == (2, expected_obs)

    # Exactly the scenario's reward terms are reported, they add up to the reward, and the
    # heading term is Eq. (3)'s indicator of the observed alpha_goal (obs[1]).
    terms = {k: v for k, v in traj.metrics.items() if k.startswith("reward/")}
    extra = {"htron_goal": set(), "htron_obstacles": {"reward/obs"}, "htron_terrain": {"reward/stable"}}[name]
    assert set(terms) == {"reward/heading", "reward/dist"} | extra
    np.testing.assert_allclose(sum(terms.values()), traj.reward, rtol=1e-5, atol=1e-5)
    heading = (np.abs(np.asarray(traj.obs)[:, 1]) <= np.pi / 4).astype(np.float32)
    np.testing.assert_array_equal(np.asarray(terms["reward/heading"]), heading)


def test_same_seed_same_trajectory_across_separately_built_envs():
    """Two envs built from the same options, each jitted on its own: the same seed gives the
    same trajectory, and another seed a different one (random layouts: not a vacuous match)."""
    from conftest import CompiledEnv

    options = dict(backend="c", episode_length=EPISODE, randomize_start_goal=True)
    first, second = (CompiledEnv(envs.make("htron_goal", **options)) for _ in range(2))
    acts = jnp.tile(jnp.array([0.8, 0.4]), (EPISODE, 1))
    _, a = first.rollout(jax.random.PRNGKey(7), acts)
    _, b = second.rollout(jax.random.PRNGKey(7), acts)
    _, c = second.rollout(jax.random.PRNGKey(8), acts)
    np.testing.assert_array_equal(np.asarray(a.pipeline_state.qpos), np.asarray(b.pipeline_state.qpos))
    np.testing.assert_array_equal(np.asarray(a.reward), np.asarray(b.reward))
    assert not np.allclose(np.asarray(a.pipeline_state.qpos[:, :2]), np.asarray(c.pipeline_state.qpos[:, :2]))


def test_brax_registry_and_make_errors():
    env = brax.envs.get_environment("htron_goal", backend="c")
    assert isinstance(env, envs.HtronNavEnv) and env.config.scenario == "goal"
    with pytest.raises(ValueError, match="unknown env 'htron_nope'"):
        envs.make("htron_nope")
    with pytest.raises(TypeError, match="unknown env option.*n_beamz"):
        envs.make("htron_obstacles", n_beamz=10)
    with pytest.raises(ValueError, match="episode_length must be a positive integer, got 0"):
        envs.make("htron_goal", episode_length=0)
    with pytest.raises(ValueError, match="backend must be 'mjx' or 'c', got 'gpu'"):
        envs.make("htron_goal", backend="gpu")
    with pytest.raises(ValueError, match="sigma_goal must be <= 0.1"):
        envs.make("htron_goal", sigma_goal=0.5)
    with pytest.raises(ValueError, match="n_beams \\(700\\) must be a multiple"):
        envs.make("htron_obstacles", n_beams=700, lidar_terrain_stride=3)
    with pytest.raises(ValueError, match="randomize_terrain needs backend='mjx'"):
        envs.make("htron_goal", backend="c", randomize_terrain=True)
    with pytest.raises(ValueError, match="linear_command must be 'symmetric' or 'forward', got 'back'"):
        envs.make("htron_goal", linear_command="back")


@pytest.mark.parametrize("mode", ["symmetric", "forward"])
def test_linear_command_maps_the_box_to_speeds_and_back(mode):
    """symmetric: v = a max_speed; forward: v = (a + 1) / 2 max_speed. Planners' inverse round-trips,
    and a reset shows the standing-still command as the previous action."""
    env = envs.make("htron_goal", backend="c", linear_command=mode, max_speed=0.8, max_yaw_rate=1.5)
    a = jnp.array([[-1.0, -1.0], [0.0, 0.5], [1.0, 1.0]])
    v, w = jax.vmap(env.action_to_velocity)(a)
    expect_v = {"symmetric": [-0.8, 0.0, 0.8], "forward": [0.0, 0.4, 0.8]}[mode]
    np.testing.assert_allclose(v, expect_v, atol=1e-6)
    np.testing.assert_allclose(w, [-1.5, 0.75, 1.5], atol=1e-6)
    np.testing.assert_allclose(jax.vmap(env.velocity_to_action)(v, w), a, atol=1e-6)
    rest = {"symmetric": [0.0, 0.0], "forward": [-1.0, 0.0]}[mode]
    np.testing.assert_array_equal(env.rest_action(), rest)
    np.testing.assert_array_equal(env.reset(jax.random.PRNGKey(0)).obs[2:4], rest)


def test_obstacles_random_per_reset_and_clear_of_start_goal():
    env = envs.make("htron_obstacles", backend="c", n_beams=72)
    states = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), 16))
    trees = np.asarray(states.info["obstacles"]["tree_xy"])
    assert not np.allclose(trees[0], trees[1]), "placements must differ between resets"
    start, goal = np.array(env.config.start), np.array(env.config.goal)
    radii = np.asarray(states.info["obstacles"]["tree_r"])
    for p in (start, goal):
        assert np.all(np.linalg.norm(trees - p, axis=-1) - radii >= 2.5 - 1e-5)
    # Nothing is within the collision distance at the start.
    assert np.all(np.asarray(states.metrics["collisions"]) == 0)
    assert np.all(np.min(np.asarray(states.info["scan"]), axis=-1) > env.config.d_collision)


def test_randomized_start_goal_distance_range():
    env = envs.make("htron_goal", backend="c", randomize_start_goal=True)
    s = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), 64))
    d0 = np.asarray(s.info["d0"])
    assert np.all((d0 >= 15.0 - 1e-4) & (d0 <= 25.0 + 1e-4)) and d0.std() > 1.0


@pytest.mark.slow
def test_randomized_terrain_per_episode_under_mjx():
    """MJX traces hfield_data: each episode may get its own procedural terrain (grid static)."""
    env = envs.make("htron_terrain", randomize_terrain=True, episode_length=5, terrain_grid=64)
    states = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), 2))
    h = np.asarray(states.info["heights"])
    assert h.shape == (2, 64, 64) and not np.allclose(h[0], h[1])
    step = jax.jit(jax.vmap(env.step))
    for _ in range(5):
        states = step(states, jnp.tile(jnp.array([1.0, 0.0]), (2, 1)))
    assert np.all(np.isfinite(np.asarray(states.pipeline_state.qpos)))
    # The robot stands on its own episode's terrain, not the other's.
    for i in range(2):
        ground = float(envs.terrain.height_at(h[i], env.hfield.half_x, env.hfield.half_y,
                                              states.pipeline_state.qpos[i, 0], states.pipeline_state.qpos[i, 1]))
        assert abs(float(states.pipeline_state.qpos[i, 2]) - ground - 0.27) < 0.15
