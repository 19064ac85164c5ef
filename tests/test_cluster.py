"""The Dask cluster engine (experiments/sweeps/cluster.py): a sweep's files are the in-process bytes
on a 2-worker cluster; a bad config fails on the driver, naming its field; a worker that runs other
code is refused; workers started with the `dask` CLI as docs/cluster.md says, one on 1 CPU and one
on 2, give the in-process bytes. Slow: a LocalCluster's workers each get their own CPU; a worker SIGKILLed mid-task on a
1-worker cluster (the task resumes from its checkpoint, same bytes), QUICK Fig. 2 and the QUICK
verdict on a 2-worker cluster. Every cluster binds 127.0.0.1 and is started and closed here.

A worker refuses a driver with other XLA flags or other code. The wall-time columns of the summaries (train_wall_s, joint_program_train_s) are times, not results:
they are the one thing compared without them."""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

distributed = pytest.importorskip("distributed")

from experiments.common.cli import QUICK_XLA_FLAGS  # noqa: E402
from experiments.common.portable_compile import XLA_POOL_THREADS  # noqa: E402

from experiments.sweeps import cli as sweep  # noqa: E402
from experiments.sweeps import cluster, process, runner  # noqa: E402
from experiments.sweeps.cluster import run_programs, scheduler_address  # noqa: E402
from experiments.sweeps.runner import RunSpec  # noqa: E402
from experiments.sweeps.thread_pool import Task  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WALL_COLUMNS = {"train_wall_s", "joint_program_train_s"}
needs_two_cpus = pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="a mixed cluster needs 2 CPUs")
# 2 programs (--separate), each 2 seeds of 20-step episodes, 4 updates: as tests/test_sweep_cli.py's
ARGV = ["--methods", "htron", "reinforce", "--separate", "--scenarios", "goal", "--preset", "literal",
        "--seeds", "0-1", "--algo", "hidden_sizes=8", "--env", "episode_length=20", "start_xy=5,4", "start_yaw=0",
        "--updates", "4", "--chunk", "2", "--jobs", "2"]


def local_cluster(n_workers, **kwargs):
    return distributed.LocalCluster(host="127.0.0.1", processes=True, n_workers=n_workers, threads_per_worker=1,
                                    dashboard_address=None, death_timeout="60s", **kwargs)


def without_wall_times(path):
    rows = list(csv.DictReader(open(path, newline="")))
    buf = io.StringIO()
    w = csv.writer(buf)
    for row in rows:
        w.writerow([f"{k}={v}" for k, v in row.items() if k not in WALL_COLUMNS])
    return buf.getvalue()


def same_files(a, b, csvs=("episodes.csv",), summaries=("summary.csv",)):
    for name in csvs:
        assert open(os.path.join(a, name), "rb").read() == open(os.path.join(b, name), "rb").read(), name
    for name in summaries:
        assert without_wall_times(os.path.join(a, name)) == without_wall_times(os.path.join(b, name)), name


@pytest.fixture(scope="module")
def in_process(tmp_path_factory):
    folder = tmp_path_factory.mktemp("in_process")
    return sweep.main([*ARGV, "--out", str(folder / "out"), "--checkpoints", str(folder / "ckpt")])


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cli_cluster(tmp_path_factory):
    """A scheduler and two workers started with the `dask` CLI, as docs/cluster.md says, on
    127.0.0.1, from a folder outside the checkout and without PYTHONPATH (the tasks import from
    the install). Heterogeneous, as nodes of two sizes: worker "small" is started under a 1-CPU
    affinity mask (as `taskset -c 0` would), worker "wide" on two CPUs; each keeps its CPUs."""
    folder = tmp_path_factory.mktemp("cli_cluster")
    dask = os.path.join(os.path.dirname(sys.executable), "dask")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DASK_SCHEDULER_ADDRESS")}
    address = f"tcp://127.0.0.1:{free_port()}"
    common = ["--no-dashboard", "--local-directory", str(folder)]
    commands = [[dask, "scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1], "--no-dashboard"],
                [dask, "worker", address, "--nthreads", "1", "--name", "small", "--host", "127.0.0.1", *common],
                [dask, "worker", address, "--nthreads", "1", "--name", "wide", "--host", "127.0.0.1", *common]]
    logs = [open(folder / f"{i}.log", "w") for i in range(len(commands))]
    one_cpu = sorted(os.sched_getaffinity(0))[:1]
    masks = [None, lambda: os.sched_setaffinity(0, one_cpu), None]
    procs = [subprocess.Popen(c, cwd=folder, env=env, stdout=log, stderr=subprocess.STDOUT, preexec_fn=mask)
             for c, log, mask in zip(commands, logs, masks)]
    try:
        with distributed.Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=30)
        for log in logs:
            log.close()


