"""The sweep runner: resume after a SIGKILL gives identical results, atomic writes, manifest,
and sharding over 2 forced host devices. Tiny configuration: 20-step episodes, C physics."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from experiments.common import provenance
from experiments.sweeps import runner
from experiments.sweeps.runner import RunSpec, SweepStopped, run_sweep

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# The sweep every test here runs: in this process (the reference) and in subprocesses (killed,
# resumed, sharded), from this one definition.
SPEC = dict(method="htron", scenario="goal", seeds=(0, 1), sigmas=(0.25,), num_updates=120, chunk_updates=1,
            env_overrides=(("backend", "c"), ("episode_length", 20)))
SWEEP_SCRIPT = textwrap.dedent(
    """
    import sys, numpy as np
    from experiments.sweeps.runner import RunSpec, run_sweep
    spec = RunSpec(**{spec!r})
    r = run_sweep(spec, checkpoint_dir=sys.argv[1])
    np.savez(sys.argv[2], **r.metrics)
    import jax
    print("devices", len(jax.devices()), "resumed", r.resumed_from)
    """
)


def run_script(args, env=None, wait=True):
    cmd = [sys.executable, "-c", SWEEP_SCRIPT.format(spec=SPEC), *args]
    full_env = dict(os.environ, PYTHONPATH=ROOT, **(env or {}))
    if wait:
        return subprocess.run(cmd, cwd=ROOT, env=full_env, capture_output=True, text=True, timeout=300)
    return subprocess.Popen(cmd, cwd=ROOT, env=full_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def load(path):
    with np.load(path) as f:
        return {k: f[k] for k in f.files}


@pytest.fixture(scope="module")
def uninterrupted():
    """SPEC run to the end in this process: the numbers every other run here must give."""
    return {k: np.asarray(v) for k, v in run_sweep(RunSpec(**SPEC)).metrics.items()}


def test_resume_after_sigkill_is_identical(tmp_path, uninterrupted):
    ckpt = tmp_path / "ckpt"
    proc = run_script([str(ckpt), str(tmp_path / "m.npz")], wait=False)
    deadline = time.time() + 240
    while time.time() < deadline and proc.poll() is None:
        files = list(ckpt.glob("*.msgpack")) if ckpt.exists() else []
        if files:
            time.sleep(0.05)  # let it get a few chunks further (of 120), then kill it mid-run
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, "the sweep finished before it could be killed"
    assert not (tmp_path / "m.npz").exists()
    # No temp files or half-written checkpoints left behind are ever read: the checkpoint is complete.
    # Resumed here (the killed process's checkpoint, this process's compiled program): the first
    # chunks' numbers come from the killed process, the rest from this one, and all must match.
    result = run_sweep(RunSpec(**SPEC), checkpoint_dir=str(ckpt))
    assert 0 < result.resumed_from < SPEC["num_updates"]
    got = {k: np.asarray(v) for k, v in result.metrics.items()}
    assert got.keys() == uninterrupted.keys()
    for k in got:
        np.testing.assert_array_equal(got[k], uninterrupted[k], err_msg=k)


def test_sharding_over_two_forced_host_devices(tmp_path, uninterrupted):
    out = run_script([str(tmp_path / "ckpt"), str(tmp_path / "m.npz")],
                     env={"XLA_FLAGS": (os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2").strip()})
    assert out.returncode == 0, out.stderr[-2000:]
    assert "devices 2" in out.stdout
    got = load(tmp_path / "m.npz")
    for k in got:  # same numbers, whatever the device count (up to float reassociation)
        np.testing.assert_allclose(got[k], uninterrupted[k], rtol=1e-5, atol=1e-5, err_msg=k)


def test_atomic_write_never_leaves_a_partial_file(tmp_path):
    target = tmp_path / "out.csv"
    provenance.atomic_write_text(str(target), "old\n")

    class Boom(Exception):
        pass

    with pytest.raises(Boom):
        with provenance.atomic_open(str(target)) as f:
            f.write("half of a new fi")
            raise Boom()
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]  # temp file removed


def test_manifest_records_what_is_needed_to_trace_a_number(tmp_path):
    m = provenance.manifest(config={"a": 1}, seeds=[0, 1], wall_time_s=1.234)
    for key in ("command", "git_commit", "config", "seeds", "packages", "device", "wall_time_s", "date_utc"):
        assert key in m, key
    assert m["seeds"] == [0, 1] and m["wall_time_s"] == 1.23
    assert m["packages"]["jax"] and m["packages"]["mujoco"]
    provenance.atomic_write_json(str(tmp_path / "manifest.json"), m)
    assert json.loads((tmp_path / "manifest.json").read_text())["config"] == {"a": 1}


def test_run_spec_validation_and_key():
    with pytest.raises(ValueError, match="sigmas must be positive finite numbers, got \\(-1.0,\\)"):
        RunSpec("htron", "goal", sigmas=(-1.0,)).validate()
    with pytest.raises(ValueError, match="num_updates must be a positive integer, got 0"):
        RunSpec("htron", "goal", num_updates=0).validate()
    a, b = RunSpec("htron", "goal"), RunSpec("htron", "goal", seeds=(0, 1))
    assert a.key() != b.key() and a.key() == RunSpec("htron", "goal").key()


def test_sweeps_running_at_once_in_threads_give_the_numbers_they_give_alone(tmp_path, uninterrupted):
    """reproduce --jobs N runs sweeps concurrently: each must still match its solo run exactly."""
    from concurrent.futures import ThreadPoolExecutor

    same_as_fixture = RunSpec(**SPEC)
    other = RunSpec(**{**SPEC, "method": "reinforce", "sigmas": (0.5,), "chunk_updates": 3})
    with ThreadPoolExecutor(2) as pool:
        a, b = pool.map(lambda spec: run_sweep(spec, physics_threads=1), [same_as_fixture, other])
    assert a.metrics.keys() == uninterrupted.keys()
    for k in a.metrics:
        np.testing.assert_array_equal(a.metrics[k], uninterrupted[k], err_msg=k)
    assert b.metrics["return"].shape == (2, 1, SPEC["num_updates"], 1)
    alone = run_sweep(other)  # now alone, with a fresh build's threads (its kept program: no new compile)
    assert b.metrics.keys() == alone.metrics.keys()
    for k in b.metrics:
        np.testing.assert_array_equal(b.metrics[k], alone.metrics[k], err_msg=k)
    assert "train/horizon" not in b.metrics  # Reinforce's own program, not HTRON's ...
    assert not np.array_equal(b.metrics["return"], a.metrics["return"])  # ... so other numbers


def test_a_spec_trained_again_in_the_process_reuses_its_compiled_program(uninterrupted):
    """runner.cached_program: the second run_sweep of SPEC here builds (traces, compiles) nothing,
    gives the same numbers, and runs with the physics threads it is given, then a fresh build's."""
    spec = runner.RunSpec(**SPEC)
    before = runner._kept.cache_info()
    again = runner.run_sweep(spec, physics_threads=1)
    after = runner._kept.cache_info()
    assert (after.misses, after.hits) == (before.misses, before.hits + 1)
    for k in uninterrupted:
        np.testing.assert_array_equal(again.metrics[k], uninterrupted[k], err_msg=k)
    _, env, fresh_threads = runner._kept(runner.sweep_program, spec)
    assert env.physics.nthread == 1
    runner.run_sweep(spec)
    assert env.physics.nthread == fresh_threads == runner.build_env(spec).physics.nthread


def test_should_stop_ends_a_sweep_after_a_checkpointed_chunk(tmp_path):
    from flax import serialization

    spec = RunSpec("htron", "goal", seeds=(0,), num_updates=4, chunk_updates=2,
                   env_overrides=(("backend", "c"), ("episode_length", 20)))
    with pytest.raises(SweepStopped, match="stopped after 2 updates"):
        run_sweep(spec, checkpoint_dir=str(tmp_path), should_stop=lambda: True)
    (ckpt,) = tmp_path.glob("*.msgpack")
    assert int(serialization.msgpack_restore(ckpt.read_bytes())["done"]) == 2
    with pytest.raises(ValueError, match="nthread must be a positive integer, got 0"):
        run_sweep(spec, physics_threads=0)
