"""The verdict's read-outs (protocol amendments 8 and 10) on hand-made inputs: Welch intervals
against scipy, the held-out best-Gaussian rule, the differences with Holm's reading, the prefix
check, the cells, and the read-out-only path against the committed tables."""

from __future__ import annotations

import json
import math
import os
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import stats

from experiments.common.stats import holm, resolvable_difference, welch_diff_ci95
from experiments.study.protocol import READINGS
from experiments.verdict import cells as c
from experiments.verdict import readout
from experiments.verdict.__main__ import main, parse_args


def test_welch_interval_matches_scipy_and_resolution_is_the_t_based_power_rule():
    a, b = [3.0, 5.0, 4.0, 8.0, 6.0], [1.0, 2.0, 2.5, 1.5]
    w = welch_diff_ci95(a, b)
    ref = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    se = math.sqrt(np.var(a, ddof=1) / 5 + np.var(b, ddof=1) / 4)  # by hand
    assert w["diff"] == pytest.approx(5.2 - 1.75)
    assert (w["low"], w["high"]) == pytest.approx((ref.low, ref.high))
    va, vb = np.var(a, ddof=1) / 5, np.var(b, ddof=1) / 4
    assert w["dof"] == pytest.approx((va + vb) ** 2 / (va**2 / 4 + vb**2 / 3))
    assert w["se"] == pytest.approx(se) and w["resolvable"] == pytest.approx(resolvable_difference(se, w["dof"]))
    approx = stats.t.ppf(0.975, w["dof"]) + stats.t.ppf(0.80, w["dof"])  # t quantiles, not 2.8
    assert w["resolvable"] / se == pytest.approx(approx, rel=0.02) and w["resolvable"] > 3.0 * se


def test_welch_of_two_constant_samples_is_the_point_itself():
    w = welch_diff_ci95([0.0] * 20, [0.0] * 20)
    assert (w["diff"], w["low"], w["high"], w["se"], w["resolvable"]) == (0.0, 0.0, 0.0, 0.0, 0.0)
    assert w["dof"] == 38.0


@pytest.mark.parametrize("a, b, message", [([1.0], [1.0, 2.0], "shapes \\(1,\\)"), ([1.0, np.nan], [1.0, 2.0], "nan"),
                                           ([[1.0, 2.0]], [1.0, 2.0], "shapes \\(1, 2\\)")])
def test_welch_rejects_bad_samples_naming_them(a, b, message):
    with pytest.raises(ValueError, match=message):
        welch_diff_ci95(a, b)


SELECTION = {"reading": "chosen", "r4": {"literal": {"pass": False}, "a": {"pass": True}, "chosen": {"pass": True},
                                        "b": {"pass": False}, "c": {"pass": True}, "d": {"pass": True}}}


def test_other_readings_are_the_first_two_r4_passes_in_protocol_order_but_the_chosen():
    assert c.other_readings(SELECTION, ["literal", "a", "chosen", "b", "c", "d"]) == ["a", "c"]
    with pytest.raises(ValueError, match="only"):
        c.other_readings(SELECTION, ["literal", "chosen", "b", "c"])
    with pytest.raises(ValueError, match="no R4 result for \\['e'\\]"):
        c.other_readings(SELECTION, ["literal", "e"])


def test_reading_env_parses_assignments_to_typed_overrides_on_the_c_engine():
    assert c.reading_env(["sigma_goal_units=m", "sigma_goal=0.1"]) == (
        ("backend", "c"), ("sigma_goal", 0.1), ("sigma_goal_units", "m"))
    with pytest.raises(ValueError, match="several"):
        c.reading_env(["sigma_goal=0.1,0.2"])


