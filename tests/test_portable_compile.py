"""experiments/common/portable_compile.py: importing `experiments` sets the portable XLA flag and
XLA's fixed pool size before JAX starts, whatever was imported first; it refuses to run when JAX
started without them. Under them a reduction, and a whole sweep (slow), gives the same bytes under a
1-CPU and a 2-CPU affinity mask. Each case is a fresh interpreter: XLA reads its settings once."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from experiments.common.portable_compile import NATIVE_ENV, POOL_ENV, PORTABLE_XLA_FLAGS, XLA_POOL_THREADS

PORTABLE = " ".join(PORTABLE_XLA_FLAGS)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TWO_CPUS = hasattr(os, "sched_getaffinity") and len(os.sched_getaffinity(0)) >= 2
needs_two_cpus = pytest.mark.skipif(not TWO_CPUS, reason="needs 2 CPUs in this process's affinity mask")


def python(code, **env):
    base = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", NATIVE_ENV, POOL_ENV)}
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
    assert python(show)[1] == [PORTABLE]
    assert python(show, XLA_FLAGS="--xla_cpu_enable_fast_min_max=false")[1] == [
        f"--xla_cpu_enable_fast_min_max=false {PORTABLE}"]
    assert python(show, XLA_FLAGS="--xla_cpu_max_isa=SSE4_2")[1] == [  # the user's own cap
        f"--xla_cpu_max_isa=SSE4_2 {PORTABLE_XLA_FLAGS[1]}"]
    assert python(show, **{NATIVE_ENV: "1"})[1] == [""]


def test_importing_experiments_fixes_the_pool_size_whatever_was_set():
    show = f"import experiments, os; print(os.environ.get('{POOL_ENV}'))"
    assert python(show)[1] == [str(XLA_POOL_THREADS)]
    assert python(show, **{POOL_ENV: "7"})[1] == [str(XLA_POOL_THREADS)]
    assert python(show, **{NATIVE_ENV: "1"})[1] == ["None"]


# A column sum of a 64 x 4096 matrix: XLA hands it to YNNPACK, which cuts it by the pool's size.
REDUCTION = """import os, sys, hashlib
os.sched_setaffinity(0, {cpus})
import experiments, jax, numpy as np
a = jax.random.normal(jax.random.PRNGKey(0), (64, 4096))
print(hashlib.sha256(np.asarray(jax.jit(lambda m: m.sum(0))(a)).tobytes()).hexdigest())"""


def reduction_digest(cpus, **env):
    rc, last, err = python(REDUCTION.format(cpus=sorted(cpus)), **env)
    assert rc == 0, err[-2000:]
    return last[0]


@needs_two_cpus
def test_a_reduction_gives_the_same_bytes_on_one_cpu_and_on_two():
    one, two = sorted(os.sched_getaffinity(0))[:2]
    assert reduction_digest({one}) == reduction_digest({one, two})
    # the control: with XLA's own pool (one thread a CPU) the same sum differs, so the probe can tell
    assert reduction_digest({one}, **{NATIVE_ENV: "1"}) != reduction_digest({one, two}, **{NATIVE_ENV: "1"})


@pytest.mark.slow
@needs_two_cpus
def test_an_obstacle_sweep_with_sac_gives_the_same_bytes_on_one_cpu_and_on_two(tmp_path):
    """The sweep CLI, obstacle scene, HTRON + PPO + SAC in one joint program, 2 seeds: the two
    processes run side by side, one under a 1-CPU mask and one under a 2-CPU mask."""
    one, two = sorted(os.sched_getaffinity(0))[:2]
    argv = ["--methods", "htron", "ppo", "sac", "--scenarios", "obstacles", "--seeds", "0-1",
            "--env", "episode_length=32", "--updates", "4", "--chunk", "4", "--jobs", "1",
            "--algo", "min_replay=64", "batch_size=32", "--eval-episodes", "4"]
    base = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", NATIVE_ENV, POOL_ENV)}
    runs = {}
    for name, cpus in (("one", {one}), ("two", {one, two})):
        code = f"import os, sys; os.sched_setaffinity(0, {sorted(cpus)}); import runpy; runpy.run_module(" \
               "'experiments.sweeps', run_name='__main__')"
        out, ckpt = tmp_path / name, tmp_path / f"{name}-ckpt"
        runs[name] = subprocess.Popen([sys.executable, "-c", code, *argv, "--out", str(out), "--checkpoints", str(ckpt),
                                       "--allow-dirty"], cwd=ROOT, env={**base, "PYTHONPATH": ROOT},
                                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for name, proc in runs.items():
        log, _ = proc.communicate(timeout=900)
        assert proc.returncode == 0, log[-3000:]
    for name in ("episodes.csv", "eval.csv"):
        assert (tmp_path / "one" / name).read_bytes() == (tmp_path / "two" / name).read_bytes(), name


def test_importing_experiments_after_jax_started_without_the_flag_fails_naming_it():
    rc, _, err = python("import jax; jax.numpy.ones(1).block_until_ready(); import experiments")
    assert rc != 0 and PORTABLE in err and NATIVE_ENV in err
