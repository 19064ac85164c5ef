"""Every generated table of README.md and docs/, in one place: its results file and its columns.

When a results file gains a column (an interval, an equivalence test), adding it to a table
is one line here, then `make docs`. A field that a results file no longer has is an error
naming the block and the field.
"""

import dataclasses

from experiments.docs.render import Table
from experiments.docs.verdict_blocks import VERDICT_BLOCKS
from htron_jax import registry

FIG2_SPEED = (("make reproduce-fig2", "results/bench/fig2_speed.json"),)
OTHER_LABELS = {  # display names of the planner and run keys used in the results files
    "dwa": "DWA", "ego_graph": "Ego-graph",
    "calibrated/fig2": "make reproduce-fig2", "quick/calibrated/fig2": "QUICK=1 make reproduce-fig2",  # runs of reproduce.json
}


def labels() -> dict:
    """Display names of the keys in the results files (`!l`): a method's is its registry
    `short_label` (a table needs no "(ours)"), then OTHER_LABELS."""
    return {**{m.name: m.short_label for m in registry.methods()}, **OTHER_LABELS}


PAPER_METHODS = registry.methods(in_paper=True)
SCENES = (("goal", "goal reaching"), ("obstacles", "obstacle avoidance"), ("terrain", "uneven terrain"))
FINAL = "{final_return_mean:.1f} ± {final_return_ci95:.1f} ({final_success_rate:.1P} %)"
FINAL_NOTE = "Last-20-episode return, mean ± 95 % t half-width over 6 seeds; in brackets, the share of those episodes at the goal."


def curves(path):
    """Fig. 2 / Fig. 3 finals: one row per method, one column per scenario."""
    return Table(path, columns=(("method", "{method!l} (σ={sigma})"),), pivot=("scenario", SCENES, FINAL),
                 note=FINAL_NOTE)


def fig2_cost(path):
    """What each Fig. 2 run cost: its gradient steps and its program's training seconds."""
    return Table(path, columns=(("method", "{method!l}"),),
                 pivot=("scenario", tuple((sc, f"{title}: gradient steps / program s") for sc, title in SCENES),
                        "{gradient_steps_per_run} / {joint_program_train_s:.0f}"),
                 note="Per run of 120 episodes x 300 steps: gradient steps (optimizer updates, "
                      "experiments/common/budget.py; SAC's: the mean over seeds) / the training "
                      "seconds of the program it ran in, shared with that program's other methods "
                      "(2 programs at a time on 2 cores).")


def only_added(table):
    """A Fig. 2 table's rows of the methods not in the paper (SAC): the six's rows of a --with-added
    run have the six-method run's numbers."""
    return dataclasses.replace(table, where=(("method", registry.names(in_paper=False)),))


def budget(path):
    return Table(path, columns=(("method", "{method!l} (σ={sigma})"), ("last-20 return (goal %)", FINAL)),
                 note="Goal reaching with 1,200 training episodes (10x the paper's); " + FINAL_NOTE[0].lower() + FINAL_NOTE[1:])


COST_COLUMNS = (("gradient steps per run", "{gradient_steps_per_run}"),
                ("training s (its program)", "{program_train_s:.0f}"))
COST_NOTE = (" Every learned row trained on 36,000 env steps per run; gradient steps per run (optimizer updates, "
             "experiments/common/budget.py; SAC's: the mean over seeds) and the training seconds of the program the "
             "run was in (shared with that program's other methods) say what each result cost.")