def test_the_cells_follow_amendment_8_on_the_committed_selection():
    with open(c.SELECTION) as f:
        selection = json.load(f)
    cells = {cell.name: cell for cell in c.make_cells(False, selection)}

    others = c.other_readings(selection, [r[0] for r in READINGS])
    assert list(cells) == ["fig2/goal", "fig2/obstacles", "fig2/terrain", *(f"reading/{r}" for r in others), "budget"]
    for cell in cells.values():
        assert {s.seeds for s in cell.specs} == {tuple(range(20))} and {s.sigmas for s in cell.specs} == {(0.25,)}
    assert [s.method for s in cells["budget"].specs] == list(c.budget_methods())
    assert c.budget_methods() == ("htron", "reinforce", "ppo", "ppo_cauchy", "sac") and all(s.specs[-1].method == "sac" for s in cells.values())  # amendment 13
    assert {s.num_updates for s in cells["budget"].specs} == {1200}
    assert cells["budget"].reads == (("1x", 120), ("3x", 360), ("10x", 1200))
    assert {s.num_updates for s in cells["fig2/obstacles"].specs} == {120}
    # the chosen reading's env is the calibrated preset's; another reading's is its own, on the literal env
    assert dict(cells["fig2/goal"].specs[0].env_overrides)["randomize_start_goal"] is True
    assert "randomize_start_goal" not in dict(cells[f"reading/{others[0]}"].specs[0].env_overrides)
    # without the added methods (SAC pending): the same cells and specs, less SAC's
    six = {cell.name: cell for cell in c.make_cells(False, selection, with_added=False)}
    assert list(six) == list(cells)
    for name, cell in six.items():
        assert cell.specs == tuple(s for s in cells[name].specs if s.method != "sac") and cell.reads == cells[name].reads


def fake(method, returns, success=None):
    """A SweepResult stand-in: metrics [seeds, sigmas=1, episodes]."""
    r = np.asarray(returns, float)
    s = np.zeros_like(r) if success is None else np.asarray(success, float)
    return SimpleNamespace(spec=SimpleNamespace(method=method, seeds=tuple(range(r.shape[0]))),
                           metrics={"return": r[:, None, :], "success": s[:, None, :]})


def test_per_seed_rows_average_the_last_20_episodes_before_each_read():
    cell = c.Cell("budget", "chosen", "goal", (), (("1x", 20), ("2x", 40)))
    ret = np.stack([np.r_[np.zeros(20), np.ones(20)], np.r_[np.ones(20) * 2, np.arange(20.0)]])
    suc = np.stack([np.r_[np.zeros(30), np.ones(10)], np.zeros(40)])
    rows = readout.per_seed_rows(cell, [fake("htron", ret, suc)])
    got = {(r["read"], r["seed"]): (r["final_return"], r["goal_fraction"]) for r in rows}
    assert got == {("1x", 0): (0.0, 0.0), ("1x", 1): (2.0, 0.0), ("2x", 0): (1.0, 0.5), ("2x", 1): (9.5, 0.0)}
    with pytest.raises(ValueError, match="needs 20..40"):
        readout.per_seed_rows(c.Cell("x", "r", "goal", (), (("9x", 60),)), [fake("htron", ret)])


def test_held_out_ranking_orders_the_gaussians_by_their_tuning_return_at_the_kept_rate():
    tuning = {"methods": {"reinforce": {"learning_rate": 0.001, "by_learning_rate": {"0.001": [0, 5.0], "0.003": [0, 99.0]}},
                          "ppo": {"learning_rate": 0.0009, "by_learning_rate": {"0.0009": [0, 7.0]}},
                          "trpo": {"learning_rate": 0.001, "by_learning_rate": {"0.001": [0, 6.0]}},
                          "htron": {"learning_rate": 0.001, "by_learning_rate": {"0.001": [0, 1e9]}}}}
    assert readout.held_out_ranking(tuning) == ("ppo", "trpo", "reinforce")  # not reinforce's 99 at another rate
    del tuning["methods"]["trpo"]
    with pytest.raises(ValueError, match="no 'trpo'"):
        readout.held_out_ranking(tuning)
    assert readout.load_ranking() == ("ppo", "trpo", "reinforce")  # the committed tuning runs, seeds 100-105


