"""What a training process runs with that can matter to its speed or its numbers: its CPUs and
its XLA flags (read by the cluster engine on the driver and on every worker)."""

from __future__ import annotations

import os


def process_cpus() -> list:
    """The CPUs this process may run on (all of them where affinity is not supported)."""
    if hasattr(os, "sched_getaffinity"):
        return sorted(os.sched_getaffinity(0))
    return list(range(os.cpu_count() or 1))


def xla_flags() -> list:
    """This process's XLA_FLAGS as a sorted set: they can change what a program computes, so a
    worker must run with the driver's (a --quick driver adds its own: start the workers with them)."""
    return sorted(set(os.environ.get("XLA_FLAGS", "").split()))
