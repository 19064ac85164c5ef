"""A result does not depend on how a sweep is cut into programs: the obstacle scene (the lidar,
the joint program) computed whole equals it computed in pieces, bit for bit, by env, by method
and by seed, including a lone seed. Compiled as experiments compile (default optimisation and
the portable flag of experiments/common/portable_compile.py), in a fresh process: the suite's own
flags turn LLVM's optimisations off, which hides the differences this guards against."""

from __future__ import annotations

import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_check(extra_env=None):
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "HTRON_NATIVE_CPU")}
    env.update(extra_env or {})
    out = subprocess.run([sys.executable, os.path.join(ROOT, "tests", "split_invariance_check.py")], cwd=ROOT,
                         env={**env, "PYTHONPATH": ROOT}, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    return [line for line in out.stdout.splitlines() if line.endswith(": same") or ": DIFFERS" in line]


def test_the_obstacle_scene_computed_in_pieces_equals_it_whole():
    lines = run_check()
    assert len(lines) == 2, lines
    assert all(line.endswith(": same") for line in lines), lines
