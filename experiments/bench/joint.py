"""Six separate (method, scenario) programs vs ONE joint program per scenario, side by side (`make bench-joint`).

    python -m experiments.bench.joint [--scenarios goal,obstacles] [--updates 10] [--seeds 6]

Real sizes (300-step episodes, the scenario's full lidar, C physics), fewer updates. For each
scenario it times, after compiling (compile time reported apart: first call minus a steady call):
  * separate, 1 at a time: the six run_sweep programs one after another (2 physics threads);
  * separate, 2 at a time: the same six in a pool of 2 threads, 1 physics thread each (as
    experiments.paper.train_all ran them before the joint program);
  * joint: experiments.sweeps.joint's one program for the six methods (2 physics threads);
and, over all scenarios, the joint programs 2 at a time in threads. Writes results/bench/joint.json.
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ThreadPoolExecutor

import jax

from experiments.common.provenance import add_allow_dirty_argument, atomic_write_json, manifest, refuse_dirty_tree
from experiments.sweeps.joint import check_joint, joint_program
from experiments.sweeps.runner import RunSpec, sweep_program

METHODS = ("htron", "reinforce", "ppo", "trpo", "ppo_cauchy", "trpo_cauchy")


def timed_call(program, state, updates, physics_threads):
    program.env.physics.set_threads(physics_threads)
    t0 = time.perf_counter()
    state, metrics = program.chunk(state, updates)
    jax.block_until_ready((state, metrics))
    return state, time.perf_counter() - t0


def compile_and_time(programs, updates, physics_threads):
    """Each program: first call (compile + run) then a steady call, one at a time.
    Returns (states after them, compile seconds each, steady seconds each)."""
    states, compile_s, steady_s = [], [], []
    for p in programs:
        state, first = timed_call(p, p.state, updates, physics_threads)
        state, steady = timed_call(p, state, updates, physics_threads)
        states.append(state)
        compile_s.append(max(first - steady, 0.0))
        steady_s.append(steady)
    return states, compile_s, steady_s


def in_threads(programs, states, updates, jobs):
    """Wall seconds of one (compiled) call of every program, `jobs` at a time in threads."""
    t0 = time.perf_counter()
    with ThreadPoolExecutor(jobs) as pool:
        list(pool.map(lambda ps: timed_call(ps[0], ps[1], updates, max(1, (os.cpu_count() or 1) // jobs)),
                      zip(programs, states)))
    return time.perf_counter() - t0


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenarios", default="goal,obstacles")
    p.add_argument("--updates", type=int, default=10, help="policy updates per timed call")
    p.add_argument("--seeds", type=int, default=6)
    p.add_argument("--out", default=os.path.join("results", "bench", "joint.json"))
    args = add_allow_dirty_argument(p).parse_args(argv)
    refuse_dirty_tree(args.allow_dirty, args.out)
    t_start, load_before = time.time(), os.getloadavg()
    threads = os.cpu_count() or 1
    rows, joints, joint_states = {}, [], []
    for scenario in args.scenarios.split(","):
        specs = check_joint([RunSpec(m, scenario, seeds=tuple(range(args.seeds)), num_updates=args.updates,
                                     chunk_updates=args.updates) for m in METHODS])
        separate = [sweep_program(spec) for spec in specs]
        states, sep_compile, sep_steady = compile_and_time(separate, args.updates, threads)
        sep_threads = in_threads(separate, states, args.updates, 2)
        joint, _ = joint_program(specs)
        (state,), (j_compile,), (j_steady,) = compile_and_time([joint], args.updates, threads)
        joints.append(joint)
        joint_states.append(state)
        steps = args.updates * joint.steps_per_update
        rows[scenario] = row = {
            "env_steps_per_program_set": steps,
            "separate_1_at_a_time": {"steady_s": sum(sep_steady), "per_method_s": dict(zip(METHODS, sep_steady)),
                                     "compile_s": sum(sep_compile),
                                     "compile_per_method_s": dict(zip(METHODS, sep_compile))},
            "separate_2_at_a_time": {"steady_s": sep_threads},
            "joint": {"steady_s": j_steady, "compile_s": j_compile},
        }
        row["speedup_joint_vs_separate_2_at_a_time"] = sep_threads / j_steady
        row["speedup_joint_vs_separate_1_at_a_time"] = sum(sep_steady) / j_steady
        print(f"{scenario}: separate 1-at-a-time {sum(sep_steady):.1f} s, 2-at-a-time {sep_threads:.1f} s "
              f"(compile {sum(sep_compile):.0f} s) | joint {j_steady:.1f} s (compile {j_compile:.0f} s) | "
              f"speedup {row['speedup_joint_vs_separate_2_at_a_time']:.2f}x", flush=True)
    result = {"scenarios": rows}
    if len(joints) > 1:
        both = in_threads(joints, joint_states, args.updates, 2)
        alone = sum(rows[s]["joint"]["steady_s"] for s in rows)
        result["joint_programs_2_at_a_time"] = {"steady_s": both, "one_at_a_time_s": alone, "speedup": alone / both}
        print(f"joint programs of {list(rows)} 2 at a time: {both:.1f} s (one at a time {alone:.1f} s)")
    atomic_write_json(args.out, manifest(
        config={"scenarios": list(rows), "updates": args.updates, "seeds": args.seeds, "episode_length": 300,
                "backend": "c", "methods": list(METHODS)},
        seeds=list(range(args.seeds)), wall_time_s=time.time() - t_start, loadavg_before=load_before,
        loadavg_after=os.getloadavg(),
        note="steady seconds exclude compiling; shared 2-core machine: compare within this run", **result))
    print(f"wrote {args.out} in {time.time() - t_start:.0f} s")


if __name__ == "__main__":
    main()
