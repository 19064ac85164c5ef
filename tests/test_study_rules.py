"""The study's selection rules on hand-made rows (results/study/protocol.md)."""

from __future__ import annotations

import math
import os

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


def _fake_tuning(monkeypatch, tmp_path, goal_of):
    """stage_tune with each sweep command replaced by runs whose last 20 episodes reach the goal
    goal_of(method, lr) times;
    returns (chosen, the rates each round trained)."""
    import csv
    import os

    from experiments.study import tune

    rounds = []

    def run_commands(argvs, checkpoint_dir, jobs=None):
        outs, trained = [], []
        for argv in argvs:
            out = argv[argv.index("--out") + 1]
            methods = argv[argv.index("--methods") + 1:argv.index("--scenarios")]
            rates = [float(x) for x in argv[argv.index("--algo") + 1].split("=")[1].split(",")]
            os.makedirs(out, exist_ok=True)
            with open(os.path.join(out, "episodes.csv"), "w", newline="") as f:
                w = csv.DictWriter(f, ["method", "seed", "learning_rate", "episode", "reached_goal", "return"])
                w.writeheader()
                for m in methods:
                    for lr in rates:
                        trained.append((m, lr))
                        hits = goal_of(m, lr)  # of the last 20 episodes
                        for row in _episodes(lr, 100, [0] * (25 - hits) + [1] * hits, [1.0] * 25):
                            w.writerow({**row, "method": m})
            outs.append(out)
        rounds.append(sorted(trained))
        return outs

    monkeypatch.setattr(tune, "run_commands", run_commands)
    monkeypatch.setattr(tune, "write_manifest", lambda *a, **k: None)
    settings = dict(root=str(tmp_path), seeds="100-101", updates=4, backend="c")
    return tune.stage_tune(settings, ("r", [], []), methods=("htron", "ppo")), rounds


def test_tuning_extends_an_edge_choice_until_it_is_interior_or_at_the_bound(monkeypatch, tmp_path):
    """Amendment 14 (a): HTRON's goal fraction falls with the rate (its choice moves down twice
    and stays at the bound, 1/27 x), PPO's peaks at 9 x its default (one rate added, then interior)."""
    hits = {"htron": {3.704e-05: 10, 0.0001111: 8, 0.0003333: 6, 0.001: 4, 0.003: 2},
            "ppo": {1e-4: 1, 3e-4: 2, 9e-4: 3, 0.0027: 5, 0.0081: 4}}
    chosen, rounds = _fake_tuning(monkeypatch, tmp_path, lambda m, lr: hits[m][lr])
    assert chosen["htron"]["learning_rate"] == 3.704e-05 and chosen["htron"]["at_bound"]
    assert chosen["htron"]["added"] == [3.704e-05, 0.0001111]
    assert chosen["ppo"]["learning_rate"] == 0.0027 and not chosen["ppo"]["at_bound"]
    assert chosen["ppo"]["added"] == [0.0027, 0.0081] and chosen["ppo"]["grid"] == [1e-4, 3e-4, 9e-4, 0.0027, 0.0081]
    # only the added rates train in a later round: nothing is trained twice
    assert rounds[1] == [("htron", 0.0001111), ("ppo", 0.0027)] and rounds[2] == [("htron", 3.704e-05), ("ppo", 0.0081)]
    assert len(rounds) == 3 and (tmp_path / "tuning.md").read_text().count("at the bound") == 1


def test_tuning_keeps_an_interior_choice_without_extending(monkeypatch, tmp_path):
    chosen, rounds = _fake_tuning(monkeypatch, tmp_path, lambda m, lr: 5 * int(lr in (1e-3, 3e-4)))
    assert len(rounds) == 1 and all(not c["added"] and not c["at_bound"] for c in chosen.values())
    assert chosen["htron"]["learning_rate"] == 1e-3 and chosen["ppo"]["learning_rate"] == 3e-4


def test_the_calibrated_preset_takes_the_studys_choices(tmp_path):
    """take-choices writes the chosen reading on the planner axes (the env half) and every method's
    kept rate with the reading's algorithm fields (the algorithm half), and refuses a tuning of
    another reading than the selection's, naming both."""
    import json

    import pytest

    from envs.presets import read_calibrated
    from experiments.study import tune
    from htron_jax import registry

    root = tmp_path / "results" / "quick" / "study"
    root.mkdir(parents=True)
    reading = "init pytorch"  # the first quick reading with an algorithm field
    axes = {"goal": {}, "obstacles": {"n_trees": 10}, "terrain": {"terrain_bumps": 80}}
    (root / "selection.json").write_text(json.dumps({"reading": reading, "planner_axes": axes}))
    rates = (1e-4, 2e-4, 3e-4, 4e-4, 5e-4, 6e-4)
    six = {m: {"learning_rate": lr} for m, lr in zip(registry.names(in_paper=True), rates)}
    (root / "tuning.json").write_text(json.dumps({"reading": reading, "methods": six}))
    (root / "tuning_added.json").write_text(json.dumps({"reading": reading, "methods": {"sac": {"learning_rate": 5e-3}}}))
    env_table, algo_table = tmp_path / "calibrated.json", tmp_path / "tuned.json"
    env_table.write_text(json.dumps({"about": "e", "scenarios": {}}))
    algo_table.write_text(json.dumps({"about": "x", "calibrated": {}}))
    os_cwd = os.getcwd()
    try:
        os.chdir(tmp_path)
        tune.take_choices(quick=True, env_path=str(env_table), algo_path=str(algo_table))
        written = json.loads(algo_table.read_text())
        assert written["about"] == "x" and list(written["calibrated"]) == list(registry.names())
        assert written["calibrated"]["ppo"] == {"network_init": "pytorch", "learning_rate": 3e-4}
        assert registry.read_tuned(str(algo_table))["calibrated"]["sac"] == {"network_init": "pytorch",
                                                                              "learning_rate": 5e-3}
        assert read_calibrated(str(env_table)) == axes and json.loads(env_table.read_text())["reading"] == reading
        (root / "tuning_added.json").write_text(json.dumps({"reading": "literal", "methods": {}}))
        with pytest.raises(ValueError, match="tuned reading 'literal', selection.json chose 'init pytorch'"):
            tune.take_choices(quick=True, env_path=str(env_table), algo_path=str(algo_table))
    finally:
        os.chdir(os_cwd)
