"""Experiments: sweeps, the paper's figures, the study, the verdict and benchmarks.

Importing this package, before JAX starts its backend, makes XLA compile for the CPU portably
(experiments.common.portable_compile): without FMA, so a number does not depend on which x86 CPU ran
it nor on how a sweep was cut into programs (docs/reproducing.md)."""

from experiments.common.portable_compile import use_portable_compile

use_portable_compile()
