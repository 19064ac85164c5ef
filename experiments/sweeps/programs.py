"""How sweep cells become training programs: cells that differ only in method and static
algorithm fields share one joint program (experiments/sweeps/joint.py); the programs run `jobs`
at a time in threads (experiments/sweeps/thread_pool.py) or as tasks on a Dask cluster
(experiments/sweeps/cluster.py). Used by the sweep CLI for one command, by
experiments/sweeps/many.py for several, and (run_joint_programs) by the verdict and the ablation."""

from __future__ import annotations

from typing import Optional

from experiments.sweeps.joint import SHARED_FIELDS, joint_task
from experiments.sweeps.runner import run_sweep
from experiments.sweeps.thread_pool import Task


def train_cells(cells, checkpoint_dir, jobs: int, joint: bool = True, scheduler=None):
    """(SweepResult, program label) of each cell: every cell trained or resumed, `jobs` programs at
    once (experiments.sweeps.thread_pool), longest first. With `joint`, cells whose specs differ only in
    method and algo overrides (experiments.sweeps.joint.SHARED_FIELDS) share ONE program, whose numbers
    are bit-identical to each cell's own; a spec given twice is trained once. `scheduler`: a Dask
    scheduler's address (experiments.sweeps.cluster; default $DASK_SCHEDULER_ADDRESS, else in-process)."""
    from experiments.sweeps.cluster import run_programs

    groups = program_groups(cells, joint)

    def task(group):
        if len(group) > 1:  # a short name for the bar; the manifest keeps every cell's label
            return joint_task(f"joint[{len(group)} cells: {group[0].label}, ...]", [c.spec for c in group],
                              checkpoint_dir, work(group))
        spec = group[0].spec  # alone: run_sweep's checkpoint key, as before joint cells existed

        def run(progress, physics_threads, should_stop):
            return [run_sweep(spec, checkpoint_dir, progress=progress, physics_threads=physics_threads,
                              should_stop=should_stop)]

        return Task(group[0].label, work(group), spec.num_updates, run, ("sweep", (spec,), checkpoint_dir))

    done = run_programs([task(group) for group in groups], max(1, min(jobs, len(groups))), scheduler)
    by_key = {r.spec.key(): r for results in done for r in results}
    program_of = {c.spec.key(): program_label(group) for group in groups for c in group}
    return [by_key[c.spec.key()] for c in cells], [program_of[c.spec.key()] for c in cells]


def work(group):
    """Episodes per update of a program: its runs' (the thread pool's unit)."""
    return sum(len(c.spec.runs()) * c.episodes_per_update for c in group)


def program_groups(cells, joint: bool = True) -> list:
    """The programs that train `cells`: lists of cells, the most work first. With `joint`, cells
    whose specs agree on experiments.sweeps.joint.SHARED_FIELDS share one; a repeated spec is kept once."""
    unique, groups = {}, {}
    for cell in cells:
        unique.setdefault(cell.spec.key(), cell)
    for key, cell in unique.items():
        groups.setdefault(tuple(getattr(cell.spec, f) for f in SHARED_FIELDS) if joint else key, []).append(cell)
    return sorted(groups.values(), key=work, reverse=True)  # stable: ties keep the cells' order


def program_label(group):
    """A cell's label, or for a joint program its cells' labels joined."""
    return group[0].label if len(group) == 1 else "joint(" + " + ".join(c.label for c in group) + ")"


def run_joint_programs(programs: dict, checkpoint_dir: Optional[str], jobs: int) -> dict:
    """{name: [SweepResult, ...]} of {name: specs}: each group trained (or resumed) as one joint
    program, `jobs` at a time under one tqdm bar counting training episodes, the most training
    episodes first (ties in the given order), so that two run side by side to the end."""
    from experiments.sweeps.cluster import run_programs
    from htron_jax.train import make_config

    def episodes_per_update(specs):
        return sum(len(s.runs()) * make_config(s.method, **dict(s.algo_overrides)).episodes_per_update for s in specs)

    tasks = [joint_task(name, specs, checkpoint_dir, episodes_per_update(specs)) for name, specs in programs.items()]
    order = sorted(range(len(tasks)), key=lambda i: -tasks[i].num_updates * tasks[i].episodes_per_update)
    done = run_programs([tasks[i] for i in order], jobs)
    names = list(programs)
    return {names[i]: result for i, result in zip(order, done)}
