"""One line per training program as it ends, with the time left for the whole command, from
measured costs: each program's cost (experiments/sweeps/schedule.py) in seconds, at the seconds
per cost unit the command's finished programs took (before one finishes: SECONDS_PER_UNIT).
Brax's `progress_fn` habit: the schedulers call it; it prints, and holds nothing a result needs."""

from __future__ import annotations

import time

from experiments.sweeps.schedule import program_cost

# Fig. 2's goal program of the six (6 methods x 6 seeds x 120 episodes x 300 steps: 1.3e6 cost
# units) trained in 230 s beside another program on 2 cores, from scratch (measured at today's code).
SECONDS_PER_UNIT = 230 / 1.296e6
MIN_TRAINED_S = 5.0  # a program that ended sooner was loaded from its checkpoint: not a measurement


def task_cost(task) -> float:
    """A Task's cost units: its specs' program_cost, else its episodes (a task without specs)."""
    if task.job is not None:
        return program_cost(task.job[1])
    return float(task.num_updates * task.episodes_per_update) * 300


class ProgramLog:
    def __init__(self, tasks, jobs: int, write=print):
        self.cost = {t.name: task_cost(t) for t in tasks}
        self.jobs, self.write, self.measured, self.left = jobs, write, [], dict(self.cost)
        self.t0, self.n, self.done = time.time(), len(tasks), 0
        if self.n > 1:
            self.write(f"{self.n} programs, about {self._eta() / 60:.0f} min in all (estimated from measured costs)")

    def _seconds_per_unit(self) -> float:
        return sum(s for s, _ in self.measured) / sum(c for _, c in self.measured) if self.measured else SECONDS_PER_UNIT

    def _eta(self) -> float:
        """Seconds left: the programs not finished, `jobs` at a time, at the measured rate."""
        left = sorted(self.left.values(), reverse=True)
        lanes = [0.0] * max(1, min(self.jobs, len(left)))
        for cost in left:  # longest first onto the lane that frees first, as the schedulers run them
            lanes[lanes.index(min(lanes))] += cost
        return max(lanes, default=0.0) * self._seconds_per_unit()

    def finished(self, name: str, seconds: float):
        self.done += 1
        self.left.pop(name, None)
        if seconds >= MIN_TRAINED_S:
            self.measured.append((seconds, self.cost[name]))
        how = f"in {seconds:.0f} s" if seconds >= MIN_TRAINED_S else "loaded from its checkpoint"
        tail = f"; about {self._eta() / 60:.0f} min left" if self.left else f"; all done in {time.time() - self.t0:.0f} s"
        self.write(f"program {self.done}/{self.n} done: {name} {how}{tail}")
