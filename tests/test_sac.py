"""SAC (htron_jax/sac.py, replay.py): it learns the toy env, its runs are deterministic and split
into chunks or resumed bit for bit, the engine trains it alone and in a joint program, its
replay buffer and squashed-Gaussian density match references, its numpy export acts as its
evaluation does, and bad configs name the field."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from toy_envs import PointGoalEnv

from experiments.sweeps.joint import run_joint_sweep
from experiments.sweeps.runner import RunSpec, SweepStopped, run_sweep
from htron_jax import NumpyPolicy, export_policy, make_config, make_train, make_trainer, replay
from htron_jax.rollout import Transition, project_inf_norm
from htron_jax.sac import gradient_steps_per_update, replay_rows, sample_action, squashed_gaussian_log_prob

TINY_LENGTH = 5
TINY = dict(episodes_per_update=2, num_updates=4, hidden_sizes=(8,), batch_size=8, min_replay=15,
            grad_steps_per_env_step=0.5)  # 10 env steps and 5 gradient steps per update, from update 2 on


# ----------------------------------------------------------------------------- learning


def test_sac_learns_the_point_goal_env_in_seconds():
    """From ~20 % success (the untrained policy's) in the first 5 updates to >= 90 % in the last 10:
    40 updates of 8 ten-step episodes, 80 gradient steps each once the buffer holds 160 transitions.
    The toy pays 1 once, on the step that ends the episode, which is less than the entropy bonus
    of living on at alpha ~ 1 (SAC would learn to avoid the goal): so here the temperature learns
    fast (3e-2) and the horizon fits the episode (gamma 0.9)."""
    config = make_config("sac", episodes_per_update=8, num_updates=40, hidden_sizes=(64, 64), batch_size=128,
                         min_replay=160, grad_steps_per_env_step=1.0, alpha_learning_rate=3e-2, gamma=0.9)
    _, metrics = jax.jit(make_train(PointGoalEnv(), config, episode_length=10))(jax.random.PRNGKey(0), 0.25)
    np.testing.assert_array_equal(metrics["return"], metrics["success"])
    success = np.asarray(metrics["success"]).mean(axis=1)
    first, last = success[:5].mean(), success[-10:].mean()
    assert first < 0.35 and last >= 0.9, (first, last)
    ready = np.asarray(metrics["train/replay_size"])[:, 0] >= 160
    assert 0 < int(metrics["train/grad_steps"][-1, 0]) == 80 * ready.sum()


# ----------------------------------------------------------------------------- determinism, chunking


@functools.lru_cache(maxsize=None)
def tiny_trainer():
    return make_trainer(PointGoalEnv(), make_config("sac", **TINY), episode_length=TINY_LENGTH)


def test_same_seed_is_bit_identical_and_two_chunks_equal_one_run():
    """Two independently built trainers, same seed: 4 updates at once == 2 + 2 updates, bitwise
    (the replay buffer, target networks and optimiser states included)."""
    whole_trainer = make_trainer(PointGoalEnv(), make_config("sac", **TINY), episode_length=TINY_LENGTH)
    start = whole_trainer.init(jax.random.PRNGKey(3), 0.25)
    whole_state, whole = jax.jit(whole_trainer.run, static_argnums=1)(start, 4)
    trainer = tiny_trainer()
    run_2 = jax.jit(functools.partial(trainer.run, num_updates=2))
    state, first = run_2(trainer.init(jax.random.PRNGKey(3), 0.25))
    state, second = run_2(state)
    chunked = jax.tree_util.tree_map(lambda a, b: np.concatenate([a, b]), first, second)
    jax.tree_util.tree_map(np.testing.assert_array_equal, whole_state, state)
    jax.tree_util.tree_map(np.testing.assert_array_equal, whole, chunked)
    # the metrics contract: [num_updates, episodes_per_update], finite, episode metrics and train/* diagnostics
    assert {"return", "length", "success", "train/critic_loss", "train/actor_loss", "train/alpha",
            "train/grad_steps", "train/replay_size"} <= set(whole)
    for key, value in whole.items():
        assert value.shape == (4, 2) and np.all(np.isfinite(value)), key
    # the buffer holds every valid step; gradient steps start once it holds min_replay
    size = np.cumsum(np.asarray(whole["length"]).sum(axis=1))
    np.testing.assert_array_equal(whole["train/replay_size"][:, 0], size)
    per_update = gradient_steps_per_update(trainer.config, TINY_LENGTH)
    np.testing.assert_array_equal(whole["train/grad_steps"][:, 0], np.cumsum((size >= 15) * per_update))
    assert per_update == 5 and int(state.grad_steps) == whole["train/grad_steps"][-1, 0] > 0
    # the targets follow the Q networks by polyak steps: moved off their start, toward the Q networks, not onto them
    flat = lambda tree: np.concatenate([np.ravel(x) for x in jax.tree_util.tree_leaves(tree)])  # noqa: E731
    target, online, initial = flat(whole_state.target_q), flat(whole_state.params["q"]), flat(start.params["q"])
    np.testing.assert_array_equal(flat(start.target_q), initial)  # they start as copies
    assert 0 < np.linalg.norm(target - online) < np.linalg.norm(initial - online) and np.any(target != initial)
    # a different seed gives different numbers; sigma is ignored
    other, _ = run_2(trainer.init(jax.random.PRNGKey(4), 0.25))
    assert not np.array_equal(other.params["policy"]["params"]["torso"]["out"]["kernel"],
                              state.params["policy"]["params"]["torso"]["out"]["kernel"])
    jax.tree_util.tree_map(np.testing.assert_array_equal, trainer.init(jax.random.PRNGKey(3), 0.5).params,
                           trainer.init(jax.random.PRNGKey(3), 0.25).params)


# ----------------------------------------------------------------------------- the sweep engine

ENGINE_ALGO = (("batch_size", 16), ("hidden_sizes", (16,)), ("min_replay", 16))


def engine_specs(methods=("htron", "sac")):
    return [RunSpec(m, "goal", seeds=(0, 1), num_updates=4, chunk_updates=2,
                    env_overrides=(("backend", "c"), ("episode_length", 16)),
                    algo_overrides=ENGINE_ALGO if m == "sac" else ()) for m in methods]


def test_joint_program_and_resume_after_a_stop_equal_sac_alone(tmp_path):
    """run_sweep of SAC alone == SAC in a joint program with HTRON, stopped after one chunk and
    resumed from its checkpoint (4 updates in chunks of 2: metrics and params bit for bit)."""
    specs = engine_specs()
    alone = run_sweep(specs[1])
    with pytest.raises(SweepStopped):
        run_joint_sweep(specs, checkpoint_dir=str(tmp_path), stop_after_chunks=1)
    htron, sac = run_joint_sweep(specs, checkpoint_dir=str(tmp_path))
    assert sac.resumed_from == 2 and sac.env_steps == 2 * 16 * 2
    assert sac.metrics.keys() == alone.metrics.keys()
    for k in alone.metrics:
        assert np.array_equal(sac.metrics[k], alone.metrics[k]), k
    jax.tree_util.tree_map(np.testing.assert_array_equal, sac.params, alone.params)
    assert sac.metrics["return"].shape == (2, 1, 4, 1)
    assert sac.metrics["train/grad_steps"][0, 0, -1, 0] > 0  # it really learned in the engine


# ----------------------------------------------------------------------------- pieces against references


def test_replay_buffer_keeps_the_last_valid_rows_in_a_ring():
    """add() against a plain Python ring: only valid rows are written, oldest overwritten first."""
    capacity, rng = 7, np.random.default_rng(0)
    buffer = replay.init_buffer({"x": jnp.zeros(2), "i": jnp.zeros((), jnp.int32)}, capacity)
    ring, position, next_id = np.zeros((capacity, 2), np.float32), 0, 0
    for n in (3, 5, 4, 6):
        valid = (rng.random(n) < 0.6).astype(np.float32)
        ids = np.arange(next_id, next_id + n)
        next_id += n
        rows = {"x": np.stack([ids, -ids], 1).astype(np.float32), "i": ids.astype(np.int32)}
        buffer = replay.add(buffer, jax.tree_util.tree_map(jnp.asarray, rows), jnp.asarray(valid))
        for row in rows["x"][valid > 0]:
            ring[position % capacity] = row
            position += 1
        np.testing.assert_array_equal(buffer.data["x"], ring)
        assert int(buffer.size) == min(position, capacity) and int(buffer.position) == position % capacity
    drawn = replay.sample(buffer, jax.random.PRNGKey(0), 64)
    assert set(np.asarray(drawn["i"]).tolist()) <= set(np.asarray(buffer.data["i"]).tolist())
    with pytest.raises(ValueError, match="replay capacity 7 is smaller than one batch of 8 rows"):
        replay.add(buffer, {"x": jnp.zeros((8, 2)), "i": jnp.zeros(8, jnp.int32)}, jnp.ones(8))


def test_replay_rows_bootstrap_time_outs_not_terminals():
    """Step t's next obs is step t + 1's (the final state's at the end); discount 0 only at a terminal."""
    t, n = 3, 2
    obs = jnp.arange(t * n, dtype=jnp.float32).reshape(t, n, 1)
    done = jnp.array([[0, 0], [1, 0], [0, 1]], jnp.float32)  # episode 0: terminal at step 1
    truncated = jnp.array([[0, 0], [0, 0], [0, 1]], jnp.float32)  # episode 1: the time limit
    valid = jnp.array([[1, 1], [1, 1], [0, 1]], jnp.float32)
    zeros = jnp.zeros((t, n))
    transitions = Transition(obs, jnp.zeros((t, n, 2)), zeros + 1.0, done, truncated, valid, zeros, zeros, {})
    rows, flat_valid = replay_rows(transitions, jnp.array([[10.0], [11.0]]))
    np.testing.assert_array_equal(rows["next_obs"][:, 0], [2, 3, 4, 5, 10, 11])
    np.testing.assert_array_equal(rows["discount"], [1, 1, 0, 1, 1, 1])
    np.testing.assert_array_equal(flat_valid, [1, 1, 1, 1, 0, 1])


def test_squashed_gaussian_log_prob_matches_brax():
    from brax.training.distribution import NormalTanhDistribution

    rng = np.random.default_rng(1)
    loc, raw, u = (jnp.asarray(rng.normal(size=(16, 3)) * s, jnp.float32) for s in (1.0, 1.0, 4.0))
    ours = squashed_gaussian_log_prob(u, loc, jax.nn.softplus(raw) + 0.001)
    brax = NormalTanhDistribution(event_size=3).log_prob(jnp.concatenate([loc, raw], -1), u)
    np.testing.assert_allclose(ours, brax, rtol=1e-5, atol=1e-4)
    assert np.all(np.isfinite(squashed_gaussian_log_prob(jnp.full((1, 3), 30.0), jnp.zeros((1, 3)), jnp.ones((1, 3)))))


# ----------------------------------------------------------------------------- config


@pytest.mark.parametrize("fields, length, message", [
    (dict(tau=1.5), None, r"tau must be in \(0.0, 1.0\], got 1.5"),
    (dict(batch_size=0), None, "batch_size must be an integer >= 1, got 0"),
    (dict(min_replay=0), None, "min_replay must be an integer >= 1, got 0"),
    (dict(alpha_learning_rate=-1.0), None, "alpha_learning_rate must be a finite number > 0, got -1.0"),
    (dict(target_entropy_per_action_dim=float("nan")), None, "target_entropy_per_action_dim must be in"),
    (dict(distribution="cauchy"), None, r"distribution must be one of \['gaussian'\], got 'cauchy'"),
    (dict(activation="gelu"), None, r"activation must be one of \['relu', 'tanh'\], got 'gelu'"),
    (dict(replay_capacity=0), None, "replay_capacity must be an integer >= 1, got 0"),
    (dict(grad_steps_per_env_step=0.3), 5, r"grad_steps_per_env_step x env steps per update = 0.3 x 5 = 1.5 must be"),
    (dict(replay_capacity=4, min_replay=1, grad_steps_per_env_step=1.0), 5, "replay_capacity must hold one update's 5 env steps, got 4"),
    (dict(num_updates=3), 300, "min_replay=2000 is more than the replay buffer .900. or the run"),
])
def test_bad_config_values_name_the_field(fields, length, message):
    with pytest.raises(ValueError, match=message):
        make_config("sac", **fields).validate(length)


def test_defaults_are_brax_sac_as_a_user_calls_it():
    config = make_config("sac")
    assert (config.batch_size, config.learning_rate, config.gamma, config.min_replay, config.tau) == \
        (256, 3e-4, 0.99, 2000, 0.005)
    assert gradient_steps_per_update(config, 300) == 75  # 4 per 16 env steps (Brax: num_envs 16, 4 updates per step)
    assert config.episodes_per_update == 1 and config.hidden_sizes == (256, 256) and config.activation == "relu"


# ----------------------------------------------------------------------------- export


def test_numpy_export_of_sac_is_its_deterministic_projected_action(tmp_path):
    config = make_config("sac", **dict(TINY, action_bound=0.6))
    trainer = make_trainer(PointGoalEnv(), config, episode_length=TINY_LENGTH)
    policy_params = trainer.algorithm.policy_params(trainer.init(jax.random.PRNGKey(1), 0.25))
    obs = np.random.default_rng(1).normal(scale=3.0, size=(200, 2)).astype(np.float32)
    act = trainer.algorithm.make_policy(policy_params, deterministic=True)
    expected = np.asarray(project_inf_norm(act(jnp.asarray(obs), None), 0.6))
    assert 0.1 < np.mean(np.abs(expected) == np.float32(0.6)) < 0.9  # the projection is exercised
    exported = export_policy(trainer.algorithm, policy_params)
    assert exported.activation == config.activation and exported.squash
    np.testing.assert_allclose(exported.act(obs), expected, rtol=1e-5, atol=1e-5)
    exported.save(tmp_path / "sac.npz")
    np.testing.assert_array_equal(NumpyPolicy.load(tmp_path / "sac.npz").act(obs), exported.act(obs))
    with pytest.raises(ValueError, match="'gelu'"):
        NumpyPolicy(exported.layers, 0.6, activation="gelu")


def test_sac_state_carries_no_fixed_scale_and_its_stochastic_policy_is_its_training_sampler():
    config = make_config("sac", **TINY)
    trainer = make_trainer(PointGoalEnv(), config, episode_length=TINY_LENGTH)
    state = trainer.init(jax.random.PRNGKey(2), 0.25)
    assert not hasattr(state, "sigma")
    policy_params = trainer.algorithm.policy_params(state)
    obs, rng = jnp.ones((5, 2)), jax.random.PRNGKey(3)
    sampled = trainer.algorithm.make_policy(policy_params, deterministic=False)(obs, rng)
    np.testing.assert_array_equal(sampled, sample_action(trainer.policy_network, state.params["policy"], obs, rng)[0])
