"""How sweep cells become training programs: cells that differ only in method and static
algorithm fields share one joint program (experiments/sweeps/joint.py); the programs run `jobs`
at a time in threads (experiments/sweeps/thread_pool.py) or as tasks on a Dask cluster
(experiments/sweeps/cluster.py), longest first (experiments/sweeps/schedule.py). Used by the sweep
CLI for one command, by experiments/sweeps/many.py for several, and (run_joint_programs) by the
verdict, the ablation and the sigma test."""

from __future__ import annotations

from typing import Callable, Optional

from experiments.sweeps.cluster import run_programs
from experiments.sweeps.joint import SHARED_FIELDS, joint_task
from experiments.sweeps.runner import run_sweep
from experiments.sweeps.schedule import episodes_per_update, longest_first
from experiments.sweeps.thread_pool import Task


def train_cells(cells, checkpoint_dir, jobs: int, joint: bool = True, scheduler=None,
                engine_fn: Optional[Callable] = None):
    """(SweepResult, program label) of each cell: every cell trained or resumed, `jobs` programs at
    once (experiments.sweeps.thread_pool), longest first. With `joint`, cells whose specs differ only in
    method and algo overrides (experiments.sweeps.joint.SHARED_FIELDS) share ONE program, whose numbers
    are bit-identical to each cell's own; a spec given twice is trained once. `scheduler`: a Dask
    scheduler's address (experiments.sweeps.cluster; default $DASK_SCHEDULER_ADDRESS, else in-process);
    `engine_fn(record)`: how the programs ran (run_programs), for the caller's manifest."""
    groups = program_groups(cells, joint)

    def task(group):
        specs = [c.spec for c in group]
        if len(group) > 1:  # a short name for the bar; the manifest keeps every cell's label
            return joint_task(f"joint[{len(group)} cells: {group[0].label}, ...]", specs, checkpoint_dir,
                              episodes_per_update(specs))
        spec = group[0].spec  # alone: run_sweep's checkpoint key, as before joint cells existed

        def run(progress, physics_threads, should_stop):
            return [run_sweep(spec, checkpoint_dir, progress=progress, physics_threads=physics_threads,
                              should_stop=should_stop)]

        return Task(group[0].label, episodes_per_update(specs), spec.num_updates, run,
                    ("sweep", (spec,), checkpoint_dir))

    done = run_programs([task(group) for group in groups], max(1, min(jobs, len(groups))), scheduler,
                        engine_fn=engine_fn)
    by_key = {r.spec.key(): r for results in done for r in results}
    program_of = {c.spec.key(): program_label(group) for group in groups for c in group}
    return [by_key[c.spec.key()] for c in cells], [program_of[c.spec.key()] for c in cells]


def program_groups(cells, joint: bool = True) -> list:
    """The programs that train `cells`: lists of cells, longest first (schedule.longest_first). With
    `joint`, cells whose specs agree on experiments.sweeps.joint.SHARED_FIELDS share one; a repeated
    spec is kept once."""
    unique, groups = {}, {}
    for cell in cells:
        unique.setdefault(cell.spec.key(), cell)
    for key, cell in unique.items():
        groups.setdefault(tuple(getattr(cell.spec, f) for f in SHARED_FIELDS) if joint else key, []).append(cell)
    return longest_first(groups.values(), lambda group: [c.spec for c in group])  # stable: ties keep the cells' order


def program_label(group):
    """A cell's label, or for a joint program its cells' labels joined."""
    return group[0].label if len(group) == 1 else "joint(" + " + ".join(c.label for c in group) + ")"


def run_joint_programs(programs: dict, checkpoint_dir: Optional[str], jobs: int,
                       engine_fn: Optional[Callable] = None) -> dict:
    """{name: [SweepResult, ...]} of {name: specs}: each group trained (or resumed) as one joint
    program, `jobs` at a time under one tqdm bar counting training episodes, longest first
    (schedule.longest_first; ties in the given order), so that two run side by side to the end.
    `engine_fn(record)`: how the programs ran (run_programs), for the caller's manifest."""
    order = list(longest_first(programs))
    tasks = [joint_task(name, programs[name], checkpoint_dir, episodes_per_update(programs[name])) for name in order]
    done = run_programs(tasks, jobs, engine_fn=engine_fn)
    by_name = dict(zip(order, done))
    return {name: by_name[name] for name in programs}
