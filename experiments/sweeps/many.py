"""Several sweep commands trained together: `run_commands([argv, ...], checkpoint_dir)`.

The study trains many readings that differ in a field or two (experiments/study/). Run one
after another, each is a few small programs; here the cells of every command are pooled, so
cells sharing an env and sizes train in one joint program (experiments/sweeps/programs.py), and
the programs of all commands run `jobs` at a time. Every command still gets its own folder,
exactly as `python -m experiments.sweeps ARGV` writes it: the numbers are the ones that command
gives alone (joint programs are bit-identical per cell), and its manifest records the command,
plus a `shared_run` naming the commands it trained with, whose wall time they all share.
"""

from __future__ import annotations

import hashlib
import os
import shlex
import time

from experiments.sweeps import cli as sweep
from experiments.sweeps import thread_pool
from experiments.sweeps.programs import train_cells


def run_commands(argvs, checkpoint_dir: str, jobs=None) -> list:
    """Each argv's output folder, after training all of them together (resumable: checkpoints of
    the shared programs go to `checkpoint_dir`; a rerun with the same commands restores them).
    Each argv's own --jobs and --checkpoints are ignored; `jobs` (default min(4, CPUs)) counts
    programs at once over all commands."""
    t0 = time.time()
    commands = [sweep.prepare(list(argv)) for argv in argvs]
    outs = [c.out for c in commands]
    if len(set(outs)) != len(outs):
        raise ValueError(f"run_commands: two commands write to the same folder ({outs})")
    if jobs is None:
        jobs = max(1, min(4, os.cpu_count() or 1))
    thread_pool.check_jobs(jobs)
    cells = [cell for c in commands for cell in c.cells]
    engine = []  # how the shared programs ran, in every command's manifest
    results, program_of = train_cells(cells, checkpoint_dir, jobs, engine_fn=engine.append)
    programs = list(dict.fromkeys(program_of))
    lines = [shlex.join(["python", "-m", "experiments.sweeps", *c.argv]) for c in commands]
    shared = {"id": hashlib.sha256("\n".join(lines).encode()).hexdigest()[:12], "commands": lines,
              "programs": programs, "train_wall_s": round(time.time() - t0, 2),
              "note": "trained together (experiments/sweeps/many.py); each folder's numbers are those of its own "
                      "command run alone, and wall_time_s is the shared run's, counted once"}
    written, start = [], 0
    for c in commands:
        mine, mine_programs = results[start:start + len(c.cells)], program_of[start:start + len(c.cells)]
        start += len(c.cells)
        mine_programs = list(dict.fromkeys(mine_programs))
        written.append(sweep.write_outputs(c, mine, mine_programs, min(jobs, len(programs)), t0, shared_run=shared,
                                           engine=engine))
    return written
