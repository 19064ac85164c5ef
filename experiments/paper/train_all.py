"""Every training sweep of a figure, run (or resumed) under one tqdm bar: one program per
(scenario, sigma) that steps all its methods' episodes in one physics call
(`experiments.joint.run_joint_sweep`; results identical to one program per method). Fig. 2,
Table 1 and Fig. 4 share the same trained policies through the checkpoints, so whichever runs
first trains them."""

from __future__ import annotations


from experiments.common.backend import DEFAULT_BACKEND
from experiments.paper.settings import FIGURES, METHODS, checkpoint_dir, run_spec, settings, sigma_for

# Relative cost of a scenario (measured on 2 cores): the lidar makes obstacles the slowest.
# Longest first; the order never changes a result.
_SCENARIO_COST = {"obstacles": 1.6, "goal": 1.0, "terrain": 1.0}


def default_jobs():
    """Programs run at once: 2. Two joint programs at once ran 1.12x faster than one after the
    other (results/bench/joint.json, `joint_programs_2_at_a_time`, robot v2; its manifest names
    the commit of the benchmark that measured it), and their compiles (one XLA thread each) overlap. Each program keeps its own batch, so no number
    depends on it (a different grouping would: the obstacle lidar's rounding depends on the batch)."""
    return 2


def groups_of(figure, quick, methods, scenarios, preset="literal", backend=DEFAULT_BACKEND):
    """{(scenario, sigmas): [RunSpec, ...]}: the specs that can share one joint program."""
    groups = {}
    for scenario in scenarios:
        for method in methods:
            spec = run_spec(method, scenario, sigma_for(method, figure), quick, preset, FIGURES[figure][1], backend)
            groups.setdefault((scenario, spec.sigmas), []).append(spec)
    return groups


def train_all(figure: str, quick: bool, methods=METHODS, scenarios=None, jobs=None, preset="literal",
              backend=DEFAULT_BACKEND):
    """Run (or resume) every (method, scenario) sweep of a figure. Returns {(m, s): SweepResult}.

    `jobs` joint programs run at once in threads (default 2), each C physics pool then gets
    cpu_count // jobs threads. Results depend on neither `jobs` nor the grouping.
    """
    from experiments.sweeps.joint import joint_task
    from experiments.sweeps.cluster import run_programs

    scenarios = scenarios or FIGURES[figure][0]
    n_seeds = len(settings(quick)["seeds"])
    groups = groups_of(figure, quick, methods, scenarios, preset, backend)
    order = sorted(groups, key=lambda g: -_SCENARIO_COST.get(g[0], 1.0))
    # A group whose runs all belong to a Fig. 2 program (Fig. 3's sigma-0.25 methods) IS that
    # program: loaded when Fig. 2 finished it, resumed when it was stopped, trained whole when
    # Fig. 3 runs first (Fig. 2 then loads it). A joint program gives each run exactly what it
    # gives alone, so no run is ever trained twice, whichever figure runs first.
    fig2 = groups_of("fig2", quick, methods, scenarios, preset, backend) if figure != "fig2" else {}
    wanted = {key: {s.key() for s in groups[key]} for key in groups}
    for key in groups:
        cover = fig2.get(key)
        if cover and wanted[key] <= {s.key() for s in cover}:
            groups[key] = cover

    def task(key):
        name = f"{key[0]}/sigma={'+'.join(f'{x:g}' for x in key[1])}"
        return joint_task(name, groups[key], checkpoint_dir(), n_seeds * len(groups[key]))

    results = run_programs([task(k) for k in order], jobs or default_jobs())
    out = {(r.spec.method, key[0]): r for key, group in zip(order, results) for r in group
           if r.spec.key() in wanted[key]}
    return {(m, sc): out[(m, sc)] for sc in scenarios for m in methods}
