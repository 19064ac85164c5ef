"""Every training sweep of a figure, run (or resumed) under one tqdm bar: one program per
(scenario, sigma) that steps all its methods' episodes in one physics call
(`experiments.joint.run_joint_sweep`; results identical to one program per method). Fig. 2,
Table 1 and Fig. 4 share the same trained policies through the checkpoints, so whichever runs
first trains them."""

from __future__ import annotations

import os
import sys

from experiments.paper import METHODS, SCENARIOS, checkpoint_dir, run_spec, settings, sigma_for

# Relative cost of a scenario (measured on 2 cores): the lidar makes obstacles the slowest.
# Longest first; the order never changes a result.
_SCENARIO_COST = {"obstacles": 1.6, "goal": 1.0, "terrain": 1.0}


def default_jobs():
    """Programs run at once: 1. A joint program already keeps both cores busy (all physics
    threads are its own); two at once measured slower (results/bench/joint.json)."""
    return 1


def groups_of(figure, quick, methods, scenarios):
    """{(scenario, sigmas): [RunSpec, ...]}: the specs that can share one joint program."""
    groups = {}
    for scenario in scenarios:
        for method in methods:
            spec = run_spec(method, scenario, sigma_for(method, figure), quick)
            groups.setdefault((scenario, spec.sigmas), []).append(spec)
    return groups


def train_all(figure: str, quick: bool, methods=METHODS, scenarios=SCENARIOS, jobs=None):
    """Run (or resume) every (method, scenario) sweep of a figure. Returns {(m, s): SweepResult}.

    `jobs` joint programs run at once in threads (default 1), each C physics pool then gets
    cpu_count // jobs threads. Results depend on neither `jobs` nor the grouping.
    """
    import threading
    from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait

    from tqdm import tqdm

    from experiments.joint import run_joint_sweep

    s = settings(quick)
    n_seeds = len(s["seeds"])
    jobs = jobs or default_jobs()
    if not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    physics_threads = max(1, (os.cpu_count() or 1) // jobs)
    groups = groups_of(figure, quick, methods, scenarios)
    order = sorted(groups, key=lambda g: -_SCENARIO_COST.get(g[0], 1.0))
    bar = tqdm(total=len(methods) * len(scenarios) * s["num_updates"] * n_seeds, unit="ep",
               dynamic_ncols=True, file=sys.stderr, smoothing=0.1)
    lock, stop, running, rates = threading.Lock(), threading.Event(), [], {}

    def one(key):
        specs, seen = groups[key], {"done": 0}
        name = f"{key[0]}/sigma={'+'.join(f'{x:g}' for x in key[1])}"
        per_update = n_seeds * len(specs)

        def cb(done, total, steps_per_s):
            with lock:
                bar.update((done - seen["done"]) * per_update)
                seen["done"] = done
                rates[name] = steps_per_s
                bar.set_postfix(steps_s=f"{sum(rates.values()):,.0f}")

        with lock:
            running.append(name)
            bar.set_description(" + ".join(running))
        try:
            results = run_joint_sweep(specs, checkpoint_dir(), progress=cb, physics_threads=physics_threads,
                                      should_stop=stop.is_set)
        finally:
            with lock:
                running.remove(name)
                rates.pop(name, None)
                bar.set_description(" + ".join(running))
        with lock:
            bar.update((specs[0].num_updates - seen["done"]) * per_update)  # restored from a checkpoint
        return results

    pool = ThreadPoolExecutor(max_workers=jobs, thread_name_prefix="sweep")
    futures = {key: pool.submit(one, key) for key in order}
    try:
        done, _ = wait(futures.values(), return_when=FIRST_EXCEPTION)
        for f in done:
            f.result()  # re-raise the first failure
        out = {(r.spec.method, key[0]): r for key, f in futures.items() for r in f.result()}
        return {(m, sc): out[(m, sc)] for sc in scenarios for m in methods}
    except BaseException:
        stop.set()  # running programs stop after their current chunk (it is checkpointed)
        for f in futures.values():
            f.cancel()
        raise
    finally:
        pool.shutdown(wait=True)
        bar.close()
