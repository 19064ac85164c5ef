"""Seeds x sigmas of one (method, scenario) as ONE jitted, vmapped training program.

The flat batch of (seed, sigma) pairs is vmapped (and sharded over `jax.devices()` when there
are several); training runs in chunks of updates with a Python loop outside jit, so we can
show progress and checkpoint after every chunk. A sweep killed at any point and restarted
resumes from its last checkpoint and ends with results identical to an uninterrupted run:
the rng lives in the train state, and a chunk is the same pure function either way.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import time
from typing import Callable, Optional

import jax
import jax.numpy as jnp
import numpy as np
from flax import serialization

import envs
from experiments.provenance import atomic_write_bytes
from htron_jax.train import make_config, make_trainer


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One (method, scenario) training sweep. Overrides are (name, value) pairs."""

    method: str
    scenario: str
    seeds: tuple = (0, 1, 2, 3, 4, 5)
    sigmas: tuple = (0.25,)
    num_updates: int = 120
    chunk_updates: int = 10
    env_overrides: tuple = (("backend", "c"),)
    algo_overrides: tuple = ()

    def validate(self):
        if not self.seeds:
            raise ValueError("RunSpec: seeds must not be empty")
        if not self.sigmas or any((not np.isfinite(s)) or s <= 0 for s in self.sigmas):
            raise ValueError(f"RunSpec: sigmas must be positive finite numbers, got {self.sigmas}")
        for name in ("num_updates", "chunk_updates"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise ValueError(f"RunSpec: {name} must be a positive integer, got {v!r}")
        return self

    def as_dict(self):
        d = dataclasses.asdict(self)
        d["env_overrides"] = dict(self.env_overrides)
        d["algo_overrides"] = dict(self.algo_overrides)
        return d

    def key(self) -> str:
        """Names the checkpoint: any change to the spec, or to the code that trains (envs/,
        htron_jax/ less the planners), starts a fresh run instead of resuming a stale one."""
        blob = json.dumps({**self.as_dict(), "code": code_fingerprint()}, sort_keys=True, default=str).encode()
        return f"{self.method}-{self.scenario}-{hashlib.sha256(blob).hexdigest()[:12]}"


@functools.lru_cache(maxsize=None)
def code_fingerprint() -> str:
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    digest = hashlib.sha256()
    for package in ("envs", "htron_jax"):
        for folder, dirs, files in os.walk(os.path.join(root, package)):  # top-down: prune in place
            dirs[:] = sorted(d for d in dirs if d not in ("planners", "__pycache__"))
            for name in sorted(files):
                if name.endswith((".py", ".xml")):
                    with open(os.path.join(folder, name), "rb") as f:
                        digest.update(os.path.relpath(os.path.join(folder, name), root).encode() + f.read())
    return digest.hexdigest()[:16]


def build(spec: RunSpec):
    env = envs.make(f"htron_{spec.scenario}", **dict(spec.env_overrides))
    config = make_config(spec.method, num_updates=spec.num_updates,
                         episode_length=env.config.episode_length, **dict(spec.algo_overrides))
    return env, config, make_trainer(env, config)


def _batch_sharding(n: int):
    """Shard the flat (seed, sigma) axis over all devices when it divides evenly."""
    devices = jax.devices()
    if len(devices) < 2 or n % len(devices):
        return None
    mesh = jax.sharding.Mesh(np.array(devices), ("batch",))
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("batch"))


@dataclasses.dataclass
class SweepResult:
    spec: RunSpec
    metrics: dict  # name -> [n_seeds, n_sigmas, num_updates, num_envs]
    params: dict  # final policy (and value) params, leaves [n_seeds, n_sigmas, ...]
    wall_time_s: float
    env_steps: int
    resumed_from: int  # updates restored from a checkpoint (0: fresh)


class SweepStopped(KeyboardInterrupt):
    """Raised between chunks when asked to stop; the last checkpoint is complete."""


