"""The numbers every published curve and Table 1 row come from, against hand-computed values."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import envs
from experiments.common.outcomes import END_STATES, end_distance_frac, end_states
from experiments.common.stats import cluster_bootstrap_rate, mean_ci95, smooth, wilson_ci95
from experiments.paper import table1 as t1
from experiments.paper.settings import COMPARED, PLANNERS, SCENARIOS, settings, trainer_for
from experiments.paper.table1 import (CAPTION, LearnedEvaluator, end_states_markdown, eval_key, evaluation_metrics, per_seed,
                                     per_seed_counts, rate_cells, table_markdown, table_row)
from htron_jax.rollout import from_action_fn

T975_DOF1 = 12.706204736  # Student t 97.5% quantiles, from a t table
T975_DOF3 = 3.182446305


def test_smooth_is_a_trailing_mean_that_keeps_the_length():
    np.testing.assert_allclose(smooth(np.array([1.0, 2.0, 3.0, 4.0]), 2), [1.0, 1.5, 2.5, 3.5])
    np.testing.assert_allclose(smooth(np.array([3.0, 0.0, 6.0, 3.0]), 3), [3.0, 1.5, 3.0, 3.0])


def test_smooth_works_row_by_row_and_window_1_is_identity():
    x = np.array([[1.0, 2.0, 3.0], [10.0, 0.0, 10.0]])
    np.testing.assert_allclose(smooth(x, 2), [[1.0, 1.5, 2.5], [10.0, 5.0, 5.0]])
    assert smooth(x, 1) is x


@pytest.mark.parametrize("window", [0, -2, 2.5])
def test_smooth_rejects_a_bad_window(window):
    with pytest.raises(ValueError, match=f"window must be a positive integer, got {window!r}"):
        smooth(np.ones(3), window)


def test_mean_ci95_uses_student_t_with_n_minus_1_dof():
    # x = 1, 2, 3, 6: mean 3, sample variance (4 + 1 + 0 + 9) / 3 = 14 / 3
    mean, half = mean_ci95(np.array([1.0, 2.0, 3.0, 6.0]))
    assert mean == pytest.approx(3.0)
    assert half == pytest.approx(T975_DOF3 * math.sqrt(14 / 3) / 2, rel=1e-8)
    assert half == pytest.approx(3.43743, abs=1e-5)


def test_mean_ci95_over_axis_0_per_column():
    # columns (1, 3) and (10, 14): means 2, 12; sample std sqrt(2), sqrt(8); n = 2
    mean, half = mean_ci95(np.array([[1.0, 10.0], [3.0, 14.0]]))
    np.testing.assert_allclose(mean, [2.0, 12.0])
    np.testing.assert_allclose(half, [T975_DOF1, 2 * T975_DOF1], rtol=1e-8)


def test_mean_ci95_of_one_seed_is_nan_width_and_of_none_is_an_error():
    mean, half = mean_ci95(np.array([[4.0, 5.0]]))
    np.testing.assert_array_equal(mean, [4.0, 5.0])
    assert np.all(np.isnan(half))  # one sample: the spread is unknown, not zero
    with pytest.raises(ValueError, match=r"got shape \(0,\)"):
        mean_ci95(np.zeros(0))


def test_wilson_interval_by_hand_and_against_scipy():
    from scipy import stats

    # 3 of 10, z = 1.95996: centre (0.3 + z^2/20) / (1 + z^2/10), half z sqrt(0.021 + z^2/400) / (1 + z^2/10)
    z2 = 1.959963984540054**2
    centre, half = (0.3 + z2 / 20) / (1 + z2 / 10), 1.959963984540054 * math.sqrt(0.021 + z2 / 400) / (1 + z2 / 10)
    low, high = wilson_ci95(3, 10)
    assert (low, high) == pytest.approx((centre - half, centre + half), rel=1e-12)
    assert (low, high) == pytest.approx((0.10779, 0.60322), abs=1e-5)
    for k, n in ((0, 102), (51, 102), (102, 102), (1, 17)):
        ci = stats.binomtest(k, n).proportion_ci(0.95, method="wilson")
        assert wilson_ci95(k, n) == pytest.approx((ci.low, ci.high), abs=1e-9), (k, n)
    assert wilson_ci95(0, 102)[1] > 0.03  # no success in 102 episodes still allows ~3.6 %


@pytest.mark.parametrize("k, n", [(-1, 10), (11, 10), (0, 0)])
def test_wilson_rejects_impossible_counts(k, n):
    with pytest.raises(ValueError, match=f"successes={k}, n={n}"):
        wilson_ci95(k, n)


EPISODES = dict(  # 2 seeds x 2 episodes: seed 0 (success, collision), seed 1 (success, flip)
    success=np.array([[1.0, 0.0], [1.0, 0.0]]),
    steps_to_goal=np.array([[50.0, 300.0], [70.0, 0.0]]),
    elevation_cost=np.array([[1.0, 2.0], [3.0, 4.0]]),
    path_length_m=np.array([[10.0, 2.0], [6.0, 4.0]]),
    collisions=np.array([[0.0, 2.0], [0.0, 0.0]]),
    flips=np.array([[0.0, 0.0], [0.0, 1.0]]),
    reached_goal=np.array([[1.0, 0.0], [1.0, 0.0]]),
    end_distance_frac=np.array([[0.02, 0.5], [0.0, 1.3]]),
)


def test_table_row_rates_with_wilson_and_seed_means_with_t_intervals():
    row = table_row("goal", "htron", EPISODES, extra_column=1)
    low, high = wilson_ci95(2, 4)
    assert row["success_rate_pct"] == 50.0 and row["episodes"] == 4 and row["seeds"] == 2
    assert (row["success_rate_ci95_low_pct"], row["success_rate_ci95_high_pct"]) == (round(100 * low, 2),
                                                                                    round(100 * high, 2))
    assert row["collision_rate_pct"] == 25.0 and row["flip_rate_pct"] == 25.0 and row["extra_column"] == 1
    # steps: seed means over successful episodes only, 50 and 70 (not 175 and 35)
    assert row["avg_trajectory_length_steps"] == 60.0 and row["avg_trajectory_length_steps_seeds"] == 2
    assert row["avg_trajectory_length_steps_ci95"] == pytest.approx(T975_DOF1 * 10.0, abs=0.05)
    assert row["elevation_cost_m"] == 2.5 and row["elevation_cost_m_ci95"] == pytest.approx(T975_DOF1, abs=1e-3)
    # per metre: 3 / 12 and 7 / 10; successful episodes only: 1 and 3
    assert row["elevation_cost_per_m"] == pytest.approx(0.475)
    assert row["elevation_cost_per_m_ci95"] == pytest.approx(T975_DOF1 * 0.45 / 2, abs=1e-4)
    assert row["elevation_cost_success_m"] == 2.0


def test_end_states_classify_each_episode_once_by_goal_then_distance_fraction():
    m = dict(reached_goal=np.array([[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]]),
             end_distance_frac=np.array([[0.9, 0.1, 0.25, 0.75, 0.76, 2.0]]))
    row = table_row("goal", "ppo", dict({k: np.zeros((1, 6)) for k in EPISODES}, **m))
    got = {k: row[f"end_{k}_pct"] for k in END_STATES}
    assert got == {"goal": round(100 / 6, 2), "past_halfway": round(100 / 6, 2), "near_halfway": round(200 / 6, 2),
                   "short_of_halfway": round(200 / 6, 2)}
    low, high = wilson_ci95(2, 6)
    assert (row["end_near_halfway_ci95_low_pct"], row["end_near_halfway_ci95_high_pct"]) == (round(100 * low, 2),
                                                                                          round(100 * high, 2))
    assert "| goal | PPO | 16.7 [" in end_states_markdown([row])
    assert end_distance_frac(np.array([5.0, -2.0]), np.array([20.0, 4.0])).tolist() == [0.75, 1.5]
    with pytest.raises(ValueError, match="shape"):
        end_states(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match="nan"):
        end_states(np.zeros(2), np.array([0.5, np.nan]))


def test_table_row_of_one_seed_has_nan_intervals_and_the_markdown_says_so():
    one = {k: v[:1] for k, v in EPISODES.items()}
    row = table_row("goal", "htron", one)
    assert row["avg_trajectory_length_steps"] == 50.0 and math.isnan(row["avg_trajectory_length_steps_ci95"])
    assert math.isnan(row["elevation_cost_m_ci95"])
    md = table_markdown([dict(row, **{f"success_rate_mean_action{k}": float("nan")
                                      for k in ("_pct", "_ci95_low_pct", "_ci95_high_pct")})])
    assert "| 50 ± n/a | 1.500 ± n/a |" in md
    assert "| 50.0 [9.4, 90.5] |" in md  # Wilson(1, 2) = [0.0945, 0.9055]


def test_table_row_length_is_nan_when_nothing_succeeded():
    row = table_row("terrain", "dwa", dict(EPISODES, success=np.zeros((2, 2))))
    assert row["success_rate_pct"] == 0.0 and row["success_rate_ci95_high_pct"] > 0.0
    assert math.isnan(row["avg_trajectory_length_steps"]) and row["avg_trajectory_length_steps_seeds"] == 0
    assert math.isnan(row["elevation_cost_success_m"])
    md = table_markdown([dict(row, success_rate_mean_action_pct=float("nan"))])
    assert "| terrain | DWA | 0.0 [0.0, 49.0] | [0.0, 0.0] | – |" in md


def test_rates_get_a_cluster_bootstrap_interval_over_seeds_beside_the_pooled_wilson_one():
    hits = np.array([[1, 1, 1, 1], [0, 0, 0, 0], [1, 1, 1, 0]], bool)  # seeds that differ: clustered outcomes
    cells = rate_cells("success_rate", hits)
    low, high = cluster_bootstrap_rate([4, 0, 3], [4, 4, 4])
    assert (cells["success_rate_cluster95_low_pct"], cells["success_rate_cluster95_high_pct"]) == (
        round(100 * low, 2), round(100 * high, 2))
    assert cells["success_rate_cluster95_low_pct"] == 0.0 and cells["success_rate_cluster95_high_pct"] == 100.0
    assert cells["success_rate_ci95_low_pct"] > 0.0  # the pooled Wilson interval ignores that seed 1 never succeeds
    one = rate_cells("success_rate", hits[:1])
    assert math.isnan(one["success_rate_cluster95_low_pct"]) and "success_rate_cluster95_low_pct" not in rate_cells(
        "x", hits.ravel())
    md = table_markdown([dict(table_row("goal", "htron", EPISODES), success_rate_mean_action_pct=float("nan"))])
    assert md.startswith(CAPTION) and "| 50.0 [15.0, 85.0] | [50.0, 50.0] |" in md  # both seeds 1 of 2
    assert "[95 % cluster-bootstrap interval over seeds]" in end_states_markdown([table_row("goal", "htron", EPISODES)])


def test_per_seed_counts_are_the_counts_behind_every_rate():
    rows = per_seed_counts("goal", "htron", (4, 9), EPISODES, mean_action={"success": np.array([[0.0, 0.0], [1.0, 1.0]])})
    assert [r["seed"] for r in rows] == [4, 9] and {r["episodes"] for r in rows} == {2}
    assert [(r["success"], r["collision"], r["flip"], r["success_mean_action"]) for r in rows] == [(1, 1, 0, 0), (1, 0, 1, 2)]
    row = table_row("goal", "htron", EPISODES)
    for key, rate in (("success", "success_rate"), ("collision", "collision_rate"), ("end_goal", "end_goal"),
                      ("end_short_of_halfway", "end_short_of_halfway")):
        assert 100 * sum(r[key] for r in rows) / 4 == row[f"{rate}_pct"], key
    assert per_seed_counts("goal", "dwa", (0, 1), EPISODES)[0]["success_mean_action"] is None
    with pytest.raises(ValueError, match=r"2 seeds of episodes, seeds are \[0\]"):
        per_seed_counts("goal", "dwa", (0,), EPISODES)


def test_table_row_without_episodes_is_an_error():
    with pytest.raises(ValueError, match="episodes for goal/ppo"):
        table_row("goal", "ppo", {k: v[:, :0] for k, v in EPISODES.items()})


def test_every_row_is_evaluated_on_the_eval_keys_of_its_seeds():
    """Planners and learned policies both go through `per_seed`: seed s gets PRNGKey(10000 + s),
    whatever extra per-seed arguments (a policy's params) ride along."""
    import jax
    import jax.numpy as jnp

    got = per_seed(lambda rng: {"key": rng}, (0, 3))
    np.testing.assert_array_equal(got["key"], np.stack([jax.random.PRNGKey(10_000), jax.random.PRNGKey(10_003)]))
    got = per_seed(lambda params, rng: {"key": rng, "p": params}, (4, 5), jnp.array([7.0, 8.0]))
    np.testing.assert_array_equal(got["key"][1], eval_key(5))
    np.testing.assert_array_equal(got["p"], [7.0, 8.0])


def test_evaluation_metrics_end_distance_is_d_end_over_d0_in_closed_form():
    """A robot given the zero command (it holds its pose) ends where it started: d_end / d0 = 1,
    having travelled nothing. Driving straight from the literal start, which faces sideways to
    the goal, ends farther away, by at most the path (triangle inequality)."""
    import jax
    import jax.numpy as jnp

    env = envs.make("htron_goal", backend="c", episode_length=30)
    def constant(v):
        action = env.velocity_to_action(jnp.float32(v), jnp.float32(0.0))
        return from_action_fn(lambda obs: jnp.broadcast_to(action, (obs.shape[0], 2)))

    m = evaluation_metrics(env, constant(0.0), jax.random.PRNGKey(0), 2, 30, 1.0)
    np.testing.assert_allclose(np.asarray(m["end_distance_frac"]), 1.0, atol=1e-3)
    assert np.asarray(m["path_length_m"]).max() < 1e-2
    m = evaluation_metrics(env, constant(1.0), jax.random.PRNGKey(0), 2, 30, 1.0)
    frac, path, d0 = np.asarray(m["end_distance_frac"]), np.asarray(m["path_length_m"]), float(np.hypot(18.0, 9.0))
    assert np.all(path > 2.0) and np.all(frac > 1.005) and np.all((frac - 1.0) * d0 <= path)


def test_table1_writes_per_seed_counts_that_add_up_to_its_rates(tmp_path, monkeypatch):
    """table1() end to end with its training and evaluation replaced by fixed episodes: the
    per-seed file holds every row's counts, and they give the table's rates and intervals."""
    import csv
    from types import SimpleNamespace

    seeds = tuple(settings(True)["seeds"])
    metrics = {k: np.tile(v[:1], (len(seeds), 1)) for k, v in EPISODES.items()}
    metrics["success"] = np.zeros((len(seeds), 2))
    metrics["success"][0] = 1.0  # only the first seed succeeds: clustered outcomes
    results = {(m, sc): SimpleNamespace(spec=SimpleNamespace(seeds=seeds), wall_time_s=1.0)
               for m in COMPARED for sc in SCENARIOS}
    monkeypatch.setattr(t1, "fig2_runs", lambda *a, **k: (results, "the test's fixed episodes"))
    monkeypatch.setattr(t1, "gradient_steps", lambda r: 120)
    monkeypatch.setattr(t1, "scenario_env", lambda specs: None)
    monkeypatch.setattr(t1, "LearnedEvaluator", lambda env, n: lambda r, sample: metrics)
    monkeypatch.setattr(t1, "evaluate_planners", lambda env, s, n: {p: metrics for p in PLANNERS})
    monkeypatch.setattr(t1, "out_dir", lambda *a: str(tmp_path))
    rows = t1.table1(True, preset="calibrated")
    with open(tmp_path / "per_seed.csv", newline="") as f:
        counts = list(csv.DictReader(f))
    assert len(counts) == len(rows) * len(seeds) and {int(c["seed"]) for c in counts} == set(seeds)
    for row in rows:
        mine = [c for c in counts if (c["scenario"], c["method"]) == (row["scenario"], row["method"])]
        hits, trials = [int(c["success"]) for c in mine], [int(c["episodes"]) for c in mine]
        assert 100 * sum(hits) / sum(trials) == row["success_rate_pct"]
        low, high = cluster_bootstrap_rate(hits, trials)
        assert (row["success_rate_cluster95_low_pct"], row["success_rate_cluster95_high_pct"]) == (
            round(100 * low, 2), round(100 * high, 2))
    assert "per_seed.csv" in json.loads((tmp_path / "manifest.json").read_text())["outputs"]
    assert (tmp_path / "table1.md").read_text().startswith(CAPTION)


def _fake_sweep(env, method, seeds, sigma=0.25):
    """A sweep result as table1 reads one: spec, untrained params and policy params [seeds, sigmas, ...]
    (SAC's min_replay down to what one update of the short episodes holds)."""
    from types import SimpleNamespace

    import jax

    overrides = (("min_replay", 12),) if method == "sac" else ()
    spec = SimpleNamespace(method=method, num_updates=1, algo_overrides=overrides, seeds=tuple(seeds), sigmas=(sigma,))
    trainer = trainer_for(spec, env)
    states = [trainer.init(jax.random.PRNGKey(100 * len(method) + s), sigma) for s in seeds]
    stacked = lambda trees: jax.tree.map(lambda *x: np.stack(x)[:, None], *trees)  # noqa: E731
    return SimpleNamespace(spec=spec, params=stacked([s.params for s in states]),
                           policy=stacked([trainer.algorithm.policy_params(s) for s in states])), trainer


def test_table1_rows_share_an_evaluation_program_only_where_it_is_the_same_computation():
    """The six paper methods' mean-action rows run one program, their sampled rows one per
    distribution, SAC its own; a row's numbers are the same through a shared program as alone."""
    env = envs.make("htron_goal", backend="c", episode_length=12)
    sweeps = {m: _fake_sweep(env, m, (0, 1)) for m in ("ppo", "reinforce", "htron", "sac")}
    shared = LearnedEvaluator(env, 2)
    mean_programs = {m: shared.program(t, False) for m, (_, t) in sweeps.items()}
    sampled = {m: shared.program(t, True) for m, (_, t) in sweeps.items()}
    assert mean_programs["ppo"] is mean_programs["reinforce"] is mean_programs["htron"] is not mean_programs["sac"]
    assert sampled["ppo"] is sampled["reinforce"] and len({id(p) for p in sampled.values()}) == 3  # Gaussian, Cauchy, SAC
    wider = shared(_fake_sweep(env, "ppo", (0, 1), sigma=0.5)[0], sample=True)  # sigma is an input of the program
    assert len(shared.programs) == 5
    first = shared(sweeps["ppo"][0], sample=True)
    assert not np.array_equal(wider["goal_progress"], first["goal_progress"])
    through_shared = shared(sweeps["reinforce"][0], sample=True)
    alone = LearnedEvaluator(env, 2)(sweeps["reinforce"][0], sample=True)
    assert through_shared.keys() == alone.keys()
    for k in alone:
        np.testing.assert_array_equal(through_shared[k], alone[k], err_msg=k)
    assert not np.array_equal(first["goal_progress"], alone["goal_progress"])  # other params: other episodes
