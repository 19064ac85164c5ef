"""The XLA CPU flag every experiment compiles with, set before JAX reads XLA_FLAGS.

XLA lets LLVM merge a multiply and an add into one fused multiply-add (FMA). Which pairs merge
depends on the CPU's instruction set and on how XLA fused the program, so a number changed
with the machine, and with the batch a run shared (the obstacle lidar, the joint programs).
Capping the instruction set at AVX (256-bit vectors, no FMA) removes both: every multiply and
add rounds on its own. Measured side by side in `make bench-compile`. HTRON_NATIVE_CPU=1 keeps
XLA's native choice (faster on some CPUs; numbers then depend on the machine and the split).
Imports no JAX: it must run before JAX's backend starts."""

from __future__ import annotations

import os
import sys

PORTABLE_XLA_FLAG = "--xla_cpu_max_isa=AVX"
NATIVE_ENV = "HTRON_NATIVE_CPU"


def wanted() -> bool:
    return os.environ.get(NATIVE_ENV, "") in ("", "0")


def use_portable_compile() -> str:
    """Add PORTABLE_XLA_FLAG to XLA_FLAGS (unless HTRON_NATIVE_CPU=1 or an --xla_cpu_max_isa is
    already given). Raises when JAX's backend has already started without it: the flag would
    silently not apply, and the numbers would not be the portable ones."""
    flags = os.environ.get("XLA_FLAGS", "")
    if not wanted() or "--xla_cpu_max_isa" in flags:
        return flags
    bridge = sys.modules.get("jax._src.xla_bridge")
    if bridge is not None and bridge.backends_are_initialized():
        raise RuntimeError(f"import experiments before JAX starts its backend: XLA_FLAGS needs {PORTABLE_XLA_FLAG} "
                           f"(or set {NATIVE_ENV}=1 to compile natively)")
    os.environ["XLA_FLAGS"] = f"{flags} {PORTABLE_XLA_FLAG}".strip()
    return os.environ["XLA_FLAGS"]