def table1(path):
    """Table 1 (navigation metrics of the final policies and the planners) and what each row's
    training cost."""
    return Table(path, columns=(
        ("scenario", "{scenario}"), ("method", "{method!l}"),
        ("success % [Wilson] [seed bootstrap]", "{success_rate_pct:.1f} [{success_rate_ci95_low_pct:.1f}, {success_rate_ci95_high_pct:.1f}] "
                                                "[{success_rate_cluster95_low_pct:.1f}, {success_rate_cluster95_high_pct:.1f}]"),
        ("steps to goal (seeds)", "{avg_trajectory_length_steps:.0f} ± {avg_trajectory_length_steps_ci95:.0f} ({avg_trajectory_length_steps_seeds})"),
        ("elevation cost m", "{elevation_cost_m:.3f} ± {elevation_cost_m_ci95:.3f}"),
        ("elevation cost per m", "{elevation_cost_per_m:.4f} ± {elevation_cost_per_m_ci95:.4f}"),
        ("collisions %", "{collision_rate_pct:.1f}"), ("flips %", "{flip_rate_pct:.1f}")) + COST_COLUMNS,
        note="102 evaluation episodes per row (6 seeds x 17), the same episodes for every row. Success: 95 % Wilson "
             "interval of the pooled episodes, then a 95 % bootstrap over whole seeds (10,000 resamples), which allows for "
             "episodes of one policy being alike; read the second for a learned policy (zero width where every seed "
             "scores the same). Other rates: Wilson; steps and costs: mean over seeds ± 95 % t half-width; per-seed "
             "counts in the folder's per_seed.csv." + COST_NOTE)


def end_states(path):
    """Where Table 1's episodes end, relative to the halfway bump of Eq. (3)."""
    def rate(k):
        return "{end_%s_pct:.1f} [{end_%s_ci95_low_pct:.1f}, {end_%s_ci95_high_pct:.1f}]" % (k, k, k)
    return Table(path, columns=(
        ("scenario", "{scenario}"), ("method", "{method!l}"), ("at goal", rate("goal")),
        ("past halfway (d < d0/4)", rate("past_halfway")), ("near halfway", rate("near_halfway")),
        ("short of it (d > 3 d0/4)", rate("short_of_halfway"))),
        note="Share of Table 1's episodes, % [95 % Wilson interval]; d is the end point's distance to the goal, d0 the start's.")


EQUIVALENCE_NOTE = ("Equivalence (TOST, margins declared in protocol amendment 10: ±5 percentage points for rates, ±10 % of "
                    "C's mean for returns): 'equivalent within margin' when the 90 % interval lies inside the margin, "
                    "'different' when the 95 % interval excludes 0, else 'undetermined'. Seeds for the margin: seeds per "
                    "engine for 80 % power at a true difference of 0 (– where met or not estimable).")
ENGINE_RATE = "{success_rate_c_pct:.1f} [{success_rate_c_ci95_pct.0:.1f}, {success_rate_c_ci95_pct.1:.1f}]"
PHYSICS = "results.current.summary."
TARGET = "config.targets."
REPRODUCE_RUNS = (  # (make target, manifest): the wall times of `make reproduce-*` and `make study`
    ("make reproduce-fig1", "results/fig1/manifest.json"),
    ("make reproduce-fig2", "results/calibrated/fig2/manifest.json"),
    ("make reproduce-fig3", "results/calibrated/fig3/manifest.json"),
    ("make reproduce-table1", "results/calibrated/table1/manifest.json"),
    ("make reproduce-fig4", "results/calibrated/fig4/manifest.json"),
    ("make reproduce-budget", "results/calibrated/budget/manifest.json"),
    ("PRESET=literal make reproduce-fig2", "results/fig2/manifest.json"),
    ("PRESET=literal make reproduce-fig3", "results/fig3/manifest.json"),
    ("PRESET=literal make reproduce-table1", "results/table1/manifest.json"),
    ("PRESET=literal make reproduce-fig4", "results/fig4/manifest.json"),
    ("PRESET=literal make reproduce-budget", "results/budget/manifest.json"),
    ("make reproduce-control", "results/control/manifest.json"),
    ("make reproduce-mechanism", "results/mechanism/mechanism.json"),
    ("make reproduce-ablation", "results/ablation/manifest.json"),
    ("make reproduce-verdict", "results/verdict/manifest.json"),
    ("make reproduce-sigma", "results/sigma/manifest.json"),
    ("make study-tune-added", "results/study/manifest_tuning_added.json"),
    # `make study` in its stages, as the re-make runs them (python -m experiments.study STAGE)
    ("make study (planners)", "results/study/manifest_planners.json"),
    ("make study (learning)", "results/study/manifest_learning.json"),
    ("make study (tune)", "results/study/manifest_tune.json"),
)
BENCH_RUNS = (
    ("make bench-env", "results/bench/env.json"), ("make bench-train", "results/bench/train.json"),
    ("make bench-physics", "results/physics/physics.json"), ("make bench-engines", "results/engines/engines.json"),
    ("make bench-joint", "results/bench/joint.json"),
    ("make bench-lidar", "results/bench/lidar.json"),
)
RUN_COLUMNS = (("command", "`{key}`"), ("wall time s", "{wall_time_s:.0f}"),
               ("resumed saved runs", "{_resumed}"), ("compile", "{_compile}"), ("writes", "`{_dir}`"))


