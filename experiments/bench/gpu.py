"""MJX on an accelerator (`make bench-gpu`; results/bench/gpu.json).

  env    control steps per second of each scenario's env on MJX (the jitted loop of a vmapped
         `env.step`, constant per-env actions) at 1k, 2k, 4k, 8k and 16k parallel envs: the
         median of --repeats calls of --steps steps, after a first call that compiles (timed
         apart). One control step is 0.1 s, 5 physics steps.
  fig2   the Fig. 2 joint programs on MJX (one per scenario: all six methods, the calibrated
         preset, the paper's 6 seeds): the first chunk of updates (compile + run) apart from
         the second (steady), so time per update and per training episode; a full run's
         estimate is compile + num_updates x per update.

Every call ends in `block_until_ready`. On a machine whose JAX has no accelerator
(`jax.default_backend() == "cpu"`) it says so and exits 0 without writing anything;
--allow-cpu runs it anyway (a smoke test of this code; never the committed file).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import envs
from experiments.bench.kernels import actions
from experiments.common.provenance import add_allow_dirty_argument, atomic_write_json, manifest, refuse_dirty_tree
from experiments.paper import settings as paper  # its method tables: read at each access
from experiments.paper.settings import run_spec, sigma_for
from experiments.sweeps.joint import check_joint, joint_program
from experiments.sweeps.schedule import episodes_per_update

NUM_ENVS = (1024, 2048, 4096, 8192, 16384)
SCENARIOS = ("goal", "obstacles", "terrain")
OUT = "results/bench/gpu.json"


def parse_args(argv=None):
    p = argparse.ArgumentParser(prog="python -m experiments.bench.gpu", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--num-envs", type=int, nargs="*", default=list(NUM_ENVS), help="parallel envs (default 1k-16k)")
    p.add_argument("--scenarios", nargs="*", default=list(SCENARIOS), choices=SCENARIOS)
    p.add_argument("--steps", type=int, default=100, help="control steps per timed call (default %(default)s)")
    p.add_argument("--repeats", type=int, default=3, help="timed calls per measurement, median kept (default %(default)s)")
    p.add_argument("--fig2-updates", type=int, default=10,
                   help="updates per timed chunk of a Fig. 2 program (default %(default)s, its checkpoint chunk; 0: skip)")
    p.add_argument("--fig2-seeds", type=int, default=6, help="seeds per Fig. 2 program (default %(default)s, the paper's)")
    p.add_argument("--out", default=OUT, help="output JSON (default %(default)s)")
    p.add_argument("--allow-cpu", action="store_true", help="run without an accelerator (a smoke test of this code)")
    args = add_allow_dirty_argument(p).parse_args(argv)
    for name in ("steps", "repeats", "fig2_seeds"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.fig2_updates < 0 or not args.num_envs or min(args.num_envs) < 1:
        p.error(f"--fig2-updates must be >= 0 and --num-envs positive, got {args.fig2_updates}, {args.num_envs}")
    return args


def timed(call):
    """(seconds, result) of `call()`, which must block until its result is ready."""
    t0 = time.perf_counter()
    out = call()
    return time.perf_counter() - t0, out


def env_rate(scenario: str, num_envs: int, steps: int, repeats: int) -> dict:
    """MJX env steps/s of `scenario` at `num_envs` parallel envs, compile timed apart."""
    import jax
    import jax.numpy as jnp

    env = envs.make(f"htron_{scenario}", preset="calibrated", backend="mjx")
    keys = jax.random.split(jax.random.PRNGKey(0), num_envs)
    act = jnp.asarray(actions(num_envs))
    reset = jax.jit(jax.vmap(env.reset))
    compile_reset_s, states = timed(lambda: jax.block_until_ready(reset(keys)))
    step = jax.vmap(env.step)
    loop = jax.jit(lambda s, a: jax.lax.fori_loop(0, steps, lambda _, x: step(x, a), s))
    first_s, _ = timed(lambda: jax.block_until_ready(loop(states, act)))
    walls = [timed(lambda: jax.block_until_ready(loop(states, act)))[0] for _ in range(repeats)]
    median = statistics.median(walls)
    return {"scenario": scenario, "num_envs": num_envs, "steps_per_call": steps, "first_reset_s": round(compile_reset_s, 3),
            "first_call_s": round(first_s, 3), "compile_s": round(max(first_s - median, 0.0), 3),
            "steady_calls_s": [round(w, 4) for w in walls], "env_steps_per_s": round(num_envs * steps / median, 1)}


def fig2_program(scenario: str, updates: int, seeds: int) -> dict:
    """A Fig. 2 joint program on MJX: its first chunk of `updates` (compile + run) and its second (steady)."""
    import dataclasses

    import jax

    specs = [dataclasses.replace(run_spec(m, scenario, sigma_for(m, "fig2"), False, "calibrated", backend="mjx"),
                                 seeds=tuple(range(seeds))) for m in paper.METHODS]
    t0 = time.perf_counter()
    program, steps = joint_program(tuple(check_joint(specs)))
    build_s = time.perf_counter() - t0
    first_s, (state, _) = timed(lambda: jax.block_until_ready(program.chunk(program.state, updates)))
    steady_s, _ = timed(lambda: jax.block_until_ready(program.chunk(state, updates)))
    per_update = steady_s / updates
    episodes = episodes_per_update(specs)
    return {"scenario": scenario, "methods": list(paper.METHODS), "seeds": seeds, "updates_per_chunk": updates,
            "build_s": round(build_s, 2), "first_chunk_s": round(first_s, 2), "steady_chunk_s": round(steady_s, 3),
            "compile_s": round(max(first_s - steady_s, 0.0), 2), "s_per_update": round(per_update, 4),
            "env_steps_per_s": round(sum(steps) / per_update, 1),
            "s_per_training_episode": round(per_update / episodes, 5),
            "full_run_estimate_s": round(build_s + max(first_s - steady_s, 0.0) + specs[0].num_updates * per_update, 1)}


def main(argv=None):
    args = parse_args(argv)
    import jax

    if jax.default_backend() == "cpu" and not args.allow_cpu:
        print(f"make bench-gpu: no accelerator here (jax.default_backend() == 'cpu', devices {jax.devices()}); "
              "it measures MJX on a GPU or TPU. Nothing written; run it on a machine with one "
              "(docs/reproducing.md, 'On a GPU').")
        return 0
    refuse_dirty_tree(args.allow_dirty, args.out)
    t0 = time.perf_counter()
    env = []
    for scenario in args.scenarios:
        for n in args.num_envs:
            env.append(env_rate(scenario, n, args.steps, args.repeats))
            print(f"env {scenario} x {n}: {env[-1]['env_steps_per_s']:.0f} steps/s "
                  f"(compile {env[-1]['compile_s']} s)", flush=True)
    fig2 = []
    for scenario in args.scenarios if args.fig2_updates else ():
        fig2.append(fig2_program(scenario, args.fig2_updates, args.fig2_seeds))
        print(f"fig2 {scenario}: {fig2[-1]['s_per_update']} s per update, compile {fig2[-1]['compile_s']} s, "
              f"full run ~{fig2[-1]['full_run_estimate_s']} s", flush=True)
    atomic_write_json(args.out, manifest(
        config={"backend": "mjx", "jax_backend": jax.default_backend(), "num_envs": args.num_envs,
                "scenarios": args.scenarios, "steps_per_call": args.steps, "repeats": args.repeats,
                "fig2_updates_per_chunk": args.fig2_updates, "fig2_seeds": args.fig2_seeds, "preset": "calibrated",
                "units": "env_steps_per_s: parallel envs x control steps / steady wall time (1 control step = "
                         "0.1 s = 5 physics steps); compile_s: first call - steady call"},
        seeds=[0], wall_time_s=time.perf_counter() - t0, env=env, fig2=fig2))
    print(f"wrote {args.out} in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
