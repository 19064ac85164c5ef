"""The verdict page's tables (docs/verdict.md and the README's finding): the verdict's read-outs
and their words, the RL report, the which-method tables, the control, the sigma test, the
mechanism and the ablation. experiments/docs/blocks.py adds them to BLOCKS."""

from experiments.docs.render import Table
from htron_jax import registry

DIFF = "{diff:+.1f} [{low:+.1f}, {high:+.1f}] ({resolvable:.1f})"
DIFF_PP = "{diff:+.1P} [{low:+.1P}, {high:+.1P}] ({resolvable:.1P})"
HOLM = "{holm_p:.3f}"
WORDS = "{shown_words}"
AMENDMENT_14_WORDS = ("Words (amendment 14): \"different\" when the Welch p, Holm-adjusted over the verdict's declared "
                      "family of 74 read-outs (those not read yet count as p = 1), is below 0.05; \"equivalent within "
                      "+-m\" when the TOST p, adjusted alike, is below 0.05 (m: 5 goal-rate points; for return, 5 % "
                      "of the cell's planner-minus-random return, `results/verdict/scales.csv`); \"undetermined\" "
                      "otherwise; no claim where both arms' goal rate is 0 in every seed.")
VERDICT_NOTE = ("The comparison's first method minus the other: difference of seed means [95 % Welch interval] (in "
                "brackets after it, the smallest difference the seeds resolve with 80 % power at two-sided 5 %, from the "
                "noncentral t). Goal rate in percentage points. " + AMENDMENT_14_WORDS +
                " The Holm p-values are in `differences.csv`, per seed values in `per_seed.csv`.")


VERDICT = Table("results/verdict/differences.csv",
                columns=(("cell", "{cell}"), ("read", "{read}"), ("comparison", "{label}")),
                pivot=("metric", (("return", "return", DIFF), ("return", "return: words", WORDS),
                                  ("goal rate", "goal rate (pp)", DIFF_PP), ("goal rate", "goal rate: words", WORDS)), DIFF),
                note=VERDICT_NOTE)


VERDICT_WORDS = Table(
    "results/verdict/words.csv", columns=(("comparison", "{label}"),),
    pivot=("metric", (("return", "return"), ("goal rate", "goal rate")), "{summary}"),
    note="In how many of the verdict's cell reads each comparison's words say the first method is higher, lower, "
         "equivalent within the margin, undetermined, or nothing (both arms' goal rate 0 in every seed). The eight "
         "reads: Fig. 2's three scenes and two other readings of the goal scene at the paper's budget, and the goal "
         "scene at 1x, 3x and 10x that budget (its 1x read is Fig. 2's goal cell again; it trains no TRPO). "
         + AMENDMENT_14_WORDS + " Which reads say what: the columns `*_in`.")


RL_NOTE = ("Each run's last-20 return normalised in its cell (0: a random policy, 1: the better planner; "
           "`results/verdict/scales.csv`), over the five 120-episode cells; 95 % stratified-bootstrap intervals, "
           "10,000 resamples (rliable; amendment 14 (f)). A method whose 20-seed cells are pending shows –.")
RL_METHODS = tuple((m.name, m.short_label) for m in registry.methods())  # the added ones too: pending shows –
VERDICT_IQM = Table("results/verdict/rl_report.csv", where=(("statistic", ("IQM",)),), columns=(("cell", "{cell}"),),
                    pivot=("method", RL_METHODS, "{value:.2f} [{low:.2f}, {high:.2f}]"),
                    note="Interquartile mean of normalised return per cell and over all cells (`all 5`). " + RL_NOTE)
VERDICT_IMPROVEMENT = Table(
    "results/verdict/rl_report.csv", where=(("statistic", ("P(improvement)",)),),
    columns=(("other method", "{other!l}"), ("P(HTRON > other) [95 % CI]", "{value:.2f} [{low:.2f}, {high:.2f}]")),
    note="The probability that a run of HTRON has a higher normalised return than a run of the other method in the "
         "same cell (0.5: neither is better). " + RL_NOTE)


WHICH_RATE = "{%s_goal_rate:.1P} %% [{%s_goal_low:.1P}, {%s_goal_high:.1P}]"


def which_method(path, seeds):
    """The user's table (protocol amendment 13): per scene and budget, the method to pick and HTRON."""
    return Table(path, columns=(
        ("scene", "{scenario}"), ("budget", "{budget}"), ("pick", "{best!l}"),
        ("its goal rate [95 % CI]", WHICH_RATE % ("best", "best", "best")), ("its return", "{best_return:.0f}"),
        ("HTRON's goal rate [95 % CI]", WHICH_RATE % ("htron", "htron", "htron")), ("HTRON's return", "{htron_return:.0f}"),
        ("methods compared", "{methods}")),
        note=f"The pick: the highest mean goal rate of the last 20 training episodes over {seeds} seeds (ties: the "
             "highest mean last-20 return). Goal rates pool those episodes; the interval resamples whole seeds "
             "(10,000 resamples). Budget 1x: the paper's 120 episodes x 300 steps; 10x: 1,200 episodes.")


