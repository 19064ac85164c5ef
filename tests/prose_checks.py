"""The checks behind tests/test_prose.py: each reads committed results and says whether one
sentence of the docs still holds. Standard library only (no JAX)."""

from __future__ import annotations

import csv
import json
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VERDICT = "results/verdict"
PAIRS = ("ppo_cauchy - ppo", "trpo_cauchy - trpo")
OBSTACLES, INIT_READING, TEN_X = "fig2/obstacles 1x", "reading/init pytorch + facing 1x", "budget 10x"


def _rows(rel):
    with open(os.path.join(ROOT, rel), newline="") as f:
        return list(csv.DictReader(f))


def _words():
    return {(r["comparison"], r["metric"]): r for r in _rows(f"{VERDICT}/words.csv")}


def _where(row, kind):
    return set(filter(None, row[f"{kind}_in"].split("; ")))


def _reads(row):
    return {read for kind in ("first_higher", "first_lower", "equivalent", "undetermined", "no_claim")
            for read in _where(row, kind)}


def htron_below_ppo_but_in_the_obstacle_scene():
    best = _words()[("htron - best gaussian", "return")]
    return _where(best, "first_lower") == _reads(best) - {OBSTACLES} and _where(best, "undetermined") == {OBSTACLES}


def ppo_reaches_the_goal_more_often_at_10x():
    goal = _words()[("htron - best gaussian", "goal rate")]
    return _where(goal, "first_lower") == {TEN_X} and not _where(goal, "first_higher")


def htron_never_differs_from_reinforce():
    w = _words()
    return all(int(w[("htron - reinforce", m)][k]) == 0 for m in ("return", "goal rate")
               for k in ("first_higher", "first_lower"))


def htron_never_differs_from_reinforce_returns_mostly_equivalent():
    ret = _words()[("htron - reinforce", "return")]
    return htron_never_differs_from_reinforce() and 2 * int(ret["equivalent"]) > int(ret["read_outs"]) and \
        int(ret["equivalent"]) + int(ret["undetermined"]) == int(ret["read_outs"])


def htron_equivalent_to_reinforce_but_two_reads():
    ret = _words()[("htron - reinforce", "return")]
    return _where(ret, "undetermined") == {OBSTACLES, INIT_READING} and \
        _where(ret, "equivalent") == _reads(ret) - {OBSTACLES, INIT_READING}


def most_htron_reinforce_goal_reads_at_the_floor_and_the_rest_equivalent():
    goal = _words()[("htron - reinforce", "goal rate")]
    return 2 * int(goal["no_claim"]) > int(goal["read_outs"]) and \
        int(goal["no_claim"]) + int(goal["equivalent"]) == int(goal["read_outs"])


def the_pairs_never_differ_mostly_undetermined():
    w = _words()
    return all(int(w[(p, m)]["first_higher"]) == int(w[(p, m)]["first_lower"]) == 0 and
               2 * int(w[(p, m)]["undetermined"]) > int(w[(p, m)]["read_outs"])
               for p in PAIRS for m in ("return", "goal rate"))


def the_pairs_undetermined_for_intervals_wider_than_the_margin_and_equivalent_with_obstacles():
    rows = [r for r in _rows(f"{VERDICT}/differences.csv") if r["comparison"] in PAIRS and r["metric"] == "return"]
    wide = all((float(r["high"]) - float(r["low"])) / 2 > float(r["margin"]) for r in rows
               if r["words"] == "undetermined")
    return wide and all(_where(_words()[(p, "return")], "equivalent") == {OBSTACLES} for p in PAIRS)


def the_pairs_point_both_ways_before_holm():
    rows = {(r["comparison"], f"{r['cell']} {r['read']}"): r for r in _rows(f"{VERDICT}/differences.csv")
            if r["metric"] == "return"}
    trpo_above = {read for (c, read), r in rows.items() if c == "trpo_cauchy - trpo" and float(r["low"]) > 0}
    return trpo_above == {"fig2/goal 1x", INIT_READING} and float(rows[("ppo_cauchy - ppo", TEN_X)]["diff"]) > 0 and \
        not any(r["words"].startswith("different") for (c, _), r in rows.items() if c in PAIRS)


