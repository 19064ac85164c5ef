"""Every training sweep of a figure, run (or resumed) under one tqdm bar: one program per
(scenario, sigma) that steps all its methods' episodes in one physics call
(`experiments.sweeps.joint.run_joint_sweep`; results identical to one program per method). Fig. 2,
Table 1 and Fig. 4 share the same trained policies through the checkpoints, so whichever runs
first trains them. The programs run longest first (experiments/sweeps/schedule.py, the one cost
model); neither the order nor the split changes a result."""

from __future__ import annotations

from experiments.common.backend import DEFAULT_BACKEND
from experiments.paper import settings as paper  # its method tables: read at each access
from experiments.paper.settings import FIGURES, checkpoint_dir, run_spec, sigma_for
from experiments.sweeps.cluster import run_programs
from experiments.sweeps.joint import joint_task
from experiments.sweeps.schedule import SCENARIO_COST, episodes_per_update, longest_first
from htron_jax import registry


def default_jobs():
    """Programs run at once: 2. Two joint programs at once ran 1.12x faster than one after the
    other (results/bench/joint.json, `joint_programs_2_at_a_time`, robot v2; its manifest names
    the commit of the benchmark that measured it), and their compiles (one XLA thread each) overlap.
    No number depends on it, nor on how the methods are grouped into programs
    (tests/test_split_invariance.py)."""
    return 2


def parts_of(scenario) -> int:
    """Programs a scenario's methods are split into, so that no program is longer than the
    cheapest scenario's and the programs pack onto the CPUs: the obstacle scene in two."""
    return max(1, round(SCENARIO_COST.get(scenario, 1.0) / min(SCENARIO_COST.values())))


def split_by_method(groups: dict) -> dict:
    """{(scenario, sigmas, part): specs}: each group's paper methods cut into parts_of(scenario)
    contiguous pieces (the first pieces one longer when they do not divide evenly); a method that
    is not the paper's is a piece of its own (part = its name), so adding it moves no other run."""
    out, alone = {}, set(registry.names(in_paper=False))
    for (scenario, sigmas), group in groups.items():
        for spec in group:
            if spec.method in alone:
                out[(scenario, sigmas, spec.method)] = [spec]
        specs = [spec for spec in group if spec.method not in alone]
        if not specs:
            continue
        n = min(parts_of(scenario), len(specs))
        size, extra = divmod(len(specs), n)
        start = 0
        for part in range(n):
            stop = start + size + (part < extra)
            out[(scenario, sigmas, f"{part + 1}of{n}")] = specs[start:stop]
            start = stop
    return out


def groups_of(figure, quick, methods, scenarios, preset="literal", backend=DEFAULT_BACKEND):
    """{(scenario, sigmas): [RunSpec, ...]}: the specs that can share one joint program."""
    groups = {}
    for scenario in scenarios:
        for method in methods:
            spec = run_spec(method, scenario, sigma_for(method, figure), quick, preset, FIGURES[figure][1], backend)
            groups.setdefault((scenario, spec.sigmas), []).append(spec)
    return groups


def train_all(figure: str, quick: bool, methods=None, scenarios=None, jobs=None, preset="literal",
              backend=DEFAULT_BACKEND, engine_fn=None, with_added=False):
    """Run (or resume) every (method, scenario) sweep of a figure (`methods`: the figure's,
    settings.figure_methods, with the added ones when `with_added`). Returns {(m, s): SweepResult}.

    `jobs` joint programs run at once in threads (default 2), each C physics pool then gets
    cpu_count // jobs threads. Results depend on neither `jobs` nor the grouping. `engine_fn(record)`
    gets how the programs ran (experiments.sweeps.cluster.run_programs), for the caller's manifest.
    """
    scenarios = scenarios or FIGURES[figure][0]
    methods = tuple(methods or paper.figure_methods(figure, with_added))
    groups = groups_of(figure, quick, methods, scenarios, preset, backend)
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

    pieces = split_by_method(groups)
    programs = longest_first(pieces)

    def task(key):
        name = f"{key[0]}/sigma={'+'.join(f'{x:g}' for x in key[1])}" + (f" ({key[2]})" if key[2] != "1of1" else "")
        return joint_task(name, programs[key], checkpoint_dir(), episodes_per_update(programs[key]))

    results = run_programs([task(k) for k in programs], jobs or default_jobs(), engine_fn=engine_fn)
    out = {(r.spec.method, key[0]): r for key, group in zip(programs, results) for r in group
           if r.spec.key() in wanted[key[:2]]}
    return {(m, sc): out[(m, sc)] for sc in scenarios for m in methods}