def test_differences_take_the_held_out_best_gaussian_and_report_the_same_seed_one():
    cell = c.Cell("fig2/goal", "chosen", "goal", (), (("1x", 20),))
    seeds = 3
    results = []
    for method, v, g in (("htron", [1.0, 2.0, 3.0], 0.1), ("reinforce", [0.0, 1.0, 2.0], 0.0),
                         ("ppo", [10.0, 11.0, 15.0], 0.5), ("trpo", [5.0, 5.0, 5.0], 0.2),
                         ("ppo_cauchy", [99.0] * 3, 1.0)):  # a Cauchy baseline is never "the best Gaussian"
        r = fake(method, np.repeat(np.asarray(v)[:, None], 20, 1), np.full((seeds, 20), g))
        results.append(r)
    rows = readout.per_seed_rows(cell, results)
    assert readout.best_gaussian(rows) == "ppo" and readout.best_gaussian(rows, ("trpo", "ppo")) == "trpo"
    held_out = {(d["comparison"], d["metric"]): d for d in readout.differences(rows, ("trpo", "ppo", "reinforce"))}
    assert held_out[("htron - best gaussian", "return")]["baseline"] == "trpo"
    assert held_out[("htron - best gaussian", "return")]["same_seed_baseline"] == "ppo"
    assert held_out[("htron - best gaussian", "return")]["diff"] == pytest.approx(2.0 - 5.0)
    diffs = {(d["comparison"], d["metric"]): d for d in readout.differences(rows, ("ppo", "trpo", "reinforce"))}
    assert diffs[("htron - best gaussian", "return")]["baseline"] == "ppo"
    assert diffs[("htron - best gaussian", "return")]["diff"] == pytest.approx(2.0 - 12.0)
    assert diffs[("htron - best gaussian", "goal rate")]["diff"] == pytest.approx(0.1 - 0.5)
    r = diffs[("htron - reinforce", "return")]
    ref = stats.ttest_ind([1, 2, 3], [0, 1, 2], equal_var=False).confidence_interval(0.95)
    assert r["diff"] == pytest.approx(1.0) and (r["low"], r["high"]) == pytest.approx((ref.low, ref.high))
    assert not r["excludes_zero"] and diffs[("htron - best gaussian", "return")]["excludes_zero"]
    assert r["p_value"] == pytest.approx(stats.ttest_ind([1, 2, 3], [0, 1, 2], equal_var=False).pvalue)
    d = list(diffs.values())
    # the declared family: best Gaussian, Reinforce, SAC (not trained here: pending, p = 1) and the
    # PPO pair (TRPO (Cauchy) is not trained, so its pair is not declared) x 2 metrics = 8
    assert {x["family_size"] for x in d} == {8} and len(d) == 6
    np.testing.assert_allclose([x["holm_p"] for x in d], holm([x["p_value"] for x in d] + [1.0, 1.0])[:6])
    assert [x["holm_rejects"] for x in d] == [x["holm_p"] < 0.05 for x in d]
    pair = diffs[("ppo_cauchy - ppo", "return")]
    assert (pair["method"], pair["baseline"], pair["diff"]) == ("ppo_cauchy", "ppo", pytest.approx(99.0 - 12.0))
    md = readout.markdown(readout.differences(rows, ("ppo", "trpo", "reinforce")))
    assert "best Gaussian (PPO)" in md and "| +10.0 [+10.0, +10.0] (0.0) pp | different |" in md  # goal rate vs Reinforce
    assert "PPO (Cauchy) - PPO" in md and "declared family of 8 read-outs (6 read so far" in md


