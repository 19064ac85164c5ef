"""The study's selection rules on hand-made rows (results/study/protocol.md)."""

from __future__ import annotations

import math

from experiments.study.rules import (choose_planner_value, choose_reading, planner_violation, r2_hard_terrain,
                                     r3_learnable, r4_gaussian_as_described)
from experiments.study.tune import choose_learning_rate, lr_grid


def planner(name, succ, steps, paper_succ, paper_steps, failed=0, unstable=0):
    ok = abs(succ - paper_succ) <= 15 and (math.isnan(steps) or abs(steps / paper_steps - 1) <= 0.25)
    return dict(planner=name, success_pct=succ, steps_to_goal=steps, paper_success_pct=paper_succ,
                paper_steps=paper_steps, r1_pass=str(ok), failed=failed, failed_unstable=unstable)


def test_planner_violation_is_in_units_of_the_tolerance():
    assert planner_violation(planner("dwa", 100, 172, 100, 172)) == 0.0
    assert planner_violation(planner("dwa", 70, 172, 100, 172)) == 1.0  # 30 points off = 2 tolerances
    assert abs(planner_violation(planner("dwa", 100, 172 * 1.5, 100, 172)) - 1.0) < 1e-9  # 50 % = 2 tolerances
    assert planner_violation(planner("dwa", 100, float("nan"), 100, 172)) == 0.0  # steps not comparable


def test_r2_needs_most_failures_unstable():
    assert r2_hard_terrain(planner("dwa", 30, 260, 27.38, 268, failed=70, unstable=40))
    assert not r2_hard_terrain(planner("dwa", 30, 260, 27.38, 268, failed=70, unstable=35))
    assert not r2_hard_terrain(planner("dwa", 100, 260, 27.38, 268, failed=0, unstable=0))


def test_planner_choice_takes_the_first_passing_value_else_the_least_violation():
    good = [planner("dwa", 100, 200, 100, 218), planner("ego_graph", 60, 230, 58.79, 238)]
    bad = [planner("dwa", 70, 200, 100, 218), planner("ego_graph", 82, 230, 58.79, 238)]
    worse = [planner("dwa", 40, 200, 100, 218), planner("ego_graph", 100, 230, 58.79, 238)]
    assert choose_planner_value("obstacles", [("literal", bad), ("sparser", good)]) == ("sparser", True)
    assert choose_planner_value("obstacles", [("literal", worse), ("sparser", bad)]) == ("sparser", False)
    terrain_easy = [planner("dwa", 30, 260, 27.38, 268, failed=70, unstable=10),
                    planner("ego_graph", 70, 200, 65.89, 198)]
    assert choose_planner_value("terrain", [("40", terrain_easy)]) == ("40", False)  # R1 passes, R2 not


def learning(method, halfway_seeds, goal):
    return dict(method=method, seeds_reaching_halfway=halfway_seeds, frac_goal=goal)


def test_r4_reads_only_the_gaussian_baselines():
    rows = [learning("reinforce", 1, 0.0), learning("ppo", 3, 0.1), learning("trpo", 2, 0.05),
            learning("htron", 0, 0.0), learning("ppo_cauchy", 0, 0.0)]
    assert r4_gaussian_as_described(rows)["pass"]
    rows_htron_changed = rows[:3] + [learning("htron", 6, 1.0)]
    assert r4_gaussian_as_described(rows_htron_changed) == r4_gaussian_as_described(rows)
    assert not r4_gaussian_as_described([learning("reinforce", 0, 0.0)] + rows[1:3])["pass"]  # never halfway
    assert not r4_gaussian_as_described([learning(m, 6, 0.5) for m in ("reinforce", "ppo", "trpo")])["pass"]
    assert not r4_gaussian_as_described(rows[:2])["pass"]  # TRPO missing


def test_r3_takes_the_best_learning_rate():
    rows = [dict(seed=s, learning_rate=lr, eval_frac_goal=v) for s in (100, 101)
            for lr, v in (("0.0003", 0.1), ("0.001", 0.6), ("0.003", 0.4))]
    out = r3_learnable(rows)
    assert out["pass"] and out["best_learning_rate"] == "0.001"
    assert not r3_learnable([dict(seed=100, learning_rate="0.001", eval_frac_goal=0.45)])["pass"]


def test_reading_choice_follows_the_protocol_order():
    r4 = {"literal": {"pass": False}, "init": {"pass": True}, "obs": {"pass": True}}
    assert choose_reading(["literal", "init", "obs"], r4, {"init": {"pass": False}, "obs": {"pass": True}}) == "obs"
    assert choose_reading(["literal", "init", "obs"], r4, {"init": {"pass": True}, "obs": {"pass": True}}) == "init"
    assert choose_reading(["literal", "init", "obs"], r4, {}) is None


def _episodes(lr, seed, goals, returns):
    return [dict(seed=seed, learning_rate=lr, episode=i, reached_goal=g, **{"return": r})
            for i, (g, r) in enumerate(zip(goals, returns))]


def test_tuning_keeps_the_learning_rate_reaching_the_goal_most_often_at_the_end():
    # lr 0.1 reaches the goal early only (the rule reads the last 20 episodes); lr 0.01 late.
    early = _episodes(0.1, 0, [1] * 30 + [0] * 20, [50] * 50)
    late = _episodes(0.01, 0, [0] * 40 + [1] * 10, [1] * 50)
    best, means = choose_learning_rate(early + late)
    assert best == 0.01 and means[0.01] == (0.5, 1.0) and means[0.1] == (0.0, 50.0)


def test_tuning_ties_go_to_the_higher_final_return_averaged_over_seeds():
    rows = (_episodes(1e-3, 0, [0] * 25, [10] * 25) + _episodes(1e-3, 1, [0] * 25, [30] * 25)
            + _episodes(3e-3, 0, [0] * 25, [15] * 25) + _episodes(3e-3, 1, [0] * 25, [15] * 25))
    best, means = choose_learning_rate(rows)
    assert best == 1e-3 and means[1e-3] == (0.0, 20.0)


def test_tuning_grid_is_a_third_one_and_three_times_each_default():
    assert lr_grid("ppo") == [1e-4, 3e-4, 9e-4]
    assert lr_grid("htron") == [float(f"{1e-3 / 3:.4g}"), 1e-3, 3e-3]
