"""The learning ablation (protocol amendments 9 and 10): its specs follow the amendment, its two
programs are valid joint programs, its read-outs are right on hand-made inputs (scipy for the
intervals, Holm over the variants), and the read-out-only path rewrites the committed tables."""

from __future__ import annotations

from types import SimpleNamespace

import jax
import numpy as np
import pytest
from scipy import stats
from toy_envs import CountdownEnv

from experiments.ablation import cells as c
from experiments.ablation import readout
from experiments.ablation.__main__ import main, parse_args
from experiments.common.stats import holm
from experiments.paper.settings import ALGO_PRESETS, run_spec
from experiments.sweeps.joint import check_joint
from htron_jax import make_config, make_trainer


def test_the_specs_follow_amendment_9():
    programs = c.make_programs(False)
    assert list(programs) == ["one per update", "10 per update"]
    for name, runs in programs.items():
        check_joint([run.spec for run in runs])  # specs that may train as one program
        for run in runs:
            per_update, normalisation = c.VARIANTS[run.variant]
            algo = dict(run.spec.algo_overrides)
            assert run.spec.seeds == tuple(range(6)) and run.spec.sigmas == (0.25,)
            assert run.spec.num_updates * per_update == 1200  # equal total episodes
            assert algo.get("episodes_per_update", 1) == per_update
            assert algo.get("return_normalisation", "none") == normalisation
            assert algo["learning_rate"] == ALGO_PRESETS["calibrated"][run.method]["learning_rate"]
    paper = next(r for r in programs["one per update"] if r.variant == "paper" and r.method == "htron")
    plain = run_spec("htron", "goal", 0.25, False, "calibrated", budget_factor=10)
    assert paper.spec.algo_overrides == plain.algo_overrides and paper.spec.env_overrides == plain.env_overrides
    assert [(r.method, r.variant) for r in programs["10 per update"]] == [
        ("htron", "10 per update"), ("reinforce", "10 per update"),
        ("htron", "10 per update, normalised"), ("reinforce", "10 per update, normalised")]
    assert c.reads(c.FULL) == (("1x", 120), ("3x", 360), ("10x", 1200))


def test_a_batch_that_does_not_divide_the_budget_is_refused():
    with pytest.raises(ValueError, match="7 episodes per update must divide 1200"):
        c.VARIANTS["odd"] = (7, "none")
        try:
            c.variant_spec("htron", "odd", c.FULL)
        finally:
            del c.VARIANTS["odd"]


