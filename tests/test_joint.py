"""One program for several methods (experiments/sweeps/joint.py) gives each method exactly the numbers
its own run_sweep gives, resumes bit-identically, and refuses specs that cannot share a program.
Tiny configuration: 2 seeds, 16-step episodes, C physics."""

from __future__ import annotations

from types import SimpleNamespace

import jax
import numpy as np
import pytest

import envs
from experiments.paper import train_all as ta
from experiments.paper.train_all import groups_of, split_by_method
from experiments.sweeps import programs as scheduling
from experiments.sweeps import thread_pool
from experiments.sweeps.joint import run_joint_sweep
from experiments.sweeps.runner import RunSpec, SweepStopped, run_sweep
from experiments.sweeps.schedule import program_cost
from htron_jax.rollout import from_action_fn, reset_episodes, run_episodes, run_episodes_together

METHODS = ("htron", "reinforce", "ppo", "trpo", "ppo_cauchy", "trpo_cauchy")
# The fast check: a REINFORCE-type and an actor-critic method (Eq. (7) and TRPO, Cauchy both);
# PPO and the Gaussian family are in the sigma-grid check below (htron + ppo, joint vs alone);
# all six together are the slow check (same code path, 3x the compile).
FAST_METHODS = ("htron", "trpo_cauchy")
TINY = (("backend", "c"), ("episode_length", 16))


def specs(scenario="goal", env_overrides=TINY, num_updates=3, chunk_updates=2, methods=METHODS, **kw):
    return [RunSpec(m, scenario, seeds=(0, 1), num_updates=num_updates, chunk_updates=chunk_updates,
                    env_overrides=env_overrides, **kw) for m in methods]


def assert_same(a, b):
    assert a.spec == b.spec
    assert a.metrics.keys() == b.metrics.keys()
    for k in a.metrics:
        assert np.array_equal(a.metrics[k], b.metrics[k], equal_nan=True), (a.spec.method, k)
    la, lb = jax.tree_util.tree_leaves_with_path(a.params), jax.tree_util.tree_leaves_with_path(b.params)
    assert [p for p, _ in la] == [p for p, _ in lb]
    for (path, x), (_, y) in zip(la, lb):
        assert np.array_equal(x, y), (a.spec.method, jax.tree_util.keystr(path))


@pytest.fixture(scope="module")
def separate():
    return {spec.method: run_sweep(spec) for spec in specs(methods=FAST_METHODS)}


def check_joint_against_alone(methods, alone):
    joint = run_joint_sweep(specs(methods=methods))
    assert [r.spec.method for r in joint] == list(methods)
    for a in joint:
        b = alone[a.spec.method]
        assert_same(a, b)
        assert a.env_steps == b.env_steps == 3 * 16 * 2 and a.resumed_from == 0


def test_joint_is_bit_identical_to_each_method_alone(separate):
    check_joint_against_alone(FAST_METHODS, separate)


@pytest.mark.slow
def test_joint_of_all_six_methods_is_bit_identical_to_each_alone():
    check_joint_against_alone(METHODS, {spec.method: run_sweep(spec) for spec in specs()})


def test_joint_with_a_sigma_grid_is_bit_identical():
    two = [s for s in specs(num_updates=2, sigmas=(0.25, 0.5)) if s.method in ("htron", "ppo")]
    for a, b in zip(run_joint_sweep(two), [run_sweep(s) for s in two]):
        assert_same(a, b)
        assert a.metrics["return"].shape == (2, 2, 2, 1)


def test_obstacles_lockstep_equals_each_method_alone():
    """Six methods' envs stepped together give each the observation (lidar scan included) it gets
    stepped alone. At the suite's flags; tests/test_split_invariance.py checks it as experiments compile."""
    env = envs.make("htron_obstacles", backend="c", episode_length=8, n_beams=72)
    act = from_action_fn(lambda obs: jax.numpy.tanh(obs[:, :2] * 0.7 + 0.3))

    def rollouts(rng):
        states = reset_episodes(env, rng, 1)
        alone = run_episodes(env, act, rng, states, 8)[0]
        together = run_episodes_together(env, (act,) * 6, (rng,) * 6, (states,) * 6, 8, (1.0,) * 6)[0][-1]
        return alone.obs[1], together.obs[1]  # after one step, from the same state

    a, b = map(np.asarray, jax.jit(jax.vmap(rollouts))(jax.random.split(jax.random.PRNGKey(0), 6)))
    assert np.array_equal(a, b)


def test_resume_after_a_stop_is_identical(tmp_path, separate):
    """Two of the methods (a REINFORCE-type and an actor-critic one): the resume path is the same
    for any number of methods, and two compile in a fraction of six's time."""
    two = [s for s in specs() if s.method in FAST_METHODS]
    with pytest.raises(SweepStopped, match="stopped after 1 chunks"):
        run_joint_sweep(two, checkpoint_dir=str(tmp_path), stop_after_chunks=1)
    (ckpt,) = tmp_path.glob("joint-goal-2-*.msgpack")
    seen = []
    resumed = run_joint_sweep(two, checkpoint_dir=str(tmp_path), progress=lambda *a: seen.append(a))
    assert [d for d, _, _ in seen] == [3]  # only the last chunk was left to do
    assert [r.spec.method for r in resumed] == list(FAST_METHODS)
    for a, b in zip(resumed, [separate[s.method] for s in two]):
        assert_same(a, b)
        assert a.resumed_from == 2 and a.env_steps == 1 * 16 * 2 and a.wall_time_s > 0


def test_should_stop_names_the_joint_program(tmp_path):
    with pytest.raises(SweepStopped, match="joint/goal: stopped after 2 updates"):
        run_joint_sweep(specs()[:2], checkpoint_dir=str(tmp_path), should_stop=lambda: True)


