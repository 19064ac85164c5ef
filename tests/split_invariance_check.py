"""Run by tests/test_split_invariance.py in a fresh process, so that XLA compiles as experiments
do (default optimisation, experiments.common.portable_compile's flag), not with the test suite's flags.
Prints one line per comparison, "<name>: same" or "<name>: DIFFERS ...", then "done"."""

from __future__ import annotations

import experiments  # noqa: F401  (sets the portable compile before JAX starts)
import jax
import jax.numpy as jnp
import numpy as np

import envs
from experiments.sweeps.joint import run_joint_sweep
from experiments.sweeps.runner import RunSpec, run_sweep

TINY = (("backend", "c"), ("episode_length", 16), ("n_beams", 72))
N_ENVS = 10  # past one 8-wide AVX vector: rows land in a vector's body and its tail
CUTS = ((0, 1), (1, 4), (4, 10))


def bits(x):
    x = np.asarray(x)
    return x.view(np.uint32) if x.dtype == np.float32 else x


def compare(name, whole, pieces):
    """whole: a pytree with leaves [n, ...]; pieces: [(start, stop, pytree [stop - start, ...])]."""
    bad = []
    for start, stop, piece in pieces:
        for (path, a), (_, b) in zip(jax.tree_util.tree_leaves_with_path(piece), jax.tree_util.tree_leaves_with_path(whole)):
            if not np.array_equal(bits(a), bits(np.asarray(b)[start:stop])):
                bad.append(f"rows {start}:{stop} {jax.tree_util.keystr(path)}")
    print(f"{name}: " + ("same" if not bad else "DIFFERS " + "; ".join(bad[:4])), flush=True)


def env_rows():
    """The obstacle env's reset and 4 steps, vmapped over 10 envs and over pieces of them."""
    env = envs.make("htron_obstacles", backend="c", preset="calibrated", n_beams=72)
    reset, step = jax.jit(jax.vmap(env.reset)), jax.jit(jax.vmap(env.step))
    keys = jax.random.split(jax.random.PRNGKey(0), N_ENVS)
    actions = jnp.asarray(np.random.default_rng(0).uniform(-1, 1, (4, N_ENVS, 2)), jnp.float32)

    def run(lo, hi):
        s = reset(keys[lo:hi])
        out = [s]
        for a in actions:
            s = step(s, a[lo:hi])
            out.append(s)
        return out

    whole = run(0, N_ENVS)
    compare("env reset and steps split by env", whole, [(lo, hi, run(lo, hi)) for lo, hi in CUTS])


def spec(method, seeds):
    return RunSpec(method, "obstacles", seeds=seeds, num_updates=2, chunk_updates=2, env_overrides=TINY)


def training():
    """The obstacle scene's joint program (2 methods x 3 seeds) against one method alone, cut by seed."""
    joint = run_joint_sweep([spec("htron", (0, 1, 2)), spec("reinforce", (0, 1, 2))])
    whole = {"metrics": joint[1].metrics, "params": joint[1].params}
    pieces = []
    for lo, hi in ((0, 1), (1, 3)):
        r = run_sweep(spec("reinforce", tuple(range(lo, hi))))
        pieces.append((lo, hi, {"metrics": r.metrics, "params": r.params}))
    compare("training split by method and by seed", whole, pieces)


if __name__ == "__main__":
    env_rows()
    training()
    print("done", flush=True)