def fake(method, returns, success, per_update=1):
    """A SweepResult stand-in: metrics [seeds, sigmas=1, updates, episodes per update]."""
    r, s = np.asarray(returns, float), np.asarray(success, float)
    shape = (r.shape[0], 1, r.shape[1] // per_update, per_update)
    return SimpleNamespace(spec=SimpleNamespace(method=method, seeds=tuple(range(r.shape[0]))),
                           metrics={"return": r.reshape(shape), "success": s.reshape(shape)})


def test_per_seed_rows_and_summary_on_hand_made_runs():
    runs = [c.Run("htron", "paper", None), c.Run("htron", "10 per update", None)]
    paper_ret = np.array([[1.0] * 20, [3.0] * 20, [2.0] * 20])
    batch_ret = np.array([[5.0] * 20, [9.0] * 20, [7.0] * 20])
    paper_goal = np.zeros((3, 20))
    batch_goal = np.zeros((3, 20))
    batch_goal[0, 3] = 1.0  # seed 0 reaches the goal once, early (outside the last 10 episodes)
    batch_goal[2, 15:] = 1.0  # seed 2 reaches it in 5 of the last 10
    results = [fake("htron", paper_ret, paper_goal), fake("htron", batch_ret, batch_goal, per_update=10)]
    rows = readout.per_seed_rows(runs, results, (("1x", 10), ("2x", 20)), last=10)
    by = {(r["variant"], r["read"], r["seed"]): r for r in rows}
    assert by[("10 per update", "2x", 2)]["goal_fraction"] == 0.5 and by[("10 per update", "2x", 2)]["goal_episodes"] == 5
    assert by[("10 per update", "1x", 0)]["reached_goal"] and not by[("10 per update", "1x", 2)]["reached_goal"]
    table = {(r["variant"], r["read"]): r for r in readout.summary(rows)}
    batch = table[("10 per update", "2x")]
    ref = stats.ttest_ind([5.0, 9.0, 7.0], [1.0, 3.0, 2.0], equal_var=False).confidence_interval(0.95)
    assert batch["final_return_minus_paper"] == pytest.approx(5.0)
    assert (batch["final_return_minus_paper_low"], batch["final_return_minus_paper_high"]) == pytest.approx((ref.low, ref.high))
    assert batch["seeds_reaching_goal"] == 2 and batch["goal_episodes"] == 6
    assert batch["goal_fraction_mean"] == pytest.approx(0.5 / 3)
    half = stats.t.ppf(0.975, 2) * np.std([5.0, 9.0, 7.0], ddof=1) / np.sqrt(3)
    assert batch["final_return_ci95"] == pytest.approx(half)
    assert table[("paper", "2x")]["final_return_minus_paper"] is None
    assert batch["final_return_minus_paper_p"] == pytest.approx(
        stats.ttest_ind([5.0, 9.0, 7.0], [1.0, 3.0, 2.0], equal_var=False).pvalue)
    family = [(r, k) for r in table.values() for k in ("final_return", "goal_fraction") if r["variant"] != "paper"]
    assert {r["family_size"] for r in table.values()} == {4} and len(family) == 4  # 2 reads x 2 metrics
    np.testing.assert_allclose([r[f"{k}_minus_paper_holm_p"] for r, k in family],
                               holm([r[f"{k}_minus_paper_p"] for r, k in family]))
    assert table[("paper", "2x")]["final_return_minus_paper_holm_p"] is None
    assert len({tuple(r) for r in readout.summary(rows)}) == 1  # one set of fields: a CSV
    md = readout.markdown(readout.summary(rows))
    assert "(reference)" in md and "| htron | 2x | 10 per update | 7.0 ± " in md and "| 2/3 |" in md
    with pytest.raises(ValueError, match="no 'paper' variant"):
        readout.summary([r for r in rows if r["variant"] != "paper"])
    with pytest.raises(ValueError, match="needs 10..20"):
        readout.per_seed_rows(runs, results, (("3x", 30),), last=10)


def test_readout_only_rewrites_the_committed_tables_from_the_committed_per_seed_file(tmp_path):
    import json
    import os
    import shutil

    shutil.copy(os.path.join("results", "ablation", "per_seed.csv"), tmp_path / "per_seed.csv")
    main(["--readout-only", "--out", str(tmp_path)])
    for name in ("summary.csv", "summary.md"):
        with open(os.path.join("results", "ablation", name)) as f:
            assert (tmp_path / name).read_text() == f.read(), name
    assert json.loads((tmp_path / "readout_manifest.json").read_text())["config"]["readout_only"] is True


def test_cli_help_and_bad_jobs():
    with pytest.raises(SystemExit) as e:
        parse_args(["--jobs", "0"])
    assert e.value.code == 2
    assert parse_args([]).jobs == 2


def test_reference_check_compares_the_paper_variant_with_a_committed_csv_as_written(tmp_path):
    path = tmp_path / "curves.csv"
    path.write_text("figure,scenario,method,sigma,seed,episode,return\n"
                    "budget,goal,htron,0.25,0,1,1.23457\nbudget,goal,htron,0.25,0,2,2\n"
                    "budget,goal,htron,0.25,1,1,3\nbudget,goal,htron,0.25,1,2,4\n")
    runs = [c.Run("htron", "paper", None), c.Run("htron", "normalised", None)]
    same = [fake("htron", [[1.234567, 2.0], [3.0, 4.0]], np.zeros((2, 2))), fake("htron", [[9.0, 9.0]] * 2, np.zeros((2, 2)))]
    check = readout.reference_check(runs, same, str(path))
    assert check["identical"] and check["episodes_compared"] == {"htron": 4}  # the other variant is not compared
    moved = [fake("htron", [[1.2346, 2.0], [3.0, 4.0]], np.zeros((2, 2))), same[1]]
    assert readout.reference_check(runs, moved, str(path))["mismatches"] == {"htron": 1}
    assert readout.reference_check(runs, same, str(tmp_path / "absent.csv"))["identical"] is None


@pytest.mark.parametrize("method", ["htron", "reinforce"])
def test_return_normalisation_ablation_changes_the_update_and_stays_finite(method):
    """return_normalisation='per_episode' reaches the update (other params than 'none' from the
    same init, on an env with a reward every step, episodes shorter than the rollout so masked
    steps are NaN), and stays finite. The default 'none' is the estimator as written."""
    env = CountdownEnv(episode_steps=4, action_size=1)
    params = {}
    for normalisation in ("none", "per_episode"):
        config = make_config(method, episodes_per_update=3, num_updates=2, hidden_sizes=(8,), return_normalisation=normalisation)
        trainer = make_trainer(env, config, episode_length=6)
        state, metrics = jax.jit(trainer.run, static_argnums=1)(trainer.init(jax.random.PRNGKey(0), 0.5), 2)
        params[normalisation] = jax.tree_util.tree_leaves(state.params)
        assert all(np.all(np.isfinite(leaf)) for leaf in params[normalisation])
        assert all(np.all(np.isfinite(v)) for v in metrics.values())
    assert any(not np.array_equal(a, b) for a, b in zip(params["none"], params["per_episode"]))
