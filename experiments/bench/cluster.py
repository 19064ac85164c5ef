"""The Dask cluster engine against the in-process one, side by side (`make bench-cluster`).

    python -m experiments.bench.cluster [--out results/bench/cluster.json]

One sweep of 4 equal programs (HTRON on goal reaching, 2 seeds, one program per start heading),
at two sizes (SIZES): Fig. 2's (120 updates of 300-step episodes, where sweeps spend their time;
the goals are read there) and a compile-bound one (20 updates of 100 steps: most of a task is its
compile, so it shows the engine's fixed costs). Each run is from scratch (fresh checkpoints, no
compile cache) as `python -m experiments.sweeps`:
  * in-process on this machine's CPUs, --jobs 2 (the default engine);
  * on a local Dask cluster of 1 worker x 1 CPU, then of 2 workers x 1 CPU (--scheduler).
Wall times are the driver command's, compiles included (each worker process compiles its
programs, as the in-process engine compiles each once); starting the cluster is timed apart.
Speed-up = 1-worker wall / 2-worker wall (goal >= 1.8); overhead = 2-worker wall / in-process
wall at the same 2 CPUs - 1 (goal <= 10 %). Each run's episodes.csv is checked against the
in-process bytes. The load average is recorded around every run: on a shared machine it moves
the numbers.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

from experiments.common.provenance import add_allow_dirty_argument, atomic_write_json, manifest, refuse_dirty_tree

ARGV = ["--methods", "htron", "--scenarios", "goal", "--preset", "literal", "--seeds", "0-1", "--chunk", "10",
        "--jobs", "2"]
SIZES = {"fig2": {"updates": 120, "episode_length": 300}, "compile-bound": {"updates": 20, "episode_length": 100}}
GOALS = {"speedup_2_workers_min": 1.8, "overhead_vs_in_process_max": 0.10}


def sweep_argv(size: dict) -> list:
    return [*ARGV, "--env", "start_yaw=0,0.5,1,1.5", f"episode_length={size['episode_length']}",
            "--updates", str(size["updates"])]


def run_sweep(folder, size, scheduler=None, timeout_s=900):
    """(wall seconds, the run's manifest) of the bench sweep written to `folder`."""
    argv = [sys.executable, "-m", "experiments.sweeps", *sweep_argv(size), "--out", folder,
            "--checkpoints", os.path.join(folder, "checkpoints")]
    if scheduler:
        argv += ["--scheduler", scheduler]
    env = {k: v for k, v in os.environ.items() if k != "DASK_SCHEDULER_ADDRESS"}
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, timeout=timeout_s, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    return wall, json.load(open(os.path.join(folder, "manifest.json")))


def measure(name, folder, size, n_workers=None):
    """One run's record: wall, load before and after, the engine's record from its manifest."""
    from distributed import LocalCluster

    load_before = list(os.getloadavg())
    record = {"name": name, "loadavg_before": load_before, "cluster_start_s": None}
    if n_workers is None:
        launched = time.time()
        wall, man = run_sweep(folder, size)
    else:
        t0 = time.perf_counter()
        with LocalCluster(host="127.0.0.1", processes=True, n_workers=n_workers, threads_per_worker=1,
                          dashboard_address=None) as cluster:
            record["cluster_start_s"] = round(time.perf_counter() - t0, 2)
            launched = time.time()
            wall, man = run_sweep(folder, size, cluster.scheduler_address)
    record.update(wall_s=round(wall, 2), loadavg_after=list(os.getloadavg()), engine=man.get("engine"),
                  train_wall_time_s=man["train_wall_time_s"], parts=where_time_goes(launched, wall, man["engine"][-1]))
    print(f"{name}: {wall:.1f} s (load {load_before[0]:.1f} -> {record['loadavg_after'][0]:.1f})", flush=True)
    return record


def where_time_goes(launched: float, wall: float, engine: dict) -> dict:
    """The driver command's wall split into its parts (seconds): the driver's start (Python, JAX and
    the imports) until the engine starts, the engine (for Dask: connecting, then the wait for the
    first task to start, the tasks, and the tail after the last task ends: result transfer), and
    the outputs after it; with each task's compile seconds (trace, lower, XLA) and training seconds."""
    start, end = engine["started_at"], engine["ended_at"]
    parts = {"driver_start_s": round(start - launched, 2), "engine_s": round(end - start, 2),
             "outputs_s": round(launched + wall - end, 2), "compile_s": engine.get("compile"),
             "connect_s": None, "first_task_start_s": None, "tail_s": None}
    tasks = list((engine.get("tasks") or {}).values())
    if tasks:
        parts.update(connect_s=round(engine["connected_at"] - start, 2),
                     first_task_start_s=round(min(t["started_at"] for t in tasks) - engine["submitted_at"], 2),
                     tail_s=round(end - max(t["ended_at"] for t in tasks), 2),
                     worker_jax_start_s=sorted({t["jax_start_s"] for t in tasks}),
                     tasks=[{k: t[k] for k in ("worker", "wall_s", "train_s", "compile")} for t in tasks],
                     compile_s={k: round(sum(t["compile"][k] for t in tasks), 2) for k in tasks[0]["compile"]})
    return parts


def speed_summary(inproc: dict, one: dict, two: dict) -> dict:
    speedup, overhead = one["wall_s"] / two["wall_s"], two["wall_s"] / inproc["wall_s"] - 1
    return {"speedup_2_workers": round(speedup, 3), "overhead_vs_in_process": round(overhead, 3),
            "goals": GOALS, "speedup_goal_met": speedup >= GOALS["speedup_2_workers_min"],
            "overhead_goal_met": overhead <= GOALS["overhead_vs_in_process_max"],
            "all_bytes_identical": all(r["episodes_csv_identical_to_in_process"] for r in (inproc, one, two))}


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m experiments.bench.cluster", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default=os.path.join("results", "bench", "cluster.json"))
    args = add_allow_dirty_argument(p).parse_args(argv)
    refuse_dirty_tree(args.allow_dirty, args.out)
    t0 = time.time()
    runs, summaries = [], {}
    for size_name, size in SIZES.items():
        with tempfile.TemporaryDirectory(prefix="bench-cluster-") as tmp:
            folders = {k: os.path.join(tmp, k) for k in ("in_process", "dask_1x1", "dask_2x1")}
            three = [measure("in-process, 2 CPUs, --jobs 2", folders["in_process"], size),
                     measure("dask, 1 worker x 1 CPU", folders["dask_1x1"], size, 1),
                     measure("dask, 2 workers x 1 CPU", folders["dask_2x1"], size, 2)]
            reference = open(os.path.join(folders["in_process"], "episodes.csv"), "rb").read()
            for run, folder in zip(three, folders.values()):
                run["size"] = size_name
                run["episodes_csv_identical_to_in_process"] = open(os.path.join(folder, "episodes.csv"),
                                                                   "rb").read() == reference
        runs += three
        summaries[size_name] = speed_summary(*three)
    summary = {**summaries["fig2"], "compile_bound": summaries["compile-bound"]}
    atomic_write_json(args.out, manifest(
        config={"sweep_argv": {k: sweep_argv(v) for k, v in SIZES.items()}, "sizes": SIZES, "programs": 4,
                "cpus": os.cpu_count()},
        seeds=[0, 1], wall_time_s=time.time() - t0, runs=runs, summary=summary,
        note="the goals are read at Fig. 2's program size; see each run's load average"))
    print(json.dumps(summary, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
