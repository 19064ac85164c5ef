"""Training throughput of every method next to raw env stepping (`make bench-train`).

    python -m experiments.bench.train [--batches 1,6,24] [--scenario goal] [--backend c] [--quick]

For each batch size B (= seeds x trajectories per update, vmapped) it times, after compiling:
raw stepping (a jitted lax.scan of vmapped env.step with fixed actions, no policy) and a
training chunk of each method (rollout + policy update), both in env steps per second, and
reports their ratio (target: training >= 0.8x raw stepping) and each compile time.
Results go to results/bench/train.json (atomically) with the run's provenance.
"""

from __future__ import annotations

import argparse
import functools
import os
import statistics
import time

import jax
import jax.numpy as jnp

import envs
from experiments.common.provenance import add_allow_dirty_argument, atomic_write_json, manifest, refuse_dirty_tree
from experiments.paper.settings import METHODS  # the paper's methods; SAC's speed: make bench-sac
from htron_jax.train import make_config, make_trainer


def timed(fn, *args, repeats=3):
    """(compile + first call seconds, median steady seconds)."""
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    steady = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        steady.append(time.perf_counter() - t0)
    return first, statistics.median(steady)


def bench_raw(env, batch, steps):
    keys = jax.random.split(jax.random.PRNGKey(0), batch)
    actions = jnp.tile(jnp.array([0.8, 0.3]), (batch, 1))

    @jax.jit
    def run(keys):
        states = jax.vmap(env.reset)(keys)
        final, _ = jax.lax.scan(lambda s, _: (jax.vmap(env.step)(s, actions), None), states, None, steps)
        return final.obs

    first, steady = timed(run, keys)
    return {"steps_per_s": batch * steps / steady, "compile_s": max(first - steady, 0.0), "steady_s": steady}


def bench_method(env, method, batch, updates, episode_length):
    trainer = make_trainer(env, make_config(method, num_updates=updates))
    keys = jax.random.split(jax.random.PRNGKey(1), batch)
    sigmas = jnp.full((batch,), 0.25)
    state = jax.jit(jax.vmap(trainer.init))(keys, sigmas)
    run = jax.jit(jax.vmap(functools.partial(trainer.run, num_updates=updates)))
    first, steady = timed(lambda s: run(s)[1]["return"], state)
    steps = batch * updates * episode_length
    return {"steps_per_s": steps / steady, "compile_s": max(first - steady, 0.0), "steady_s": steady}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batches", default="1,6,24", help="comma-separated batch sizes (seeds x trajectories)")
    p.add_argument("--scenario", default="goal", choices=envs.SCENARIOS)
    p.add_argument("--backend", default="c", choices=["c", "mjx"])
    p.add_argument("--updates", type=int, default=2, help="policy updates (episodes) per timed training chunk")
    p.add_argument("--quick", action="store_true", help="batch 1 and 6, 100-step episodes: a smoke test")
    p.add_argument("--out", default=os.path.join("results", "bench", "train.json"))
    args = add_allow_dirty_argument(p).parse_args(argv)
    refuse_dirty_tree(args.allow_dirty, args.out)
    batches = [1, 6] if args.quick else [int(b) for b in args.batches.split(",")]
    episode_length = 100 if args.quick else 300
    t0 = time.time()
    load_before = os.getloadavg()
    env = envs.make(f"htron_{args.scenario}", backend=args.backend, episode_length=episode_length)
    rows = []
    for batch in batches:
        raw = bench_raw(env, batch, args.updates * episode_length)
        row = {"batch": batch, "raw_env": raw}
        for method in METHODS:
            m = bench_method(env, method, batch, args.updates, episode_length)
            m["ratio_to_raw"] = m["steps_per_s"] / raw["steps_per_s"]
            row[method] = m
        rows.append(row)
        print(f"batch {batch:4d}: raw {raw['steps_per_s']:9,.0f} steps/s | " + " | ".join(
            f"{k} {row[k]['steps_per_s']:8,.0f} ({row[k]['ratio_to_raw']:.2f}x)" for k in METHODS), flush=True)
    load_after = os.getloadavg()
    result = manifest(
        config={"scenario": args.scenario, "backend": args.backend, "batches": batches, "updates": args.updates,
                "episode_length": episode_length, "quick": args.quick},
        seeds=[1], wall_time_s=time.time() - t0,
        target="training env-steps/s >= 0.8x raw env stepping at the same batch",
        target_met={str(r["batch"]): {k: r[k]["ratio_to_raw"] >= 0.8 for k in METHODS} for r in rows},
        loadavg_before=load_before, loadavg_after=load_after,
        note="shared 2-core machine: compare ratios within this run, not absolute numbers across runs",
        results=rows)
    atomic_write_json(args.out, result)
    print(f"wrote {args.out} in {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