def same_seed_choice_is_ppo_but_reinforce_with_obstacles():
    rows = [r for r in _rows(f"{VERDICT}/differences.csv") if r["comparison"] == "htron - best gaussian"]
    return {r["baseline"] for r in rows} == {"ppo"} and \
        {f"{r['cell']} {r['read']}" for r in rows if r["same_seed_baseline"] != "ppo"} == {OBSTACLES} and \
        {r["same_seed_baseline"] for r in rows if f"{r['cell']} {r['read']}" == OBSTACLES} == {"reinforce"}


def _iqm():
    return {(r["cell"], r["method"]): r for r in _rows(f"{VERDICT}/rl_report.csv") if r["statistic"] == "IQM"}


def htron_and_reinforce_near_random_but_below_it_in_the_init_reading():
    iqm = _iqm()
    cells = {c for c, m in iqm if not c.startswith("all")}
    init = INIT_READING.rsplit(" ", 1)[0]
    return all(abs(float(iqm[(c, m)]["value"])) < 0.1 for c in cells - {init} for m in ("htron", "reinforce")) and \
        all(float(iqm[(init, m)]["high"]) < 0 for m in ("htron", "reinforce"))


def ppo_and_its_cauchy_twin_have_the_highest_aggregate_iqm():
    total = {m: float(r["value"]) for (c, m), r in _iqm().items() if c.startswith("all")}
    top = sorted(total, key=total.get, reverse=True)[:2]
    return set(top) == {"ppo", "ppo_cauchy"}


def htron_beats_reinforce_by_a_coin_flip_and_no_other():
    poi = {r["other"]: r for r in _rows(f"{VERDICT}/rl_report.csv") if r["statistic"] == "P(improvement)"}
    return float(poi["reinforce"]["low"]) <= 0.5 <= float(poi["reinforce"]["high"]) and \
        all(float(r["high"]) < 0.5 for o, r in poi.items() if o != "reinforce")


def twenty_seed_picks_are_ppo_or_its_cauchy_twin_and_10x_reaches_the_goal_mostly():
    rows = _rows(f"{VERDICT}/which_method.csv")
    ten = [r for r in rows if r["budget"] == "10x"]
    return {r["best"] for r in rows} <= {"ppo", "ppo_cauchy"} and [r["best"] for r in ten] == ["ppo_cauchy"] and \
        float(ten[0]["best_goal_rate"]) > 0.5 and \
        _where(_words()[("ppo_cauchy - ppo", "goal rate")], "first_higher") == set()


def no_learner_reaches_the_goal_often_at_the_papers_budget():
    paths = (f"{VERDICT}/which_method.csv", "results/calibrated/fig2/which_method.csv", "results/fig2/which_method.csv")
    return all(float(r["best_goal_rate"]) < 0.1 for p in paths for r in _rows(p) if r["budget"] == "1x")


def no_literal_learner_reaches_the_goal():
    return all(float(r["best_goal_rate"]) == 0 for r in _rows("results/fig2/which_method.csv"))


def planners_beat_every_learner_in_every_scene():
    ok = True
    for path in ("results/calibrated/table1/table1.csv", "results/table1/table1.csv"):
        rows = _rows(path)
        for scene in {r["scenario"] for r in rows}:
            rate = {r["method"]: float(r["success_rate_pct"]) for r in rows if r["scenario"] == scene}
            planners = min(rate.pop("dwa"), rate.pop("ego_graph"))
            ok &= planners > 5 * max(max(rate.values()), 1.0)
    return ok


def fig3_takes_htron_and_the_cauchy_rows_from_fig2():
    ok = True
    for preset in ("results/calibrated", "results"):
        with open(os.path.join(ROOT, preset, "fig3", "manifest.json")) as f:
            resumed = json.load(f)["resumed_updates"]
        fig2 = {(r["scenario"], r["method"]): r for r in _rows(f"{preset}/fig2/summary.csv")}
        for r in _rows(f"{preset}/fig3/summary.csv"):
            if r["method"] in ("htron", "ppo_cauchy", "trpo_cauchy"):
                ok &= resumed[f"{r['method']}/{r['scenario']}"] > 0
                ok &= r["final_return_mean"] == fig2[(r["scenario"], r["method"])]["final_return_mean"]
    return ok


