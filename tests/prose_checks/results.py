"""Checks of results.md and study.md: Fig. 2, Fig. 3, Table 1, 10x, Brax PPO and the study."""

from __future__ import annotations

import json
import os

from ._files import ROOT, _rows
from .verdict import VERDICT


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


def brax_ppo_literal_earns_only_heading_reward_and_ends_further_away():
    rows = _rows("results/brax_ppo/htron_goal/final_eval.csv")
    return all(abs(float(r["return"]) - float(r["reward/heading"])) < 1e-3 and float(r["goal_progress"]) < 0 for r in rows)


def brax_ppo_calibrated_stops_at_the_halfway_bump():
    with open(os.path.join(ROOT, "results/brax_ppo/htron_goal_calibrated/manifest.json")) as f:
        ends = json.load(f)["final_eval_end_states"]
    return ends["near_halfway"] == 1.0 and ends["goal"] == 0.0


def _summary(folder):
    return {(r["scenario"], r["method"]): r for r in _rows(f"{folder}/summary.csv")}


def _leader(summary, scene):
    """The method with the highest mean last-20 return in `scene`."""
    return max((r for (sc, _), r in summary.items() if sc == scene), key=lambda r: float(r["final_return_mean"]))["method"]


def _same_numbers(six, with_added, seconds_field):
    """The six's rows of a --with-added run are the six-method run's, but for their program's seconds."""
    def numbers(row):
        return {k: v for k, v in row.items() if k != seconds_field}

    return all(numbers(with_added[k]) == numbers(r) for k, r in six.items())


FIG2 = {"calibrated": "results/calibrated/fig2", "literal": "results/fig2"}
FIG3 = {"calibrated": "results/calibrated/fig3", "literal": "results/fig3"}


def ppo_leads_goal_and_terrain_but_ppo_cauchy_on_the_literal_terrain_intervals_overlap():
    for preset, folder in FIG2.items():
        s = _summary(folder)
        for scene in ("goal", "terrain"):
            if _leader(s, scene) != ("ppo_cauchy" if (preset, scene) == ("literal", "terrain") else "ppo"):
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


WITH_SAC = "results/calibrated/fig2_with_sac"


def sac_leads_goal_and_terrain_from_more_gradient_steps_and_trails_with_obstacles():
    s = _summary(WITH_SAC)
    ret = {k: float(r["final_return_mean"]) for k, r in s.items()}
    steps = [int(s[(scene, "sac")]["gradient_steps_per_run"]) / int(s[(scene, "ppo")]["gradient_steps_per_run"])
             for scene in ("goal", "obstacles", "terrain")]
    return all(_leader(s, scene) == "sac" for scene in ("goal", "terrain")) and all(1.65 <= x < 1.85 for x in steps) and \
        ret[("obstacles", "sac")] < min(ret[("obstacles", "reinforce")], ret[("obstacles", "ppo")])


def the_sixs_rows_with_sac_are_the_six_method_runs():
    return _same_numbers(_summary(FIG2["calibrated"]), _summary(WITH_SAC), "joint_program_train_s")


def sac_is_the_pick_in_goal_and_terrain_and_no_learner_reaches_the_goal_with_obstacles():
    picks, summary = {r["scenario"]: r for r in _rows(f"{WITH_SAC}/which_method.csv")}, _summary(WITH_SAC)
    return all(picks[sc]["best"] == _leader(summary, sc) == "sac" for sc in ("goal", "terrain")) and float(picks["obstacles"]["best_goal_rate"]) == 0


def sacs_figure_trained_every_run_from_scratch():
    with open(os.path.join(ROOT, WITH_SAC, "manifest.json")) as f:
        m = json.load(f)
    return bool(m["resumed_updates"]) and not any(m["resumed_updates"].values()) and "--with-added" in m["command"]


TABLE1_WITH_SAC = "results/calibrated/table1_with_sac"
LEARNERS = ("htron", "reinforce", "ppo", "trpo", "ppo_cauchy", "trpo_cauchy", "sac")


def sac_reaches_the_goal_most_flips_most_on_terrain_and_never_arrives_with_obstacles():
    t = _table1(TABLE1_WITH_SAC)

    def ranked(scene, field):
        return sorted(LEARNERS, key=lambda m: float(t[(scene, m)][field]))

    goal = ranked("goal", "success_rate_pct")
    episodes = [round(1.02 * float(t[("goal", m)]["success_rate_pct"])) for m in goal[-2:]]  # of 102
    return goal[-2:] == ["trpo_cauchy", "sac"] and episodes[1] - episodes[0] == 1 and \
        float(t[("goal", "sac")]["end_short_of_halfway_pct"]) == 0 and \
        ranked("terrain", "flip_rate_pct")[-1] == "sac" and float(t[("terrain", "sac")]["flip_rate_pct"]) == 50 and \
        float(t[("obstacles", "sac")]["success_rate_pct"]) == 0


def the_sixs_table1_rows_with_sac_are_the_six_method_rows():
    return _same_numbers(_table1("results/calibrated/table1"), _table1(TABLE1_WITH_SAC), "program_train_s")


def literal_sac_leads_goal_and_obstacles_ppo_cauchy_the_terrain_and_sacs_seeds_agree():
    s = _summary("results/fig2_with_sac")
    return tuple(_leader(s, scene) for scene in ("goal", "obstacles", "terrain")) == ("sac", "sac", "ppo_cauchy") and \
        all(float(s[(scene, "sac")]["final_return_ci95"]) < 1 for scene in ("goal", "terrain"))


def literal_sac_ends_short_of_halfway_everywhere_and_the_ppos_reach_the_bump():
    t = _table1("results/table1_with_sac")
    scenes = ("goal", "obstacles", "terrain")
    return all(float(t[(sc, "sac")]["end_short_of_halfway_pct"]) == 100 for sc in scenes) and \
        all(float(t[(sc, m)]["end_near_halfway_pct"]) > 0 for sc in ("goal", "terrain") for m in ("ppo", "ppo_cauchy"))


GAUSSIAN = ("reinforce", "ppo", "trpo")


def almost_no_last_20_episode_reaches_the_goal_in_either_preset():
    rates = [float(r["final_success_rate"]) for folder in FIG2.values() for r in _summary(folder).values()]
    return max(rates) <= 0.05 and sum(rates) / len(rates) <= 0.01


def htron_below_the_best_gaussian_but_in_the_literal_obstacle_scene_where_the_intervals_overlap():
    below, overlap = set(), set()
    for preset, folder in FIG2.items():
        s = _summary(folder)
        for scene in {sc for sc, _ in s}:
            htron = s[(scene, "htron")]
            best = max((s[(scene, m)] for m in GAUSSIAN), key=lambda r: float(r["final_return_mean"]))
            h, b = (float(r["final_return_mean"]) for r in (htron, best))
            if h < b:
                below.add((preset, scene))
            elif h - b < float(htron["final_return_ci95"]) + float(best["final_return_ci95"]):
                overlap.add((preset, scene))
    return overlap == {("literal", "obstacles")} and len(below) == 5


def sac_takes_the_most_gradient_steps_and_at_most_9000():
    ok = True
    for folder in (WITH_SAC, "results/fig2_with_sac"):
        s = _summary(folder)
        for scene in {sc for sc, _ in s}:
            steps = {m: float(r["gradient_steps_per_run"]) for (sc, m), r in s.items() if sc == scene}
            sac = steps.pop("sac")
            ok &= 1.5 * max(steps.values()) <= sac <= 120 * 75
    return ok