def control(path, sigma):
    return Table(path, where=(("sigma", (sigma,)),), columns=(
        ("method", "{method!l}"), ("delta", "{delta:.0f}"),
        ("seeds ever at the global goal [95 % CI]", "{ever_global:.0P} % [{ever_global_lo:.0P}, {ever_global_hi:.0P}]"),
        ("... within 120 episodes", "{ever_global_by_paper_budget:.0P} %"),
        ("global-goal rate, last 20 episodes [95 % CI]", "{last_global_rate:.1P} % [{last_global_rate_lo:.1P}, {last_global_rate_hi:.1P}]"),
        ("local-goal rate, last 20", "{last_local_rate:.1P} %")),
        note="20 seeds per row, 1,000 one-episode updates, sigma %s. Wilson intervals." % sigma)


VERDICT_BLOCKS = {
    "verdict": VERDICT,
    "which-method-fig2": which_method("results/calibrated/fig2/which_method.csv", 6),
    "which-method-fig2-literal": which_method("results/fig2/which_method.csv", 6),
    "which-method-fig2-with-sac": which_method("results/calibrated/fig2_with_sac/which_method.csv", 6),
    "which-method-verdict": which_method("results/verdict/which_method.csv", 20),
    "sigma-test": Table("results/sigma/differences.csv", columns=(("sigma", "{sigma}"), ("HTRON minus", "{comparison}")),
                        pivot=("metric", (("return", "return", DIFF), ("return", "return: Holm p", HOLM),
                                          ("goal rate", "goal rate (pp)", DIFF_PP), ("goal rate", "goal rate: Holm p", HOLM)),
                               DIFF),
                        note="Goal reaching, calibrated preset, 20 seeds, 120 episodes; last-20 return and goal rate. "
                             "Difference of seed means [95 % Welch interval] (resolves: 80 % power at two-sided 5 %); "
                             "Holm p over the test's 16 read-outs."),
    "headline": VERDICT_WORDS,
    "verdict-iqm": VERDICT_IQM,
    "verdict-improvement": VERDICT_IMPROVEMENT,
    "control-start-0": control("results/control/cells.csv", "0.25"),
    "control-start-2": control("results/control/start_2_2/cells.csv", "0.25"),
    "control-diagnosis": Table("results/control/diagnosis/diagnosis.csv", columns=(
        ("variant", "{variant}"), ("global-goal episodes", "{global_episodes}"), ("seeds", "{seeds_ever_global}/20"),
        ("last-20 global", "{last20_global_rate:.1P} %"), ("last-20 local", "{last20_local_rate:.1P} %"),
        ("grad inf-norm before clip: global / local", "{grad_inf_norm_global_eps:.0f} / {grad_inf_norm_local_eps:.0f}"))),
    "mechanism": Table("results/mechanism/exploration.csv", columns=(("scenario", "{scenario}"), ("sigma", "{sigma}")),
                       pivot=("head", (("cauchy", "Cauchy: halfway % [CI]"), ("gaussian", "Gaussian: halfway % [CI]"),
                                       ("cauchy", "Cauchy: actions at the bound", "{at_bound_linear:.1P} %"),
                                       ("gaussian", "Gaussian: actions at the bound", "{at_bound_linear:.1P} %")),
                              "{reached_halfway:.1P} [{reached_halfway_lo:.1P}, {reached_halfway_hi:.1P}]"),
                       note="The initial policy: 8 network inits x 125 episodes per cell, actions sampled and clipped as in training."),
    "ablation": Table("results/ablation/summary.csv", where=(("read", ("1x", "10x")),), columns=(
        ("method", "{method!l}"), ("read", "{read}"), ("variant", "{variant}"),
        ("last-20 return", "{final_return_mean:.0f} ± {final_return_ci95:.0f}"),
        ("minus paper [95 % CI] (resolves)", "{final_return_minus_paper:+.0f} [{final_return_minus_paper_low:+.0f}, "
                                             "{final_return_minus_paper_high:+.0f}] ({final_return_resolvable:.0f})"),
        ("Holm p", "{final_return_minus_paper_holm_p:.2f}"),
        ("goal rate", "{goal_fraction_mean:.1P} %"), ("seeds ever at goal", "{seeds_reaching_goal}/{n_seeds}")),
        note="Ablations, not the paper's method. 6 seeds; mean ± 95 % t; differences from the paper variant with 95 % "
             "Welch intervals, the smallest difference the seeds resolve (80 % power, two-sided 5 %) and the Holm p over "
             "all the ablation's read-outs (family-wise 5 %: Holm p < 0.05)."),
}
