"""The engines benchmark's equivalence verdicts and summaries on hand-made inputs (nothing is
compiled), and its read-out-only path against the committed engines.json."""

from __future__ import annotations

import math

import numpy as np
import pytest

from scipy import stats

from experiments.bench import engines as eng
from experiments.bench import engines_equivalence as eq
from experiments.common.stats import cluster_bootstrap_rate, newcombe_diff, wilson_ci95, wilson_interval
from experiments.sweeps.runner import RunSpec


def test_inside_is_inclusive_and_undefined_with_nan():
    assert eng.inside(5.0, 5.0, 6.0) and eng.inside(6.0, 5.0, 6.0)
    assert eng.inside(4.9, 5.0, 6.0) is False
    assert eng.inside(float("nan"), 0.0, 1.0) is None and eng.inside(0.5, 0.0, float("nan")) is None


def _row(scenario, method, backend, success, reached, low=(80.0, 85.0), high=(95.0, 99.0)):
    return {"scenario": scenario, "method": method, "backend": backend,
            "success_rate_pct": success, "success_rate_ci95_low_pct": low[0], "success_rate_ci95_high_pct": high[0],
            "reached_goal_pct": reached, "reached_goal_ci95_low_pct": low[1], "reached_goal_ci95_high_pct": high[1]}


def test_planner_agreement_pairs_backends_and_judges_each_rate():
    rows = [_row("goal", "dwa", "c", 90.0, 92.0), _row("goal", "dwa", "mjx", 85.0, 99.5),
            _row("goal", "ego_graph", "c", 90.0, 92.0), _row("goal", "ego_graph", "mjx", 94.0, 90.0),
            _row("terrain", "dwa", "c", 90.0, 92.0)]  # no MJX row: not judged
    out = {(v["scenario"], v["method"]): v for v in eng.planner_agreement(rows)}
    assert set(out) == {("goal", "dwa"), ("goal", "ego_graph")}
    dwa = out[("goal", "dwa")]
    assert dwa["success_rate_mjx_inside_c"] and dwa["reached_goal_mjx_inside_c"] is False and dwa["agrees"] is False
    assert dwa["success_rate_c_ci95_pct"] == [80.0, 95.0] and dwa["reached_goal_mjx_pct"] == 99.5
    assert out[("goal", "ego_graph")]["agrees"] is True


def test_curve_summary_uses_each_seeds_last_episodes():
    returns = np.array([[0.0] * 10 + [1.0] * 20, [0.0] * 10 + [3.0] * 20])  # 2 seeds x 30 episodes
    reached = np.zeros_like(returns)
    reached[0, -10:] = 1.0  # seed 0 reaches the goal in half its last 20, seed 1 never
    s = eng.curve_summary(returns, reached, last=20)
    assert s["seeds"] == 2 and s["last_episodes"] == 20
    assert s["final_return"] == pytest.approx(2.0) and s["final_return_per_seed"] == [1.0, 3.0]
    assert s["goal_fraction"] == pytest.approx(0.25) and s["goal_fraction_per_seed"] == [0.5, 0.0]
    assert s["final_return_ci95"] == pytest.approx(12.706 * 1.0, rel=1e-3)  # t(0.975, 1) x sd 1.414 / sqrt 2
    assert (s["goal_hits"], s["goal_episodes"]) == (10, 40)
    assert s["goal_fraction_wilson95"] == pytest.approx(list(wilson_ci95(10, 40)))
    assert s["goal_fraction_cluster95"] == pytest.approx(list(cluster_bootstrap_rate([10, 0], [20, 20])))
    one = eng.curve_summary(returns[:1, :5], reached[:1, :5], last=20)  # fewer episodes than `last`: all of them
    assert one["last_episodes"] == 5 and math.isnan(one["final_return_ci95"]) and one["goal_fraction_cluster95"] is None
    with pytest.raises(ValueError):
        eng.curve_summary(returns, reached[:, :3])


