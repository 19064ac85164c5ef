"""experiments/sweeps/thread_pool.py: programs side by side share the cores, and one that is
left alone takes the physics threads a finished one freed (polled between chunks)."""

import threading
import time
from types import SimpleNamespace

import pytest

from experiments.sweeps import thread_pool
from experiments.sweeps.runner import set_physics_threads
from experiments.sweeps.thread_pool import Task, run_in_threads


def wait_for(condition, seconds=10.0):
    deadline = time.time() + seconds
    while not condition() and time.time() < deadline:
        time.sleep(0.005)
    return condition()


@pytest.fixture
def four_cpus(monkeypatch):
    monkeypatch.setattr(thread_pool.os, "cpu_count", lambda: 4)


def test_the_last_program_running_gets_the_freed_threads(four_cpus):
    seen = {}
    a_done = threading.Event()

    def a(progress, physics_threads, should_stop):
        seen["a"] = physics_threads()
        a_done.set()
        return "a"

    def b(progress, physics_threads, should_stop):
        seen["b_before"] = physics_threads()  # A may not have started yet: both are unfinished
        a_done.wait(10)
        seen["b_after"] = wait_for(lambda: physics_threads() == 4) and physics_threads()
        return "b"

    assert run_in_threads([Task("b", 1, 1, b), Task("a", 1, 1, a)], jobs=2) == ["b", "a"]
    assert seen == {"a": 2, "b_before": 2, "b_after": 4}


def test_a_waiting_program_keeps_the_share(four_cpus):
    """Three programs, two at a time: when A finishes, C starts, so B keeps half the cores."""
    seen, c_started, b_read = {}, threading.Event(), threading.Event()

    def a(progress, physics_threads, should_stop):
        return "a"

    def b(progress, physics_threads, should_stop):
        assert c_started.wait(10)
        seen["b"] = physics_threads()
        b_read.set()
        return "b"

    def c(progress, physics_threads, should_stop):
        c_started.set()
        seen["c"] = physics_threads()
        assert b_read.wait(10)
        return "c"

    assert run_in_threads([Task("b", 1, 1, b), Task("a", 1, 1, a), Task("c", 1, 1, c)], jobs=2) == ["b", "a", "c"]
    assert seen == {"b": 2, "c": 2}


def test_set_physics_threads_polls_a_function_and_rebuilds_only_on_change():
    calls = []
    physics = SimpleNamespace(nthread=2)

    def set_threads(n):
        calls.append(n)
        physics.nthread = n

    physics.set_threads = set_threads
    env = SimpleNamespace(physics=physics)
    counts = iter([2, 2, 4, 4, 1])
    for _ in range(5):
        set_physics_threads(env, lambda: next(counts))
    set_physics_threads(env, None)
    set_physics_threads(env, 3)
    assert calls == [4, 1, 3]
    set_physics_threads(SimpleNamespace(physics=object()), 2)  # the MJX backend has no thread pool


@pytest.mark.parametrize("jobs, share", [(2, 2), (1, 4)])
def test_programs_running_at_once_share_the_cores_by_jobs_not_by_programs(four_cpus, jobs, share):
    """Three programs, `jobs` at a time, 4 cores: while all three are unfinished, each running
    program gets 4 // jobs threads (the waiting one holds no cores), not 4 // 3 = 1."""
    seen, lock = {}, threading.Lock()
    barrier = threading.Barrier(jobs, timeout=10)

    def program(name):
        def run(progress, physics_threads, should_stop):
            if name in "ab"[:jobs]:  # the first `jobs` programs read while every program is unfinished
                barrier.wait()
                with lock:
                    seen[name] = physics_threads()
                barrier.wait()
            return name

        return run

    tasks = [Task(n, 1, 1, program(n)) for n in "abc"]
    assert run_in_threads(tasks, jobs=jobs) == ["a", "b", "c"]
    assert seen == {n: share for n in "ab"[:jobs]}