@pytest.mark.parametrize("change, field", [
    (dict(scenario="obstacles"), "scenario"),
    (dict(seeds=(0, 2)), "seeds"),
    (dict(sigmas=(0.5,)), "sigmas"),
    (dict(num_updates=4), "num_updates"),
    (dict(env_overrides=TINY + (("n_beams", 36),)), "env_overrides"),
])
def test_specs_that_differ_in_more_than_method_are_refused(change, field):
    bad = specs()[:2]
    bad[1] = RunSpec(**{**bad[1].__dict__, **change})
    with pytest.raises(ValueError, match=f"differ only in method .*their {field} differ \\(htron: .*, reinforce: "):
        run_joint_sweep(bad)
    with pytest.raises(ValueError, match="a spec is repeated"):
        run_joint_sweep([bad[0], bad[0]])
    with pytest.raises(ValueError, match="no specs"):
        run_joint_sweep([])


def tiny_figures(tmp_path, monkeypatch):
    """train_all on 2-update, 1-seed specs of HTRON and Reinforce on goal, checkpoints in tmp_path."""
    def tiny(method, scenario, sigma, quick, preset="literal", budget_factor=1, backend="c"):
        return RunSpec(method, scenario, seeds=(0,), sigmas=(sigma,), num_updates=2, chunk_updates=2,
                       env_overrides=TINY)

    monkeypatch.setattr(ta, "run_spec", tiny)
    monkeypatch.setattr(ta, "checkpoint_dir", lambda: str(tmp_path))
    return ta, dict(methods=("htron", "reinforce"), scenarios=("goal",))


def test_fig3_loads_its_sigma_025_runs_from_a_finished_fig2_program(tmp_path, monkeypatch):
    """Fig. 3's HTRON (sigma 0.25) is Fig. 2's run: once Fig. 2's program has finished, Fig. 3
    loads it instead of training it again; its Gaussian baselines (sigma 0.5) still train."""
    ta, kw = tiny_figures(tmp_path, monkeypatch)
    fig2 = ta.train_all("fig2", True, **kw)
    fig3 = ta.train_all("fig3", True, **kw)
    assert fig3[("htron", "goal")].resumed_from == 2, "must be loaded, not retrained"
    assert_same(fig3[("htron", "goal")], fig2[("htron", "goal")])
    baseline = fig3[("reinforce", "goal")]
    assert baseline.spec.sigmas == (0.5,) and baseline.resumed_from == 0


def test_fig3_first_trains_fig2s_whole_program_so_fig2_trains_nothing(tmp_path, monkeypatch):
    """Run first, Fig. 3 trains its sigma-0.25 runs as Fig. 2's program (Reinforce at 0.25 too),
    so Fig. 2 afterwards loads every run: no run is trained twice in either order."""
    ta, kw = tiny_figures(tmp_path, monkeypatch)
    fig3 = ta.train_all("fig3", True, **kw)
    assert set(fig3) == {("htron", "goal"), ("reinforce", "goal")}
    assert fig3[("reinforce", "goal")].spec.sigmas == (0.5,)
    fig2 = ta.train_all("fig2", True, **kw)
    assert all(r.resumed_from == 2 for r in fig2.values()), "Fig. 2 must load Fig. 3's program"
    assert_same(fig3[("htron", "goal")], fig2[("htron", "goal")])


def test_run_joint_programs_starts_the_most_episodes_first_and_returns_by_name(monkeypatch):
    """The longest program first, so two at once stay busy to the end; ties keep the given order."""
    started = []

    def fake_run_in_threads(tasks, jobs):
        started.extend(t.name for t in tasks)
        return [t.name for t in tasks]

    monkeypatch.setattr(thread_pool, "run_in_threads", fake_run_in_threads)
    programs = {"short": specs(num_updates=3, methods=("htron",)),
                "tie": specs(num_updates=3, methods=("reinforce",)),
                "long": specs(num_updates=30, methods=("htron", "ppo"))}
    results = scheduling.run_joint_programs(programs, None, 2)
    assert started == ["long", "short", "tie"]
    assert results == {"short": "short", "tie": "tie", "long": "long"}


def test_the_obstacle_scene_is_split_in_two_by_method_and_nothing_else_is():
    def specs(names):
        return [SimpleNamespace(method=n) for n in names]

    groups = {("obstacles", (0.25,)): specs("abcde"), ("goal", (0.25,)): specs("xyz")}
    assert split_by_method(groups) == {("obstacles", (0.25,), "1of2"): specs("abc"),
                                       ("obstacles", (0.25,), "2of2"): specs("de"),
                                       ("goal", (0.25,), "1of1"): specs("xyz")}


def test_a_method_not_in_the_paper_is_a_program_of_its_own_and_moves_no_other_run():
    paper = groups_of("fig2", False, ("htron", "reinforce", "ppo", "trpo", "ppo_cauchy", "trpo_cauchy"),
                      ("goal", "obstacles"), "calibrated")
    with_sac = groups_of("fig2", False, ("htron", "reinforce", "ppo", "trpo", "ppo_cauchy", "trpo_cauchy", "sac"),
                         ("goal", "obstacles"), "calibrated")
    before, after = split_by_method(paper), split_by_method(with_sac)
    assert {k: v for k, v in after.items() if k[2] != "sac"} == before  # the same programs, so the same checkpoints
    assert [s.method for s in after[("goal", (0.25,), "sac")]] == ["sac"]
    assert [s.method for s in after[("obstacles", (0.25,), "sac")]] == ["sac"]
    assert program_cost(after[("goal", (0.25,), "sac")]) > program_cost(before[("goal", (0.25,), "1of1")])
