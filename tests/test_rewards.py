"""Each reward term against hand-computed values (Eqs. 3-5), and the termination rules."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from env_helpers import GRID, env_on

from envs.config import NavConfig
from envs.nav_env import reward_terms


def terms(scenario="goal", d=20.0, d0=20.0, alpha=0.0, min_scan=5.0, roll=0.0, pitch=0.0, **cfg):
    c = NavConfig(scenario=scenario, **cfg).validate()
    out = reward_terms(c, jnp.float32(d), jnp.float32(d0), jnp.float32(alpha), jnp.float32(min_scan),
                       jnp.float32(roll), jnp.float32(pitch))
    return {k: float(v) for k, v in out.items()}


def test_heading_indicator():
    assert terms(alpha=0.0)["heading"] == 1.0
    assert terms(alpha=math.pi / 4 - 1e-3)["heading"] == 1.0
    assert terms(alpha=-(math.pi / 4 - 1e-3))["heading"] == 1.0
    assert terms(alpha=math.pi / 4 + 1e-3)["heading"] == 0.0
    assert terms(alpha=-3.0)["heading"] == 0.0


def test_distance_bumps():
    beta, sigma, d0 = 10.0, 0.05, 20.0
    assert abs(terms(d=0.0)["dist"] - beta) < 1e-4  # at the goal: beta_g
    assert abs(terms(d=d0 / 2)["dist"] - beta / 2) < 1e-4  # halfway: beta_g / 2
    assert terms(d=d0 * 0.75)["dist"] < 1e-4  # elsewhere: ~zero (5 sigma from either bump)
    assert terms(d=d0)["dist"] < 1e-6
    # Gaussian shape: one sigma (in units of d0) from the goal gives beta * exp(-1/2).
    assert abs(terms(d=sigma * d0)["dist"] - beta * math.exp(-0.5)) < 1e-4
    assert abs(terms(d=d0 / 2 + sigma * d0)["dist"] - beta / 2 * math.exp(-0.5)) < 1e-4
    assert abs(terms(d=0.0, beta_goal=3.0)["dist"] - 3.0) < 1e-5


def test_distance_bumps_in_metres():
    """sigma_goal_units='m': the bumps' width is in metres, whatever d0."""
    beta, sigma = 10.0, 0.1
    for d0 in (5.0, 40.0):
        assert abs(terms(d=sigma, d0=d0, sigma_goal=sigma, sigma_goal_units="m")["dist"] - beta * math.exp(-0.5)) < 1e-4
        assert abs(terms(d=d0 / 2 - sigma, d0=d0, sigma_goal=sigma, sigma_goal_units="m")["dist"]
                   - beta / 2 * math.exp(-0.5)) < 1e-4
    with pytest.raises(ValueError, match="sigma_goal_units must be 'd0' or 'm', got 'cm'"):
        NavConfig(sigma_goal_units="cm").validate()


def test_goal_distance_observation_raw_or_normalised(tmp_path):
    flat = np.zeros((GRID, GRID))
    raw = env_on(tmp_path, flat, name="htron_goal", goal_xy=(2.0, 5.0))
    scaled = env_on(tmp_path, flat, name="htron_goal", goal_xy=(2.0, 5.0), goal_distance_obs="d0")
    d0 = math.hypot(12.0, 5.0)  # start (-10, 0)
    assert abs(float(raw.reset(jax.random.PRNGKey(0)).obs[0]) - d0) < 1e-4
    assert abs(float(scaled.reset(jax.random.PRNGKey(0)).obs[0]) - 1.0) < 1e-6


def test_collision_penalty():
    assert terms("obstacles", min_scan=0.59)["obs"] == -100.0
    assert terms("obstacles", min_scan=0.61)["obs"] == 0.0
    assert "obs" not in terms("goal")


def test_stability_penalty():
    edge = math.pi / 4
    assert terms("terrain", roll=edge + 1e-3)["stable"] == -5.0
    assert terms("terrain", pitch=-(edge + 1e-3))["stable"] == -5.0
    assert terms("terrain", roll=edge - 1e-3, pitch=-(edge - 1e-3))["stable"] == 0.0
    assert "stable" not in terms("goal")