def at_10x_the_gaussian_and_cauchy_ppo_trpo_learn_and_htron_reinforce_never():
    rate = {r["method"]: float(r["final_success_rate"]) for r in _rows("results/calibrated/budget/summary.csv")}
    return all(rate[m] > 0 for m in ("ppo", "trpo", "ppo_cauchy", "trpo_cauchy")) and \
        rate["htron"] == rate["reinforce"] == 0


def no_ablation_variant_lifts_either_method():
    rows = [r for r in _rows("results/ablation/summary.csv") if r["variant"] != "paper"]
    return rows and all(float(r["final_return_minus_paper_holm_p"]) >= 0.05 and
                        float(r["goal_fraction_minus_paper_holm_p"]) >= 0.05 for r in rows) and \
        all(float(r["goal_fraction_mean"]) == 0 for r in rows if r["read"] in ("1x", "10x"))


def six_seeds_resolve_only_large_differences_at_1x():
    rows = [r for r in _rows("results/ablation/summary.csv") if r["variant"] != "paper" and r["read"] == "1x"]
    plateau = min(float(r["final_return_mean"]) for r in _rows("results/ablation/summary.csv"))
    return rows and all(float(r["final_return_resolvable"]) > 0.2 * plateau for r in rows)


def _heads():
    rows = _rows("results/mechanism/exploration.csv")
    return [({r["head"]: r for r in rows if (r["scenario"], r["sigma"]) == key})
            for key in dict.fromkeys((r["scenario"], r["sigma"]) for r in rows)]


def both_heads_rarely_reach_halfway_and_overlap():
    cells = _heads()
    return cells and all(float(c["cauchy"]["reached_halfway_lo"]) <= float(c["gaussian"]["reached_halfway_hi"]) and
                         float(c["gaussian"]["reached_halfway_lo"]) <= float(c["cauchy"]["reached_halfway_hi"]) and
                         max(float(c[h]["reached_halfway"]) for h in c) < 0.2 for c in cells)


def many_more_cauchy_actions_at_the_bound():
    return all(float(c["cauchy"]["at_bound_linear"]) > max(0.1, 2 * float(c["gaussian"]["at_bound_linear"]))
               for c in _heads())


def _control(path, sigma="0.25"):
    return {(r["method"], float(r["delta"])): r for r in _rows(path) if r["sigma"] == sigma}


NEAR_PEAK, VALLEY = "results/control/start_2_2/cells.csv", "results/control/cells.csv"


def near_the_peak_only_htron_reaches_the_jackpot_more_with_delta():
    cells = _control(NEAR_PEAK)
    deltas = sorted(d for m, d in cells if m == "htron")
    ever = [float(cells[("htron", d)]["ever_global"]) for d in deltas]
    return all(float(cells[("reinforce", d)]["ever_global"]) == 0 for d in deltas) and ever[-1] > 0 and \
        ever == sorted(ever)


def at_delta_1_the_advantage_vanishes():
    peak, valley = _control(NEAR_PEAK), _control(VALLEY)
    return peak[("htron", 1.0)]["ever_global"] == peak[("reinforce", 1.0)]["ever_global"] and \
        valley[("htron", 1.0)]["last_global_rate"] == valley[("reinforce", 1.0)]["last_global_rate"]


def htron_finds_the_jackpot_more_often_than_it_learns_to_go_there():
    return all(float(r["ever_global"]) > float(r["last_global_rate"])
               for path in (NEAR_PEAK, VALLEY) for (m, _), r in _control(path).items()
               if m == "htron" and float(r["ever_global"]) > 0)


def the_escape_is_the_cauchy_tail():
    rows = {r["variant"]: r for r in _rows("results/control/diagnosis/diagnosis.csv")}
    htron, cauchy_reinforce = rows["htron (protocol)"], rows["ABLATION reinforce, Cauchy head"]
    return int(rows["ABLATION htron, Gaussian head"]["global_episodes"]) == 0 and \
        cauchy_reinforce["seeds_ever_global"] == htron["seeds_ever_global"] and \
        abs(int(cauchy_reinforce["global_episodes"]) - int(htron["global_episodes"])) <= 0.1 * int(htron["global_episodes"])


