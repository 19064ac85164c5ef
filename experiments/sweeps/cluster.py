"""Where training programs run: as tasks on a Dask distributed cluster (`--scheduler ADDRESS` or
$DASK_SCHEDULER_ADDRESS); else in threads of this process (experiments/sweeps/thread_pool.py, the
default), or, with HTRON_ENGINE=processes or pinned-processes, on a private cluster of local
worker processes, one per program slot. Threads are the default: they were the fastest on
Fig. 2 on 2 cores (results/bench/fig2_speed.json). Where programs run changes no number.

A cluster task trains one program from its checkpoint (runner.train_in_chunks) and returns its
SweepResults; the driver writes every output exactly as in-process, so the files are the same
bytes. A task is idempotent: a worker that dies mid-task loses nothing but its current chunk, and
the scheduler reruns the task elsewhere, which resumes from the last (atomically written)
checkpoint. The checkpoint folder must be one every worker sees (a shared filesystem). Every
thread of a worker process (XLA's pool, the C physics threads) runs on the CPUs that worker was
given (experiments/sweeps/cluster_worker.py). Every manifest records the engine, its resources
and each task's worker.
"""

from __future__ import annotations

import hashlib
import os
import sys
import threading
import time
import uuid
from typing import Callable, Optional

from experiments.common.portable_compile import pool_threads
from experiments.sweeps import process, runner, thread_pool  # modules: their functions are read at each call
from experiments.sweeps.progress import ProgramLog

ADDRESS_ENV = "DASK_SCHEDULER_ADDRESS"  # Dask's own name for it (dask.config's scheduler-address)
ENGINE_ENV = "HTRON_ENGINE"  # how programs run without a scheduler (local_engine)
ENGINES = ("threads", "processes", "pinned-processes")
CONNECT_TIMEOUT = "30s"


def scheduler_address(explicit: Optional[str] = None) -> Optional[str]:
    """The scheduler to use: `explicit`, else $DASK_SCHEDULER_ADDRESS, else None (in-process)."""
    return explicit or os.environ.get(ADDRESS_ENV) or None


def local_engine(tasks, jobs: int) -> str:
    """How programs run without a scheduler: $HTRON_ENGINE, default "threads"; "processes" (local
    worker processes sharing every CPU) or "pinned-processes" (each confined to its own CPUs)
    where they can run: two programs or more at once, each with a picklable job, and `distributed`
    installed (else threads)."""
    choice = os.environ.get(ENGINE_ENV, "").strip() or "threads"
    if choice not in ENGINES:
        raise ValueError(f"{ENGINE_ENV} must be one of {ENGINES}, got {choice!r}")
    if choice == "threads" or min(jobs, len(tasks)) < 2 or any(t.job is None for t in tasks):
        return "threads"
    try:
        import distributed  # noqa: F401  (the [cluster] extra; `make` installs it)
    except ImportError:
        return "threads"
    return choice


def run_programs(tasks, jobs: int, scheduler: Optional[str] = None, engine_fn: Optional[Callable] = None) -> list:
    """Results of thread_pool Tasks in their order: on the cluster at `scheduler` (see
    scheduler_address), else `jobs` at a time in local worker processes or threads (local_engine).
    Either way `engine_fn(record)` (when given) gets the run's record (engine, resources, workers),
    for the caller's manifest (provenance.manifest(..., engine=records)); nothing is kept here.
    """
    thread_pool.check_jobs(jobs)
    report = engine_fn or (lambda record: None)
    address = scheduler_address(scheduler)
    engine = local_engine(tasks, jobs) if address is None else None
    if engine in ("processes", "pinned-processes"):
        results, record = run_on_local_processes(tasks, jobs, pin=engine == "pinned-processes")
        report(record)
        return results
    if address is None:
        t0, compiled = time.time(), process.compile_seconds()
        results = thread_pool.run_in_threads(tasks, jobs)
        report({"engine": "in-process", "jobs": jobs, "cpus": len(process.process_cpus()),
                "programs": [t.name for t in tasks], "started_at": round(t0, 3),
                "ended_at": round(time.time(), 3),
                "compile": process.compile_seconds_since(compiled)})
        return results
    results, record = run_on_cluster(tasks, address)
    report(record)
    return results


