"""The sweeps of several methods on one scenario as ONE jitted program, their episodes in lockstep.

`run_sweep` compiles one program per (method, scenario), so each env step is a physics call
(and a few hundred small XLA ops) for a batch of len(seeds) envs, and per-op overhead dominates
on a small CPU. Here the methods train together (htron_jax.train.run_together): per update,
each method acts on its own envs, then ONE vmapped env.step (one C physics callback) steps
every method's envs, then each method learns from its own transitions. Each method's numbers
are exactly what `run_sweep` gives for its spec alone; the program is chunked, checkpointed
and resumable just as run_sweep's (runner.train_in_chunks), under a key naming every spec.
"""

from __future__ import annotations

import functools
import hashlib
from typing import Callable, Optional, Sequence

import jax

from experiments.sweeps.runner import (Program, RunSpec, SweepResult, batch_inputs, build, build_env, by_runs,
                                       cached_program, check_float_grid, checkpoint_path, env_steps_per_update,
                                       train_in_chunks, trainer_factory)
from experiments.sweeps.thread_pool import Task
from htron_jax.train import run_together

# What the specs of one joint program share: the env, the run batch and the chunking. Only the
# method (and its algo_overrides) may differ.
SHARED_FIELDS = ("scenario", "seeds", "sigmas", "num_updates", "chunk_updates", "env_overrides", "float_grid")


def check_joint(specs: Sequence[RunSpec]) -> list:
    """The validated specs, or a ValueError naming the field in which they differ."""
    specs = [spec.validate() for spec in specs]
    if not specs:
        raise ValueError("run_joint_sweep: no specs")
    for field in SHARED_FIELDS:
        values = [getattr(spec, field) for spec in specs]
        if any(v != values[0] for v in values):
            listed = ", ".join(f"{spec.method}: {v!r}" for spec, v in zip(specs, values))
            raise ValueError(f"run_joint_sweep: specs must differ only in method (and algo_overrides), "
                             f"but their {field} differ ({listed})")
    keys = [spec.key() for spec in specs]
    if len(set(keys)) != len(keys):
        raise ValueError(f"run_joint_sweep: a spec is repeated ({[spec.method for spec in specs]})")
    return specs


def joint_key(specs: Sequence[RunSpec]) -> str:
    """Names the joint checkpoint: every spec's key (so any spec or code change starts afresh)."""
    digest = hashlib.sha256("|".join(spec.key() for spec in specs).encode()).hexdigest()[:12]
    return f"joint-{specs[0].scenario}-{len(specs)}-{digest}"


def run_joint_sweep(specs: Sequence[RunSpec], checkpoint_dir: Optional[str] = None, progress=None,
                    stop_after_chunks: Optional[int] = None, physics_threads=None,
                    should_stop: Optional[Callable[[], bool]] = None) -> list:
    """`[run_sweep(spec) for spec in specs]`, trained as one program; one SweepResult per spec.

    Arguments as run_sweep's (progress reports the program's env steps/s over all specs). Each
    result's metrics and params are bit-identical to run_sweep's for that spec alone;
    `wall_time_s` is the joint program's (shared by all its specs, resumes included), and
    `env_steps` the spec's own.
    """
    specs = check_joint(specs)
    program, steps = cached_program(joint_program, tuple(specs), physics_threads)
    state, metrics, wall_s, resumed = train_in_chunks(
        program, specs[0].num_updates, specs[0].chunk_updates, checkpoint_path(checkpoint_dir, joint_key(specs)),
        progress, stop_after_chunks, should_stop, physics_threads)
    policies = program.policy_params(state)
    return [SweepResult(spec, by_runs(spec, metrics[spec.key()]), by_runs(spec, state[spec.key()].params),
                        by_runs(spec, policies[spec.key()]), wall_s, (spec.num_updates - resumed) * n, resumed)
            for spec, n in zip(specs, steps)]


def joint_task(name: str, specs: Sequence[RunSpec], checkpoint_dir: Optional[str], episodes_per_update: int):
    """A thread_pool Task that trains `specs` as one joint program (run_joint_sweep); the
    reproduction's figure groups and the sweep CLI's joint cells both run through it."""
    def run(progress, physics_threads, should_stop):
        return run_joint_sweep(specs, checkpoint_dir, progress=progress, physics_threads=physics_threads,
                               should_stop=should_stop)

    specs = check_joint(specs)  # on the driver: a cluster task never gets a bad config
    return Task(name, episodes_per_update, specs[0].num_updates, run, ("joint", tuple(specs), checkpoint_dir))


def joint_program(specs: Sequence[RunSpec]):
    """(Program, env steps per update of each spec) of check_joint-ed `specs`; the train state
    and metrics are dicts by spec key."""
    first = specs[0]
    env = build_env(first)
    built = [build(spec, env)[1:] for spec in specs]  # (config, trainer) each, on the shared env
    for spec, (config, _) in zip(specs, built):
        check_float_grid(config, spec.float_grid)
    rngs, sigmas, floats, sharding = batch_inputs(first)
    factories = [trainer_factory(env, config, trainer) for config, trainer in built]
    keys = [spec.key() for spec in specs]

    def init(rng, sigma, values):
        return {k: make(values).init(rng, sigma) for k, make in zip(keys, factories)}

    @functools.lru_cache(maxsize=None)
    def chunk_fn(num):
        def run(states, values):
            trainers = [make(values) for make in factories]
            states, metrics = run_together(env, trainers, [states[k] for k in keys], num)
            return dict(zip(keys, states)), dict(zip(keys, metrics))

        return jax.jit(jax.vmap(run))

    steps = [env_steps_per_update(config, trainer.episode_length) * len(first.runs()) for config, trainer in built]
    state = jax.jit(jax.vmap(init))(rngs, sigmas, floats)
    def policy_params(states):
        return {k: trainer.algorithm.policy_params(states[k]) for k, (_, trainer) in zip(keys, built)}

    return Program(f"joint/{first.scenario}", state, lambda state, num: chunk_fn(num)(state, floats), sum(steps),
                   sharding, env, policy_params), steps
