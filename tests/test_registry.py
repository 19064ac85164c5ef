"""The method registry (htron_jax/registry.py): a toy method registered here trains through the
sweep engine and shows up, with its label, wherever a consumer lists methods; the built-in
entries keep their order; no module special-cases a method by name.

Tiny: one seed, 2 updates of 20-step episodes (C physics), an 8-unit policy."""

from __future__ import annotations

import ast
import glob
import json
import os

import numpy as np
import pytest

import toy_method
from experiments.common import budget
from experiments.docs import blocks
from experiments.paper import settings as paper
from experiments.paper import train_all
from experiments.study import tune
from experiments.sweeps import cli as sweep
from experiments.sweeps import schedule
from experiments.sweeps.runner import RunSpec, per_episode, run_sweep
from experiments.verdict import cells as verdict_cells
from experiments.verdict import readout
from htron_jax import registry
from htron_jax.train import make_config, make_trainer
from toy_envs import PointGoalEnv

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAPER = ("htron", "reinforce", "ppo", "trpo", "ppo_cauchy", "trpo_cauchy")
TOY = registry.Method("toy", toy_method, toy_method.ToyConfig(), "Toy (a test's)", "tab:pink",
                      lambda config, episode_length: 3, short_label="Toy", cost=2.5,
                      quick_overrides={"gamma": 0.9}, tuned={"literal": {}, "calibrated": {"learning_rate": 0.002}})
TINY = RunSpec(method="toy", scenario="goal", seeds=(0,), sigmas=(0.25,), num_updates=2, chunk_updates=2,
               env_overrides=(("backend", "c"), ("episode_length", 20)), algo_overrides=(("hidden_sizes", (8,)),))


@pytest.fixture(scope="module")
def toy():
    """TOY registered for this module's tests, and removed after them: other tests see the usual registry."""
    registry.register(TOY)
    try:
        yield TOY
    finally:
        registry.unregister("toy")
        assert "toy" not in registry.names()


def test_the_built_in_methods_keep_their_order_and_facts():
    assert registry.names() == PAPER + ("sac",)  # the order of every program, plot and table
    assert registry.names(in_paper=True) == PAPER and registry.names(in_paper=False) == ("sac",)
    sac = registry.get("sac")
    assert (sac.cost, dict(sac.quick_overrides), sac.learns_its_scale) == (15.0, {"min_replay": 256}, True)
    assert registry.get("htron").label == "HTRON (ours)" and registry.get("htron").short_label == "HTRON"


def test_a_bad_name_is_an_error_naming_it_and_the_valid_ones():
    with pytest.raises(ValueError, match=r"got 'nope'") as e:
        registry.get("nope")
    assert all(name in str(e.value) for name in registry.names())
    with pytest.raises(ValueError, match="taken"):
        registry.register(registry.get("ppo"))
    with pytest.raises(ValueError, match="label"):
        registry.register(registry.Method("unlabelled", toy_method, toy_method.ToyConfig(), "", "tab:pink",
                                          registry.one_step))
    with pytest.raises(ValueError, match="unknown config field"):
        registry.register(registry.Method("typo", toy_method, toy_method.ToyConfig(), "Typo", "tab:pink",
                                          registry.one_step, tuned={"calibrated": {"learnig_rate": 1.0}}))
    assert "unlabelled" not in registry.names() and "typo" not in registry.names()


def test_the_toy_trains_through_the_sweep_engine(toy):
    assert type(make_config("toy")) is toy_method.ToyConfig
    assert make_trainer(PointGoalEnv(), make_config("toy"), episode_length=5).episode_length == 5
    result = run_sweep(TINY)
    ret = per_episode(result, "return")
    assert ret.shape == (1, 2) and np.isfinite(ret).all()
    assert budget.gradient_steps(result) == 2 * 3  # its own counter, 3 per update


def test_the_toy_is_listed_with_its_label_wherever_methods_are(toy):
    assert paper.COMPARED == PAPER + ("sac", "toy") and paper.NOT_IN_THE_PAPER == ("sac", "toy")
    assert paper.METHODS == PAPER and "toy" not in paper.GAUSSIAN + paper.LEARNS_ITS_SCALE
    assert (paper.LABELS["toy"], paper.COLORS["toy"], blocks.labels()["toy"]) == ("Toy (a test's)", "tab:pink", "Toy")
    assert paper.figure_methods("fig2", with_added=True)[-1] == "toy" and "toy" not in paper.FIGURE_METHODS["fig2"]
    assert paper.QUICK_ALGO["toy"] == {"gamma": 0.9}
    assert paper.ALGO_PRESETS["calibrated"]["toy"] == {"learning_rate": 0.002}
    spec = paper.run_spec("toy", "goal", 0.25, quick=True, preset="calibrated")
    assert dict(spec.algo_overrides) == {"learning_rate": 0.002, "gamma": 0.9}
    # the sweep CLI: its help, and the preset's fields of the method
    assert "toy" in sweep.parser().format_help()
    (cell,) = sweep.make_cells(sweep.parse_grid(sweep.parser().parse_args(["--methods", "toy"])))
    assert dict(cell.spec.algo_overrides) == {"learning_rate": 0.002}