def run(env, action, steps, state=None):
    """`steps` steps at a constant action from `state` (default: the reset, inside the jit)."""

    def body(s, _):
        s = env.step(s, jnp.asarray(action, jnp.float32))
        return s, s

    if state is None:
        return jax.jit(lambda rng: jax.lax.scan(body, env.reset(rng), None, steps))(jax.random.PRNGKey(0))
    return jax.jit(lambda s: jax.lax.scan(body, s, None, steps))(state)


def wall_ahead(env, wall_x):
    """The reset state of `env` with no trees and one wall across the path at x = wall_x."""
    state = jax.jit(env.reset)(jax.random.PRNGKey(0))  # an op-by-op reset is slower than its compile
    wall = {"wall_a": jnp.array([[wall_x, -3.0]]), "wall_b": jnp.array([[wall_x, 3.0]])}
    obst = dict(state.info["obstacles"], **{k: jnp.concatenate([v[:0], wall[k]]) for k, v in wall.items()})
    obst["tree_xy"] = jnp.full_like(obst["tree_xy"], 1e4)
    return state.replace(info=dict(state.info, obstacles=obst))


def test_collision_ends_the_episode(tmp_path):
    env = env_on(tmp_path, np.zeros((GRID, GRID)), name="htron_obstacles", n_beams=72, episode_length=100)
    # A wall 3 m ahead of the robot (start (-10, 0), facing +x).
    _, traj = run(env, [1.0, 0.0], 60, wall_ahead(env, -7.0))
    done = np.asarray(traj.done)
    first = int(np.argmax(done))
    assert done[first] == 1 and 15 <= first <= 40, first  # ~2.4 m at 1 m/s
    assert float(traj.metrics["reward/obs"][first]) == -100.0
    assert float(traj.metrics["collisions"][first]) == 1.0
    assert float(traj.metrics["success"][first]) == 0.0
    x_at_hit = float(traj.pipeline_state.qpos[first, 0])
    assert -7.0 - 0.6 - 0.15 <= x_at_hit <= -7.0 - 0.6 + 0.1


def test_a_crash_after_reaching_the_goal_voids_the_success(tmp_path):
    """Goal 4 m ahead (reached ~3 m in, within its 1 m radius), a wall 7 m ahead: success +1 on
    reaching the goal, -1 on the later collision, so the episode's success sums to 0 while
    reached_goal stays 1 (the success_loss path of the env's step)."""
    env = env_on(tmp_path, np.zeros((GRID, GRID)), name="htron_obstacles", n_beams=72, episode_length=100,
                 goal_xy=(-6.0, 0.0))
    _, traj = run(env, [1.0, 0.0], 80, wall_ahead(env, -3.0))
    success = np.asarray(traj.metrics["success"])
    reach, hit = int(np.argmax(np.asarray(traj.metrics["reached_goal"]))), int(np.argmax(np.asarray(traj.done)))
    assert 0 < reach < hit, (reach, hit)
    assert success[reach] == 1.0 and success[hit] == -1.0 and float(traj.metrics["collisions"][hit]) == 1.0
    assert success.sum() == 0.0 and np.asarray(traj.metrics["reached_goal"]).sum() == 1.0
    assert float(traj.info["counted_success"][hit - 1]) == 1.0


def test_reaching_goal_success_and_end_at_goal_flag(tmp_path):
    flat = np.zeros((GRID, GRID))
    keep_going = env_on(tmp_path, flat, name="htron_goal", goal_xy=(-4.0, 0.0), episode_length=100)
    _, traj = run(keep_going, [1.0, 0.0], 100)
    reached = np.asarray(traj.metrics["reached_goal"])  # per-step event: 1 on the first-reach step
    first = int(np.argmax(reached))
    assert reached.sum() == 1.0 and np.asarray(traj.done)[:99].max() == 0.0  # runs on past the goal
    steps = np.asarray(traj.metrics["steps_to_goal"])
    assert steps.sum() == first + 1 and steps[first] == first + 1  # the step count at first arrival
    assert 45 <= first + 1 <= 65  # 5 m (6 m minus the 1 m goal radius) at ~1 m/s, 0.1 s steps
    assert np.asarray(traj.metrics["success"]).sum() == 1.0
    halfway = np.asarray(traj.metrics["reached_halfway"])  # d0 = 6 m: d_goal <= 3 m after ~3 m
    assert halfway.sum() == 1.0 and 20 <= int(np.argmax(halfway)) + 1 <= 40
    progress = np.asarray(traj.metrics["goal_progress"]).sum()
    d_final = np.linalg.norm(np.asarray(traj.pipeline_state.qpos[-1, :2]) - np.array([-4.0, 0.0]))
    np.testing.assert_allclose(progress, 6.0 - d_final, atol=1e-3)
    stop = env_on(tmp_path, flat, name="htron_goal", goal_xy=(-4.0, 0.0), episode_length=100, end_at_goal=True)
    _, traj2 = run(stop, [1.0, 0.0], 100)
    assert int(np.argmax(np.asarray(traj2.done))) == first


