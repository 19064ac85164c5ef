"""Training programs run a few at a time in threads, under one tqdm bar and one line per program as
it ends (experiments/sweeps/progress.py; the reproduction's joint programs and the sweep CLI's cells). Programs share no state, so each gives the numbers
it gives alone; a failure or Ctrl-C stops the others after their current (checkpointed) chunk."""

from __future__ import annotations

import os
import sys
import threading
import time
from typing import Callable, NamedTuple, Optional

from experiments.sweeps.progress import ProgramLog


class Task(NamedTuple):
    name: str
    episodes_per_update: int  # bar units one done update stands for (all its runs' episodes)
    num_updates: int
    # run(progress, physics_threads, should_stop) -> result; progress(done, total, steps_per_s);
    # physics_threads() is the program's share of the cores now (poll it between chunks)
    run: Callable
    # what a cluster worker needs to train the same program in its own process (picklable):
    # ("joint" or "sweep", specs, checkpoint folder); see experiments/sweeps/cluster.py
    job: Optional[tuple] = None


def check_jobs(jobs) -> int:
    """`jobs` (programs at once) if it is a positive integer; the one check of every runner."""
    if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    return jobs


def run_in_threads(tasks, jobs: int):
    """Results of `tasks` in their order, `jobs` at once. Each C physics pool gets
    cpu_count // (programs running or waiting, at most jobs) threads: when one of two programs
    finishes with none waiting, the other takes the freed threads at its next chunk."""
    from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait

    from tqdm import tqdm

    check_jobs(jobs)
    bar = tqdm(total=sum(t.num_updates * t.episodes_per_update for t in tasks), unit="ep",
               dynamic_ncols=True, file=sys.stderr, smoothing=0.1)
    log = ProgramLog(tasks, jobs, write=lambda line: tqdm.write(line, file=sys.stderr))
    lock, stop, running, rates = threading.Lock(), threading.Event(), [], {}
    cpus, unfinished = os.cpu_count() or 1, [len(tasks)]

    def physics_threads():
        with lock:
            return max(1, cpus // max(1, min(jobs, unfinished[0])))

    def one(task):
        seen = {"done": 0}

        def progress(done, total, steps_per_s):
            with lock:
                bar.update((done - seen["done"]) * task.episodes_per_update)
                seen["done"] = done
                rates[task.name] = steps_per_s
                bar.set_postfix(steps_s=f"{sum(rates.values()):,.0f}")

        with lock:
            running.append(task.name)
            bar.set_description(" + ".join(running))
        started = time.time()
        try:
            result = task.run(progress, physics_threads, stop.is_set)
        finally:
            with lock:
                unfinished[0] -= 1
                running.remove(task.name)
                rates.pop(task.name, None)
                bar.set_description(" + ".join(running))
        with lock:
            bar.update((task.num_updates - seen["done"]) * task.episodes_per_update)  # restored from a checkpoint
            log.finished(task.name, time.time() - started)
        return result

    pool = ThreadPoolExecutor(max_workers=jobs, thread_name_prefix="train")
    futures = [pool.submit(one, t) for t in tasks]
    try:
        done, _ = wait(futures, return_when=FIRST_EXCEPTION)
        for f in done:
            f.result()  # re-raise the first failure
        return [f.result() for f in futures]
    except BaseException:
        stop.set()  # running programs stop after their current chunk (it is checkpointed)
        for f in futures:
            f.cancel()
        raise
    finally:
        pool.shutdown(wait=True)
        bar.close()