def run_on_local_processes(tasks, jobs: int, pin: bool = False):
    """run_on_cluster on a private LocalCluster bound to 127.0.0.1: min(jobs, tasks) worker
    processes of cpu_count // jobs task slots each (`pin`: each confined to its own CPUs by
    PinCpus, else sharing them all, so the last program running uses every CPU), no memory limit
    (a worker is never paused or killed for its size), closed when the tasks end."""
    import logging

    from distributed import LocalCluster

    cpus = len(process.process_cpus())
    workers = min(jobs, len(tasks))
    t0 = time.time()
    with LocalCluster(host="127.0.0.1", processes=True, n_workers=workers, threads_per_worker=max(1, cpus // jobs),
                      dashboard_address=None, memory_limit=0, silence_logs=logging.ERROR) as cluster:
        started = time.time()
        results, record = run_on_cluster(tasks, cluster.scheduler_address, pin=pin)
    record.update(engine="local pinned processes" if pin else "local processes", scheduler="local (127.0.0.1)",
                  jobs=jobs, cpus=cpus, programs=[t.name for t in tasks], cluster_start_s=round(started - t0, 2),
                  started_at=round(t0, 3), ended_at=round(time.time(), 3))
    return results, record


def checked_job(task) -> tuple:
    """`task.job` validated on the driver, before anything is submitted: a bad config fails here,
    naming its field (RunSpec.validate; joint_task ran joint.check_joint), and is never retried.
    The checkpoint folder is made absolute: a worker started elsewhere has another working directory."""
    if task.job is None:
        raise ValueError(f"program {task.name!r} has no job description and cannot run on a cluster")
    kind, specs, checkpoint_dir = task.job
    if kind not in ("joint", "sweep"):
        raise ValueError(f"program {task.name!r}: unknown job kind {kind!r}")
    specs = tuple(spec.validate() for spec in specs)
    return kind, specs, os.path.abspath(checkpoint_dir) if checkpoint_dir else None


def task_key(name: str, specs) -> str:
    """The task's Dask key: the same program gets the same key (two drivers share one task)."""
    return f"train-{hashlib.sha256('|'.join(s.key() for s in specs).encode()).hexdigest()[:16]}-{name[:60]}"


def run_on_cluster(tasks, address: str, pin: bool = True):
    """(results in the tasks' order, the run's record) of every task trained on the cluster at
    `address`. Submitted longest first (the tasks' order); the first failure cancels the rest."""
    # distributed is optional (the [cluster] extra), and cluster_worker imports it: both only here
    from distributed import Client, as_completed
    from tqdm import tqdm

    from experiments.sweeps.cluster_worker import PinCpus, train_program

    jobs = [checked_job(t) for t in tasks]
    code = runner.code_fingerprint()
    t0 = time.time()
    with Client(address, timeout=CONNECT_TIMEOUT) as client:
        connected = time.time()
        resources = cluster_resources(client)
        if not resources["workers"]:
            raise RuntimeError(f"the Dask cluster at {address} has no workers")
        client.register_plugin(PinCpus(pin), name="htron-pin-cpus")  # before any task starts JAX on a worker
        bar = tqdm(total=sum(t.num_updates * t.episodes_per_update for t in tasks), unit="ep", file=sys.stderr,
                   dynamic_ncols=True, desc=f"dask ({resources['workers']} workers)")
        topic, shown, lock = f"htron-progress-{uuid.uuid4().hex}", {}, threading.Lock()
        per_update = {t.name: t.episodes_per_update for t in tasks}

        def show(name, done_updates):  # the bar's units of `name` not shown yet
            with lock:
                if done_updates > shown.get(name, 0):  # a rerun task reports from its checkpoint on
                    bar.update((done_updates - shown.get(name, 0)) * per_update[name])
                    shown[name] = done_updates

        # each task reports its updates after every chunk (cluster_worker.train_program)
        client.subscribe_topic(topic, lambda event: show(event[1]["program"], event[1]["done"]))
        submitted = time.time()
        futures = [client.submit(train_program, *job, code, process.xla_flags(), pool_threads(), topic, t.name,
                                 key=task_key(t.name, job[1]), pure=False, retries=0, priority=len(tasks) - i)
                   for i, (t, job) in enumerate(zip(tasks, jobs))]
        name_of = {f.key: t.name for f, t in zip(futures, tasks)}
        updates = {f.key: t.num_updates for f, t in zip(futures, tasks)}
        log = ProgramLog(tasks, resources["threads"], write=lambda line: tqdm.write(line, file=sys.stderr))
        done = {}
        try:
            for future in as_completed(futures):
                done[future.key] = future.result()  # re-raises the task's error (a config error names its field)
                show(name_of[future.key], updates[future.key])  # restored from a checkpoint: no report came
                bar.set_postfix_str(name_of[future.key][:40])
                runs = done[future.key][0]  # a run restored whole from its checkpoint trained nothing now
                loaded = all(r.resumed_from >= r.spec.num_updates for r in runs)
                log.finished(name_of[future.key], 0.0 if loaded else max((r.wall_time_s for r in runs), default=0.0))
        except BaseException:
            client.cancel(futures)
            raise
        finally:
            bar.close()
    outputs = [done[f.key] for f in futures]
    record = {"engine": "dask", "scheduler": address, **resources, "wall_s": round(time.time() - t0, 2),
              "started_at": round(t0, 3), "connected_at": round(connected, 3), "submitted_at": round(submitted, 3),
              "ended_at": round(time.time(), 3),
              "tasks": {t.name: where for t, (_, where) in zip(tasks, outputs)}}
    return [results for results, _ in outputs], record


def cluster_resources(client) -> dict:
    """Workers, threads (task slots) and memory of the cluster, as its scheduler reports them."""
    workers = client.scheduler_info(n_workers=-1)["workers"]
    return {"workers": len(workers), "threads": sum(w["nthreads"] for w in workers.values()),
            "memory_bytes": sum(int(w.get("memory_limit") or 0) for w in workers.values())}
