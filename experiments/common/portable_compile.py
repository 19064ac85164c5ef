"""How every experiment compiles and runs on the CPU, set before JAX starts, so that a number
depends on the code, the config and the seed, not on the machine.

Three machine facts used to reach the numbers:
- The instruction set of XLA's code. XLA lets LLVM merge a multiply and an add into one fused
  multiply-add (FMA); which pairs merge depends on the CPU and on how XLA fused the program, so a
  number changed with the machine and with the batch a run shared. Capping the instruction set at
  AVX (no FMA) makes every multiply and add round on its own (`make bench-compile`).
- YNNPACK. XLA hands reductions (and some dots) to the YNNPACK library (`__ynn_fusion` in the
  optimised HLO), which (like XNNPACK) picks its kernels by the CPU it finds at run time, past the cap:
  the six methods' full-size goal program on an AVX-512 CPU differed from the committed run of an
  AVX2 CPU from the 4th episode. `--xla_cpu_experimental_ynn_fusion_type=` (an empty list) keeps
  every op in XLA's own code, under the cap; the goal program then took 78 s against 75 s here.
- The size of XLA's CPU thread pool. YNNPACK cut a reduction into one piece per pool thread, so
  the summation order followed the pool's size, which XLA takes from the CPUs the process may use:
  a sweep on 1 CPU differed from the same sweep on 2 from its 2nd episode. XLA's CPU client reads
  the pool size from the environment variable NPROC when it starts (`DefaultThreadPoolSize`), and
  Eigen's threaded kernels split by it too, so it is fixed at XLA_POOL_THREADS on every machine
  (tests/test_portable_compile.py: the same bytes under a 1-CPU and a 2-CPU affinity mask). A
  larger machine gets its speed from programs side by side (--jobs, cluster workers), not from a
  wider pool.

HTRON_NATIVE_CPU=1 keeps XLA's native instruction set and pool (faster on some machines; numbers
then depend on the machine and the split). Imports no JAX: it must run before JAX's backend starts."""

from __future__ import annotations

import os
import sys

ISA_FLAG = "--xla_cpu_max_isa=AVX"
NO_YNN_FLAG = "--xla_cpu_experimental_ynn_fusion_type="
PORTABLE_XLA_FLAGS = (ISA_FLAG, NO_YNN_FLAG)
POOL_ENV = "NPROC"  # read once by XLA's CPU client when JAX's backend starts
XLA_POOL_THREADS = 2
NATIVE_ENV = "HTRON_NATIVE_CPU"


def wanted() -> bool:
    return os.environ.get(NATIVE_ENV, "") in ("", "0")


def pool_threads():
    """The XLA CPU pool size this process asked for (None: XLA's own choice, the CPU count)."""
    value = os.environ.get(POOL_ENV, "")
    return int(value) if value.isdigit() else None


def missing_flags(flags: str) -> list:
    """The portable flags `flags` lacks (a flag of the same name with another value counts as
    given: the user's own choice, e.g. another --xla_cpu_max_isa)."""
    given = {f.split("=", 1)[0] for f in flags.split()}
    return [f for f in PORTABLE_XLA_FLAGS if f.split("=", 1)[0] not in given]


def compile_kind(flags: str) -> str:
    """"portable" when XLA_FLAGS `flags` hold every portable flag as set here, else "native"."""
    return "portable" if all(f in flags.split() for f in PORTABLE_XLA_FLAGS) else "native"


def use_portable_compile() -> str:
    """Add the PORTABLE_XLA_FLAGS that XLA_FLAGS lacks (unless HTRON_NATIVE_CPU=1) and fix XLA's
    thread pool at XLA_POOL_THREADS. Raises when JAX's backend has already started otherwise: the
    settings would silently not apply, and the numbers would not be the portable ones."""
    flags = os.environ.get("XLA_FLAGS", "")
    if not wanted():
        return flags
    missing = missing_flags(flags)
    needs_pool = os.environ.get(POOL_ENV) != str(XLA_POOL_THREADS)
    if not (missing or needs_pool):
        return flags
    bridge = sys.modules.get("jax._src.xla_bridge")
    if bridge is not None and bridge.backends_are_initialized():
        raise RuntimeError(f"import experiments before JAX starts its backend: XLA_FLAGS needs {' '.join(PORTABLE_XLA_FLAGS)} "
                           f"and {POOL_ENV}={XLA_POOL_THREADS} (or set {NATIVE_ENV}=1 to compile natively)")
    os.environ["XLA_FLAGS"] = " ".join([flags, *missing]).strip()
    os.environ[POOL_ENV] = str(XLA_POOL_THREADS)
    return os.environ["XLA_FLAGS"]
