"""The verdict cut into slices (experiments/verdict/slices.py): each slice trains its group's
methods on its cells and seeds, and the assembled folder is byte for byte an uncut run's."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from experiments.common.provenance import atomic_write_csv
from experiments.verdict import cells as c
from experiments.verdict import readout, slices

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def cells():
    with open(os.path.join(REPO, c.SELECTION)) as f:
        return c.make_cells(True, json.load(f))


def test_a_slice_holds_its_groups_methods_on_its_cells_and_seeds(cells):
    added = slices.slice_cells(cells, "added", "budget", (0,))
    assert [cell.name for cell in added] == ["budget"] and [s.method for s in added[0].specs] == ["sac"]
    assert added[0].specs[0].seeds == (0,) and added[0].reads == cells[-1].reads
    paper = slices.slice_cells(cells, "paper", "120", (1,))
    assert [cell.name for cell in paper] == [cell.name for cell in cells if cell.name != "budget"]
    assert all("sac" not in [s.method for s in cell.specs] and {s.seeds for s in cell.specs} == {(1,)} for cell in paper)
    with pytest.raises(ValueError, match="one of"):
        slices.slice_cells(cells, "mine", "all", (0,))


def _row(cell, method, read, seed, value):
    return dict(cell=cell, reading="r", scenario="goal", read=read, episodes=4, method=method, seed=seed,
                final_return=value, goal_fraction=0.0)


def test_assembly_orders_rows_as_the_uncut_run_and_leaves_a_partial_added_group_out(tmp_path):
    specs = lambda *ms: tuple(SimpleNamespace(method=m) for m in ms)  # noqa: E731
    cells = [SimpleNamespace(name="a", specs=specs("htron", "ppo", "sac"), reads=(("1x", 4),)),
             SimpleNamespace(name="budget", specs=specs("htron", "sac"), reads=(("1x", 4), ("3x", 12)))]
    uncut = [_row(cell.name, s.method, read, seed, 0.1 * seed + len(s.method))
             for cell in cells for s in cell.specs for read, _ in cell.reads for seed in (0, 1)]
    by_slice = {"paper_all_seeds_1-1": [r for r in uncut if r["method"] != "sac" and r["seed"] == 1],
                "paper_all_seeds_0-0": [r for r in uncut if r["method"] != "sac" and r["seed"] == 0],
                "added_all_seeds_0-1": [r for r in uncut if r["method"] == "sac"]}
    for name, rows in by_slice.items():
        atomic_write_csv(str(tmp_path / "slices" / name / "per_seed.csv"), rows)
    atomic_write_csv(str(tmp_path / "uncut.csv"), uncut)
    text, _, used, left_out = slices.assemble_rows(str(tmp_path), cells, (0, 1))
    assert text == (tmp_path / "uncut.csv").read_text() and left_out == [] and len(used) == 3
    # SAC's seed 1 pending: its group is left out whole, never half-read
    atomic_write_csv(str(tmp_path / "slices" / "added_all_seeds_0-1" / "per_seed.csv"),
                     [r for r in uncut if r["method"] == "sac" and r["seed"] == 0])
    text, _, _, left_out = slices.assemble_rows(str(tmp_path), cells, (0, 1))
    assert left_out == ["added"] and ",sac," not in text
    os.remove(tmp_path / "slices" / "paper_all_seeds_0-0" / "per_seed.csv")
    with pytest.raises(ValueError, match="the paper's slices miss"):
        slices.assemble_rows(str(tmp_path), cells, (0, 1))


def test_assemble_reads_the_slices_rows_and_writes_nothing_when_the_read_out_fails(tmp_path):
    """per_seed.csv is written with the tables, never before them: a read-out that fails (the
    planners' scales, a plot) leaves the committed verdict folder whole."""
    specs = lambda *ms: tuple(SimpleNamespace(method=m) for m in ms)  # noqa: E731
    cells = [c.Cell("a", "r", "goal", specs("htron", "sac"), (("1x", 4),))]
    rows = [_row("a", m, "1x", seed, 1.5 * seed + len(m)) for m in ("htron", "sac") for seed in (0, 1)]
    for name, group in (("paper_all_seeds_0-1", "htron"), ("added_all_seeds_0-1", "sac")):
        atomic_write_csv(str(tmp_path / "slices" / name / "per_seed.csv"), [r for r in rows if r["method"] == group])
        (tmp_path / "slices" / name / "manifest.json").write_text(json.dumps({"git_commit": "c", "wall_time_s": 1}))
    (tmp_path / "per_seed.csv").write_text("the committed verdict\n")
    seen = {}

    def failing_read_out(folder, kept, read_rows, check, t0, config):
        seen.update(rows=read_rows, config=config, methods=[s.method for s in kept[0].specs])
        raise RuntimeError("the planners failed")

    with pytest.raises(RuntimeError, match="the planners failed"):
        slices.assemble(str(tmp_path), cells, dict(seeds=(0, 1), updates=4), failing_read_out, {})
    assert (tmp_path / "per_seed.csv").read_text() == "the committed verdict\n"
    atomic_write_csv(str(tmp_path / "expected.csv"), rows)
    assert seen["rows"] == readout.load_per_seed(str(tmp_path / "expected.csv"))
    assert seen["methods"] == ["htron", "sac"] and seen["config"]["with_added"] is True
    assert sorted(seen["config"]["assembled_from"]) == ["slices/added_all_seeds_0-1", "slices/paper_all_seeds_0-1"]


def test_the_prefix_check_of_committed_returns_is_readouts_on_the_runs():
    def run(method, returns):
        r = np.asarray(returns, float)
        return SimpleNamespace(spec=SimpleNamespace(method=method, seeds=tuple(range(r.shape[0]))),
                               metrics={"return": r[:, None, :]})

    long = [run("htron", np.arange(12.0).reshape(2, 6)), run("ppo", np.ones((2, 6)))]
    short = [run("htron", np.arange(12.0).reshape(2, 6)[:, :2]), run("ppo", np.ones((2, 2)) + 0.5)]
    rows = slices.prefix_rows({"budget": long, "fig2/goal": short}, 2)
    seeds_apart = [rows[i] for i in (0, 2, 4, 6)], [rows[i] for i in (1, 3, 5, 7)]
    assert slices.prefix_check_of_rows(rows, 2) == readout.prefix_check(long, short, 2)
    assert slices.prefix_check_of_rows(seeds_apart[0] + seeds_apart[1], 2) == readout.prefix_check(long, short, 2)


def test_cli_refuses_a_slice_without_its_group_and_seeds_outside_the_verdicts(capsys):
    from experiments.verdict.__main__ import parse_args

    for argv, message in ((["--seeds", "0-3"], "give --slice too"), (["--slice", "added", "--seeds", "18-25"],
                                                                     "must lie in the verdict's seeds"),
                          (["--slice", "added", "--assemble"], "give one")):
        with pytest.raises(SystemExit) as stop:
            parse_args(argv)
        assert stop.value.code == 2 and message in capsys.readouterr().err, argv
    assert parse_args(["--slice", "added", "--cells", "budget", "--seeds", "2-3"]).seeds == (2, 3)


@pytest.mark.slow  # two QUICK verdicts (uncut, and in four slices): about 10 min on 2 cores
def test_the_assembled_quick_verdict_is_byte_for_byte_the_uncut_one(tmp_path):
    env = {**os.environ, "PYTHONPATH": REPO}

    def verdict(folder, *argv):
        subprocess.run([sys.executable, "-m", "experiments.verdict", "--quick", "--out", str(folder), *argv], cwd=REPO,
                       env=env, check=True, timeout=2400, capture_output=True)

    verdict(tmp_path / "uncut")
    for argv in (("--slice", "paper", "--seeds", "0-0"), ("--slice", "paper", "--seeds", "1-1"),
                 ("--slice", "added", "--cells", "120"), ("--slice", "added", "--cells", "budget")):
        verdict(tmp_path / "cut", *argv)
    verdict(tmp_path / "cut", "--assemble")
    for name in ("per_seed.csv", "differences.csv", "differences.md", "scales.csv", "rl_report.csv", "which_method.csv"):
        assert (tmp_path / "cut" / name).read_bytes() == (tmp_path / "uncut" / name).read_bytes(), name
    cut, uncut = (json.loads((tmp_path / f / "manifest.json").read_text()) for f in ("cut", "uncut"))
    assert cut["prefix_check"] == uncut["prefix_check"] and cut["config"]["with_added"] is True