def test_prefix_check_finds_identical_prefixes_and_reports_a_difference():
    long = [fake("htron", np.arange(8.0).reshape(2, 4)), fake("ppo", np.ones((2, 4)))]
    short = [fake("htron", np.arange(8.0).reshape(2, 4)[:, :2]), fake("ppo", np.ones((2, 2)) + 0.5),
             fake("trpo", np.ones((2, 2)))]
    check = readout.prefix_check(long, short, 2)
    assert check["max_abs_return_difference"] == {"htron": 0.0, "ppo": 0.5} and not check["identical"]
    assert readout.prefix_check(long[:1], short, 2)["identical"]


def test_cli_help_and_bad_jobs():
    with pytest.raises(SystemExit) as e:
        parse_args(["--jobs", "0"])
    assert e.value.code == 2
    assert parse_args(["--quick"]).quick and parse_args(["--readout-only"]).readout_only


def test_the_committed_differences_and_words_are_the_read_out_of_the_committed_per_seed_file(tmp_path):
    """The fast half of the check below: differences.md and words.csv, byte for byte, without the
    RL report's 10,000-resample bootstraps (about 4 min on 2 cores)."""
    from experiments.common import results_index as ri
    from experiments.common.provenance import atomic_write_csv
    from experiments.verdict.__main__ import load_scales

    folder = os.path.join("results", "verdict")
    with open(os.path.join(folder, "manifest.json")) as f:
        if ri.status(json.load(f), ri.today()) != "fresh":
            assert "results/verdict/manifest.json" in ri.pending()
            return
    rows = readout.load_per_seed(os.path.join(folder, "per_seed.csv"))
    scales = {c: s["scale"] for c, s in load_scales(os.path.join(folder, "scales.csv")).items()}
    diffs = readout.differences(rows, readout.load_ranking(), scales)
    with open(os.path.join(folder, "differences.md")) as f:
        assert readout.markdown(diffs) == f.read()
    atomic_write_csv(str(tmp_path / "words.csv"), readout.word_counts(diffs))
    with open(os.path.join(folder, "words.csv")) as f:
        assert (tmp_path / "words.csv").read_text() == f.read()


@pytest.mark.slow
def test_readout_only_rewrites_the_committed_tables_from_the_committed_per_seed_file(tmp_path):
    """A fresh committed verdict's tables are what the read-out gives from its per_seed.csv and
    scales.csv; a stale one must be pending its re-make (results/pending.txt). Slow: the RL report."""
    import shutil

    from experiments.common import results_index as ri

    for name in ("per_seed.csv", "manifest.json", "scales.csv"):
        if os.path.exists(os.path.join("results", "verdict", name)):
            shutil.copy(os.path.join("results", "verdict", name), tmp_path / name)
    main(["--readout-only", "--out", str(tmp_path)])
    with open(os.path.join("results", "verdict", "manifest.json")) as f:
        fresh = ri.status(json.load(f), ri.today()) == "fresh"
    if not fresh:
        assert "results/verdict/manifest.json" in ri.pending()
    for name in ("differences.csv", "differences.md", "words.csv", "rl_report.md") if fresh else ():
        with open(os.path.join("results", "verdict", name)) as f:
            assert (tmp_path / name).read_text() == f.read(), name
    record = json.loads((tmp_path / "readout_manifest.json").read_text())
    assert record["config"]["readout_only"] is True and record["seeds"] == list(range(20))


