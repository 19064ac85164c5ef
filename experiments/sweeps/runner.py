"""Seeds x sigmas (x float hyperparameters) of one (method, scenario) as ONE jitted, vmapped program.

The flat batch of (seed, sigma, *float_grid values) tuples is vmapped (and sharded over
`jax.devices()` when there are several); training runs in chunks of updates with a Python loop
outside jit, so we can show progress and checkpoint after every chunk. A sweep killed at any
point and restarted resumes from its last checkpoint and ends with results identical to an
uninterrupted run: the rng lives in the train state, and a chunk is the same pure function either way.
Float hyperparameters in `RunSpec.float_grid` are pytree leaves of the algorithm config: the
trainer is built inside the vmapped function from `config.replace(field=traced_value)`.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import os
import time
from typing import Any, Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np
from flax import serialization

import envs
from experiments.common.provenance import atomic_write_bytes
from experiments.common.fingerprint import tree_fingerprint
from experiments.sweeps.process import xla_flags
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
    float_grid: tuple = ()  # ((field, (v1, v2, ...)), ...): float config leaves vmapped in the program

    def validate(self):
        if not self.seeds:
            raise ValueError("RunSpec: seeds must not be empty")
        fields = [f for f, _ in self.float_grid]
        if len(set(fields)) != len(fields) or set(fields) & {k for k, _ in self.algo_overrides}:
            raise ValueError(f"RunSpec: float_grid fields {fields} repeat or are also in algo_overrides")
        for name, values in self.float_grid:
            if not values or not all(isinstance(v, float) and np.isfinite(v) for v in values):
                raise ValueError(f"RunSpec: float_grid {name} needs finite float values, got {values!r}")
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
        if self.float_grid:
            d["float_grid"] = {name: list(values) for name, values in self.float_grid}
        else:  # absent, not empty: a spec without it keeps the key (and checkpoint) it had before
            del d["float_grid"]
        return d

    def runs(self) -> list:
        """The flat batch the program vmaps: (seed, sigma, *float values), in batch_shape's C order."""
        return list(itertools.product(self.seeds, self.sigmas, *(values for _, values in self.float_grid)))

    @property
    def batch_shape(self) -> tuple:
        """The run axes in front of every metric: (seeds, sigmas, *float_grid lengths)."""
        return (len(self.seeds), len(self.sigmas), *(len(v) for _, v in self.float_grid))

    def key(self) -> str:
        """Names the checkpoint: any change to the spec, or to the code that trains (envs/,
        htron_jax/ less the planners), starts a fresh run instead of resuming a stale one."""
        blob = json.dumps({**self.as_dict(), "code": code_fingerprint(), "xla_flags": xla_flags()},
                          sort_keys=True, default=str).encode()
        return f"{self.method}-{self.scenario}-{hashlib.sha256(blob).hexdigest()[:12]}"


