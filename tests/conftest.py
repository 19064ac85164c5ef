"""Session-wide compiled env fixtures: MJX compiles take 10-30 s, so each env compiles once."""

from __future__ import annotations



import jax
import jax.numpy as jnp
import pytest

import envs


class CompiledEnv:
    """An env with a jitted scan rollout of given actions (one MJX compile per env config)."""

    def __init__(self, env):
        self.env = env

        def rollout(rng, actions):
            state = env.reset(rng)

            def body(s, a):
                s = env.step(s, a)
                return s, s

            return jax.lax.scan(body, state, actions)

        self.rollout = jax.jit(rollout)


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