def test_the_toy_is_a_program_of_its_own_and_moves_no_other_run(toy):
    with_toy = train_all.split_by_method(train_all.groups_of("fig2", False, paper.COMPARED, ("goal",), "calibrated"))
    without = train_all.split_by_method(train_all.groups_of("fig2", False, PAPER + ("sac",), ("goal",), "calibrated"))
    assert {k: v for k, v in with_toy.items() if k[2] != "toy"} == without
    assert [s.method for s in with_toy[("goal", (0.25,), "toy")]] == ["toy"]
    (spec,) = with_toy[("goal", (0.25,), "toy")]  # its registry `cost` (2.5) x the goal scene's (1) x its env steps
    steps = (len(spec.runs()) * spec.num_updates * make_config("toy").episodes_per_update
             * paper.env_config(spec).episode_length)
    assert schedule.program_cost([spec]) == 2.5 * steps


def test_the_verdict_trains_the_toy_in_every_cell_and_reads_htron_minus_it(toy):
    with open(verdict_cells.SELECTION) as f:
        cells = verdict_cells.make_cells(True, json.load(f))
    assert all(cell.specs[-1].method == "toy" for cell in cells) and verdict_cells.budget_methods()[-1] == "toy"
    programs = verdict_cells.programs_of(cells)
    assert all([s.method for s in programs[f"{cell.name} (toy)"]] == ["toy"] for cell in cells)
    rows = [dict(cell="fig2/goal", reading="r", read="1x", method=m, seed=seed, final_return=float(seed + i),
                 goal_fraction=0.0) for i, m in enumerate(("htron", "reinforce", "ppo", "toy")) for seed in range(3)]
    diffs = readout.differences(rows, ("ppo", "reinforce"))
    toy_rows = {d["metric"]: d for d in diffs if d["comparison"] == "htron - toy"}
    assert toy_rows["return"]["baseline"] == "toy" and toy_rows["return"]["diff"] == pytest.approx(-3.0)


def test_the_study_tunes_the_toy_with_the_added_methods(toy, monkeypatch):
    asked = []
    monkeypatch.setattr(tune, "stage_tune", lambda s, reading, jobs, methods, stem: asked.append((methods, stem)))
    tune.stage_tune_chosen(False, added=True)
    assert asked == [(("sac", "toy"), "tuning_added")]


# ---------------------------------------------------------------------------- no special cases
SUBJECT = "htron"  # the method the study tests: every read-out is HTRON minus another, so naming it is the point
ALLOWED = {  # (file, name): where naming a method is what the file is for
    ("experiments/bench/sac.py", "sac"),  # make bench-sac compares our SAC with Brax's
}


def _strings(node):
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return [node.value]
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return [s for e in node.elts for s in _strings(e)]
    return []


def special_cases(path, names, others):
    """(line, name, why) of each place in `path` that names a method to treat it apart: any
    mention of a method that is not the paper's, a comparison with another method's name than
    SUBJECT, and a dict keyed by method names (a table of their facts)."""
    found = []
    for node in ast.walk(ast.parse(open(path).read())):
        if isinstance(node, ast.Constant) and node.value in others:
            found.append((node.lineno, node.value, "names a method that is not the paper's"))
        elif isinstance(node, ast.Compare):
            found += [(node.lineno, s, "compares with a method's name") for side in (node.left, *node.comparators)
                      for s in _strings(side) if s in names and s != SUBJECT]
        elif isinstance(node, ast.Dict):
            found += [(node.lineno, k.value, "keys a table by method") for k in node.keys
                      if isinstance(k, ast.Constant) and k.value in names]
    return found


def test_no_module_special_cases_a_method_by_name():
    own = {os.path.abspath(m.module.__file__) for m in registry.methods()} | {os.path.abspath(registry.__file__)}
    paths = [p for p in glob.glob(os.path.join(ROOT, "experiments", "**", "*.py"), recursive=True)
             + glob.glob(os.path.join(ROOT, "htron_jax", "**", "*.py"), recursive=True) if os.path.abspath(p) not in own]
    names, others = set(registry.names()), set(registry.names(in_paper=False))
    bad = [f"{rel}:{line}: {name!r} ({why})" for p in sorted(paths) for rel in [os.path.relpath(p, ROOT)]
           for line, name, why in special_cases(p, names, others) if (rel, name) not in ALLOWED]
    assert not bad, "read the method's entry in htron_jax/registry.py instead:\n" + "\n".join(bad)


def test_the_scan_finds_a_special_case(tmp_path):
    path = tmp_path / "m.py"
    path.write_text('COST = {"ppo": 2.0}\nif method == "trpo" or method in ("sac",):\n    pass\nok = method == "htron"\n')
    assert set(special_cases(str(path), set(registry.names()), {"sac"})) == {
        (1, "ppo", "keys a table by method"), (2, "trpo", "compares with a method's name"),
        (2, "sac", "compares with a method's name"), (2, "sac", "names a method that is not the paper's")}
