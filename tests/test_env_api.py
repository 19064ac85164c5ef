"""API conformance of every registered env (C engine fast, MJX slow; the MJX goal env in test_mjx_goal.py): jit,
vmap, shapes, no NaN."""

from __future__ import annotations

import brax.envs
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
import envs.terrain
from envs.config import TREE_RADIUS_M, max_trees
from env_helpers import CONTRACT_STEPS, check_env_contract

EPISODE = CONTRACT_STEPS

# Every registered env on the C engine is the fast check; on its default engine (MJX) the slow
# one, but for the goal env, whose fast MJX check is tests/test_mjx_goal.py's (one MJX compile
# for the contract and the engines' agreement). Lidar and terrain code is the engines' shared JAX.
ENGINE_CASES = [pytest.param(name, backend, marks=[pytest.mark.slow] if backend == "mjx" else [])
                for name in sorted(envs.ENV_NAMES) for backend in ("mjx", "c") if (name, backend) != ("htron_goal", "mjx")]


@pytest.mark.parametrize("name, backend", ENGINE_CASES)
def test_registered_env_runs_jitted_and_vmapped(compiled_env, name, backend):
    ce = compiled_env(name, episode_length=EPISODE, **({} if backend == "mjx" else {"backend": backend}))
    check_env_contract(ce, name, backend, EPISODE)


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


@pytest.mark.parametrize("command", [["-c", "import envs"], ["-m", "experiments.sweeps", "--help"]])
def test_commands_start_without_the_missing_warp_notice(command):
    """mujoco.mjx print()s two lines when its optional warp backend is absent; `import envs` drops them."""
    import os
    import subprocess
    import sys

    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    done = subprocess.run([sys.executable, *command], cwd=repo, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "Failed to import" not in done.stdout + done.stderr
    assert command[0] == "-c" or "usage: python -m experiments.sweeps" in done.stdout  # the rest still prints


def test_only_the_missing_warp_notice_is_dropped(tmp_path, monkeypatch, capsys):
    """Any other captured line, e.g. a broken warp install's error, is printed, in order."""
    lines = [*envs.WARP_MISSING, "Failed to import warp: libcuda.so.1: cannot open shared object file",
             "Failed to import mujoco_warp: No module named 'warp._src'", "a line of its own"]
    (tmp_path / "noisy_module.py").write_text("".join(f"print({line!r})\n" for line in lines) + "VALUE = 7\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    capsys.readouterr()
    assert envs.import_without_warp_notice("noisy_module").VALUE == 7
    assert capsys.readouterr().out.splitlines() == lines[2:]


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
    assert np.all(np.min(np.asarray(states.info["scan"]), axis=-1) > env.config.d_collision)
    # One step standing still: no collision from a drawn layout; a tree moved to 0.7 m from the
    # robot (surface 0.4 m, inside d_collision = 0.6 m) is one collision, and ends the episode.
    pair = jax.tree.map(lambda x: jnp.stack([x[0], x[0]]), states)
    trees = pair.info["obstacles"]["tree_xy"].at[1, 0].set(jnp.asarray(start, jnp.float32) + jnp.array([0.0, 0.7]))
    pair.info["obstacles"].update(tree_xy=trees, tree_r=pair.info["obstacles"]["tree_r"].at[1, 0].set(0.3))
    stepped = jax.jit(jax.vmap(env.step))(pair, jnp.tile(env.rest_action(), (2, 1)))
    np.testing.assert_array_equal(np.asarray(stepped.metrics["collisions"]), [0.0, 1.0])
    np.testing.assert_array_equal(np.asarray(stepped.done), [0.0, 1.0])
    assert float(stepped.reward[1]) < float(stepped.reward[0]) - 50.0  # Eq. (4)'s -100


def test_tree_count_is_capped_by_what_the_map_holds():
    """At config.max_trees (the trees of the largest radius a map holds side by side) the env builds
    and its reset lays out every tree (traced, not compiled); one more is refused, naming both."""
    cap = max_trees(100.0)
    assert cap == int(100.0 / (2 * TREE_RADIUS_M[1])) ** 2 == 125**2 and max_trees(50.0) == 62**2
    envs.NavConfig(scenario="obstacles", n_trees=cap).validate()
    small = max_trees(50.0)  # a 50 m map's cap builds and lays out (traced) in seconds, 100 m's in half a minute
    env = envs.make("htron_obstacles", backend="c", n_beams=8, n_trees=small, terrain_size_m=50.0)
    obstacles = jax.eval_shape(env.reset, jax.random.PRNGKey(0)).info["obstacles"]
    assert obstacles["tree_xy"].shape == (small, 2) and obstacles["tree_r"].shape == (small,)
    with pytest.raises(ValueError, match=f"n_trees={cap + 1} is more than the {cap} trees a 100 m map holds"):
        envs.NavConfig(scenario="obstacles", n_trees=cap + 1).validate()
    with pytest.raises(ValueError, match="n_trees=3845 is more than the 3844 trees a 50 m map"):
        envs.NavConfig(n_trees=3845, terrain_size_m=50.0).validate()
    envs.NavConfig(n_trees=3844, terrain_size_m=50.0).validate()
    with pytest.raises(ValueError, match="max_speed must be a positive finite number, got 1e\\+39"):
        envs.NavConfig(max_speed=1e39).validate()  # finite in Python, inf in float32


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
