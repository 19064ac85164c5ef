"""How every experiment compiles and runs on the CPU, set before JAX starts, so that a number
depends on the code, the config and the seed, not on the machine.

Two machine facts used to reach the numbers:
- The instruction set. XLA lets LLVM merge a multiply and an add into one fused multiply-add
  (FMA); which pairs merge depends on the CPU and on how XLA fused the program, so a number
  changed with the machine and with the batch a run shared. Capping the instruction set at AVX
  (no FMA) makes every multiply and add round on its own (`make bench-compile`).
- The size of XLA's CPU thread pool. XLA hands reductions to YNNPACK (`__ynn_fusion` in the
  optimised HLO), which cuts a reduction into one piece per pool thread, so the summation order
  followed the pool's size, and XLA sizes the pool by the CPUs the process may use. A sweep on
  1 CPU differed from the same sweep on 2 from its 2nd episode. XLA's CPU client reads the pool
  size from the environment variable NPROC when it starts (`DefaultThreadPoolSize`); fixing it
  at XLA_POOL_THREADS on every machine makes the pieces, and so the bytes, the same under any
  affinity mask or CPU count (tests/test_portable_compile.py). Two threads keep the numbers that
  2-core machines made before the pool was fixed. A larger machine gets its speed from programs
  side by side (--jobs, cluster workers), not from a wider pool.

HTRON_NATIVE_CPU=1 keeps XLA's native instruction set and pool (faster on some machines; numbers
then depend on the machine and the split). Imports no JAX: it must run before JAX's backend starts."""

from __future__ import annotations

import os
import sys

PORTABLE_XLA_FLAG = "--xla_cpu_max_isa=AVX"
POOL_ENV = "NPROC"  # read once by XLA's CPU client when JAX's backend starts
XLA_POOL_THREADS = 2
NATIVE_ENV = "HTRON_NATIVE_CPU"


def wanted() -> bool:
    return os.environ.get(NATIVE_ENV, "") in ("", "0")


def pool_threads():
    """The XLA CPU pool size this process asked for (None: XLA's own choice, the CPU count)."""
    value = os.environ.get(POOL_ENV, "")
    return int(value) if value.isdigit() else None


def use_portable_compile() -> str:
    """Add PORTABLE_XLA_FLAG to XLA_FLAGS (unless HTRON_NATIVE_CPU=1 or an --xla_cpu_max_isa is
    already given) and fix XLA's thread pool at XLA_POOL_THREADS. Raises when JAX's backend has
    already started otherwise: the settings would silently not apply, and the numbers would not
    be the portable ones."""
    flags = os.environ.get("XLA_FLAGS", "")
    if not wanted():
        return flags
    needs_flag = "--xla_cpu_max_isa" not in flags
    needs_pool = os.environ.get(POOL_ENV) != str(XLA_POOL_THREADS)
    if not (needs_flag or needs_pool):
        return flags
    bridge = sys.modules.get("jax._src.xla_bridge")
    if bridge is not None and bridge.backends_are_initialized():
        raise RuntimeError(f"import experiments before JAX starts its backend: XLA_FLAGS needs {PORTABLE_XLA_FLAG} "
                           f"and {POOL_ENV}={XLA_POOL_THREADS} (or set {NATIVE_ENV}=1 to compile natively)")
    if needs_flag:
        os.environ["XLA_FLAGS"] = f"{flags} {PORTABLE_XLA_FLAG}".strip()
    os.environ[POOL_ENV] = str(XLA_POOL_THREADS)
    return os.environ["XLA_FLAGS"]
