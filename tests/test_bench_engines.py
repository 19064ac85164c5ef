"""The engines benchmark's verdicts and summaries on hand-made inputs (nothing is compiled)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.bench import engines as eng
from experiments.common.stats import wilson_ci95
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
    one = eng.curve_summary(returns[:1, :5], reached[:1, :5], last=20)  # fewer episodes than `last`: all of them
    assert one["last_episodes"] == 5 and math.isnan(one["final_return_ci95"])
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
    assert eng.parse_args([]).out == eng.OUT_DIR
    assert eng.parse_args(["--quick"]).out == eng.QUICK_OUT_DIR
    assert eng.parse_args(["--quick", "--out", "x"]).out == "x"
