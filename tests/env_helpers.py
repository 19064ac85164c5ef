"""Shared helpers for env tests: synthetic terrains written as user elevation maps (they live
in experiments/bench/physics_checks.py, which the physics benchmark uses too), the contract
every registered env meets, and the engines' common command sequence."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from experiments.bench.physics_checks import GRID, SIZE_M, env_on, ramp, xs  # noqa: F401

# Steps of the contract check's rollout; SEQUENCE (65 steps of 0.1 s) is 5 scans of it, so
# tests/test_mjx_goal.py runs both on one compiled MJX program.
CONTRACT_STEPS = 13
SEQUENCE = [(0.0, 0.8, 1.0), (1.0, 0.0, 2.0), (0.6, 0.5, 2.0), (0.0, 0.0, 1.5)]  # spin, drive, arc, stop: 6.5 s
OBSERVATION_SIZE = {"htron_goal": 4, "htron_obstacles": 4 + 720, "htron_terrain": 6}
EXTRA_REWARD_TERMS = {"htron_goal": set(), "htron_obstacles": {"reward/obs"}, "htron_terrain": {"reward/stable"}}


def leaf_types(tree):
    return jax.tree.map(lambda x: (x.dtype, x.shape, getattr(x, "weak_type", False)), tree)


def check_env_contract(ce, name, backend, steps):
    """`ce` (conftest.CompiledEnv of env `name` on `backend`, made with episode_length=steps):
    finite under NaN, inf and huge actions, the applied command clipped, no time limit of its
    own, pytree types stable from reset to step, vmappable, and the reward the sum of exactly
    the scenario's reward terms, the heading term Eq. (3)'s indicator."""
    env = ce.env
    assert env.config.backend == backend  # mjx: what envs.make gives by default
    assert env.action_size == 2
    expected_obs = OBSERVATION_SIZE[name]
    assert env.observation_size == expected_obs

    # Actions include NaN, inf and huge Cauchy-like samples: the state must stay finite.
    raw = jnp.array([[1.0, 0.2], [jnp.nan, 0.5], [jnp.inf, -jnp.inf], [1e30, -1e30]] * (steps // 4 + 1),
                    jnp.float32)[:steps]
    final, traj = ce.rollout(jax.random.PRNGKey(1), raw)
    assert traj.obs.shape == (steps, expected_obs)
    for leaf in jax.tree.leaves((traj.obs, traj.reward, traj.metrics, traj.pipeline_state.qpos)):
        assert np.all(np.isfinite(np.asarray(leaf))), name
    # The time limit is the wrapper's (tests/test_brax_wrappers.py): alone, the env runs on.
    np.testing.assert_array_equal(np.asarray(traj.done), 0.0)
    assert int(final.info["step"]) == steps
    # The applied command (the observation's previous action): NaN -> 0, +-inf and huge -> +-1.
    applied = np.clip(np.nan_to_num(np.asarray(raw), nan=0.0, posinf=1.0, neginf=-1.0), -1.0, 1.0)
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
    assert set(terms) == {"reward/heading", "reward/dist"} | EXTRA_REWARD_TERMS[name]
    np.testing.assert_allclose(sum(terms.values()), traj.reward, rtol=1e-5, atol=1e-5)
    heading = (np.abs(np.asarray(traj.obs)[:, 1]) <= np.pi / 4).astype(np.float32)
    np.testing.assert_array_equal(np.asarray(terms["reward/heading"]), heading)
