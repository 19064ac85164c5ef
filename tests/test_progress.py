"""The one line per program and the time left (experiments/sweeps/progress.py)."""

from __future__ import annotations

import pytest

from experiments.sweeps import progress
from experiments.sweeps.thread_pool import Task, run_in_threads


def _task(name, cost_units):
    return Task(name, 1, cost_units, lambda progress_fn, physics_threads, should_stop: name)


def test_the_time_left_packs_the_programs_left_onto_the_jobs_at_the_measured_rate(monkeypatch):
    lines = []
    monkeypatch.setattr(progress, "task_cost", lambda task: float(task.num_updates))
    log = progress.ProgramLog([_task("a", 400), _task("b", 300), _task("c", 200), _task("d", 100)], 2, lines.append)
    assert lines[0] == f"4 programs, about {round(500 * progress.SECONDS_PER_UNIT / 60)} min in all (estimated from measured costs)"
    log.finished("a", 600.0)  # 1.5 s per unit measured; left: b 300 | c + d 300 -> 450 s
    assert lines[-1] == "program 1/4 done: a in 600 s; about 8 min left"
    log.finished("b", 1.0)  # loaded from its checkpoint: not a measurement; left c | d -> 200 units x 1.5 s
    assert lines[-1] == "program 2/4 done: b loaded from its checkpoint; about 5 min left"
    log.finished("c", 300.0)
    log.finished("d", 150.0)
    assert lines[-1].startswith("program 4/4 done: d in 150 s; all done in ")


def test_every_program_of_a_threaded_run_prints_its_line(capsys):
    assert run_in_threads([_task("x", 1), _task("y", 1)], 2) == ["x", "y"]
    err = capsys.readouterr().err
    assert "2 programs, about" in err and "program 1/2 done:" in err and "program 2/2 done:" in err
    with pytest.raises(ValueError, match="jobs must be a positive integer"):
        run_in_threads([_task("x", 1)], 0)


@pytest.mark.parametrize("jobs", [0, -1, 1.5, True, "2"])
def test_every_runner_refuses_a_bad_jobs_naming_it(jobs):
    """One check (thread_pool.check_jobs) serves the threads, the cluster engines and run_commands."""
    from experiments.sweeps.cluster import run_programs
    from experiments.sweeps.many import run_commands

    for run in (lambda: run_in_threads([], jobs), lambda: run_programs([], jobs), lambda: run_commands([], None, jobs)):
        with pytest.raises(ValueError, match=f"jobs must be a positive integer, got {jobs!r}"):
            run()