@functools.lru_cache(maxsize=None)
def code_fingerprint() -> str:
    return tree_fingerprint(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


# ---- the one place that knows how the algorithm config names its episode sizes -------------
RUNNER_SET_ALGO_FIELDS = ("num_updates",)  # set here, not by a sweep's --algo


def algo_config(method: str, episode_length: int, num_updates: int, overrides: dict):
    """The validated config of `method` for an env with `episode_length`-step episodes (the
    length itself lives in the env; it is passed so size checks such as PPO's minibatch
    split run here, before anything is compiled)."""
    return make_config(method, num_updates=num_updates, **overrides).validate(episode_length)


def episodes_per_update(config) -> int:
    return config.episodes_per_update


def env_steps_per_update(config, episode_length: int) -> int:
    """Env steps one policy update collects (episodes per update x steps per episode)."""
    return episodes_per_update(config) * episode_length


def float_leaves(config) -> tuple:
    """Names of the config's float pytree leaves: the fields a sweep can vmap over."""
    return tuple(f.name for f in dataclasses.fields(config)
                 if f.metadata.get("pytree_node", True) and isinstance(getattr(config, f.name), float))


def check_float_grid(config, float_grid):
    """Each float_grid field must be a float leaf of `config`; each value must validate."""
    leaves = float_leaves(config)
    for name, values in float_grid:
        if name not in leaves:
            raise ValueError(f"float_grid field {name!r} is not a float hyperparameter of "
                             f"{type(config).__name__}; vmappable: {list(leaves)}")
        for v in values:
            config.replace(**{name: v}).validate()


def build_env(spec: RunSpec):
    return envs.make(f"htron_{spec.scenario}", **dict(spec.env_overrides))


def build(spec: RunSpec, env=None):
    """(env, config, trainer) of `spec`; `env` (spec's own) may be given to share one between specs."""
    env = build_env(spec) if env is None else env
    config = algo_config(spec.method, env.config.episode_length, spec.num_updates, dict(spec.algo_overrides))
    return env, config, make_trainer(env, config)


def set_physics_threads(env, physics_threads):
    """Set the C backend's rollout threads: `physics_threads` is None (leave them), an int, or a
    function of no arguments (the thread pool's current share of the cores, polled before every
    chunk, so a program gets the threads another one freed when it finished). Results do not
    depend on it; the pool is rebuilt only when the count changes."""
    n = physics_threads() if callable(physics_threads) else physics_threads
    if n is not None and hasattr(env.physics, "set_threads") and n != getattr(env.physics, "nthread", None):
        env.physics.set_threads(n)


# The smallest batch a program vmaps. At batch 1 XLA's algebraic simplifier rewrites size-1
# arrays as scalars and reassociates products of constants ((x c)^2 -> x^2 c^2), so a run alone
# would round differently from the same run beside others; a lone run is computed twice instead.
MIN_BATCH = 2


def batch_inputs(spec: RunSpec):
    """(rngs, sigmas, {float field: values}, sharding) of the flat run batch, placed on the devices;
    a lone run repeated to MIN_BATCH rows (by_runs drops the copies)."""
    names = [name for name, _ in spec.float_grid]
    runs = spec.runs()
    runs = runs + [runs[-1]] * (MIN_BATCH - len(runs))
    rngs = jnp.stack([jax.random.PRNGKey(r[0]) for r in runs])
    sigmas = jnp.asarray([r[1] for r in runs], jnp.float32)
    floats = {name: jnp.asarray([r[2 + i] for r in runs], jnp.float32) for i, name in enumerate(names)}
    sharding = _batch_sharding(len(runs))
    if sharding is not None:
        rngs, sigmas, floats = jax.device_put((rngs, sigmas, floats), sharding)
    return rngs, sigmas, floats, sharding


def trainer_factory(env, config, trainer):
    """trainer_for(values): the trainer of config.replace(**values) ({} keeps the built one)."""
    return lambda values: make_trainer(env, config.replace(**values)) if values else trainer


def by_runs(spec: RunSpec, tree):
    """numpy leaves [n, ...] of the flat run batch -> [*spec.batch_shape, ...] (MIN_BATCH's copies dropped)."""
    n = len(spec.runs())
    return jax.tree.map(lambda x: np.asarray(x)[:n].reshape(spec.batch_shape + x.shape[1:]), tree)


def _batch_sharding(n: int):
    """Shard the flat run axis over all devices when it divides evenly."""
    devices = jax.devices()
    if len(devices) < 2 or n % len(devices):
        return None
    mesh = jax.sharding.Mesh(np.array(devices), ("batch",))
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("batch"))


@dataclasses.dataclass
class SweepResult:
    spec: RunSpec
    metrics: dict  # name -> [*spec.batch_shape, num_updates, num_envs]
    params: dict  # final policy (and value) params, leaves [*spec.batch_shape, ...]
    policy: Any  # each run's algorithm.policy_params (make_policy's input), leaves [*spec.batch_shape, ...]
    wall_time_s: float  # training time summed over every process that worked on it (resumes too)
    env_steps: int
    resumed_from: int  # updates restored from a checkpoint (0: fresh)


def per_episode(result, key):
    """[seeds, training episodes] of one metric of a sweep (its first sigma)."""
    return np.asarray(result.metrics[key][:, 0], float).reshape(len(result.spec.seeds), -1)


class SweepStopped(KeyboardInterrupt):
    """Raised between chunks when asked to stop; the last checkpoint is complete."""


def run_sweep(spec: RunSpec, checkpoint_dir: Optional[str] = None, progress=None,
              stop_after_chunks: Optional[int] = None, physics_threads=None,
              should_stop: Optional[Callable[[], bool]] = None) -> SweepResult:
    """Train every (seed, sigma, *float values) of `spec`; resume from `checkpoint_dir` when possible.

    `progress(done_updates, total_updates, env_steps_per_s)` is called after every chunk.
    `physics_threads` sets the C backend's rollout threads: an int, or a function polled before
    every chunk (set_physics_threads); results do not depend on it.
    The checkpoint also carries the training time so far: `wall_time_s` is the total over every
    process (a checkpoint written before that field counts as 0 s).
    `should_stop()` is polled after every chunk (how a sweep running in a worker thread is
    interrupted); `stop_after_chunks` exists for tests (a clean stand-in for being killed).
    Runs of different specs share no state, so several may run at once in threads: each is
    its own compiled program and gives the numbers it gives alone.
    """
    spec.validate()
    program = cached_program(sweep_program, spec, physics_threads)
    state, metrics, wall_s, resumed = train_in_chunks(
        program, spec.num_updates, spec.chunk_updates, checkpoint_path(checkpoint_dir, spec.key()), progress,
        stop_after_chunks, should_stop, physics_threads)
    return SweepResult(spec, by_runs(spec, metrics), by_runs(spec, state.params),
                       by_runs(spec, program.policy_params(state)), wall_s,
                       (spec.num_updates - resumed) * program.steps_per_update, resumed)


