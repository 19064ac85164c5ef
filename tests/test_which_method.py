"""The user's table (experiments/common/which_method.py): the rule picks the highest goal rate,
then the highest return, reports HTRON beside it, and refuses groups it cannot compare."""

from __future__ import annotations

import pytest

from experiments.common.stats import cluster_bootstrap_rate
from experiments.common.which_method import which_method


def rows(method, goals, returns, scenario="goal", budget="1x"):
    return [dict(scenario=scenario, budget=budget, method=method, seed=i, goal_fraction=g, final_return=r)
            for i, (g, r) in enumerate(zip(goals, returns))]


def test_the_highest_goal_rate_wins_then_the_highest_return():
    data = (rows("htron", [0.0, 0.05], [100, 120]) + rows("ppo", [0.1, 0.2], [300, 320])
            + rows("sac", [0.1, 0.2], [500, 520]) + rows("reinforce", [0.0, 0.0], [900, 900]))
    (row,) = which_method(data, last=20)
    assert row["best"] == "sac"  # ties PPO on goal rate, wins on return; Reinforce's return does not count first
    assert row["best_goal_rate"] == pytest.approx(6 / 40) and row["best_return"] == pytest.approx(510)
    assert (row["best_goal_low"], row["best_goal_high"]) == pytest.approx(cluster_bootstrap_rate([2, 4], [20, 20]))
    assert row["htron_goal_rate"] == pytest.approx(1 / 40) and row["htron_return"] == pytest.approx(110)
    assert row["seeds"] == 2 and row["methods"] == "htron ppo sac reinforce"


def test_one_row_per_scene_and_budget():
    data = rows("htron", [0, 0], [1, 2]) + rows("ppo", [0.5, 0.5], [3, 4])
    data += rows("htron", [0.5, 1.0], [1, 2], budget="10x") + rows("ppo", [0.5, 0.5], [3, 4], budget="10x")
    out = {r["budget"]: r["best"] for r in which_method(data, last=20)}
    assert out == {"1x": "ppo", "10x": "htron"}


def test_groups_it_cannot_compare_are_errors_naming_them():
    with pytest.raises(ValueError, match="different seed counts"):
        which_method(rows("htron", [0, 0], [1, 2]) + rows("ppo", [0.5], [3]), last=20)
    with pytest.raises(ValueError, match="has no 'htron' rows"):
        which_method(rows("ppo", [0, 0], [1, 2]), last=20)