def test_the_rl_report_normalises_by_each_cells_scale_and_reads_htron_against_the_others(tmp_path):
    from experiments.verdict import rl

    rng = np.random.default_rng(2)
    cells = ["fig2/goal", "fig2/obstacles", "reading/a"]
    rows = [dict(cell=c, read="1x", method=m, seed=s, final_return=float(base + rng.normal()))
            for c in cells for m, base in (("htron", 50.0), ("ppo", 150.0)) for s in range(10)]
    rows += [dict(cell="budget", read="1x", method="htron", seed=0, final_return=1e9)]  # not a 120-episode cell
    scales = {"fig2/goal": dict(random_return=0.0, planner_return=100.0), "reading/a": dict(random_return=0.0,
                                                                                            planner_return=200.0)}
    scores, used, left_out = rl.score_table(rows, scales)
    assert used == ["fig2/goal", "reading/a"] and left_out == ["fig2/obstacles"]
    assert scores["htron"].shape == (10, 2) and np.mean(scores["htron"][:, 1]) == pytest.approx(0.25, abs=0.05)
    report = rl.report_rows(rows, scales, reps=300)
    poi = next(r for r in report if r["statistic"] == "P(improvement)")
    assert poi["other"] == "ppo" and poi["value"] == pytest.approx(0.0) and poi["cells_left_out"] == "fig2/obstacles"
    md = rl.markdown(report)
    assert "Left out for want of a scale: fig2/obstacles" in md and "| HTRON |" in md
    rl.plot_profiles(rows, scales, str(tmp_path / "p.png"))
    assert (tmp_path / "p.png").stat().st_size > 0


def test_the_random_policy_acts_uniformly_in_the_action_box():
    import jax

    from experiments.verdict.scales import random_policy

    a = np.asarray(random_policy(2)(np.zeros((4000, 7)), jax.random.PRNGKey(0)))
    assert a.shape == (4000, 2) and a.min() >= -1 and a.max() <= 1 and abs(a.mean()) < 0.05 and a.std() == pytest.approx(
        1 / np.sqrt(3), abs=0.02)


def test_a_cell_with_sac_adds_htron_minus_sac_to_the_family():
    cell = c.Cell("fig2/goal", "chosen", "goal", (), (("1x", 20),))
    results = [fake(m, np.repeat(np.asarray(v)[:, None], 20, 1), np.zeros((3, 20)))
               for m, v in (("htron", [1.0, 2.0, 3.0]), ("reinforce", [0.0, 1.0, 2.0]), ("ppo", [4.0, 5.0, 6.0]),
                            ("sac", [30.0, 31.0, 35.0]))]
    diffs = readout.differences(readout.per_seed_rows(cell, results), ("ppo", "reinforce"))
    sac = {d["metric"]: d for d in diffs if d["comparison"] == "htron - sac"}
    assert sac["return"]["baseline"] == "sac" and sac["return"]["diff"] == pytest.approx(2.0 - 32.0)
    assert {d["family_size"] for d in diffs} == {6} and len(diffs) == 6  # no Cauchy arm: no heavy-tail pair
    assert "HTRON - SAC" in readout.markdown(diffs)


def test_the_declared_family_is_amendment_14s_74_read_outs_and_pending_ones_count_as_p_1():
    """8 cell reads x (best Gaussian, Reinforce, SAC, the PPO pair) + the 5 reads that train TRPO x
    its pair = 37 comparisons x 2 metrics; with SAC's cells pending, 58 are read and the family stays 74."""
    with open(c.SELECTION) as f:
        cells = c.make_cells(False, json.load(f))
    rng = np.random.default_rng(0)

    def rows_of(methods):
        return [dict(cell=cell.name, reading=cell.reading, scenario=cell.scenario, read=label, episodes=end, method=m,
                     seed=seed, final_return=float(rng.normal()), goal_fraction=float(rng.uniform()))
                for cell in cells for label, end in cell.reads for m in methods(cell) for seed in range(20)]

    every = readout.differences(rows_of(lambda cell: [s.method for s in cell.specs]), ("ppo", "trpo", "reinforce"))
    assert len(every) == 74 and {d["family_size"] for d in every} == {74}
    six = readout.differences(rows_of(lambda cell: [s.method for s in cell.specs if s.method != "sac"]),
                              ("ppo", "trpo", "reinforce"))
    assert len(six) == 74 - 8 * 2 and {d["family_size"] for d in six} == {74}
    assert {d["comparison"] for d in every} == {"htron - best gaussian", "htron - reinforce", "htron - sac",
                                                "ppo_cauchy - ppo", "trpo_cauchy - trpo"}
    assert not [d for d in every if d["cell"] == "budget" and d["comparison"] == "trpo_cauchy - trpo"]