class Program(NamedTuple):
    """A vmapped training program: `chunk(state, num) -> (state, metrics [n, num, ...])` from
    `state` (the initial train state, leaves [n, ...]); each num compiles once, on first use."""

    name: str
    state: Any
    chunk: Callable
    steps_per_update: int  # env steps of one update over the whole batch
    sharding: Any
    env: Any  # the env it steps (e.g. to set its physics threads between calls)
    policy_params: Callable  # state -> the policy parameters of every run (the algorithm's policy_params)


def sweep_program(spec: RunSpec) -> Program:
    """run_sweep's program: every (seed, sigma, *float values) of `spec`, vmapped."""
    env, config, trainer = build(spec)
    check_float_grid(config, spec.float_grid)
    rngs, sigmas, floats, sharding = batch_inputs(spec)
    trainer_for = trainer_factory(env, config, trainer)
    state = jax.jit(jax.vmap(lambda rng, sigma, values: trainer_for(values).init(rng, sigma)))(rngs, sigmas, floats)

    @functools.lru_cache(maxsize=None)
    def chunk_fn(num):
        return jax.jit(jax.vmap(lambda state, values: trainer_for(values).run(state, num_updates=num)))

    steps_per_update = env_steps_per_update(config, trainer.episode_length) * len(spec.runs())
    return Program(f"{spec.method}/{spec.scenario}", state, lambda state, num: chunk_fn(num)(state, floats),
                   steps_per_update, sharding, env, trainer.algorithm.policy_params)


# A spec trained again in the same process (a resume after a stop, Fig. 3 loading Fig. 2's
# finished program, a test comparing two runs) reuses its compiled program: tracing and
# compiling cost more than a small sweep's training. Bounded: a long study holds at most this many.
PROGRAMS_KEPT = 8


def cached_program(build_program, specs, physics_threads=None):
    """`build_program(specs)` (a RunSpec, or a tuple of them), compiled once per process and kept
    (the last PROGRAMS_KEPT); its C physics threads set to `physics_threads`, or when None back to
    the count a fresh build has, so a reused program runs as a new one would."""
    built, env, fresh_threads = _kept(build_program, specs)
    set_physics_threads(env, fresh_threads if physics_threads is None else physics_threads)
    return built


@functools.lru_cache(maxsize=PROGRAMS_KEPT)
def _kept(build_program, specs):
    built = build_program(specs)
    env = (built if isinstance(built, Program) else built[0]).env
    return built, env, getattr(getattr(env, "physics", None), "nthread", None)


def checkpoint_path(checkpoint_dir: Optional[str], key: str) -> Optional[str]:
    return os.path.join(checkpoint_dir, key + ".msgpack") if checkpoint_dir else None


def train_in_chunks(program: Program, num_updates, chunk_updates, ckpt, progress=None, stop_after_chunks=None,
                    should_stop=None, physics_threads=None):
    """Run `program` until `num_updates` updates are done, resuming from and checkpointing to
    `ckpt` (when not None) after every chunk (the train state and metrics may be any pytrees).
    A callable `physics_threads` is polled before every chunk (set_physics_threads).

    Returns (state, metrics [n, num_updates, ...], wall seconds over every process that worked
    on it, updates restored from the checkpoint).
    """
    state, done, chunks, resumed, wall_before = program.state, 0, [], 0, 0.0
    if ckpt and os.path.exists(ckpt):
        with open(ckpt, "rb") as f:
            saved = serialization.msgpack_restore(f.read())
        state = serialization.from_state_dict(state, saved["state"])
        if program.sharding is not None:
            state = jax.device_put(state, program.sharding)
        done = resumed = int(saved["done"])
        chunks = [saved["metrics"]] if done else []
        wall_before = float(saved.get("wall_s", 0.0))  # checkpoints older than this field: 0

    def merged():
        return jax.tree.map(lambda *c: np.concatenate(c, axis=1), *chunks)

    start = time.time()
    n_chunks = 0
    while done < num_updates:
        num = min(chunk_updates, num_updates - done)
        if callable(physics_threads):
            set_physics_threads(program.env, physics_threads)
        t0 = time.time()
        state, metrics = program.chunk(state, num)
        chunks.append(jax.tree.map(np.asarray, metrics))  # [n, num, ...]
        done += num
        if ckpt:
            chunks = [merged()]
            payload = {"done": done, "state": serialization.to_state_dict(jax.tree.map(np.asarray, state)),
                       "metrics": chunks[0], "wall_s": wall_before + time.time() - start}
            atomic_write_bytes(ckpt, serialization.msgpack_serialize(payload))
        if progress:
            progress(done, num_updates, num * program.steps_per_update / max(time.time() - t0, 1e-9))
        n_chunks += 1
        if stop_after_chunks is not None and n_chunks >= stop_after_chunks and done < num_updates:
            raise SweepStopped(f"stopped after {n_chunks} chunks (test hook)")
        if should_stop is not None and done < num_updates and should_stop():
            raise SweepStopped(f"{program.name}: stopped after {done} updates (checkpointed)")
    return state, merged(), wall_before + time.time() - start, resumed
