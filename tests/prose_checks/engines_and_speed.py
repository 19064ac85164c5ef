"""Checks of physics.md, speed.md, cluster.md and the SAC bench: the engines and the benches."""

from __future__ import annotations

import json
import os

from ._files import ROOT, _bench, _rows


def _engines():
    with open(os.path.join(ROOT, "results/engines/engines.json")) as f:
        e = json.load(f)
    planners = [(r["scenario"], {k: r[f"{k}_verdict"] for k in ("success_rate", "reached_goal")})
                for r in e["planner_equivalence"]]
    curves = [("goal " + m, {k: r[f"{k}_verdict"] for k in ("final_return", "goal_fraction")})
              for m, r in e["curve_equivalence"].items()]
    return planners, curves


def goal_planner_rows_and_htrons_goal_rate_equivalent_across_engines():
    planners, curves = _engines()
    return all(set(v.values()) == {"equivalent within margin"} for s, v in planners if s == "goal") and \
        dict(curves)["goal htron"]["goal_fraction"] == "equivalent within margin"


def no_engine_reading_is_different_and_most_others_undetermined():
    planners, curves = _engines()
    readings = [w for s, v in planners for w in v.values()] + [w for _, v in curves for w in v.values()]
    others = [w for s, v in planners if s != "goal" for w in v.values()] + \
        [w for m, v in curves for k, w in v.items() if not (m == "goal htron" and k == "goal_fraction")]
    return "different" not in readings and 2 * others.count("undetermined") > len(others)


def the_one_agreement_miss_is_a_stop_on_a_terrain_layout_where_both_flip():
    with open(os.path.join(ROOT, "results/physics/physics.json")) as f:
        p = json.load(f)
    targets, motion = p["config"]["targets"], p["results"]["current"]["motion"]
    misses = [(scene, command, i, pair["flipped"][i]) for scene, m in motion.items()
              for command, pair in m["agreement_mjx_vs_c"].items() for i in range(len(pair["yaw_gap_pct"]))
              if pair["yaw_gap_pct"][i] > targets["yaw_gap_pct"] or pair["end_gap_m"][i] > targets["end_gap_m"]]
    return len(misses) == 1 and misses[0][:2] == ("terrain/calibrated", "stop") and misses[0][3] == [True, True]


def mjx_steps_at_a_fifth_of_c_on_the_cpu():
    with open(os.path.join(ROOT, "results/physics/physics.json")) as f:
        p = json.load(f)
    summary = p["results"]["current"]["summary"]
    return p["device"]["platform"] == "cpu" and summary["cost_batch"] == 36 and round(summary["mjx_over_c"], 2) == 0.18


def _fig2_speed():
    with open(os.path.join(ROOT, "results/bench/fig2_speed.json")) as f:
        return json.load(f)


def threads_about_the_baselines_wall_and_the_goal_not_met():
    s = _fig2_speed()["summary"]
    return not s["threads_meets_goal"] and abs(s["threads_over_baseline"] - 1) < 0.1


def a_perfect_packing_is_above_the_goal():
    b = _fig2_speed()
    return sum(b["arms"]["threads"]["train_wall_time_s"].values()) / 2 > \
        b["summary"]["goal_ratio_max"] * b["arms"]["baseline"]["make_reproduce_fig2_s"]


def worker_processes_are_slower_than_threads():
    s = _fig2_speed()["summary"]
    return s["processes_over_threads"] > 1 and s["pinned-processes_over_threads"] > 1


def every_arm_reproduces_and_so_does_the_quick_run():
    arms = _fig2_speed()["arms"]
    said = [v for a in arms.values() for v in a.get("reproduction", {}).values()]
    said += list(arms["threads"]["quick_reproduction"].values())
    ok = ("byte-identical", "the same numbers", "manifest rewritten")
    return said and all(v.startswith(ok) for v in said) and arms["threads"]["quick_reproduction"]