def test_words_say_equivalent_different_or_nothing_at_a_floor():
    """Amendment 14 (c), (d): TOST at the declared margins; both arms at goal rate 0 claim nothing."""
    cell = c.Cell("fig2/goal", "chosen", "goal", (), (("1x", 20),))
    seeds = 20
    rng = np.random.default_rng(1)
    results = [fake(m, np.repeat((base + 0.01 * rng.normal(size=seeds))[:, None], 20, 1), np.zeros((seeds, 20)))
               for m, base in (("htron", 100.0), ("reinforce", 100.0), ("ppo", 150.0))]
    rows = readout.per_seed_rows(cell, results)
    diffs = {(d["comparison"], d["metric"]): d for d in readout.differences(rows, ("ppo",), {"fig2/goal": 200.0})}
    assert diffs[("htron - reinforce", "return")]["margin"] == pytest.approx(10.0)  # 5 % of the scale
    assert diffs[("htron - reinforce", "return")]["words"] == "equivalent within +-10"
    assert diffs[("htron - best gaussian", "return")]["words"] == "different"
    assert diffs[("htron - reinforce", "goal rate")]["words"] == "no claim: both arms at 0 in every seed"
    no_scale = {(d["comparison"], d["metric"]): d for d in readout.differences(rows, ("ppo",))}
    assert no_scale[("htron - reinforce", "return")]["words"] == "undetermined (no scale for a margin)"


def test_the_verdict_in_words_counts_each_comparisons_words_and_names_where():
    """words.csv: per comparison and metric, how many reads say higher, lower, equivalent,
    undetermined or nothing; a goal-rate margin is printed in percentage points."""
    rng = np.random.default_rng(2)
    results = [fake(m, np.repeat((base + 0.01 * rng.normal(size=20))[:, None], 20, 1), np.zeros((20, 20)))
               for m, base in (("htron", 100.0), ("reinforce", 100.0), ("ppo", 150.0))]
    rows = [dict(row, cell=name) for name in ("fig2/goal", "fig2/terrain")
            for row in readout.per_seed_rows(c.Cell(name, "chosen", "goal", (), (("1x", 20),)), results)]
    diffs = readout.differences(rows, ("ppo",), {"fig2/goal": 200.0, "fig2/terrain": 200.0})
    counts = {(w["comparison"], w["metric"]): w for w in readout.word_counts(diffs)}
    best = counts[("htron - best gaussian", "return")]
    assert (best["first_lower"], best["first_higher"], best["read_outs"]) == (2, 0, 2)
    assert best["first_lower_in"] == "fig2/goal 1x; fig2/terrain 1x" and best["summary"] == "lower 2 (of 2)"
    assert best["label"] == "HTRON - best Gaussian (PPO)"
    assert counts[("htron - reinforce", "return")]["summary"] == "equivalent 2 (of 2)"
    assert counts[("htron - reinforce", "goal rate")]["no_claim"] == 2
    goal = next(d for d in diffs if d["comparison"] == "htron - best gaussian" and d["metric"] == "goal rate")
    assert readout.shown_words(dict(goal, words="equivalent within +-0.05")) == "equivalent within +-5 pp"


def test_sac_trains_in_a_program_of_its_own_per_cell_and_results_come_back_in_cell_order():
    with open(c.SELECTION) as f:
        cells = c.make_cells(False, json.load(f))
    programs = c.programs_of(cells)
    assert len(programs) == 2 * len(cells)
    for cell in cells:
        assert [s.method for s in programs[cell.name]] == [s.method for s in cell.specs if s.method != "sac"]
        assert [s.method for s in programs[f"{cell.name} (sac)"]] == ["sac"]
    by_program = {name: [SimpleNamespace(spec=s) for s in reversed(specs)] for name, specs in programs.items()}
    results = c.cell_results(cells, by_program)
    assert all([r.spec for r in results[cell.name]] == list(cell.specs) for cell in cells)