def test_leaving_the_map_ends_the_episode_as_a_terminal_under_brax(tmp_path):
    """Off-map is a terminal: under brax's training.wrap its `truncation` is 0, with a wrapper
    time limit far away and with one that falls on the very same step."""
    from brax.envs.wrappers import training as brax_training

    env = env_on(tmp_path, np.zeros((GRID, GRID)), name="htron_goal", start_xy=(14.0, 0.0), goal_xy=(0.0, 5.0),
                 episode_length=100)
    _, traj = run(env, [1.0, 0.0], 100)
    done = np.asarray(traj.done)
    end = int(np.argmax(done))
    assert done.max() == 1 and float(traj.pipeline_state.qpos[end, 0]) > 17.9
    assert float(traj.metrics["flips"][end]) == 0.0 and float(traj.metrics["physics_error"][end]) == 0.0  # off-map itself
    for length in (100, end + 1):
        wrapped = brax_training.wrap(env, episode_length=length, action_repeat=1)

        def body(s, _):
            s = wrapped.step(s, jnp.array([[1.0, 0.0]]))
            return s, s

        states = jax.jit(lambda s: jax.lax.scan(body, s, None, end + 1)[1])(
            wrapped.reset(jax.random.PRNGKey(0)[None]))
        np.testing.assert_array_equal(np.asarray(states.done)[:, 0], done[: end + 1], err_msg=str(length))
        np.testing.assert_array_equal(np.asarray(states.info["truncation"])[:, 0], 0.0, err_msg=str(length))


def test_elevation_cost_is_norm_of_vertical_motion(tmp_path):
    x = np.linspace(-20, 20, GRID)
    heights = np.repeat((0.5 + 0.5 * np.sin(x / 2.0))[None, :], GRID, axis=0)
    env = env_on(tmp_path, heights, name="htron_goal", episode_length=50)
    _, traj = run(env, [1.0, 0.0], 50)
    z = np.concatenate([[float(env.reset(jax.random.PRNGKey(0)).pipeline_state.qpos[2])],
                        np.asarray(traj.pipeline_state.qpos[:, 2])])
    cost = np.asarray(traj.metrics["elevation_cost"]).sum()  # per-step increments of ||dz||
    np.testing.assert_allclose(cost, np.linalg.norm(np.diff(z)), rtol=1e-3)
    assert cost > 0.05


@pytest.mark.parametrize("signed", [True, False])
def test_alpha_goal_sign_convention(tmp_path, signed):
    # Goal straight to the robot's left (+y while facing +x): alpha = +pi/2 (or |.| unsigned).
    env = env_on(tmp_path, np.zeros((GRID, GRID)), name="htron_goal", goal_xy=(-10.0, 10.0), signed_alpha=signed)
    obs = np.asarray(env.reset(jax.random.PRNGKey(0)).obs)
    assert abs(obs[0] - 10.0) < 0.05 and abs(obs[1] - math.pi / 2) < 0.02
    env_r = env_on(tmp_path, np.zeros((GRID, GRID)), name="htron_goal", goal_xy=(-10.0, -10.0), signed_alpha=signed)
    obs_r = np.asarray(env_r.reset(jax.random.PRNGKey(0)).obs)
    assert abs(obs_r[1] - (-math.pi / 2 if signed else math.pi / 2)) < 0.02
