"""The mechanism read-outs (experiments/mechanism) on hand-made inputs with known answers."""

from __future__ import annotations

import jax
import numpy as np
import pytest
from toy_envs import PointGoalEnv

from experiments.common.stats import wilson_ci95
from experiments.mechanism import HEADS
from experiments.mechanism.measure import bound_counts, initial_groups, initial_states, progress_from_steps
from experiments.mechanism.summary import bound_fractions, distribution_stats, group_rows, rate_cells, survival
from experiments.paper.settings import ALGO_PRESETS
from htron_jax.train import make_config


def test_progress_is_best_and_final_decrease_of_the_goal_distance():
    # [T=4, n=2]: episode 0 closes 3 m then loses 3.5 m; episode 1 only moves away (best: the start).
    steps = np.array([[1.0, -1.0], [2.0, -1.0], [-4.0, 0.0], [0.5, 0.0]], np.float32)
    best, final = map(np.asarray, progress_from_steps(steps))
    np.testing.assert_allclose(best, [3.0, 0.0])
    np.testing.assert_allclose(final, [-0.5, -2.0])


def test_bound_counts_only_valid_steps_and_never_nan():
    # [T=3, n=1, 2]: step 2 has a NaN linear sample (sent as 0) and |angular| just under 1; step 3 has ended.
    action = np.array([[[1.0, -0.2]], [[-3.0, 1.0]], [[np.nan, 0.99]], [[5.0, -7.0]]], np.float32)
    valid = np.array([[1.0], [1.0], [1.0], [0.0]], np.float32)
    at, high = map(np.asarray, bound_counts(action, valid, 1.0))
    np.testing.assert_array_equal(at, [[2, 1]])
    np.testing.assert_array_equal(high, [[1, 1]])
    fractions = bound_fractions(at, high, valid.sum(0))
    assert fractions == {"at_bound_linear": round(2 / 3, 4), "at_bound_angular": round(1 / 3, 4),
                         "at_plus_bound_linear": round(1 / 3, 4), "at_plus_bound_angular": round(1 / 3, 4)}


def test_distribution_stats_and_survival():
    assert distribution_stats("p", np.arange(11.0)) == {"p_mean": 5.0, "p_median": 5.0, "p_p90": 9.0, "p_max": 10.0}
    np.testing.assert_allclose(survival([0.0, 0.5, 1.0], np.array([0.0, 0.5, 0.75, 1.0, 1.1])),
                               [1.0, 2 / 3, 1 / 3, 1 / 3, 0.0])


def test_rate_cells_pool_inits_and_keep_their_extremes():
    hits = np.array([[1, 0, 0, 0], [1, 1, 0, 0]], bool)  # 3 of 8: init 0 1/4, init 1 2/4
    cells = rate_cells("r", hits)
    lo, hi = wilson_ci95(3, 8)
    assert cells == {"r": 0.375, "r_lo": round(float(lo), 4), "r_hi": round(float(hi), 4),
                     "r_init_min": 0.25, "r_init_max": 0.5}


def test_group_rows_from_hand_made_measurements():
    # 2 inits x 1 group x 2 episodes, d0 = 10 m everywhere.
    shape = (2, 1, 2)
    data = {"d0": np.full(shape, 10.0), "progress_best_m": np.array([1.0, 2.0, 3.0, 6.0]).reshape(shape),
            "progress_final_m": np.array([0.0, -1.0, 1.0, 4.0]).reshape(shape),
            "reached_halfway": np.array([0, 0, 0, 1], bool).reshape(shape),
            "reached_goal": np.zeros(shape, bool), "ended_early": np.zeros(shape, bool),
            "steps": np.full(shape, 10.0), "at_bound": np.ones(shape + (2,)), "at_high": np.zeros(shape + (2,)),
            "return": np.array([100.0, 300.0, 200.0, 200.0]).reshape(shape)}
    (row,) = group_rows("goal", [("cauchy", "htron", 0.25, None)], data)
    assert (row["inits"], row["episodes"], row["d0_mean_m"]) == (2, 4, 10.0)
    assert row["progress_best_m_mean"] == 3.0 and row["progress_best_m_max"] == 6.0
    assert row["progress_best_frac_median"] == 0.25 and row["progress_final_frac_max"] == 0.4
    assert row["reached_halfway"] == 0.25 and row["reached_halfway_init_max"] == 0.5
    assert row["at_bound_linear"] == 0.1 and row["at_plus_bound_angular"] == 0.0
    assert row["progress_best_m_mean_ci95_inits"] == pytest.approx(12.706 * 1.5, abs=1e-3)  # t(0.975, 1) * sd / sqrt(2)
    assert row["return_mean"] == 200.0 and row["return_max"] == 300.0
    assert row["return_mean_ci95_inits"] == 0.0  # both inits average 200


def test_both_heads_start_from_the_same_initial_network_of_the_preset():
    env = PointGoalEnv()  # a toy env: the trainers need only its spaces and episode length
    env.episode_length = 5
    groups = initial_groups(env, (0.25, 0.5), HEADS, "calibrated")
    assert [(g[0], g[2]) for g in groups] == [("cauchy", 0.25), ("cauchy", 0.5), ("gaussian", 0.25), ("gaussian", 0.5)]
    init = make_config("htron", **ALGO_PRESETS["calibrated"]["htron"]).network_init  # the preset's init
    assert all(g[3].config.network_init == init for g in groups)
    states = initial_states(groups, (0, 1))
    for s in states[1:]:
        jax.tree.map(np.testing.assert_array_equal, s.params, states[0].params)
    np.testing.assert_allclose([float(s.sigma[0]) for s in states], [0.25, 0.5, 0.25, 0.5])
