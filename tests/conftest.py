"""Session-wide compiled env fixtures: MJX compiles take 10-30 s, so each env compiles once."""

from __future__ import annotations



import experiments  # noqa: F401  (first: the portable compile is set before JAX starts, in any subset of files)

import jax
import jax.numpy as jnp
import pytest

import envs


class CompiledEnv:
    """An env with a jitted reset and a jitted scan of given actions from a state (one MJX compile
    of each per env config and action count): `rollout` runs one from a reset, and a longer run
    continues `steps` chunk by chunk on the same compiled program."""

    def __init__(self, env):
        self.env = env

        def steps(state, actions):
            def body(s, a):
                s = env.step(s, a)
                return s, s

            return jax.lax.scan(body, state, actions)

        self.reset = jax.jit(env.reset)
        self.steps = jax.jit(steps)

    def rollout(self, rng, actions):
        """(final state, states after each action) from reset(rng)."""
        return self.steps(self.reset(rng), actions)

    def qpos_path(self, rng, actions, chunk):
        """qpos (T + 1, nq) from reset(rng), the reset pose first, stepping `chunk` actions at a time
        (len(actions) must be a multiple of it: each scan is the same compiled program)."""
        if len(actions) % chunk:
            raise ValueError(f"{len(actions)} actions are not a whole number of {chunk}-step scans")
        state = self.reset(rng)
        path = [state.pipeline_state.qpos[None]]
        for i in range(0, len(actions), chunk):
            state, traj = self.steps(state, actions[i:i + chunk])
            path.append(traj.pipeline_state.qpos)
        return jnp.concatenate(path)


@pytest.fixture(scope="session")
def compiled_env():
    cache = {}

    def get(name, **overrides):
        key = (name, tuple(sorted(overrides.items())))
        if key not in cache:
            cache[key] = CompiledEnv(envs.make(name, **overrides))
        return cache[key]

    return get


@pytest.fixture(scope="session")
def rng():
    return jax.random.PRNGKey(0)


def actions(n, v=1.0, w=0.0):
    return jnp.tile(jnp.array([v, w], jnp.float32), (n, 1))
