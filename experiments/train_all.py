"""Every (method, scenario) training sweep of a figure, run (or resumed) in a pool of threads
under one tqdm bar. Fig. 2, Table 1 and Fig. 4 share the same trained policies through the
checkpoints, so whichever runs first trains them."""

from __future__ import annotations

import os
import sys

from experiments.paper import METHODS, SCENARIOS, checkpoint_dir, run_spec, settings, sigma_for

# Relative cost of a run (measured on 2 cores): the lidar makes obstacles the slowest scenario,
# PPO/TRPO updates cost more than Reinforce's. Longest first keeps the worker threads busy;
# the order never changes a result.
_SCENARIO_COST = {"obstacles": 1.6, "goal": 1.0, "terrain": 1.0}
_METHOD_COST = {"trpo": 1.3, "trpo_cauchy": 1.3, "ppo": 1.3, "ppo_cauchy": 1.3, "htron": 1.0, "reinforce": 1.0}


def default_jobs():
    """Sweeps run at once: 2 on 2 cores (faster than one at a time there: one program's
    physics overlaps the other's XLA work and compiles), at most 4."""
    return max(1, min(4, os.cpu_count() or 1))


def train_all(figure: str, quick: bool, methods=METHODS, scenarios=SCENARIOS, jobs=None):
    """Run (or resume) every (method, scenario) sweep of a figure. Returns {(m, s): SweepResult}.

    Each sweep is one jitted program (seeds vmapped); `jobs` of them run at once in threads,
    each C physics pool then gets cpu_count // jobs threads. Results do not depend on `jobs`.
    """
    import threading
    from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait

    from tqdm import tqdm

    from experiments.runner import run_sweep

    s = settings(quick)
    n_seeds = len(s["seeds"])
    jobs = jobs or default_jobs()
    if not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    physics_threads = max(1, (os.cpu_count() or 1) // jobs)
    runs = [(m, sc) for sc in scenarios for m in methods]
    order = sorted(runs, key=lambda r: -_SCENARIO_COST.get(r[1], 1.0) * _METHOD_COST.get(r[0], 1.0))
    bar = tqdm(total=len(runs) * s["num_updates"] * n_seeds, unit="ep",
               dynamic_ncols=True, file=sys.stderr, smoothing=0.1)
    lock, stop, running, rates = threading.Lock(), threading.Event(), [], {}

    def one(run):
        method, scenario = run
        spec = run_spec(method, scenario, sigma_for(method, figure), quick)
        seen = {"done": 0}
        name = f"{scenario}/{method}"

        def cb(done, total, steps_per_s):
            with lock:
                bar.update((done - seen["done"]) * n_seeds)
                seen["done"] = done
                rates[name] = steps_per_s
                bar.set_postfix(steps_s=f"{sum(rates[r] for r in running if r in rates):,.0f}")

        with lock:
            running.append(name)
            bar.set_description(" + ".join(running))
        try:
            result = run_sweep(spec, checkpoint_dir(), progress=cb, physics_threads=physics_threads,
                               should_stop=stop.is_set)
        finally:
            with lock:
                running.remove(name)
                rates.pop(name, None)
                bar.set_description(" + ".join(running))
        with lock:
            bar.update((spec.num_updates - seen["done"]) * n_seeds)  # runs restored from a checkpoint
        return result

    pool = ThreadPoolExecutor(max_workers=jobs, thread_name_prefix="sweep")
    futures = {run: pool.submit(one, run) for run in order}
    try:
        done, _ = wait(futures.values(), return_when=FIRST_EXCEPTION)
        for f in done:
            f.result()  # re-raise the first failure
        return {run: futures[run].result() for run in runs}
    except BaseException:
        stop.set()  # running sweeps stop after their current chunk (it is checkpointed)
        for f in futures.values():
            f.cancel()
        raise
    finally:
        pool.shutdown(wait=True)
        bar.close()
