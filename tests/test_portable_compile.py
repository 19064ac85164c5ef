"""experiments/common/portable_compile.py: importing `experiments` sets the portable XLA flag
before JAX starts, whatever was imported first; it refuses to run when JAX started without it.
Each case is a fresh interpreter: XLA reads its flags once per process."""

from __future__ import annotations

import os
import subprocess
import sys

from experiments.common.portable_compile import NATIVE_ENV, PORTABLE_XLA_FLAG

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def python(code, **env):
    base = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", NATIVE_ENV)}
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env={**base, "PYTHONPATH": ROOT, **env},
                         capture_output=True, text=True, timeout=120)
    return out.returncode, out.stdout.strip().splitlines()[-1:] or [""], out.stderr


def test_importing_the_packages_starts_no_jax_backend():
    """So `import htron_jax` (or envs) before `import experiments` still gets the portable compile."""
    code = ("import htron_jax, envs, experiments.sweeps.runner, experiments.paper.settings\n"
            "from jax._src import xla_bridge; print(xla_bridge.backends_are_initialized())")
    rc, last, err = python(code)
    assert rc == 0, err[-2000:]
    assert last == ["False"]


def test_importing_experiments_adds_the_flag_unless_told_not_to():
    show = "import htron_jax, experiments, os; print(os.environ.get('XLA_FLAGS', ''))"
    assert python(show)[1] == [PORTABLE_XLA_FLAG]
    assert python(show, XLA_FLAGS="--xla_cpu_enable_fast_min_max=false")[1] == [
        f"--xla_cpu_enable_fast_min_max=false {PORTABLE_XLA_FLAG}"]
    assert python(show, XLA_FLAGS="--xla_cpu_max_isa=SSE4_2")[1] == ["--xla_cpu_max_isa=SSE4_2"]  # the user's own cap
    assert python(show, **{NATIVE_ENV: "1"})[1] == [""]


def test_importing_experiments_after_jax_started_without_the_flag_fails_naming_it():
    rc, _, err = python("import jax; jax.numpy.ones(1).block_until_ready(); import experiments")
    assert rc != 0 and PORTABLE_XLA_FLAG in err and NATIVE_ENV in err