def test_curve_agreement_against_cs_interval():
    c = {"final_return": 10.0, "final_return_ci95": 2.0, "goal_fraction": 0.5, "goal_fraction_wilson95": [0.4, 0.6]}
    near = {"final_return": 11.5, "final_return_ci95": 5.0, "goal_fraction": 0.45, "goal_fraction_wilson95": [0.2, 0.7]}
    far = {**near, "goal_fraction": 0.7}
    one_seed = {**c, "final_return_ci95": float("nan")}
    out = eng.curve_agreement({"ppo": {"c": c, "mjx": near}, "htron": {"c": c, "mjx": far},
                               "trpo": {"c": one_seed, "mjx": near}})
    assert out["ppo"] == {"final_return_mjx_inside_c": True, "goal_fraction_mjx_inside_c": True, "agrees": True}
    assert out["htron"]["goal_fraction_mjx_inside_c"] is False and out["htron"]["agrees"] is False
    assert out["trpo"]["final_return_mjx_inside_c"] is None and out["trpo"]["agrees"] is None
    # C never at the goal in 120 episodes: Wilson [0, 3.1 %] still holds one MJX episode at the goal
    zero = {**c, "goal_fraction": 0.0, "goal_fraction_wilson95": list(wilson_ci95(0, 120))}
    assert eng.curve_agreement({"ppo": {"c": zero, "mjx": {**near, "goal_fraction": 1 / 120}}})["ppo"]["agrees"]
    assert not eng.curve_agreement({"ppo": {"c": zero, "mjx": {**near, "goal_fraction": 0.05}}})["ppo"]["agrees"]


def test_with_backend_replaces_only_the_backend():
    spec = RunSpec("ppo", "goal", env_overrides=(("backend", "c"), ("linear_command", "forward")))
    mjx = eng.with_backend(spec, "mjx")
    assert mjx.env_overrides == (("backend", "mjx"), ("linear_command", "forward"))
    assert (mjx.method, mjx.seeds, mjx.num_updates) == (spec.method, spec.seeds, spec.num_updates)
    with pytest.raises(ValueError):
        eng.with_backend(RunSpec("ppo", "goal", env_overrides=()), "mjx")


def test_cli_defaults():
    assert eng.parse_args([]).out == eng.OUT_DIR and eng.parse_args(["--readout-only"]).readout_only
    assert eng.parse_args(["--quick"]).out == eng.QUICK_OUT_DIR
    assert eng.parse_args(["--quick", "--out", "x"]).out == "x"


def _prow(scenario, method, backend, success_pct, episodes=102, **extra):
    return {"scenario": scenario, "method": method, "backend": backend, "episodes": episodes,
            "success_rate_pct": success_pct, "reached_goal_pct": success_pct, **extra}


def test_planner_equivalence_reads_newcombe_intervals_against_the_5_point_margin():
    rows = [_prow("goal", "dwa", "c", 100.0), _prow("goal", "dwa", "mjx", 100.0),
            _prow("obstacles", "dwa", "c", 72.55), _prow("obstacles", "dwa", "mjx", 68.63),
            _prow("terrain", "dwa", "c", 90.0, episodes=1000), _prow("terrain", "dwa", "mjx", 50.0, episodes=1000)]
    out = {v["scenario"]: v for v in eq.planner_equivalence(rows, 17)}
    assert out["goal"]["success_rate_verdict"] == "equivalent within margin"
    assert out["goal"]["success_rate_seeds_for_margin"] is None
    obstacles = out["obstacles"]
    d, low, high = newcombe_diff(70, 102, 74, 102, level=0.90)  # 68.63 % and 72.55 % of 102
    assert obstacles["success_rate_mjx_minus_c_pp"] == pytest.approx(100 * d, abs=0.01)
    assert obstacles["success_rate_ci90_pp"] == pytest.approx([100 * low, 100 * high], abs=0.01)
    assert obstacles["success_rate_verdict"] == "undetermined" and obstacles["success_rate_seeds_for_margin"] > 50
    assert out["terrain"]["success_rate_verdict"] == "different"
    assert eq.verdict_of(obstacles, eq.PLANNER_RATES) == "undetermined"


