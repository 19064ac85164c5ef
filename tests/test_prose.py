"""The docs' findings in prose, held to their files: each sentence below must be in its page word
for word, and what it says must hold in the committed results. A re-made result that moves a
finding fails here until the sentence is rewritten. Standard library only (no JAX)."""

from __future__ import annotations

import csv
import os
import re

import pytest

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


def _page(rel):
    with open(os.path.join(ROOT, rel)) as f:
        return re.sub(r"\s+", " ", f.read())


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
    import json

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
    import json

    with open(os.path.join(ROOT, "results/study/tuning.json")) as f:
        methods = json.load(f)["methods"]
    return all(not m["at_bound"] and min(m["grid"]) < m["learning_rate"] < max(m["grid"]) for m in methods.values())


def _sigma(comparison):
    return {float(r["sigma"]): r for r in _rows("results/sigma/differences.csv")
            if r["comparison"] == comparison and r["metric"] == "return"}


def the_sigma_hypothesis_fails_and_htron_never_differs_from_reinforce():
    import json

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


CLAIMS = [
    ("docs/verdict.md", "on its lineage's own benchmark it escapes a trap that Gaussian Reinforce does not",
     near_the_peak_only_htron_reaches_the_jackpot_more_with_delta),
    ("docs/verdict.md", "in our scenes the bounded action turns the Cauchy tail into saturated commands.",
     many_more_cauchy_actions_at_the_bound),
    ("docs/verdict.md", "At no sigma does HTRON's return differ from Reinforce's after Holm's adjustment, and every "
                        "interval includes zero.", the_sigma_hypothesis_fails_and_htron_never_differs_from_reinforce),
    ("docs/verdict.md", "its mean last-20 return is no higher at sigma 0.02 than at 0.25.", a_smaller_sigma_does_not_lift_htron),
    ("docs/verdict.md", "PPO gains from a larger sigma; at sigma 0.02 and 0.05 its difference from HTRON is no longer "
                        "significant.", ppo_gains_from_sigma_and_is_not_different_from_htron_at_the_smallest_two),
    ("docs/verdict.md", "Every method uses its tuned learning rate, interior to its tuning grid", every_tuned_rate_is_interior),
    ("docs/verdict.md", "Next to the lower peak, Gaussian Reinforce never reaches the jackpot. HTRON does, more often the "
                        "larger delta.", near_the_peak_only_htron_reaches_the_jackpot_more_with_delta),
    ("docs/verdict.md", "At delta 1 the projection clips every Cauchy jump and the advantage vanishes.",
     at_delta_1_the_advantage_vanishes),
    ("docs/verdict.md", "HTRON at sigma 0.25 finds the jackpot more often than it learns to go there.",
     htron_finds_the_jackpot_more_often_than_it_learns_to_go_there),
    ("docs/verdict.md", "a Gaussian-head HTRON never escapes, a Cauchy-head Reinforce escapes as often.",
     the_escape_is_the_cauchy_tail),
    ("docs/verdict.md", "Both heads rarely reach the halfway bump, and their 95 % intervals overlap in every cell.",
     both_heads_rarely_reach_halfway_and_overlap),
    ("docs/verdict.md", "Many more of the Cauchy head's actions sit at the `[-1, 1]` bound.", many_more_cauchy_actions_at_the_bound),
    ("docs/verdict.md", "no variant differs from the paper's after Holm's adjustment, and at 1x and 10x none reaches "
                        "the goal in its last 20 episodes.", no_ablation_variant_lifts_either_method),
    ("docs/verdict.md", "At 1x six seeds resolve only large return differences", six_seeds_resolve_only_large_differences_at_1x),
    ("README.md", "No learner reaches the goal often at the paper's budget;",
     no_learner_reaches_the_goal_often_at_the_papers_budget),
    ("docs/verdict.md", "At the paper's budget no learner reaches the goal often",
     no_learner_reaches_the_goal_often_at_the_papers_budget),
    ("README.md", "The 20-seed cells pick PPO or PPO (Cauchy) in every scene",
     twenty_seed_picks_are_ppo_or_its_cauchy_twin_and_10x_reaches_the_goal_mostly),
    ("README.md", "DWA and the ego-graph planner succeed far more often than any learner in every scene.",
     planners_beat_every_learner_in_every_scene),
    ("docs/results.md", "Its HTRON and Cauchy rows are the runs of Fig. 2 above, loaded from their checkpoints.",
     fig3_takes_htron_and_the_cauchy_rows_from_fig2),
    ("docs/results.md", "Given the time, PPO, TRPO and their Cauchy variants learn to reach the goal in the calibrated "
                        "preset; HTRON and Gaussian Reinforce never reach it in their last 20 episodes.",
     at_10x_the_gaussian_and_cauchy_ppo_trpo_learn_and_htron_reinforce_never),
    ("README.md", "HTRON's return is lower than PPO's (the best Gaussian baseline) in every read but the obstacle "
                  "scene, where nothing learns and the difference is undetermined.",
     htron_below_ppo_but_in_the_obstacle_scene),
    ("README.md", "At 10x the paper's budget PPO also reaches the goal far more often.", ppo_reaches_the_goal_more_often_at_10x),
    ("README.md", "HTRON is never higher than Gaussian Reinforce: their returns are equivalent within the margin in "
                  "most reads, undetermined in the rest.", htron_never_differs_from_reinforce_returns_mostly_equivalent),
    ("README.md", "In most reads both reach the goal in no seed, so no goal-rate difference can show there.",
     most_htron_reinforce_goal_reads_at_the_floor_and_the_rest_equivalent),
    ("README.md", "find no difference in any read; most are undetermined.", the_pairs_never_differ_mostly_undetermined),
    ("docs/verdict.md", "HTRON's return is below the best Gaussian baseline (PPO) wherever a method learns, and never "
                        "differs from Gaussian Reinforce's.", htron_never_differs_from_reinforce),
    ("docs/verdict.md", "HTRON against Reinforce, PPO (Cauchy) against PPO and TRPO (Cauchy) against TRPO differ in no cell.",
     the_pairs_never_differ_mostly_undetermined),
    ("docs/verdict.md", "HTRON's return is lower in every read but the obstacle scene, where nothing learns and the "
                        "difference is undetermined.", htron_below_ppo_but_in_the_obstacle_scene),
    ("docs/verdict.md", "Its goal rate is lower at 10x", ppo_reaches_the_goal_more_often_at_10x),
    ("docs/verdict.md", "The returns are equivalent within 5 % of the cell's scale in every read but the obstacle scene "
                        "and the PyTorch-initialised reading, which are undetermined.",
     htron_equivalent_to_reinforce_but_two_reads),
    ("docs/verdict.md", "where either does, the two are equivalent within 5 points.",
     most_htron_reinforce_goal_reads_at_the_floor_and_the_rest_equivalent),
    ("docs/verdict.md", "Most reads are undetermined, because their intervals are wider than the margin; in the obstacle "
                        "scene the Cauchy and Gaussian returns are equivalent.",
     the_pairs_undetermined_for_intervals_wider_than_the_margin_and_equivalent_with_obstacles),
    ("docs/verdict.md", "TRPO (Cauchy)'s raw 95 % interval lies above TRPO's in Fig. 2's goal cell and in the "
                        "PyTorch-initialised reading, and PPO (Cauchy) is ahead of PPO at 10x in the means.",
     the_pairs_point_both_ways_before_holm),
    ("docs/verdict.md", "Choosing on seeds 0-19 instead picks PPO in every cell but the obstacle scene",
     same_seed_choice_is_ppo_but_reinforce_with_obstacles),
    ("docs/verdict.md", "HTRON and Reinforce score about what a random policy scores in every cell but the "
                        "PyTorch-initialised reading, where both score below it.",
     htron_and_reinforce_near_random_but_below_it_in_the_init_reading),
    ("docs/verdict.md", "PPO and PPO (Cauchy) have the highest interquartile mean over the five cells.",
     ppo_and_its_cauchy_twin_have_the_highest_aggregate_iqm),
    ("docs/verdict.md", "the interval of that probability holds 0.5. Against every other method it lies below 0.5.",
     htron_beats_reinforce_by_a_coin_flip_and_no_other),
    ("docs/verdict.md", "The 20-seed cells below pick PPO or PPO (Cauchy) in every scene; the verdict finds no difference "
                        "between those two. Given 10x the budget, PPO (Cauchy) reaches the goal in most of its last-20 "
                        "episodes.", twenty_seed_picks_are_ppo_or_its_cauchy_twin_and_10x_reaches_the_goal_mostly),
    ("docs/verdict.md", "In the literal preset none reaches it at all in its last 20 episodes",
     no_literal_learner_reaches_the_goal),
    ("docs/verdict.md", "DWA and the ego-graph planner succeed far more often than any learner in every scene",
     planners_beat_every_learner_in_every_scene),
]


@pytest.mark.parametrize("page, sentence, holds", CLAIMS, ids=[c[2].__name__ for c in CLAIMS])
def test_the_prose_says_what_its_files_hold(page, sentence, holds):
    assert sentence in _page(page), f"{page} no longer says: {sentence!r} (rewrite this claim's check too)"
    assert holds(), f"{page}: the results no longer support: {sentence!r}"
