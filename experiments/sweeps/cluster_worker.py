"""What a Dask worker runs for experiments/sweeps/cluster.py: the task that trains one program,
and the plugin that gives each worker process its own CPUs. Module-level, so both pickle."""

from __future__ import annotations

import os
import socket
import sys
import time
from typing import Optional

from distributed import WorkerPlugin, get_worker

from experiments.common.portable_compile import pool_threads
from experiments.sweeps.process import compile_seconds, compile_seconds_since, process_cpus, xla_flags


def train_program(kind: str, specs: tuple, checkpoint_dir: Optional[str], code: str, driver_xla_flags: list,
                  driver_pool_threads: Optional[int] = None, progress_topic: Optional[str] = None,
                  program: str = ""):
    """(SweepResults of one program, where it ran): the cluster task. Trains `specs` (a joint
    program, or one spec alone) from `checkpoint_dir`'s checkpoint; pure given the code, the
    XLA flags and XLA's pool size, which must be the driver's (`code`, its fingerprint;
    `driver_xla_flags`; `driver_pool_threads`), or the numbers could differ. After every chunk it
    logs {"program", "done"} (updates done) to the event topic `progress_topic`, for the driver's bar."""
    # Imported here, not at the top: a worker imports this module to unpickle PinCpus, and the
    # training code (JAX, MuJoCo, numpy) is loaded only once the plugin has pinned its CPUs.
    from experiments.sweeps.joint import run_joint_sweep
    from experiments.sweeps.runner import code_fingerprint, run_sweep

    if code_fingerprint() != code:
        raise RuntimeError(f"worker {socket.gethostname()} runs other code than the driver (fingerprint "
                           f"{code_fingerprint()} != {code}): start workers from the same checkout")
    if xla_flags() != driver_xla_flags:
        raise RuntimeError(f"worker {socket.gethostname()} has XLA_FLAGS {xla_flags()}, the driver "
                           f"{driver_xla_flags}: start the workers with the driver's XLA_FLAGS")
    if pool_threads() != driver_pool_threads:
        raise RuntimeError(f"worker {socket.gethostname()} sizes XLA's thread pool {pool_threads()}, the driver "
                           f"{driver_pool_threads} (experiments/common/portable_compile.py): start both the same way")
    cpus = process_cpus()  # PinCpus confined the process when the worker joined
    t0, compiled = time.time(), compile_seconds()
    progress = None
    if progress_topic:
        worker = get_worker()

        def progress(done, total, steps_per_s):
            worker.log_event(progress_topic, {"program": program, "done": int(done)})
    if kind == "joint":
        results = run_joint_sweep(specs, checkpoint_dir, progress=progress, physics_threads=len(cpus))
    else:
        results = [run_sweep(specs[0], checkpoint_dir, progress=progress, physics_threads=len(cpus))]
    spent = compile_seconds_since(compiled)
    return results, {**worker_record(cpus, time.time() - t0), **PINNED, "started_at": round(t0, 3),
                     "ended_at": round(time.time(), 3), "compile": spent,
                     "train_s": round(max(r.wall_time_s for r in results), 2)}


# What claim_cpus did in this worker process: recorded with every task it runs.
PINNED = {"pinned": False, "jax_started_before_pinning": None, "xla_pool_cpus": None, "jax_start_s": None}


class PinCpus(WorkerPlugin):
    """Registered by the driver on every worker, present and future (a restarted one too): runs
    claim_cpus when the worker joins, before any task runs there (pin=False: JAX starts, nothing
    is confined; the local engine's unpinned workers share every CPU)."""

    def __init__(self, pin: bool = True):
        self.pin = pin

    def setup(self, worker):
        claim_cpus(worker, self.pin)


def claim_cpus(worker, pin: bool = True) -> list:
    """Confine this worker process, every thread of it, to the CPUs its worker was given; returns them.

    A worker named by an integer i with n threads (a LocalCluster's, or `dask worker --name i`)
    takes CPUs [i n, (i + 1) n) of the affinity it started with; any other keeps that affinity
    (SLURM's cgroup, `taskset`). JAX's backend starts first; its thread pool has the fixed size
    of experiments/common/portable_compile.py whatever the CPUs (the numbers depend on that size,
    not on the CPUs), and its threads then share the worker's CPUs."""
    import jax

    jax_module = sys.modules.get("jax._src.xla_bridge")
    PINNED["jax_started_before_pinning"] = bool(jax_module and jax_module.backends_are_initialized())
    t0 = time.time()
    jax.devices()  # start the backend (its thread pool has its fixed size)
    compile_seconds()  # start the compile clock before any task compiles
    PINNED["jax_start_s"] = round(time.time() - t0, 3)
    mine = process_cpus()
    n = worker.state.nthreads
    if pin and hasattr(os, "sched_setaffinity") and len(mine) > n and str(worker.name).isdigit():
        start = (int(worker.name) * n) % len(mine)
        cpus = (mine + mine)[start:start + n]
        for tid in os.listdir("/proc/self/task"):  # every thread of the process, not just this one
            try:
                os.sched_setaffinity(int(tid), cpus)
            except OSError:  # a thread that ended meanwhile
                pass
        PINNED["pinned"] = True
    PINNED["xla_pool_cpus"] = pool_threads() or len(mine)
    return process_cpus()


def worker_record(cpus, wall_s: float) -> dict:
    """Where a task ran: its worker, host, pid, CPUs, the process's thread count and its wall time."""
    threads = len(os.listdir("/proc/self/task")) if os.path.isdir("/proc/self/task") else None
    return {"worker": get_worker().address, "host": socket.gethostname(), "pid": os.getpid(), "cpus": list(cpus),
            "process_threads": threads, "wall_s": round(wall_s, 2)}