def test_the_paired_planner_reading_counts_the_episodes_whose_outcome_differs():
    same = [[1, 0] * 51]
    rows = [_prow("goal", "dwa", "c", 50.0, success_rate_per_episode=same, reached_goal_per_episode=same),
            _prow("goal", "dwa", "mjx", 50.0, success_rate_per_episode=same, reached_goal_per_episode=same)]
    v = eq.planner_equivalence(rows, 17)[0]
    assert v["success_rate_verdict_unpaired"] == "undetermined"  # 50 % vs 50 % of 102: Newcombe is too wide
    assert v["success_rate_verdict"] == "equivalent within margin" and v["success_rate_discordant_episodes"] == [0, 0]
    assert v["success_rate_discordance_upper95_pp"] == pytest.approx(100 * wilson_interval(0, 102, 1.644854)[1], abs=0.01)
    flipped = [[1] * 20 + [1, 0] * 41]  # 20 more successes on MJX, in episodes where C failed
    c_out = [[0] * 20 + [1, 0] * 41]
    diff = eq.paired_reading(flipped, c_out, "success_rate")
    assert diff["success_rate_discordant_episodes"] == [20, 0] and diff["success_rate_verdict"] == "different"
    assert diff["success_rate_mcnemar_p"] == pytest.approx(stats.binomtest(20, 20).pvalue)
    with pytest.raises(ValueError, match="not the same ones"):
        eq.paired_reading([[1, 0]], [[1, 0, 1]], "success_rate")


def test_curve_equivalence_uses_welch_over_seeds_and_margins_of_c():
    c = {"final_return_per_seed": [100.0, 102.0, 99.0, 101.0], "goal_fraction_per_seed": [0.0] * 4, "final_return": 100.5}
    mjx = {"final_return_per_seed": [101.0, 100.0, 100.0, 102.0], "goal_fraction_per_seed": [0.0] * 4}
    v = eq.curve_equivalence({"ppo": {"c": c, "mjx": mjx}})["ppo"]
    ref = stats.ttest_ind(mjx["final_return_per_seed"], c["final_return_per_seed"], equal_var=False)
    assert v["final_return_ci90"] == pytest.approx(list(ref.confidence_interval(0.90)), abs=1e-4)
    assert v["final_return_margin"] == pytest.approx(10.05)
    assert v["final_return_verdict"] == "equivalent within margin" and v["final_return_seeds_for_margin"] is None
    assert v["goal_fraction_verdict"] == "undetermined"  # both engines 0 at every seed: no spread to judge from
    assert v["goal_fraction_seeds_for_margin"] is None and eq.verdict_of(v, ("final_return",)) == "equivalent within margin"
    wide = {**mjx, "final_return_per_seed": [60.0, 150.0, 70.0, 140.0]}
    w = eq.curve_equivalence({"ppo": {"c": c, "mjx": wide}})["ppo"]
    assert w["final_return_verdict"] == "undetermined" and w["final_return_seeds_for_margin"] > 4


def test_readout_only_rewrites_the_committed_verdicts(tmp_path):
    import json
    import os
    import shutil

    committed = os.path.join("results", "engines", "engines.json")
    shutil.copy(committed, tmp_path / "engines.json")
    eng.main(["--readout-only", "--out", str(tmp_path)])
    got = json.loads((tmp_path / "engines.json").read_text())
    with open(committed) as f:
        want = json.load(f)
    for key in ("equivalence_margins", "planner_equivalence", "curve_equivalence", "curve_summary", "planner_rows"):
        assert got[key] == want[key], key
    assert got["readout"]["config"]["readout_only"] is True and got["git_commit"] == want["git_commit"]
