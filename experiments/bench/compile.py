"""What the portable compile costs: the Fig. 2 joint programs compiled natively and portably
(experiments/common/portable_compile.py), side by side in one run (`make bench-compile`).

    python -m experiments.bench.compile [--scenarios goal,obstacles] [--updates 2] [--repeats 3]

Each compile runs in its own child process (XLA reads its flags when JAX starts): the real
programs (six methods, six seeds, 300-step episodes, the scenario's full lidar, C physics), the
calibrated preset, `--updates` updates per timed call after a first call that compiles. The
children alternate native, portable, portable, native, so a drift in the machine's load falls on
both. Writes results/bench/compile.json: steady seconds per call, median over repeats, and the
ratio portable / native per scenario.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

from experiments.bench.subprocess_runner import REPO_ROOT
from experiments.common.portable_compile import NATIVE_ENV, PORTABLE_XLA_FLAGS
from experiments.common.provenance import add_allow_dirty_argument, atomic_write_json, manifest, refuse_dirty_tree
from experiments.paper.settings import run_spec
from experiments.sweeps.joint import check_joint, joint_program

MARK = "@@COMPILE "
METHODS = ("htron", "reinforce", "ppo", "trpo", "ppo_cauchy", "trpo_cauchy")


def child(scenarios, updates, repeats):
    """In a fresh process: each scenario's joint program, compiled, then timed `repeats` times."""
    import jax

    for scenario in scenarios:
        specs = check_joint([run_spec(m, scenario, 0.25, False, "calibrated") for m in METHODS])
        program, _ = joint_program(specs)
        t0 = time.perf_counter()
        state = jax.block_until_ready(program.chunk(program.state, updates)[0])
        first = time.perf_counter() - t0
        steady = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            state = jax.block_until_ready(program.chunk(state, updates)[0])
            steady.append(time.perf_counter() - t0)
        print(MARK + json.dumps({"scenario": scenario, "first_call_s": first, "steady_s": steady,
                                 "xla_flags": os.environ.get("XLA_FLAGS", ""), "loadavg": os.getloadavg()}), flush=True)


def run_child(native: bool, args) -> list:
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    env[NATIVE_ENV] = "1" if native else "0"
    cmd = [sys.executable, "-m", "experiments.bench.compile", "--child", "--scenarios", args.scenarios,
           "--updates", str(args.updates), "--repeats", str(args.repeats)]
    out = subprocess.run(cmd, cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=args.timeout)
    if out.returncode:
        raise RuntimeError(f"child ({'native' if native else 'portable'}) failed:\n{out.stderr[-3000:]}")
    return [json.loads(line[len(MARK):]) for line in out.stdout.splitlines() if line.startswith(MARK)]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenarios", default="goal,obstacles")
    p.add_argument("--updates", type=int, default=2, help="policy updates per timed call")
    p.add_argument("--repeats", type=int, default=3, help="timed calls per child")
    p.add_argument("--timeout", type=int, default=900, help="seconds a child may take")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--out", default=os.path.join("results", "bench", "compile.json"))
    args = add_allow_dirty_argument(p).parse_args(argv)
    if args.updates < 1 or args.repeats < 1:
        raise SystemExit(f"--updates and --repeats must be at least 1, got {args.updates} and {args.repeats}")
    if args.child:
        return child(args.scenarios.split(","), args.updates, args.repeats)
    refuse_dirty_tree(args.allow_dirty, args.out)
    t_start, load_before = time.time(), os.getloadavg()
    runs = {"native": [], "portable": []}
    for native in (True, False, False, True):
        name = "native" if native else "portable"
        rows = run_child(native, args)
        runs[name].extend(rows)
        print(name, [(r["scenario"], round(statistics.median(r["steady_s"]), 2)) for r in rows], flush=True)
    per_scenario = {}
    for scenario in args.scenarios.split(","):
        med = {name: statistics.median(s for r in rows if r["scenario"] == scenario for s in r["steady_s"])
               for name, rows in runs.items()}
        per_scenario[scenario] = {"native_steady_s": med["native"], "portable_steady_s": med["portable"],
                                  "portable_over_native": med["portable"] / med["native"]}
        print(f"{scenario}: native {med['native']:.2f} s, portable {med['portable']:.2f} s per "
              f"{args.updates} updates: portable / native {med['portable'] / med['native']:.2f}")
    atomic_write_json(args.out, manifest(
        config={"scenarios": args.scenarios.split(","), "updates": args.updates, "repeats": args.repeats,
                "seeds": 6, "methods": list(METHODS), "preset": "calibrated", "portable_flags": list(PORTABLE_XLA_FLAGS)},
        seeds=list(range(6)), wall_time_s=time.time() - t_start, loadavg_before=load_before,
        loadavg_after=os.getloadavg(), scenarios=per_scenario, children=runs,
        note="steady seconds exclude compiling; children alternate native, portable, portable, native"))
    print(f"wrote {args.out} in {time.time() - t_start:.0f} s")


if __name__ == "__main__":
    main()
