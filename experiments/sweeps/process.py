"""What a training process runs with that can matter to its speed or its numbers: its CPUs and
its XLA flags (read by the cluster engine on the driver and on every worker)."""

from __future__ import annotations

import os
import threading


def process_cpus() -> list:
    """The CPUs this process may run on (all of them where affinity is not supported)."""
    if hasattr(os, "sched_getaffinity"):
        return sorted(os.sched_getaffinity(0))
    return list(range(os.cpu_count() or 1))


def xla_flags() -> list:
    """This process's XLA_FLAGS as a sorted set: they can change what a program computes, so a
    worker must run with the driver's (a --quick driver adds its own: start the workers with them)."""
    return sorted(set(os.environ.get("XLA_FLAGS", "").split()))


# JAX's own timing events of a compile: tracing to a jaxpr, lowering to MLIR, XLA's backend compile.
COMPILE_EVENTS = {"/jax/core/compile/jaxpr_trace_duration": "trace_s",
                  "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower_s",
                  "/jax/core/compile/backend_compile_duration": "backend_compile_s"}
_compile_seconds = {name: 0.0 for name in COMPILE_EVENTS.values()}  # this process's, since the clock started
_clock_lock = threading.Lock()
_listening = []  # [True] once the listener is registered (JAX has no way to ask)


def _on_duration(event, duration, **_):
    name = COMPILE_EVENTS.get(event)
    if name is not None:
        with _clock_lock:
            _compile_seconds[name] += duration


def compile_seconds() -> dict:
    """Seconds this process has spent compiling, by phase (summed over threads), since the first call:
    where a program's time goes (`make bench-cluster`). Reads JAX's monitoring events; one listener
    per process (JAX keeps its listeners process-wide), installed on the first call."""
    import jax

    with _clock_lock:
        if not _listening:
            jax.monitoring.register_event_duration_secs_listener(_on_duration)
            _listening.append(True)
        return {k: round(v, 3) for k, v in _compile_seconds.items()}


def compile_seconds_since(before: dict) -> dict:
    """The compile seconds by phase spent since `before` (an earlier compile_seconds())."""
    return {k: round(v - before[k], 2) for k, v in compile_seconds().items()}
