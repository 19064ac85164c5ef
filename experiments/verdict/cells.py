"""The cells of protocol amendment 8, each one joint training program (experiments/sweeps/joint.py).

| cell                   | methods                                    | episodes            |
| fig2/<scenario>        | all six and SAC                            | 120                 |
| reading/<label>        | all six and SAC, goal                      | 120                 |
| budget                 | HTRON, Reinforce, PPO, PPO (Cauchy), SAC   | 1200, read at 120, 360, 1200 |

Every method that is not the paper's (`htron_jax.registry`, SAC) joins every cell through
amendment 13, each in a program of its own.

The two readings are the first two, in protocol order, that passed R4 in the current study run
other than the chosen one (results/study/selection.json): a rule, so no one picks them.
"""

from __future__ import annotations

import dataclasses
import json
import os

from envs.config import NavConfig
from experiments.common.provenance import REPO_ROOT
from experiments.paper import settings as paper  # its method tables: read at each access
from experiments.paper.settings import run_algo, run_spec
from experiments.study.protocol import READINGS
from experiments.sweeps import grid as g
from htron_jax import registry

SEEDS = tuple(range(20))  # 0-5 are Fig. 2's reported seeds, 6-19 new (amendment 8)
SIGMA = 0.25
BUDGET_PAPER_METHODS = ("htron", "reinforce", "ppo", "ppo_cauchy")  # amendment 8's; the others join (amendment 13)
BUDGET_MULTIPLES = (1, 3, 10)  # read from the 10x runs at these multiples of the paper's budget
PRESET = "calibrated"
FULL = dict(seeds=SEEDS, updates=120, chunk=10, last=20)
QUICK = dict(seeds=(0, 1), updates=4, chunk=2, last=2)  # a smoke test: reads at 4, 12 and 40 episodes
SELECTION = os.path.join("results", "study", "selection.json")


@dataclasses.dataclass(frozen=True)
class Cell:
    """One joint program: its specs (one per method) and where its episodes are read: `reads`
    is ((label, last episode), ...); each read averages the LAST episodes before it."""

    name: str
    reading: str
    scenario: str
    specs: tuple
    reads: tuple


def budget_methods(with_added: bool = True) -> tuple:
    """The budget cell's methods: amendment 8's four, then every method that is not the paper's."""
    return BUDGET_PAPER_METHODS + (registry.names(in_paper=False) if with_added else ())


def programs_of(cells) -> dict:
    """{program name: specs}: each cell's paper methods as one joint program, and each method
    that is not the paper's (SAC) as a program of its own, so adding it moves no other run."""
    alone = set(registry.names(in_paper=False))
    programs = {}
    for cell in cells:
        paper = [s for s in cell.specs if s.method not in alone]
        if paper:  # a slice of the added methods alone has none
            programs[cell.name] = paper
        programs.update({f"{cell.name} ({s.method})": [s] for s in cell.specs if s.method in alone})
    return programs


def cell_results(cells, by_program: dict) -> dict:
    """{cell name: [SweepResult in the cell's spec order]} from programs_of's results."""
    by_key = {r.spec.key(): r for results in by_program.values() for r in results}
    return {cell.name: [by_key[s.key()] for s in cell.specs] for cell in cells}


def other_readings(selection: dict, protocol_order, n: int = 2) -> list:
    """The first `n` readings, in protocol order, that passed R4, other than the chosen one."""
    r4, chosen = selection["r4"], selection["reading"]
    missing = [label for label in protocol_order if label not in r4]
    if missing:
        raise ValueError(f"other_readings: selection has no R4 result for {missing}; re-run `make study`")
    passed = [label for label in protocol_order if r4[label]["pass"] and label != chosen]
    if len(passed) < n:
        raise ValueError(f"other_readings: only {passed} passed R4 besides {chosen!r}; amendment 8 needs {n}")
    return passed[:n]


def reading_env(env_args) -> tuple:
    """A study reading's --env assignments (one value each) as a spec's env_overrides, on the C engine."""
    fields = {k: v for k, v in g.field_types(NavConfig).items() if k != "scenario"}
    parsed = g.parse_assignments(env_args, fields, "--env")
    many = [k for k, values in parsed if len(values) != 1]
    if many:
        raise ValueError(f"reading_env: a reading fixes one value per field, got several for {many}")
    return (("backend", "c"),) + tuple(sorted((k, values[0]) for k, values in parsed))


def _spec(method, scenario, size, budget=1, env_overrides=None):
    spec = run_spec(method, scenario, SIGMA, size is QUICK, PRESET, budget)
    spec = dataclasses.replace(spec, seeds=size["seeds"], num_updates=budget * size["updates"],
                               chunk_updates=budget * size["chunk"])
    if env_overrides is not None:  # another reading: its env on the literal one, the tuned learning rates kept
        spec = dataclasses.replace(spec, env_overrides=env_overrides)
    return spec


def make_cells(quick: bool, selection: dict = None, with_added: bool = True) -> list:
    """Every cell of amendment 8 (`selection`: results/study/selection.json's contents); without
    `with_added`, the paper's six only (SAC's cells pending)."""
    size = QUICK if quick else FULL
    if selection is None:
        with open(os.path.join(REPO_ROOT, SELECTION)) as f:  # the committed study's, from any working directory
            selection = json.load(f)
    one = (("1x", size["updates"]),)
    compared = paper.COMPARED if with_added else paper.METHODS
    cells = [Cell(f"fig2/{sc}", selection["reading"], sc, tuple(_spec(m, sc, size) for m in compared), one)
             for sc in ("goal", "obstacles", "terrain")]
    env_args = {label: env for label, env, _, _ in READINGS}
    for label in other_readings(selection, [r[0] for r in READINGS]):
        env = reading_env(env_args[label])
        cells.append(Cell(f"reading/{label}", label, "goal",
                          tuple(_spec(m, "goal", size, env_overrides=env) for m in compared), one))
    top = BUDGET_MULTIPLES[-1]
    cells.append(Cell("budget", selection["reading"], "goal",
                      tuple(_spec(m, "goal", size, budget=top) for m in budget_methods(with_added)),
                      tuple((f"{k}x", k * size["updates"]) for k in BUDGET_MULTIPLES)))
    for cell in cells:  # every method keeps its tuned learning rate (amendment 8)
        for spec in cell.specs:
            want = dict(run_algo(spec.method, quick, PRESET))
            if dict(spec.algo_overrides) != want:
                raise AssertionError(f"{cell.name}/{spec.method}: algo_overrides {spec.algo_overrides} != {want}")
    return cells