@needs_two_cpus
def test_a_sweep_on_a_cli_started_mixed_cluster_writes_the_in_process_bytes(tmp_path, in_process, cli_cluster,
                                                                          monkeypatch):
    argv = [*ARGV, "--out", str(tmp_path / "out"), "--checkpoints", str(tmp_path / "ckpt")]
    out = sweep.main([*argv, "--scheduler", cli_cluster])
    same_files(in_process, out)
    record = json.load(open(f"{out}/manifest.json"))["engine"][-1]  # this process's last run
    assert record["engine"] == "dask" and record["workers"] == 2 and record["threads"] == 2
    tasks = {t["worker"]: t for t in record["tasks"].values()}
    assert len(tasks) == 2  # one program on each worker
    cpus = sorted(len(t["cpus"]) for t in tasks.values())
    assert cpus == [1, 2], cpus  # one worker on one CPU, the other on two: the same bytes
    assert all(t["xla_pool_cpus"] == XLA_POOL_THREADS for t in tasks.values())
    assert json.load(open(f"{in_process}/manifest.json"))["engine"][0]["engine"] == "in-process"
    # a worker refuses a driver with other XLA flags or other code (it would compute other numbers)
    monkeypatch.setattr(process, "xla_flags", lambda: ["--xla_cpu_enable_fast_math=true"])
    with pytest.raises(RuntimeError, match="start the workers with the driver's XLA_FLAGS"):
        sweep.main([*argv[:-1], str(tmp_path / "ckpt2"), "--scheduler", cli_cluster])
    monkeypatch.undo()
    monkeypatch.setattr(runner, "code_fingerprint", lambda: "0" * 12)
    with pytest.raises(RuntimeError, match="runs other code than the driver"):
        sweep.main([*argv[:-1], str(tmp_path / "ckpt2"), "--scheduler", cli_cluster])


@pytest.mark.slow
@needs_two_cpus
@pytest.mark.parametrize("engine", ["processes", "pinned-processes"])
def test_a_sweep_in_local_worker_processes_writes_the_in_process_bytes(tmp_path, in_process, monkeypatch, engine):
    """The engines without a scheduler: a private LocalCluster of two worker processes, sharing the
    CPUs or each on one of its own, the bar fed by the workers' progress events."""
    monkeypatch.setenv("HTRON_ENGINE", engine)
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    out = sweep.main([*ARGV, "--out", str(tmp_path / "out"), "--checkpoints", str(tmp_path / "ckpt")])
    same_files(in_process, out)
    record = json.load(open(f"{out}/manifest.json"))["engine"][-1]
    pinned = engine == "pinned-processes"
    assert record["engine"] == ("local pinned processes" if pinned else "local processes") and record["workers"] == 2
    tasks = record["tasks"].values()
    mine = sorted(os.sched_getaffinity(0))
    assert sorted(c for t in tasks for c in t["cpus"]) == (mine[:2] if pinned else sorted(mine + mine))
    assert all(t["pinned"] == pinned and t["xla_pool_cpus"] == XLA_POOL_THREADS for t in tasks)


def test_programs_run_in_threads_unless_worker_processes_are_asked_for_and_can_run(monkeypatch):
    job = ("sweep", (RunSpec("htron", "goal"),), None)
    two = [Task("a", 1, 1, None, job), Task("b", 1, 1, None, job)]
    monkeypatch.delenv("HTRON_ENGINE", raising=False)
    assert cluster.local_engine(two, 2) == "threads"
    monkeypatch.setenv("HTRON_ENGINE", "processes")
    assert cluster.local_engine(two, 2) == "processes"
    assert cluster.local_engine(two, 1) == "threads" and cluster.local_engine(two[:1], 2) == "threads"
    assert cluster.local_engine([two[0], Task("closure only", 1, 1, None)], 2) == "threads"
    monkeypatch.setenv("HTRON_ENGINE", "procs")
    with pytest.raises(ValueError, match="HTRON_ENGINE must be one of .* got 'procs'"):
        cluster.local_engine(two, 2)
    with pytest.raises(ValueError, match="jobs must be a positive integer, got 0"):
        run_programs(two, 0)
    monkeypatch.setenv("HTRON_ENGINE", "processes")
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    ran = {}

    def fake_local_processes(tasks, jobs, pin):
        ran["args"] = (tasks, jobs, pin)
        return [1, 2], {"engine": "x"}

    monkeypatch.setattr(cluster, "run_on_local_processes", fake_local_processes)
    records = []
    assert run_programs(two, 2, engine_fn=records.append) == [1, 2]
    assert ran["args"] == (two, 2, False) and records == [{"engine": "x"}]
    monkeypatch.setenv("HTRON_ENGINE", "pinned-processes")
    assert run_programs(two, 2) == [1, 2] and ran["args"] == (two, 2, True)


