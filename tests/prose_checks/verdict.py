"""Checks of the README and verdict.md: the verdict's words, the RL report, the control, the
mechanism, the ablation, the tuning and the sigma test."""

from __future__ import annotations

import json
import os

from ._files import ROOT, _rows


VERDICT = "results/verdict"
PAIRS = ("ppo_cauchy - ppo", "trpo_cauchy - trpo")
OBSTACLES, INIT_READING, TEN_X = "fig2/obstacles 1x", "reading/init pytorch + facing 1x", "budget 10x"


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
        not any(r["words"].startswith("different") for (c, _), r in rows.items() if c in PAIRS) and \
        {int(r["family_size"]) for r in _rows(f"{VERDICT}/differences.csv")} == {74}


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


def sacs_twenty_seed_cells_are_not_made_yet():
    """True until the assembled verdict holds SAC's rows: the assemble then drops "added" from
    left_out, this fails, and the sentences saying SAC's cells are pending must be rewritten."""
    with open(os.path.join(ROOT, VERDICT, "manifest.json")) as f:
        config = json.load(f)["config"]
    rows = {r["method"] for r in _rows(f"{VERDICT}/per_seed.csv")}
    return "added" in config.get("left_out", ()) and "sac" not in config["methods"] and "sac" not in rows


def htron_is_never_higher_than_a_gaussian_baseline():
    w = _words()
    return all(int(w[(c, m)]["first_higher"]) == 0 for c in ("htron - best gaussian", "htron - reinforce")
               for m in ("return", "goal rate"))


def the_lr_reading_cell_is_the_literal_goal_scene_at_the_tuned_rates():
    with open(os.path.join(ROOT, VERDICT, "manifest.json")) as f:
        cell = json.load(f)["config"]["cells"]["reading/lr 1e-2"]
    with open(os.path.join(ROOT, "htron_jax/tuned.json")) as f:
        tuned = json.load(f)["calibrated"]  # the study's choices, every method's
    return cell["env_overrides"] == {"backend": "c"} and \
        all(a["learning_rate"] == tuned[m]["learning_rate"] != 1e-2 for m, a in cell["algo_overrides"].items())