def run_sweep(spec: RunSpec, checkpoint_dir: Optional[str] = None, progress=None,
              stop_after_chunks: Optional[int] = None, physics_threads: Optional[int] = None,
              should_stop: Optional[Callable[[], bool]] = None) -> SweepResult:
    """Train every (seed, sigma) of `spec`; resume from `checkpoint_dir` when possible.

    `progress(done_updates, total_updates, env_steps_per_s)` is called after every chunk.
    `physics_threads` sets the C backend's rollout threads (results do not depend on it).
    `should_stop()` is polled after every chunk (how a sweep running in a worker thread is
    interrupted); `stop_after_chunks` exists for tests (a clean stand-in for being killed).
    Runs of different specs share no state, so several may run at once in threads: each is
    its own compiled program and gives the numbers it gives alone.
    """
    spec.validate()
    env, config, trainer = build(spec)
    if physics_threads is not None and hasattr(env.physics, "set_threads"):
        env.physics.set_threads(physics_threads)
    pairs = [(s, g) for s in spec.seeds for g in spec.sigmas]
    n = len(pairs)
    rngs = jnp.stack([jax.random.PRNGKey(s) for s, _ in pairs])
    sigmas = jnp.asarray([g for _, g in pairs], jnp.float32)
    sharding = _batch_sharding(n)
    if sharding is not None:
        rngs, sigmas = jax.device_put(rngs, sharding), jax.device_put(sigmas, sharding)
    state = jax.jit(jax.vmap(trainer.init))(rngs, sigmas)

    @functools.lru_cache(maxsize=None)
    def chunk_fn(num):
        return jax.jit(jax.vmap(functools.partial(trainer.run, num_updates=num)))

    done, chunks, resumed = 0, [], 0
    ckpt = os.path.join(checkpoint_dir, spec.key() + ".msgpack") if checkpoint_dir else None
    if ckpt and os.path.exists(ckpt):
        with open(ckpt, "rb") as f:
            saved = serialization.msgpack_restore(f.read())
        state = serialization.from_state_dict(state, saved["state"])
        if sharding is not None:
            state = jax.device_put(state, sharding)
        done = resumed = int(saved["done"])
        chunks = [saved["metrics"]] if done else []

    steps_per_update = config.num_envs * config.episode_length * n
    start = time.time()
    n_chunks = 0
    while done < spec.num_updates:
        num = min(spec.chunk_updates, spec.num_updates - done)
        t0 = time.time()
        state, metrics = chunk_fn(num)(state)
        metrics = jax.tree.map(np.asarray, metrics)  # [n, num, num_envs]
        chunks.append(metrics)
        done += num
        if ckpt:
            merged = {k: np.concatenate([c[k] for c in chunks], axis=1) for k in chunks[0]}
            chunks = [merged]
            payload = {"done": done, "state": serialization.to_state_dict(jax.tree.map(np.asarray, state)),
                       "metrics": merged}
            atomic_write_bytes(ckpt, serialization.msgpack_serialize(payload))
        if progress:
            progress(done, spec.num_updates, num * steps_per_update / max(time.time() - t0, 1e-9))
        n_chunks += 1
        if stop_after_chunks is not None and n_chunks >= stop_after_chunks and done < spec.num_updates:
            raise SweepStopped(f"stopped after {n_chunks} chunks (test hook)")
        if should_stop is not None and done < spec.num_updates and should_stop():
            raise SweepStopped(f"{spec.method}/{spec.scenario}: stopped after {done} updates (checkpointed)")

    merged = {k: np.concatenate([c[k] for c in chunks], axis=1) for k in chunks[0]}
    shape = (len(spec.seeds), len(spec.sigmas))
    metrics = {k: v.reshape(shape + v.shape[1:]) for k, v in merged.items()}
    params = jax.tree.map(lambda x: np.asarray(x).reshape(shape + x.shape[1:]), state.params)
    return SweepResult(spec, metrics, params, time.time() - start,
                       (spec.num_updates - resumed) * steps_per_update, resumed)