def test_a_bad_config_fails_on_the_driver_naming_the_field():
    """Validated before anything is submitted (the address is never even dialled)."""
    bad = RunSpec("htron", "goal", num_updates=0)
    task = Task("bad", 1, 1, None, ("sweep", (bad,), None))
    with pytest.raises(ValueError, match="num_updates must be a positive integer, got 0"):
        run_programs([task], 1, scheduler="tcp://127.0.0.1:9")
    with pytest.raises(ValueError, match="no job description"):
        run_programs([Task("closure only", 1, 1, lambda *a: None)], 1, scheduler="tcp://127.0.0.1:9")


def test_the_cli_reads_the_scheduler_from_the_environment(monkeypatch):
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    assert scheduler_address() is None and scheduler_address("tcp://127.0.0.1:1") == "tcp://127.0.0.1:1"
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://127.0.0.1:2")
    assert scheduler_address() == "tcp://127.0.0.1:2" and scheduler_address("tcp://127.0.0.1:1") == "tcp://127.0.0.1:1"
    assert sweep.parser().parse_args(["--scheduler", "tcp://127.0.0.1:3"]).scheduler == "tcp://127.0.0.1:3"


# ---------------------------------------------------------------------------- slow: faults, figures
LONG = [*ARGV[:ARGV.index("--updates")], "--updates", "60", "--chunk", "2", "--jobs", "1", "--methods", "htron"]


@pytest.mark.slow
def test_a_worker_killed_mid_task_resumes_from_its_checkpoint(tmp_path):
    """SIGKILL the only worker's process once the task's first checkpoint is written: the nanny
    restarts it, the scheduler reruns the task there, it resumes, and the files are the same bytes."""
    ckpt = tmp_path / "ckpt"
    reference = sweep.main([*LONG, "--out", str(tmp_path / "ref"), "--checkpoints", str(tmp_path / "ref_ckpt")])
    with local_cluster(1) as cluster, distributed.Client(cluster) as client:
        (pid,) = client.run(os.getpid).values()
        done = {}
        driver = threading.Thread(target=lambda: done.setdefault("out", sweep.main(
            [*LONG, "--out", str(tmp_path / "out"), "--checkpoints", str(ckpt), "--scheduler", cluster.scheduler_address])))
        driver.start()
        deadline = time.time() + 300
        while not list(ckpt.glob("*.msgpack")) and time.time() < deadline:
            time.sleep(0.01)
        assert list(ckpt.glob("*.msgpack")), "no checkpoint within 300 s"
        os.kill(pid, signal.SIGKILL)
        driver.join(300)
        assert "out" in done, "the sweep did not finish within 300 s of the kill"
    same_files(reference, done["out"])
    manifest = json.load(open(f"{done['out']}/manifest.json"))
    (resumed,) = manifest["resumed_updates"].values()
    assert 0 < resumed < 60  # restored from a checkpoint, then trained to the end
    (task,) = manifest["engine"][-1]["tasks"].values()
    assert task["pid"] != pid  # the restarted worker process finished it


def run_module(args, cwd, scheduler=None):
    """`python -m ARGS` in `cwd` (results/ and results/checkpoints/ under it), bounded in time."""
    env = {**os.environ, "PYTHONPATH": REPO}
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    if scheduler:
        env["DASK_SCHEDULER_ADDRESS"] = scheduler
    subprocess.run([sys.executable, "-m", *args], cwd=cwd, env=env, check=True, timeout=1200)


@pytest.mark.slow
@pytest.mark.parametrize("target, folder, csvs, summaries", [
    (("experiments.paper", "fig2", "--quick"), "results/quick/calibrated/fig2", ("curves.csv",), ("summary.csv",)),
    (("experiments.verdict", "--quick"), "results/quick/verdict", ("per_seed.csv", "differences.csv"), ()),
], ids=["fig2", "verdict"])
def test_quick_targets_on_two_workers_write_the_in_process_bytes(tmp_path, target, folder, csvs, summaries):
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    run_module(target, tmp_path / "a")
    quick_flags = f"{os.environ.get('XLA_FLAGS', '')} {QUICK_XLA_FLAGS}".strip()  # the --quick driver's
    with local_cluster(2, env={"XLA_FLAGS": quick_flags}) as cluster:
        run_module(target, tmp_path / "b", cluster.scheduler_address)
    same_files(tmp_path / "a" / folder, tmp_path / "b" / folder, csvs, summaries)
    assert json.load(open(tmp_path / "b" / folder / "manifest.json"))["engine"][0]["engine"] == "dask"
