"""The docs' findings in prose, held to their files: each sentence below must be in its page word
for word, and what it says must hold in the committed results. A re-made result that moves a
finding fails here until the sentence is rewritten. Standard library only (no JAX)."""

from __future__ import annotations

import os
import re

import pytest

import prose_checks as checks

ROOT = checks.ROOT


def _page(rel):
    with open(os.path.join(ROOT, rel)) as f:
        return re.sub(r"\s+", " ", f.read())


CLAIMS = [
    ("docs/speed.md", "From scratch on 2 cores the four add up to nearly twice the wall time above",
     checks.fig2_programs_add_up_to_nearly_twice_the_wall),
    ("docs/speed.md", "With its programs in threads, today's code takes about the baseline's wall",
     checks.threads_about_the_baselines_wall_and_the_goal_not_met),
    ("docs/speed.md", "Even a perfect packing of today's programs onto 2 cores, half the sum of the three scene columns, "
                      "would take more than 0.8x of the baseline's wall.", checks.a_perfect_packing_is_above_the_goal),
    ("docs/speed.md", "both kinds of worker process are slower than threads.", checks.worker_processes_are_slower_than_threads),
    ("docs/speed.md", "Every arm of today's code gives the committed numbers", checks.every_arm_reproduces_and_so_does_the_quick_run),
    ("README.md", "Its outputs are committed too, so its first run says of each whether it reproduced.",
     checks.every_arm_reproduces_and_so_does_the_quick_run),
    ("docs/physics.md", "Goal reaching's planner rows are equivalent within 5 points; so is HTRON's goal rate.",
     checks.goal_planner_rows_and_htrons_goal_rate_equivalent_across_engines),
    ("docs/physics.md", "The one miss is the \"stop\" command (3 s ahead, then stop) on one random terrain layout. Both "
                        "engines tip over on it", checks.the_one_agreement_miss_is_a_stop_on_a_terrain_layout_where_both_flip),
    ("docs/reproducing.md", "at the physics bench's batch of 36 envs, MJX makes 0.18x the env steps per second of C",
     checks.mjx_steps_at_a_fifth_of_c_on_the_cpu),
    ("docs/results.md", "In the literal preset its whole return is the heading reward, and it ends further from the goal "
                        "than it started.", checks.brax_ppo_literal_earns_only_heading_reward_and_ends_further_away),
    ("docs/results.md", "In the calibrated preset it learns to drive and stops at the halfway bump.",
     checks.brax_ppo_calibrated_stops_at_the_halfway_bump),
    ("docs/results.md", "PPO has the highest mean return in goal reaching and on the uneven terrain, in both presets, except "
                        "on the literal terrain, where PPO (Cauchy) does. The two's 95 % intervals overlap in each of these cells.",
     checks.ppo_leads_goal_and_terrain_but_ppo_cauchy_on_the_literal_terrain_intervals_overlap),
    ("docs/results.md", "Here sigma 0.5 raises PPO's mean return in goal reaching and on the uneven terrain, in both presets. "
                        "Gaussian Reinforce reaches the goal in no last-20 episode at either sigma.",
     checks.sigma_half_raises_ppo_in_goal_and_terrain_and_reinforce_never_reaches_the_goal),
    ("docs/results.md", "In the calibrated goal scene most PPO episodes end near the halfway bump, the paper's trap. Most HTRON "
                        "and Reinforce episodes end short of it", checks.most_ppo_episodes_end_near_halfway_most_htron_and_reinforce_short_of_it),
    ("docs/algorithms.md", "agrees with Brax's SAC within the intervals at every point but one, where ours is higher; at the "
                           "last point the interval of the difference includes zero. Four seeds resolve only large "
                           "differences: at the last point that interval is wider than ±100 in return.",
     checks.ours_and_braxs_sac_agree_but_at_one_point_where_ours_is_higher),
    ("docs/algorithms.md", "Ours steps slightly slower per env step than Brax's here", checks.ours_steps_slower_than_braxs_sac),
    ("docs/study.md", "No terrain passes: with 80 or more bumps DWA tips and never reaches the goal, while Ego-graph always does.",
     checks.with_80_or_more_bumps_dwa_always_tips_and_ego_graph_always_arrives),
    ("docs/study.md", "The literal reading fails R3: our PPO at 10x the budget reaches the goal in no evaluation episode, at "
                      "any of the three learning rates.", checks.the_literal_reading_never_reaches_the_goal_at_10x),
    ("docs/speed.md", "On a 2-core CPU MJX is slower than C at every batch but one: the obstacle env at batch 1, where C's "
                      "env step is at its slowest against its raw physics. From batch 8 on MJX makes at most 0.75x C's env "
                      "steps per second", checks.mjx_slower_than_c_but_the_obstacle_env_at_batch_1_and_at_most_075x_from_batch_8),
    ("docs/speed.md", "At every batch training keeps between half and nearly all of raw stepping's rate: the learners never "
                      "cost more than the stepping itself.", checks.training_keeps_half_to_all_of_raw_stepping_at_every_batch),
    ("docs/speed.md", "Which method is cheapest changes from batch to batch", checks.the_cheapest_method_changes_with_the_batch),
    ("docs/speed.md", "The obstacle scene costs about twice the goal scene per env step.",
     checks.the_obstacle_step_about_twice_the_goal_step),
    ("docs/speed.md", "The lidar scan (`scan_components`) is about two fifths of the obstacle step, and most of the scan is "
                      "its march over the terrain.", checks.the_scan_about_two_fifths_of_the_obstacle_step_mostly_the_terrain_march),
    ("docs/speed.md", "The joint program wins in the goal scene and loses in the obstacle scene",
     checks.the_joint_program_wins_for_goals_and_loses_with_obstacles),
    ("docs/cluster.md", "The overhead goal is met at both sizes: two Dask workers take about as long as the in-process engine "
                        "on the same two CPUs. The speed-up goal is missed at both sizes: two workers on the 2-core CPU "
                        "do not take half the time of one.",
     checks.the_cluster_overhead_goal_is_met_and_the_speed_up_goal_missed_at_both_sizes),
    ("docs/cluster.md", "Every run wrote the same episodes.csv bytes.", checks.every_cluster_run_wrote_the_in_process_bytes),
    ("docs/cluster.md", "On 2 cores threads are the fastest for Fig. 2", checks.worker_processes_are_slower_than_threads),
    ("docs/verdict.md", "So `reading/lr 1e-2`, whose reading changes only the learning rate, is the literal goal scene "
                        "trained at the tuned rates, not at 1e-2.", checks.the_lr_reading_cell_is_the_literal_goal_scene_at_the_tuned_rates),
    ("README.md", "HTRON does not beat the Gaussian baselines in our envs.", checks.htron_is_never_higher_than_a_gaussian_baseline),
    ("README.md", "SAC takes far more gradient steps for the same env steps.", checks.sac_takes_the_most_gradient_steps_and_at_most_9000),
    ("docs/algorithms.md", "At the paper's budget SAC takes at most 120 x 75 = 9,000 gradient steps",
     checks.sac_takes_the_most_gradient_steps_and_at_most_9000),
    ("docs/study.md", "In the paper read literally no learned method reaches the goal, so its question cannot be asked there.",
     checks.no_literal_learner_reaches_the_goal),
    ("docs/speed.md", "A program alone already uses both cores in part (XLA's thread pool), so two at a time gain less than 2x.",
     checks.the_cluster_overhead_goal_is_met_and_the_speed_up_goal_missed_at_both_sizes),
    ("docs/results.md", "In short: no learned method reaches the goal reliably at the paper's budget.",
     checks.no_learner_reaches_the_goal_often_at_the_papers_budget),
    ("docs/results.md", "HTRON's mean return is below the best Gaussian baseline's in every scene of both presets but the "
                        "literal obstacle scene, where their 95 % intervals overlap.",
     checks.htron_below_the_best_gaussian_but_in_the_literal_obstacle_scene_where_the_intervals_overlap),
    ("docs/results.md", "In both presets almost no last-20 episode reaches the goal.",
     checks.almost_no_last_20_episode_reaches_the_goal_in_either_preset),
    ("docs/tests.md", "Today's suite takes about as long as the baseline's, with a fifth more tests. Neither meets the "
                      "5-minute goal on this machine today, though the baseline met it when it was made: the machine has "
                      "slowed, not the suite.",
     checks.the_suite_takes_the_baselines_time_with_a_fifth_more_tests_and_neither_meets_the_goal),
    ("docs/results.md", "SAC has the highest mean return of any learner in calibrated goal reaching and on the uneven terrain, "
                        "and takes 1.7x to 1.8x PPO's gradient steps. In the obstacle scene its return is below Reinforce's "
                        "and PPO's.", checks.sac_leads_goal_and_terrain_from_more_gradient_steps_and_trails_with_obstacles),
    ("docs/results.md", "the six's rows there have the numbers above; only their programs' seconds differ.", checks.the_sixs_rows_with_sac_are_the_six_method_runs),
    ("README.md", "At 6 seeds SAC is the pick in goal reaching and on the uneven terrain, with the highest return there; in "
                  "the obstacle scene no learner reaches the goal.",
     checks.sac_is_the_pick_in_goal_and_terrain_and_no_learner_reaches_the_goal_with_obstacles),
    ("docs/verdict.md", "At 6 seeds SAC is the pick in goal reaching and on the uneven terrain, with the highest return there",
     checks.sac_is_the_pick_in_goal_and_terrain_and_no_learner_reaches_the_goal_with_obstacles),
    ("README.md", "every run trained from scratch (the manifest's `resumed_updates` are 0)",
     checks.sacs_figure_trained_every_run_from_scratch),
    ("docs/results.md", "SAC reaches the goal in more calibrated goal-reaching episodes than any other learner (one more than TRPO "
                        "(Cauchy) of 102), and none of its "
                        "episodes there ends short of the bump. On the uneven terrain half of its episodes flip the robot, more "
                        "than any other learner's. In the obstacle scene none reaches the goal.",
     checks.sac_reaches_the_goal_most_flips_most_on_terrain_and_never_arrives_with_obstacles),
    ("docs/results.md", "(`results/calibrated/table1_with_sac/`; the six's rows there have the numbers above)",
     checks.the_sixs_table1_rows_with_sac_are_the_six_method_rows),
    ("docs/results.md", "In the literal preset SAC has the highest mean return in goal reaching and in the obstacle scene, and "
                        "PPO (Cauchy) on the uneven terrain. Its goal-reaching and terrain returns are almost the same in "
                        "every seed (half-widths below 1).",
     checks.literal_sac_leads_goal_and_obstacles_ppo_cauchy_the_terrain_and_sacs_seeds_agree),
    ("docs/results.md", "In the literal preset every SAC evaluation episode ends short of halfway, in all three scenes, though "
                        "its training return is the highest in two of them.",
     checks.literal_sac_ends_short_of_halfway_everywhere_and_the_ppos_reach_the_bump),
    ("docs/results.md", "In the literal preset SAC has the highest mean return in goal reaching and in the obstacle scene",
     checks.literal_sac_leads_goal_and_obstacles_ppo_cauchy_the_terrain_and_sacs_seeds_agree),
    ("docs/results.md", "PPO and PPO (Cauchy) at least reach the bump in some goal-reaching and terrain episodes.",
     checks.literal_sac_ends_short_of_halfway_everywhere_and_the_ppos_reach_the_bump),
    ("docs/physics.md", "No row is \"different\": no engine effect was detected.",
     checks.no_engine_reading_is_different_and_most_others_undetermined),
    ("docs/physics.md", "Most other readings are undetermined: 6 seeds cannot show equivalence at these margins.",
     checks.no_engine_reading_is_different_and_most_others_undetermined),
    ("docs/verdict.md", "on its lineage's own benchmark it escapes a trap that Gaussian Reinforce does not",
     checks.near_the_peak_only_htron_reaches_the_jackpot_more_with_delta),
    ("docs/verdict.md", "in our scenes the bounded action turns the Cauchy tail into saturated commands.",
     checks.many_more_cauchy_actions_at_the_bound),
    ("docs/verdict.md", "At no sigma does HTRON's return differ from Reinforce's after Holm's adjustment, and every "
                        "interval includes zero.", checks.the_sigma_hypothesis_fails_and_htron_never_differs_from_reinforce),
    ("docs/verdict.md", "its mean last-20 return is no higher at sigma 0.02 than at 0.25.", checks.a_smaller_sigma_does_not_lift_htron),
    ("docs/verdict.md", "PPO gains from a larger sigma; at sigma 0.02 and 0.05 its difference from HTRON is no longer "
                        "significant.", checks.ppo_gains_from_sigma_and_is_not_different_from_htron_at_the_smallest_two),
    ("docs/verdict.md", "Every method uses its tuned learning rate, interior to its tuning grid", checks.every_tuned_rate_is_interior),
    ("docs/verdict.md", "Next to the lower peak, Gaussian Reinforce never reaches the jackpot. HTRON does, more often the "
                        "larger delta.", checks.near_the_peak_only_htron_reaches_the_jackpot_more_with_delta),
    ("docs/verdict.md", "At delta 1 the projection clips every Cauchy jump and the advantage vanishes.",
     checks.at_delta_1_the_advantage_vanishes),
    ("docs/verdict.md", "HTRON at sigma 0.25 finds the jackpot more often than it learns to go there.",
     checks.htron_finds_the_jackpot_more_often_than_it_learns_to_go_there),
    ("docs/verdict.md", "a Gaussian-head HTRON never escapes, a Cauchy-head Reinforce escapes as often.",
     checks.the_escape_is_the_cauchy_tail),
    ("docs/verdict.md", "Both heads rarely reach the halfway bump, and their 95 % intervals overlap in every cell.",
     checks.both_heads_rarely_reach_halfway_and_overlap),
    ("docs/verdict.md", "Many more of the Cauchy head's actions sit at the `[-1, 1]` bound.", checks.many_more_cauchy_actions_at_the_bound),
    ("docs/verdict.md", "no variant differs from the paper's after Holm's adjustment, and at 1x and 10x none reaches "
                        "the goal in its last 20 episodes.", checks.no_ablation_variant_lifts_either_method),
    ("docs/verdict.md", "At 1x six seeds resolve only large return differences", checks.six_seeds_resolve_only_large_differences_at_1x),
    ("README.md", "No learner reaches the goal often at the paper's budget;",
     checks.no_learner_reaches_the_goal_often_at_the_papers_budget),
    ("docs/verdict.md", "At the paper's budget no learner reaches the goal often",
     checks.no_learner_reaches_the_goal_often_at_the_papers_budget),
    ("README.md", "Among the paper's six, the 20-seed cells pick PPO or PPO (Cauchy) in every scene",
     checks.twenty_seed_picks_are_ppo_or_its_cauchy_twin_and_10x_reaches_the_goal_mostly),
    ("README.md", "DWA and the ego-graph planner succeed far more often than any learner in every scene.",
     checks.planners_beat_every_learner_in_every_scene),
    ("docs/results.md", "Its HTRON and Cauchy rows are the runs of Fig. 2 above, loaded from their checkpoints.",
     checks.fig3_takes_htron_and_the_cauchy_rows_from_fig2),
    ("docs/results.md", "Given the time, PPO, TRPO and their Cauchy variants learn to reach the goal in the calibrated "
                        "preset; HTRON and Gaussian Reinforce never reach it in their last 20 episodes.",
     checks.at_10x_the_gaussian_and_cauchy_ppo_trpo_learn_and_htron_reinforce_never),
    ("README.md", "HTRON's return is lower than PPO's (the best Gaussian baseline) in every read but the obstacle "
                  "scene, where nothing learns and the difference is undetermined.",
     checks.htron_below_ppo_but_in_the_obstacle_scene),
    ("README.md", "At 10x the paper's budget PPO also reaches the goal far more often.", checks.ppo_reaches_the_goal_more_often_at_10x),
    ("README.md", "HTRON is never higher than Gaussian Reinforce: their returns are equivalent within the margin in "
                  "most reads, undetermined in the rest.", checks.htron_never_differs_from_reinforce_returns_mostly_equivalent),
    ("README.md", "In most reads both reach the goal in no seed, so no goal-rate difference can show there.",
     checks.most_htron_reinforce_goal_reads_at_the_floor_and_the_rest_equivalent),
    ("README.md", "find no difference in any read; most are undetermined.", checks.the_pairs_never_differ_mostly_undetermined),
    ("docs/verdict.md", "HTRON's return is below the best Gaussian baseline (PPO) wherever a method learns, and never "
                        "differs from Gaussian Reinforce's.", checks.htron_never_differs_from_reinforce),
    ("docs/verdict.md", "HTRON against Reinforce, PPO (Cauchy) against PPO and TRPO (Cauchy) against TRPO differ in no cell.",
     checks.the_pairs_never_differ_mostly_undetermined),
    ("docs/verdict.md", "HTRON's return is lower in every read but the obstacle scene, where nothing learns and the "
                        "difference is undetermined.", checks.htron_below_ppo_but_in_the_obstacle_scene),
    ("docs/verdict.md", "Its goal rate is lower at 10x; at the paper's budget it is equivalent within 5 points, undetermined, "
                        "or at the floor.", checks.ppo_reaches_the_goal_more_often_at_10x),
    ("docs/verdict.md", "The returns are equivalent within 5 % of the cell's scale in every read but the obstacle scene "
                        "and the PyTorch-initialised reading, which are undetermined.",
     checks.htron_equivalent_to_reinforce_but_two_reads),
    ("docs/verdict.md", "where either does, the two are equivalent within 5 points.",
     checks.most_htron_reinforce_goal_reads_at_the_floor_and_the_rest_equivalent),
    ("docs/verdict.md", "Most reads are undetermined, because their intervals are wider than the margin; in the obstacle "
                        "scene the Cauchy and Gaussian returns are equivalent.",
     checks.the_pairs_undetermined_for_intervals_wider_than_the_margin_and_equivalent_with_obstacles),
    ("docs/verdict.md", "TRPO (Cauchy)'s raw 95 % interval lies above TRPO's in Fig. 2's goal cell and in the "
                        "PyTorch-initialised reading, and PPO (Cauchy) is ahead of PPO at 10x in the means. None survives "
                        "Holm's adjustment over the 74 read-outs.",
     checks.the_pairs_point_both_ways_before_holm),
    ("docs/verdict.md", "Choosing on seeds 0-19 instead picks PPO in every cell but the obstacle scene",
     checks.same_seed_choice_is_ppo_but_reinforce_with_obstacles),
    ("docs/verdict.md", "HTRON and Reinforce score about what a random policy scores in every cell but the "
                        "PyTorch-initialised reading, where both score below it.",
     checks.htron_and_reinforce_near_random_but_below_it_in_the_init_reading),
    ("docs/verdict.md", "PPO and PPO (Cauchy) have the highest interquartile mean over the five cells.",
     checks.ppo_and_its_cauchy_twin_have_the_highest_aggregate_iqm),
    ("docs/verdict.md", "the interval of that probability holds 0.5. Against every other method it lies below 0.5.",
     checks.htron_beats_reinforce_by_a_coin_flip_and_no_other),
    ("docs/verdict.md", "The 20-seed cells below pick PPO or PPO (Cauchy) in every scene; the verdict finds no difference "
                        "between those two. Given 10x the budget, PPO (Cauchy) reaches the goal in most of its last-20 "
                        "episodes.", checks.twenty_seed_picks_are_ppo_or_its_cauchy_twin_and_10x_reaches_the_goal_mostly),
    ("docs/verdict.md", "In the literal preset none reaches it at all in its last 20 episodes",
     checks.no_literal_learner_reaches_the_goal),
    ("docs/verdict.md", "DWA and the ego-graph planner succeed far more often than any learner in every scene",
     checks.planners_beat_every_learner_in_every_scene),
    ("README.md", "SAC's 20-seed cells are not made yet.", checks.sacs_twenty_seed_cells_are_not_made_yet),
    ("docs/verdict.md", "its 20-seed cells are not made yet, so no verdict compares it with PPO.",
     checks.sacs_twenty_seed_cells_are_not_made_yet),
    ("docs/verdict.md", "The verdict's cells (20 seeds; SAC's 20-seed runs are not made yet, so it is not in this table):",
     checks.sacs_twenty_seed_cells_are_not_made_yet),
]


@pytest.mark.parametrize("page, sentence, holds", CLAIMS, ids=[c[2].__name__ for c in CLAIMS])
def test_the_prose_says_what_its_files_hold(page, sentence, holds):
    assert sentence in _page(page), f"{page} no longer says: {sentence!r} (rewrite this claim's check too)"
    assert holds(), f"{page}: the results no longer support: {sentence!r}"