def every_tuned_rate_is_interior():
    with open(os.path.join(ROOT, "results/study/tuning.json")) as f:
        methods = json.load(f)["methods"]
    return all(not m["at_bound"] and min(m["grid"]) < m["learning_rate"] < max(m["grid"]) for m in methods.values())


def _sigma(comparison):
    return {float(r["sigma"]): r for r in _rows("results/sigma/differences.csv")
            if r["comparison"] == comparison and r["metric"] == "return"}


def the_sigma_hypothesis_fails_and_htron_never_differs_from_reinforce():
    with open(os.path.join(ROOT, "results/sigma/decision.json")) as f:
        supported = json.load(f)["supported"]
    return not supported and all(float(r["holm_p"]) >= 0.05 and float(r["low"]) <= 0 <= float(r["high"])
                                 for r in _sigma("htron - reinforce").values())


def a_smaller_sigma_does_not_lift_htron():
    rows = _sigma("htron - reinforce")
    return float(rows[min(rows)]["htron_mean"]) <= float(rows[max(rows)]["htron_mean"])


def ppo_gains_from_sigma_and_is_not_different_from_htron_at_the_smallest_two():
    rows = _sigma("htron - ppo")
    sigmas = sorted(rows)
    ppo = [float(rows[s]["other_mean"]) for s in sigmas]
    return ppo == sorted(ppo) and all(float(rows[s]["holm_p"]) >= 0.05 for s in sigmas[:2]) and \
        float(rows[sigmas[-1]]["holm_p"]) < 0.05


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


def brax_ppo_literal_earns_only_heading_reward_and_ends_further_away():
    rows = _rows("results/brax_ppo/htron_goal/final_eval.csv")
    return all(abs(float(r["return"]) - float(r["reward/heading"])) < 1e-3 and float(r["goal_progress"]) < 0 for r in rows)


def brax_ppo_calibrated_stops_at_the_halfway_bump():
    with open(os.path.join(ROOT, "results/brax_ppo/htron_goal_calibrated/manifest.json")) as f:
        ends = json.load(f)["final_eval_end_states"]
    return ends["near_halfway"] == 1.0 and ends["goal"] == 0.0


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


def _bench(name):
    with open(os.path.join(ROOT, f"results/bench/{name}.json")) as f:
        return json.load(f)


def the_obstacle_step_about_twice_the_goal_step_and_the_scan_about_half_of_it():
    k = _bench("lidar")["kernels"]
    step = k["env.step"]["wall_us"]
    return 1.5 < step / k["htron_goal env.step"]["wall_us"] < 2.5 and 0.35 < k["scan_components"]["wall_us"] / step < 0.65


def the_joint_program_wins_for_goals_and_loses_with_obstacles():
    s = _bench("joint")["scenarios"]
    return s["goal"]["speedup_joint_vs_separate_2_at_a_time"] > 1 > s["obstacles"]["speedup_joint_vs_separate_2_at_a_time"]


def mjx_slower_than_c_at_every_batch():
    ratios = _bench("env")["ratios"]
    return all(r[k] < 0.5 for r in ratios.values() for k in ("mjx_over_c_env_goal", "mjx_over_c_env_obstacles",
                                                                  "mjx_over_c_raw_physics"))


def learners_cost_a_fraction_of_stepping_from_batch_6_not_at_batch_1():
    by_batch = {r["batch"]: r for r in _bench("train")["results"]}
    ratios = {b: [v["ratio_to_raw"] for v in r.values() if isinstance(v, dict) and "ratio_to_raw" in v]
              for b, r in by_batch.items()}
    return max(ratios[1]) < 0.5 and all(min(v) >= 0.4 for b, v in ratios.items() if b >= 6)


def both_cluster_goals_met_at_fig2_size_and_dask_beats_threads():
    s = _bench("cluster")["summary"]
    return s["speedup_goal_met"] and s["overhead_goal_met"] and s["overhead_vs_in_process"] < 0


def the_speed_up_goal_is_missed_at_the_compile_bound_size():
    return not _bench("cluster")["summary"]["compile_bound"]["speedup_goal_met"]


def every_cluster_run_wrote_the_in_process_bytes():
    b = _bench("cluster")
    return b["summary"]["all_bytes_identical"] and all(r["episodes_csv_identical_to_in_process"] for r in b["runs"])


