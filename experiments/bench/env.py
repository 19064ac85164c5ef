"""Env throughput benchmark (`make bench-env`): MJX vs MuJoCo C, raw physics vs the full env.

One run measures, for each batch size (default 1, 8, 64, 256, 1024), the kernels of
experiments/bench/kernels.py: `c_rollout` (MuJoCo's C engine alone, on htron_goal's model),
`mjx_raw` (MJX physics alone) and `env` (the env's jitted step loop) for htron_goal (no lidar)
and htron_obstacles (720-beam lidar), backend "mjx" and backend "c".

Every number is in *control steps per second* (batch x control steps / wall time; one control
step = 0.1 s = 5 physics steps), steady state after compile, the median of 3 timed calls. The
number of steps per call is chosen from a rate measured in the same run, so one call lasts
about --call-s. Compile time = first call - a warm call of the same size. Each call starts
from the same reset states with the same per-env constant actions (v in [0.3, 0.7],
|omega| in [0.3, 0.8]: the robots drive circles and stay on the map).

Pitfalls handled:
  * a vmapped `mjx.step` at batch 1024 hung (twice) in the batched Cholesky on a 2-core CPU:
    for batches > 128 every MJX computation (reset, physics, env step) runs as `jax.lax.map`
    over chunks of 128 envs, vmapped inside. The C backend is not chunked
    (its `pure_callback` must see the whole batch to use all threads).
  * each group of measurements runs in a worker subprocess (experiments/bench/subprocess_runner.py)
    that is killed on a hang; the measurement is recorded as "timeout" and a fresh worker goes
    on. A global budget marks what is left as "skipped".

The project's target is MJX >= 0.5x C on CPU. It is expected NOT to be met on a 2-core CPU
(that is why the C backend exists); the JSON says whether it is.

    python -m experiments.bench.env                       # full, ~10-15 min on 2 cores
    python -m experiments.bench.env --quick               # smoke test: batches 1, 8, short calls
    python -m experiments.bench.env --batches 1,64 --out /tmp/b.json
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time

from experiments.bench import kernels as bench_kernels, report as bench_report, subprocess_runner
from experiments.common.provenance import (add_allow_dirty_argument, atomic_write_json, device_description, manifest,
                                           refuse_dirty_tree)

TARGET_CALL_S = 2.0
QUICK_CALL_S = 0.5
GROUPS = [  # (name, kind, env, backend)
    ("c_rollout", "c_rollout", "htron_goal", "c"),
    ("mjx_raw", "mjx_raw", "htron_goal", "mjx"),
    ("goal_c", "env", "htron_goal", "c"),
    ("goal_mjx", "env", "htron_goal", "mjx"),
    ("obstacles_c", "env", "htron_obstacles", "c"),
    ("obstacles_mjx", "env", "htron_obstacles", "mjx"),
]


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batches", default=None, help="comma-separated batch sizes (default 1,8,64,256,1024; --quick: 1,8)")
    p.add_argument("--quick", action="store_true", help="smoke mode: batches 1,8, ~0.5 s calls, shorter timeouts")
    p.add_argument("--out", default=None,
                   help="output JSON (default results/bench/env.json; --quick: results/bench/env_quick.json)")
    p.add_argument("--repeats", type=int, default=3, help="steady calls per measurement, median kept (default %(default)s)")
    p.add_argument("--call-s", type=float, default=None,
                   help=f"target seconds per timed call, sets the step counts (default {TARGET_CALL_S}; quick {QUICK_CALL_S})")
    p.add_argument("--timeout", type=float, default=None,
                   help="seconds per measurement before the worker is killed and it is recorded as 'timeout' "
                        "(default 240; quick 150; the first of a worker includes its start-up)")
    p.add_argument("--budget-s", type=float, default=None,
                   help="wall budget of the whole bench; measurements not started in time are 'skipped' "
                        "(default 1380, under the Makefile's `timeout 1500`; quick 600)")
    p.add_argument("--only", default=None,
                   help="comma-separated subset of groups: " + ", ".join(g[0] for g in GROUPS))
    p.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = add_allow_dirty_argument(p).parse_args(argv)
    if args.batches is None:
        args.batches = "1,8" if args.quick else "1,8,64,256,1024"
    try:
        args.batch_list = [int(b) for b in args.batches.split(",") if b.strip()]
    except ValueError:
        p.error(f"--batches must be comma-separated integers, got {args.batches!r}")
    if not args.batch_list or min(args.batch_list) < 1:
        p.error(f"--batches must list positive integers, got {args.batches!r}")
    if args.repeats < 1:
        p.error(f"--repeats must be >= 1, got {args.repeats}")
    if args.call_s is not None and args.call_s <= 0:
        p.error(f"--call-s must be > 0, got {args.call_s}")
    if args.out is None:
        args.out = "results/bench/env_quick.json" if args.quick else "results/bench/env.json"
    args.call_s = args.call_s or (QUICK_CALL_S if args.quick else TARGET_CALL_S)
    args.timeout = args.timeout or (150.0 if args.quick else 240.0)
    args.budget_s = args.budget_s or (600.0 if args.quick else 1380.0)
    return args


def plan(args):
    wanted = None if args.only is None else {g.strip() for g in args.only.split(",")}
    unknown = (wanted or set()) - {g[0] for g in GROUPS}
    if unknown:
        raise SystemExit(f"--only: unknown group(s) {sorted(unknown)}; known: {[g[0] for g in GROUPS]}")
    return [(name, [dict(id=f"{name}/b{b}", group=name, kind=kind, env=env, backend=backend, batch=b,
                         call_s=args.call_s, repeats=args.repeats) for b in args.batch_list])
            for name, kind, env, backend in GROUPS if wanted is None or name in wanted]


def worker_main(specs):
    """Child side: run the measurements and report each over stdout."""
    import jax

    bench_kernels.check_substeps()
    subprocess_runner.serve(specs, lambda spec: bench_kernels.RUNNERS[spec["kind"]](spec),
                            hello={"platform": jax.devices()[0].platform, "devices": [str(d) for d in jax.devices()]})


def main(argv=None):
    args = parse_args(argv)
    if args.worker is not None:
        worker_main(json.loads(args.worker))
        return
    refuse_dirty_tree(args.allow_dirty, args.out)
    t_start = time.perf_counter()
    load_before = list(os.getloadavg())
    groups = plan(args)
    log = lambda msg: print(msg, flush=True)  # noqa: E731
    log(f"bench_env: batches {args.batch_list}, {sum(len(s) for _, s in groups)} measurements, "
        f"loadavg {load_before}, cpu_count {os.cpu_count()}")
    device = device_description(with_jax=False)  # jax runs in the workers only: the parent must not hold a GPU
    config = {
        "mode": "quick" if args.quick else "full", "batches": args.batch_list, "repeats": args.repeats,
        "target_call_s": args.call_s, "timeout_per_measurement_s": args.timeout, "budget_s": args.budget_s,
        "out": args.out, "mjx_chunk": bench_kernels.CHUNK,
        "units": "control steps per second = batch x control steps / steady wall time; 1 control step = "
                 f"{bench_kernels.SUBSTEPS} physics steps (0.1 s)",
        "steps_per_call": "measured: steps x4 from 2 until a call lasts target_call_s / 4, then the steps "
                          "for target_call_s at that rate (a traced loop bound: one compile)",
        "mjx_chunking": f"MJX batches > {bench_kernels.CHUNK} run as jax.lax.map over chunks of "
                        f"{bench_kernels.CHUNK} vmapped envs (a plain vmap at 1024 hung in the batched Cholesky)",
        "c_backend_chunking": "none (one pure_callback / rollout call per control step for the whole batch)",
        "actions": "per-env constant (v, omega): v in [0.3, 0.7], |omega| in [0.3, 0.8]",
        "raw_physics_model": "htron_goal's env.mj_model (same robot/solver as htron_obstacles; terrain differs)",
        "c_rollout": "mujoco.rollout.Rollout(nthread=os.cpu_count()), one call of nstep = 5 x steps, "
                     "preallocated output, same initial states and wheel-speed controls as the env",
    }
    results, info = {}, {}

    def record(complete, **extra):
        rates, ratios = bench_report.summarise(groups, results, args.batch_list)
        dev = {**device, **info}  # the workers' jax platform and devices, once one has said hello
        out = manifest(config=config, seeds=[0], wall_time_s=time.perf_counter() - t_start, device=dev,
                       complete=complete, load_before=load_before,
                       measurements=bench_report.measurements(groups, results), rates=rates, ratios=ratios, **extra)
        atomic_write_json(args.out, out)
        return out

    def on_term(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    signal.signal(signal.SIGTERM, on_term)
    interrupted = None
    cmd = lambda pending: [sys.executable, "-m", "experiments.bench.env", "--worker", json.dumps(pending)]  # noqa: E731
    try:
        for name, specs in groups:
            log(f"[{name}]")
            subprocess_runner.run_specs(specs, cmd, args.timeout, t_start + args.budget_s, log, results,
                                        lambda: record(False), bench_report.describe, info)
    except KeyboardInterrupt as e:  # Ctrl-C or an outer `timeout`: keep what was measured
        interrupted = str(e) or "KeyboardInterrupt"
        log(f"interrupted ({interrupted}): writing what was measured")
        for _, specs in groups:
            for s in specs:
                results.setdefault(s["id"], {"status": "interrupted"})

    load_after = list(os.getloadavg())
    rates, ratios = bench_report.summarise(groups, results, args.batch_list)
    note, bad = bench_report.load_note(load_before, load_after, bench_report.measurements(groups, results),
                                       os.cpu_count() or 1)
    if interrupted:
        note += f" The bench was interrupted ({interrupted})."
    result = record(interrupted is None, load_after=load_after, note=note,
                    target=bench_report.target_check(rates, ratios))
    log(bench_report.table(groups, results, rates, ratios, args.batch_list))
    tc = result["target"]
    peaks = ", ".join(f"{k} {bench_report.fmt(v, 0, '.3f')}" for k, v in tc["peak_ratios"].items())
    log(f"\nTarget {tc['target']}: peak MJX/C ratios {peaks} -> met: {tc['met']} (expected not met on a 2-core CPU)")
    log(f"Not ok: {bad}" if bad else "All measurements ok.")
    log(f"Note: {note}")
    log(f"Bench wall time {time.perf_counter() - t_start:.0f} s; wrote {os.path.relpath(args.out)}")


if __name__ == "__main__":
    main()