def fig2_programs_add_up_to_nearly_twice_the_wall():
    rows = _rows("results/calibrated/fig2/summary.csv")
    programs = {(r["scenario"], r["joint_program_train_s"]) for r in rows}
    with open(os.path.join(ROOT, "results/calibrated/fig2/manifest.json")) as f:
        wall = json.load(f)["wall_time_s"]
    return len(programs) == 4 and 1.6 < sum(float(s) for _, s in programs) / wall <= 2.0


def the_obstacle_step_about_twice_the_goal_step():
    k = _bench("lidar")["kernels"]
    return 1.6 < k["env.step"]["wall_us"] / k["htron_goal env.step"]["wall_us"] < 2.4


def the_scan_about_two_fifths_of_the_obstacle_step_mostly_the_terrain_march():
    k = _bench("lidar")["kernels"]
    scan = k["scan_components"]["wall_us"]
    return 0.3 < scan / k["env.step"]["wall_us"] < 0.5 and k["terrain_march"]["wall_us"] > scan / 2


def the_joint_program_wins_for_goals_and_loses_with_obstacles():
    s = _bench("joint")["scenarios"]
    return s["goal"]["speedup_joint_vs_separate_2_at_a_time"] > 1 > s["obstacles"]["speedup_joint_vs_separate_2_at_a_time"]


def mjx_slower_than_c_but_the_obstacle_env_at_batch_1_and_at_most_075x_from_batch_8():
    b = _bench("env")
    ratios, keys = b["ratios"], ("mjx_over_c_env_goal", "mjx_over_c_env_obstacles", "mjx_over_c_raw_physics")
    faster = [(batch, k) for batch, r in ratios.items() for k in keys if r[k] >= 1]
    slowest_c = min(ratios, key=lambda batch: ratios[batch]["c_env_obstacles_over_c_rollout"])
    return faster == [("1", "mjx_over_c_env_obstacles")] and slowest_c == "1" and \
        all(r[k] <= 0.75 for batch, r in ratios.items() if int(batch) >= 8 for k in keys)


def _train_ratios():
    return {r["batch"]: {m: v["ratio_to_raw"] for m, v in r.items() if isinstance(v, dict) and "ratio_to_raw" in v}
            for r in _bench("train")["results"]}


def training_keeps_half_to_all_of_raw_stepping_at_every_batch():
    return all(0.5 <= v < 1 for r in _train_ratios().values() for v in r.values())


def the_cheapest_method_changes_with_the_batch():
    return len({max(r, key=r.get) for r in _train_ratios().values()}) > 1


def the_cluster_overhead_goal_is_met_and_the_speed_up_goal_missed_at_both_sizes():
    s = _bench("cluster")["summary"]
    return all(x["overhead_goal_met"] and abs(x["overhead_vs_in_process"]) < 0.05 and not x["speedup_goal_met"]
               and x["speedup_2_workers"] < 2 for x in (s, s["compile_bound"]))


def every_cluster_run_wrote_the_in_process_bytes():
    b = _bench("cluster")
    return b["summary"]["all_bytes_identical"] and all(r["episodes_csv_identical_to_in_process"] for r in b["runs"])


def ours_and_braxs_sac_agree_but_at_one_point_where_ours_is_higher():
    points = [c["return"] for c in _bench("sac")["comparison"]]
    apart = [p for p in points if not p["interval_covers_0"]]
    last = points[-1]["diff_ci95"]
    return len(apart) == 1 and apart[0]["diff"] > 0 and points[-1]["interval_covers_0"] and (last[1] - last[0]) / 2 > 100


def ours_steps_slower_than_braxs_sac():
    speed = _bench("sac")["speed"]
    return speed["ours"]["env_steps_per_s"] < speed["brax"]["env_steps_per_s"]


def the_suite_takes_the_baselines_time_with_a_fifth_more_tests_and_neither_meets_the_goal():
    b = _bench("make_test")
    s, arms = b["summary"], b["arms"]
    return 0.9 <= s["head_over_baseline"] <= 1.1 and 1.15 <= s["head_tests_over_baseline"] <= 1.25 and \
        not s["baseline_meets_goal"] and not s["head_meets_goal"] and all(a["make_test_exit"] == 0 for a in arms.values())