def _summary(folder):
    return {(r["scenario"], r["method"]): r for r in _rows(f"{folder}/summary.csv")}


FIG2 = {"calibrated": "results/calibrated/fig2", "literal": "results/fig2"}
FIG3 = {"calibrated": "results/calibrated/fig3", "literal": "results/fig3"}


def ppo_leads_goal_and_terrain_but_ppo_cauchy_on_the_literal_terrain_intervals_overlap():
    for preset, folder in FIG2.items():
        s = _summary(folder)
        for scene in ("goal", "terrain"):
            rows = [r for (sc, _), r in s.items() if sc == scene]
            lead = max(rows, key=lambda r: float(r["final_return_mean"]))["method"]
            if lead != ("ppo_cauchy" if (preset, scene) == ("literal", "terrain") else "ppo"):
                return False
            ppo, cauchy = s[(scene, "ppo")], s[(scene, "ppo_cauchy")]
            gap = abs(float(ppo["final_return_mean"]) - float(cauchy["final_return_mean"]))
            if gap >= float(ppo["final_return_ci95"]) + float(cauchy["final_return_ci95"]):
                return False
    return True


def sigma_half_raises_ppo_in_goal_and_terrain_and_reinforce_never_reaches_the_goal():
    for preset in FIG2:
        at_025, at_05 = _summary(FIG2[preset]), _summary(FIG3[preset])
        for scene in ("goal", "terrain"):
            if float(at_05[(scene, "ppo")]["final_return_mean"]) <= float(at_025[(scene, "ppo")]["final_return_mean"]):
                return False
        if at_05[("goal", "reinforce")]["sigma"] != "0.5" or any(
                float(s[(scene, "reinforce")]["final_success_rate"]) > 0 for s in (at_025, at_05)
                for scene in ("goal", "obstacles", "terrain")):
            return False
    return True


def _table1(folder):
    return {(r["scenario"], r["method"]): r for r in _rows(f"{folder}/table1.csv")}


def most_ppo_episodes_end_near_halfway_most_htron_and_reinforce_short_of_it():
    t = _table1("results/calibrated/table1")
    return float(t[("goal", "ppo")]["end_near_halfway_pct"]) > 50 and all(
        float(t[("goal", m)]["end_short_of_halfway_pct"]) > 50 for m in ("htron", "reinforce"))


def at_10x_every_ppo_and_trpo_variant_reaches_the_goal_htron_and_reinforce_never():
    s = {r["method"]: float(r["final_success_rate"]) for r in _rows("results/calibrated/budget/summary.csv")}
    return all(s[m] > 0 for m in ("ppo", "trpo", "ppo_cauchy", "trpo_cauchy")) and s["htron"] == s["reinforce"] == 0


def ours_and_braxs_sac_agree_but_at_one_point_where_ours_is_lower():
    points = [c["return"] for c in _bench("sac")["comparison"]]
    apart = [p for p in points if not p["interval_covers_0"]]
    last = points[-1]["diff_ci95"]
    return len(apart) == 1 and apart[0]["diff"] < 0 and points[-1]["interval_covers_0"] and (last[1] - last[0]) / 2 > 100


def ours_steps_slower_than_braxs_sac():
    speed = _bench("sac")["speed"]
    return speed["ours"]["env_steps_per_s"] < speed["brax"]["env_steps_per_s"]


def with_80_or_more_bumps_dwa_always_tips_and_ego_graph_always_arrives():
    rows = [r for r in _rows("results/study/planners.csv") if r["axis"] == "terrain bumps" and int(r["value"]) >= 80]
    by = {(r["value"], r["planner"]): r for r in rows}
    return bool(rows) and all(float(r["success_pct"]) == 0 and float(r["flip_pct"]) == 100
                              for (_, p), r in by.items() if p == "dwa") and \
        all(float(r["success_pct"]) == 100 for (_, p), r in by.items() if p == "ego_graph")


def the_literal_reading_never_reaches_the_goal_at_10x():
    with open(os.path.join(ROOT, "results/study/learnability.json")) as f:
        literal = json.load(f)["literal"]
    rates = literal["eval_goal_fraction_by_learning_rate"]
    return not literal["pass"] and len(rates) == 3 and all(v == 0 for v in rates.values())
