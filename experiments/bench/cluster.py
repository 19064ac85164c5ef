"""The Dask cluster engine against the in-process one, side by side (`make bench-cluster`).

    python -m experiments.bench.cluster [--updates 20] [--out results/bench/cluster.json]

One sweep of 4 equal programs (HTRON on goal reaching, 2 seeds, 100-step episodes, one program
per start heading), each run from scratch (fresh checkpoints) as `python -m experiments.sweeps`:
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

from experiments.common import provenance  # noqa: F401  (records the commit at process start)

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

from experiments.common.provenance import add_allow_dirty_argument, refuse_dirty_tree

ARGV = ["--methods", "htron", "--scenarios", "goal", "--preset", "literal", "--seeds", "0-1",
        "--env", "start_yaw=0,0.5,1,1.5", "episode_length=100", "--chunk", "10", "--jobs", "2"]
GOALS = {"speedup_2_workers_min": 1.8, "overhead_vs_in_process_max": 0.10}


def run_sweep(folder, updates, scheduler=None, timeout_s=900):
    """(wall seconds, the run's manifest) of the bench sweep written to `folder`."""
    argv = [sys.executable, "-m", "experiments.sweeps", *ARGV, "--updates", str(updates), "--out", folder,
            "--checkpoints", os.path.join(folder, "checkpoints")]
    if scheduler:
        argv += ["--scheduler", scheduler]
    env = {k: v for k, v in os.environ.items() if k != "DASK_SCHEDULER_ADDRESS"}
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, timeout=timeout_s, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    return wall, json.load(open(os.path.join(folder, "manifest.json")))


def measure(name, folder, updates, n_workers=None):
    """One run's record: wall, load before and after, the engine's record from its manifest."""
    from distributed import LocalCluster

    load_before = list(os.getloadavg())
    record = {"name": name, "loadavg_before": load_before, "cluster_start_s": None}
    if n_workers is None:
        wall, man = run_sweep(folder, updates)
    else:
        t0 = time.perf_counter()
        with LocalCluster(host="127.0.0.1", processes=True, n_workers=n_workers, threads_per_worker=1,
                          dashboard_address=None) as cluster:
            record["cluster_start_s"] = round(time.perf_counter() - t0, 2)
            wall, man = run_sweep(folder, updates, cluster.scheduler_address)
    record.update(wall_s=round(wall, 2), loadavg_after=list(os.getloadavg()), engine=man.get("engine"),
                  train_wall_time_s=man["train_wall_time_s"])
    print(f"{name}: {wall:.1f} s (load {load_before[0]:.1f} -> {record['loadavg_after'][0]:.1f})", flush=True)
    return record


def main(argv=None):
    from experiments.common.provenance import atomic_write_json, manifest

    p = argparse.ArgumentParser(prog="python -m experiments.bench.cluster", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--updates", type=int, default=20, help="policy updates per program (default 20)")
    p.add_argument("--out", default=os.path.join("results", "bench", "cluster.json"))
    args = add_allow_dirty_argument(p).parse_args(argv)
    if args.updates < 1:
        p.error(f"--updates must be >= 1, got {args.updates}")
    refuse_dirty_tree(args.allow_dirty, args.out)
    t0 = time.time()
    with tempfile.TemporaryDirectory(prefix="bench-cluster-") as tmp:
        folders = {k: os.path.join(tmp, k) for k in ("in_process", "dask_1x1", "dask_2x1")}
        runs = [measure("in-process, 2 CPUs, --jobs 2", folders["in_process"], args.updates),
                measure("dask, 1 worker x 1 CPU", folders["dask_1x1"], args.updates, 1),
                measure("dask, 2 workers x 1 CPU", folders["dask_2x1"], args.updates, 2)]
        reference = open(os.path.join(folders["in_process"], "episodes.csv"), "rb").read()
        for run, folder in zip(runs, folders.values()):
            run["episodes_csv_identical_to_in_process"] = open(os.path.join(folder, "episodes.csv"), "rb").read() == reference
    inproc, one, two = (r["wall_s"] for r in runs)
    speedup, overhead = one / two, two / inproc - 1
    summary = {"speedup_2_workers": round(speedup, 3), "overhead_vs_in_process": round(overhead, 3),
               "goals": GOALS, "speedup_goal_met": speedup >= GOALS["speedup_2_workers_min"],
               "overhead_goal_met": overhead <= GOALS["overhead_vs_in_process_max"],
               "all_bytes_identical": all(r["episodes_csv_identical_to_in_process"] for r in runs)}
    atomic_write_json(args.out, manifest(
        config={"sweep_argv": ARGV, "updates": args.updates, "programs": 4, "cpus": os.cpu_count()},
        seeds=[0, 1], wall_time_s=time.time() - t0, runs=runs, summary=summary,
        note="one run on a machine shared with other jobs: see each run's load average"))
    print(json.dumps(summary, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