BLOCKS = {
    "fig2-calibrated": curves("results/calibrated/fig2/summary.csv"),
    "fig2-literal": curves("results/fig2/summary.csv"),
    "fig2-cost-calibrated": fig2_cost("results/calibrated/fig2/summary.csv"),
    "fig2-cost-literal": fig2_cost("results/fig2/summary.csv"),
    "fig2-sac-calibrated": only_added(curves("results/calibrated/fig2_with_sac/summary.csv")),
    "fig2-cost-sac-calibrated": only_added(fig2_cost("results/calibrated/fig2_with_sac/summary.csv")),
    "fig2-sac-literal": only_added(curves("results/fig2_with_sac/summary.csv")),
    "fig3-calibrated": curves("results/calibrated/fig3/summary.csv"),
    "fig3-literal": curves("results/fig3/summary.csv"),
    "budget-calibrated": budget("results/calibrated/budget/summary.csv"),
    "budget-literal": budget("results/budget/summary.csv"),
    "table1-calibrated": table1("results/calibrated/table1/table1.csv"),
    "table1-literal": table1("results/table1/table1.csv"),
    "endstates-calibrated": end_states("results/calibrated/table1/table1.csv"),
    "endstates-literal": end_states("results/table1/table1.csv"),
    "table1-sac-calibrated": only_added(table1("results/calibrated/table1_with_sac/table1.csv")),
    "endstates-sac-calibrated": only_added(end_states("results/calibrated/table1_with_sac/table1.csv")),
    "endstates-sac-literal": only_added(end_states("results/table1_with_sac/table1.csv")),
    "study-planners": Table("results/study/planners.csv", columns=(("scenario", "{scenario}"), ("axis", "{axis}"), ("value", "{value}")),
                            pivot=("planner", (("dwa", "DWA success % (paper)"), ("ego_graph", "Ego-graph success % (paper)"),
                                               ("dwa", "DWA: R1", "{r1_pass}"), ("ego_graph", "Ego-graph: R1", "{r1_pass}")),
                                   "{success_pct:.1f} ({paper_success_pct})"),
                            note="102 episodes per row. R1: the planner's row matches the paper's Table 1 row within the protocol's tolerance."),
    "study-learning": Table("results/study/learning.csv", columns=(("reading", "{reading}"),),
                            pivot=("method", tuple((m.name, m.short_label) for m in PAPER_METHODS),
                                   "{frac_halfway:.1P} / {frac_goal:.1P}"),
                            note="Goal scenario, 120 episodes, sigma 0.25, study seeds 100-105: % of training episodes reaching the halfway bump / the goal."),
    "study-learnability": Table("results/study/learnability.json", rows="", columns=(
        ("reading", "{key}"), ("PPO at 10x: eval goal % at lr 3e-4 / 1e-3 / 3e-3",
                               "{eval_goal_fraction_by_learning_rate.0.0003:.0P} / {eval_goal_fraction_by_learning_rate.0.001:.0P} / "
                               "{eval_goal_fraction_by_learning_rate.0.003:.0P}"), ("R3 passes", "{pass}"))),
    "study-tuning": Table("results/study/tuning.json", rows="methods", columns=(
        ("method", "{key!l}"), ("kept learning rate", "{learning_rate}"), ("rates tried", "{grid}"),
        ("added beyond an edge", "{added}"), ("kept rate at an edge", "{at_bound}")),
        note="Each method trained at {1/3, 1, 3} x its default learning rate on study seeds 100-105; a pick at the "
             "grid's edge added the next rate beyond it by the grid's factor and the rule ran again, until the pick "
             "was interior (amendment 14 (a)). The rule keeps the highest last-20 goal rate (ties: return)."),
    "study-tuning-added": Table("results/study/tuning_added.json", rows="methods", columns=(
        ("method", "{key!l}"), ("kept learning rate", "{learning_rate}"),
        ("last-20 goal rate at 1e-4 / 3e-4 / 9e-4", "{by_learning_rate.0.0001.0:.1P} / {by_learning_rate.0.0003.0:.1P} / "
                                                    "{by_learning_rate.0.0009.0:.1P} %"),
        ("last-20 return at 1e-4 / 3e-4 / 9e-4", "{by_learning_rate.0.0001.1:.0f} / {by_learning_rate.0.0003.1:.0f} / "
                                                 "{by_learning_rate.0.0009.1:.0f}")),
        note="Goal reaching in the chosen reading, 120 episodes, study seeds 100-105, means over seeds; the same rule as above."),
    "bench-sac": Table("results/bench/sac.json", rows="comparison", columns=(
        ("env steps", "{env_steps}"), ("ours: eval return", "{return.ours.0:.0f} ± {return.ours.1:.0f}"),
        ("Brax's: eval return", "{return.brax.0:.0f} ± {return.brax.1:.0f}"),
        ("ours minus Brax's [95 % Welch]", "{return.diff:.0f} [{return.diff_ci95.0:.0f}, {return.diff_ci95.1:.0f}]"),
        ("interval covers 0", "{return.interval_covers_0}"),
        ("goal %: ours / Brax's", "{reached_goal.ours.0:.0P} / {reached_goal.brax.0:.0P}")),
        note="Goal reaching, calibrated preset, the paper's budget; both at SACConfig's defaults (Brax's SAC as a user "
             "calls it). Every policy scored by one evaluator: deterministic action on fresh episodes (the JSON's "
             "config.eval_episodes per seed and point), mean ± 95 % t half-width over the run's seeds; Brax's curve "
             "interpolated onto our env steps."),
    "bench-sac-speed": Table("results/bench/sac.json", rows="speed", columns=(
        ("trainer", "{key}"), ("env steps / s", "{env_steps_per_s:.0f}"), ("gradient steps / s", "{grad_steps_per_s:.0f}")),
        note="Measured side by side in one run on the shared 2-core CPU. Ours: all seeds vmapped in one program, "
             "compile apart; Brax's: one seed at a time, its own evaluations included."),
    "brax-compare": Table("results/compare_brax_ppo/results.csv", columns=(
        ("trainer", "{method}"), ("env steps", "{env_steps}"), ("eval return", "{eval_return_mean:.0f}")),
        note="Brax's `inverted_pendulum`, one seed, deterministic evaluation over 16 episodes of 1,000 steps (at most 1,000)."),
    "brax-ppo": Table((("literal", "results/brax_ppo/htron_goal/manifest.json"),
                       ("calibrated", "results/brax_ppo/htron_goal_calibrated/manifest.json")), columns=(
        ("preset", "{key}"), ("env steps asked", "{config.brax_ppo.num_timesteps}"), ("fresh layouts", "{config.fresh_layouts}"),
        ("eval return", "{final_eval_mean.return:.0f}"), ("halfway %", "{final_eval_mean.reached_halfway:.0P}"),
        ("goal %", "{final_eval_mean.reached_goal:.0P}"), ("goal progress m", "{final_eval_mean.goal_progress:.1f}"),
        ("wall time s", "{wall_time_s:.0f}"), ("folder", "`{_dir}`")),
        note="Brax's PPO with the hyperparameters in each manifest's config, one seed, scored by our evaluator (deterministic action)."),
    "physics": Table("results/physics/physics.json", transpose=("criterion", "measured [target]"), columns=(
        ("MJX vs C end point, worst pair", "{%send_gap_m:.2f} m [{%send_gap_m} m]" % (PHYSICS, TARGET)),
        ("MJX vs C yaw change, worst pair", "{%syaw_gap_pct:.1f} %% [{%syaw_gap_pct} %%]" % (PHYSICS, TARGET)),
        ("flips in one engine only", "{%sflip_disagreements_mjx_vs_c}" % PHYSICS),
        ("C vs fine-step reference: yaw, path", "{%sconvergence_c_yaw_pct:.1f} %%, {%sconvergence_c_path_pct:.1f} %% [{%sconvergence_pct} %%]" % (PHYSICS, PHYSICS, TARGET)),
        ("MJX vs fine-step reference: yaw, path", "{%sconvergence_mjx_yaw_pct:.1f} %%, {%sconvergence_mjx_path_pct:.1f} %% [{%sconvergence_pct} %%]" % (PHYSICS, PHYSICS, TARGET)),
        ("parking creep, C / MJX", "{%screep_c_m:.4f} / {%screep_mjx_m:.4f} m [{%screep_m} m]" % (PHYSICS, PHYSICS, TARGET)),
        ("flat tracking v, C / MJX", "{%sflat_v_pct_c} / {%sflat_v_pct_mjx} %% [{%sflat_v_pct} %%]" % (PHYSICS, PHYSICS, TARGET)),
        ("flat tracking omega, C / MJX", "{%sflat_omega_pct_c} / {%sflat_omega_pct_mjx} %% [{%sflat_omega_pct} %%]" % (PHYSICS, PHYSICS, TARGET)),
        ("paper checks (climb 35°, tip at 40°, tip sideways on 50°, bad actions): C / MJX", "{%spaper_checks_c} / {%spaper_checks_mjx}" % (PHYSICS, PHYSICS)),
        ("C env steps/s, batch 36", "{%sc_steps_per_s:.0f}" % PHYSICS), ("MJX / C steps/s", "{%smjx_over_c}" % PHYSICS))),
    "engines-planners": Table("results/engines/engines.json", rows="planner_agreement", columns=(
        ("scenario", "{scenario}"), ("planner", "{method!l}"), ("C: success % [95 % CI]", ENGINE_RATE),
        ("MJX: success %", "{success_rate_mjx_pct:.1f}")),
        note="Table 1's 102 evaluation episodes per scenario on each engine; pooled Wilson intervals (planners do not learn, "
             "so their episodes are independent)."),
    "engines-planner-equivalence": Table("results/engines/engines.json", rows="planner_equivalence", columns=(
        ("scenario", "{scenario}"), ("planner", "{method!l}"),
        ("success: MJX minus C, pp [90 % CI]", "{success_rate_mjx_minus_c_pp:+.1f} [{success_rate_ci90_pp.0:+.1f}, {success_rate_ci90_pp.1:+.1f}]"),
        ("success: reading", "{success_rate_verdict}"), ("seeds for the margin", "{success_rate_seeds_for_margin}"),
        ("goal reached: MJX minus C, pp [90 % CI]", "{reached_goal_mjx_minus_c_pp:+.1f} [{reached_goal_ci90_pp.0:+.1f}, {reached_goal_ci90_pp.1:+.1f}]"),
        ("goal reached: reading", "{reached_goal_verdict}")),
        note=EQUIVALENCE_NOTE + " Planner rates: Newcombe's interval for two independent rates; seeds of 17 episodes."),
    "engines-curves": Table("results/engines/engines.json", rows="curve_summary", columns=(
        ("method (goal reaching)", "{key!l}"), ("C: last-20 return", "{c.final_return:.0f} ± {c.final_return_ci95:.0f}"),
        ("MJX: last-20 return", "{mjx.final_return:.0f} ± {mjx.final_return_ci95:.0f}"), ("C: goal %", "{c.goal_fraction:.1P}"),
        ("MJX: goal %", "{mjx.goal_fraction:.1P}")),
        note="6 seeds per engine; last-20-episode return, mean ± 95 % t half-width over seeds."),
    "engines-curve-equivalence": Table("results/engines/engines.json", rows="curve_equivalence", columns=(
        ("method (goal reaching)", "{key!l}"),
        ("return: MJX minus C [90 % CI]", "{final_return_mjx_minus_c:+.1f} [{final_return_ci90.0:+.1f}, {final_return_ci90.1:+.1f}]"),
        ("margin", "± {final_return_margin:.1f}"), ("return: reading", "{final_return_verdict}"),
        ("seeds for the margin", "{final_return_seeds_for_margin}"),
        ("goal %: MJX minus C, pp [90 % CI]", "{goal_fraction_mjx_minus_c:+.1f} [{goal_fraction_ci90.0:+.1f}, {goal_fraction_ci90.1:+.1f}]"),
        ("goal %: reading", "{goal_fraction_verdict}")),
        note=EQUIVALENCE_NOTE + " Learned rows: Welch intervals over seeds; the return margin is 10 % of C's mean."),
    "reproduce-times": Table(REPRODUCE_RUNS, columns=RUN_COLUMNS, note="One run each on the 2-core CPU. \"resumed saved runs\": the run loaded finished training runs from checkpoints (– where the manifest does not say). \"compile\": portable (experiments/common/portable_compile.py) or native; a native run predates the portable compile and is stale: its command re-makes it."),
    "bench-times": Table(BENCH_RUNS, columns=RUN_COLUMNS),
    # the default command (programs in threads) from a fresh clone, quiet: `make bench-fig2-speed`
    "quick-times": Table(FIG2_SPEED, columns=(
        ("command", "`{key}`"), ("set-up (`make venv`) s", "{arms.threads.make_venv_s:.0f}"),
        ("the figure s", "{arms.threads.make_reproduce_fig2_s:.0f}"),
        ("from a fresh clone in all s", "{arms.threads.from_scratch_s:.0f}"),
        ("`QUICK=1` from a fresh clone s", "{arms.threads.quick_from_scratch_s:.0f}"), ("date", "{date_utc:.10}")),
        note="One run on the 2-core CPU with nothing else running, from a fresh clone (no venv, no checkpoints); "
             "the `QUICK=1` run is timed after it in the same clone, and its set-up time is the same `make venv`."),
    # the same command with SAC, from a checkpoint folder of its own (nothing loaded): the campaign's piece
    "with-added-time": Table((("WITH_ADDED=1 make reproduce-fig2", "results/calibrated/fig2_with_sac/manifest.json"),),
                             columns=(("command", "`{key}`"), ("the figure s", "{wall_time_s:.0f}"),
                                      ("goal program s", "{train_wall_time_s.goal:.0f}"),
                                      ("terrain program s", "{train_wall_time_s.terrain:.0f}"),
                                      ("obstacle programs s", "{train_wall_time_s.obstacles:.0f}"), ("date", "{date_utc:.10}")),
        note="One run of its command (`python -m experiments.paper fig2 --preset calibrated --with-added`) on the 2-core "
             "CPU with nothing else running, from a checkpoint folder of its own: every run trained from scratch "
             "(the manifest's `resumed_updates` are 0), in an existing venv (add the set-up time above). Per scene: "
             "the training seconds of its programs, SAC's and the six's, compile included."),
    # `make test` from fresh clones, today's beside the baseline's: `make bench-test`
    "make-test-time": Table("results/bench/make_test.json", rows="arms", columns=(
        ("arm", "{key}"), ("`make venv` s", "{make_venv_s:.0f}"),
        ("`make test` s", "{make_test_s:.0f}"), ("from a fresh clone s", "{from_scratch_s:.0f}"), ("passed", "{passed}"),
        ("load before → after", "{loadavg_before.0:.1f} → {loadavg_after.0:.1f}")),
        note="One run each on the 2-core CPU, one after the other, each from a fresh clone (no venv): `head` is "
             "today's code, `baseline` the last commit whose suite met the goal of 5 minutes from a clean clone "
             "(`experiments/bench/make_test_baseline.json`)."),
    "fig2-speed": Table("results/bench/fig2_speed.json", rows="arms", columns=(
        ("arm", "{key}"), ("`make venv` s", "{make_venv_s:.0f}"),
        ("`make reproduce-fig2` s", "{make_reproduce_fig2_s:.0f}"), ("goal s", "{train_wall_time_s.goal:.0f}"),
        ("terrain s", "{train_wall_time_s.terrain:.0f}"), ("obstacles s (both halves)", "{train_wall_time_s.obstacles:.0f}"),
        ("load before → after", "{loadavg_before.0:.1f} → {loadavg_after.0:.1f}")),
        note="One run each, one after the other, each from a fresh clone. Per scene: its programs' training "
             "seconds (compile included), summed over the obstacle scene's two halves; the baseline trains the "
             "obstacle scene as one program."),
    "speed-lidar": Table("results/bench/lidar.json", rows="kernels", columns=(
        ("piece (obstacle scene, batch 36)", "{key}"), ("median wall µs per env step", "{wall_us:.0f}"))),
    "compile-cost": Table("results/bench/compile.json", rows="scenarios", columns=(
        ("scenario", "{key}"), ("native steady s", "{native_steady_s:.2f}"),
        ("portable steady s", "{portable_steady_s:.2f}"), ("portable / native", "{portable_over_native:.2f}x")),
        note="Each scene's Fig. 2 joint program (six methods, six seeds, calibrated preset, C physics): seconds per "
             "timed call of a few updates (the JSON's `config.updates`), compiles excluded, median over the calls of children that "
             "alternate native, portable, portable, native in one run on the 2-core CPU."),
    "speed-joint": Table("results/bench/joint.json", rows="scenarios", columns=(
        ("scenario", "{key}"), ("joint program s", "{joint.steady_s:.1f}"),
        ("6 programs, 2 at a time s", "{separate_2_at_a_time.steady_s:.1f}"),
        ("speed-up", "{speedup_joint_vs_separate_2_at_a_time:.2f}x"),
        ("compile: joint / separate s", "{joint.compile_s:.0f} / {separate_1_at_a_time.compile_s:.0f}"))),
    "cluster-runs": Table("results/bench/cluster.json", rows="runs", columns=(
        ("programs", "{size}"), ("engine", "{name}"), ("sweep wall s", "{wall_s:.1f}"),
        ("driver start s", "{parts.driver_start_s:.1f}"), ("compile s (all tasks)", "{parts.compile_s.backend_compile_s:.1f}"),
        ("first task starts after s", "{parts.first_task_start_s:.1f}"), ("cluster start s", "{cluster_start_s:.1f}"),
        ("load average before → after", "{loadavg_before.0:.1f} → {loadavg_after.0:.1f}"),
        ("episodes.csv = in-process bytes", "{episodes_csv_identical_to_in_process}")),
        note="4 equal programs of 2 seeds, each run from scratch, compiles included: \"fig2\" 120 updates of 300 steps, "
             "\"compile-bound\" 20 of 100. Compile s: XLA's backend compile summed over the programs (JAX's own timing "
             "events); the load average is the 1-minute one."),
    "cluster-summary": Table("results/bench/cluster.json", transpose=("measure", "measured [goal]"), columns=(
        ("speed-up, 2 workers over 1 (fig2 programs)",
         "{summary.speedup_2_workers:.2f}x [>= {summary.goals.speedup_2_workers_min}x]"),
        ("overhead, 2 workers x 1 CPU over in-process on 2 CPUs (fig2 programs)",
         "{summary.overhead_vs_in_process:+.1%} [<= {summary.goals.overhead_vs_in_process_max:.0%}]"),
        ("speed-up, 2 workers over 1 (compile-bound programs)", "{summary.compile_bound.speedup_2_workers:.2f}x"),
        ("overhead over in-process (compile-bound programs)", "{summary.compile_bound.overhead_vs_in_process:+.1%}"))),
    "speed-env": Table("results/bench/env.json", rows="ratios", sort="key", columns=(
        ("batch", "{key}"), ("MJX / C, raw physics", "{mjx_over_c_raw_physics:.3f}"),
        ("MJX / C, goal env", "{mjx_over_c_env_goal:.3f}"), ("MJX / C, obstacle env", "{mjx_over_c_env_obstacles:.3f}"),
        ("C goal env / raw C rollout", "{c_env_goal_over_c_rollout:.2f}"))),
    "speed-train": Table("results/bench/train.json", rows="results", columns=(
        ("batch", "{batch}"), ("raw env steps/s", "{raw_env.steps_per_s:.0f}"),
        *((m.short_label, "{%s.ratio_to_raw:.2f}" % m.name) for m in PAPER_METHODS)),
        note="Training env steps/s over raw env stepping at the same batch (goal scene, C backend)."),
    **VERDICT_BLOCKS,
}
