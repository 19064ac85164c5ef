"""Robot physics (robot v2, envs/robot.py): flat-ground tracking, climbing and tipping on ramps, parking on a
slope, MJX vs C agreement on the scenes' hills, and the drive controller and resting pose in
closed form. The full benchmark is `make bench-physics`; the long agreement suite is `slow`."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
from env_helpers import GRID, SEQUENCE, env_on, ramp
from envs import drive, layout, robot
from envs.geometry import quat_from_roll_pitch_yaw, roll_pitch_yaw
from experiments.bench import physics_checks as pc



def run(env, segments_per_row, keys=(0,)):
    """qpos (rows, T + 1, nq) and physics-error steps for command sequences from reset(PRNGKey(k))."""
    acts = np.stack([np.asarray(pc.command_actions(env, segs)) for segs in segments_per_row])
    kk = np.stack([np.asarray(jax.random.PRNGKey(k)) for k in keys])
    q, err = pc.make_rollout(env)(np.repeat(kk, len(acts), 0), np.tile(acts, (len(keys), 1, 1)))
    return np.asarray(q), np.asarray(err)


def test_flat_ground_tracking_within_the_issue_bounds(tmp_path):
    """Steady state (after 3 s): speed within 5 % and yaw rate within 15 % of the command."""
    env = env_on(tmp_path, np.zeros((GRID, GRID)), name="htron_goal", episode_length=200)
    cmds = [(1.0, 0.0), (0.5, 0.0), (0.0, 0.8), (0.5, 0.5), (0.3, -0.8)]
    q, err = run(env, [[(v, w, 9.0)] for v, w in cmds])
    assert not err.any()
    steady = q[:, 30:]
    n = steady.shape[1] - 1
    speed = pc.path_length(steady) / (env.dt * n)
    yaw = pc.yaw_of(steady)
    rate = (yaw[:, -1] - yaw[:, 0]) / (env.dt * n)
    for (v, w), s, r in zip(cmds, speed, rate):
        assert abs(s - v) <= 0.05 * v + 0.01, (v, s)
        assert abs(r - w) <= 0.15 * abs(w) + 0.01, (w, r)


def test_climbs_35_degrees(tmp_path):
    env = env_on(tmp_path, ramp(35.0), episode_length=200)
    q, err = run(env, [[(1.0, 0.0, 15.0)]])
    assert not err.any() and pc.tilt_deg(q[0]).max() < np.degrees(env.config.flip_angle)
    assert q[0, -1, 2] > 3.0, "must get well up the 35 deg ramp"


def test_tips_driving_at_40_degrees(tmp_path):
    env = env_on(tmp_path, ramp(40.0), episode_length=200)
    _, (qpos, flips, done) = pc.drive(env, 1.0, 0.0, 120)
    assert np.max(np.asarray(flips)) == 1 and np.max(np.asarray(done)) == 1


def test_tips_standing_sideways_on_50_degrees(tmp_path):
    env = env_on(tmp_path, ramp(50.0, start_x=-1.0, axis="y"), episode_length=100, start_xy=(-10.0, 0.0))
    _, (_, flips, _) = pc.drive(env, 0.0, 0.0, 60)
    assert np.max(np.asarray(flips)) == 1


@pytest.mark.parametrize("backend,yaw", [("c", 0.0), ("c", np.pi / 2), pytest.param("mjx", 0.0, marks=pytest.mark.slow),
                                         pytest.param("mjx", np.pi / 2, marks=pytest.mark.slow)],
                         ids=["c-facing_up", "c-sideways", "mjx-facing_up", "mjx-sideways"])
def test_parked_robot_holds_on_25_degrees(tmp_path, backend, yaw):
    """rest_action() for 12 s on a 25 deg ramp: at most 2 cm of creep from 2 s to 12 s, and it
    must be resting on the ramp (not at its foot)."""
    env = env_on(tmp_path, ramp(25.0, start_x=-14.0), episode_length=200, start_yaw=yaw, backend=backend)
    q, err = run(env, [[(0.0, 0.0, 12.0)]])
    assert not err.any() and pc.tilt_deg(q[0]).max() < 30.0
    assert q[0, 20, 2] > 1.5
    assert pc.creep(q, 20)[0] <= 0.02


def test_extreme_nan_and_inf_actions_neither_nan_nor_sink(tmp_path):
    env = env_on(tmp_path, ramp(20.0), episode_length=200)
    bad = np.array([[1e6, -1e6], [np.nan, np.nan], [np.inf, -np.inf], [-np.inf, np.nan]], np.float32)
    acts = np.stack([np.tile(b, (50, 1)) for b in bad])
    q, err = pc.make_rollout(env)(np.stack([np.asarray(jax.random.PRNGKey(0))] * len(bad)), acts)
    q = np.asarray(q)
    assert np.isfinite(q).all() and not np.asarray(err).any()
    assert q[..., 2].min() > 0.5 * (robot.WHEEL_RADIUS + robot.CHASSIS_Z)


def _agreement(name, keys, preset="literal"):
    q = {b: run(envs.make(name, preset=preset, backend=b, episode_length=1000), [SEQUENCE], keys)[0]
         for b in ("c", "mjx")}
    return pc.end_point_gap(q["mjx"], q["c"]), pc.yaw_change_gap_pct(q["mjx"], q["c"]), q


@pytest.mark.slow
@pytest.mark.parametrize("name", ["htron_goal", "htron_obstacles", "htron_terrain"])
def test_mjx_and_c_agree_on_every_scene(name):
    """Point 1 in full: default start and 4 calibrated layouts per scene (the goal scene's default
    start is also the fast check, tests/test_mjx_goal.py)."""
    gap, yaw_gap, _ = _agreement(name, [0])
    gap2, yaw_gap2, _ = _agreement(name, [1, 2, 3, 4], preset="calibrated")
    assert np.all(np.concatenate([gap, gap2]) <= 0.15) and np.all(np.concatenate([yaw_gap, yaw_gap2]) <= 5.0)


# ---- the drive controller and the resting pose, in closed form ---------------------------
def _qpos(x, y, yaw):
    return jnp.concatenate([jnp.array([x, y, 0.3]), quat_from_roll_pitch_yaw(0.0, 0.0, yaw)])


def test_moving_command_passes_through_with_zero_lateral_setpoint():
    ctrl, hold = drive.setpoints(jnp.asarray(0.7), jnp.asarray(-0.2), _qpos(1.0, 2.0, 0.5), 1.0, jnp.zeros(3))
    np.testing.assert_allclose(np.asarray(ctrl), [0.7, 0.0, -0.2])
    assert float(hold["holding"]) == 0.0


def test_zero_command_latches_the_pose_then_steers_back_in_the_body_frame():
    zero = jnp.asarray(0.0)
    ctrl, hold = drive.setpoints(zero, zero, _qpos(1.0, 2.0, np.pi / 2), 0.0, jnp.zeros(3))
    np.testing.assert_allclose(np.asarray(ctrl), 0.0, atol=1e-6)  # just latched: no error yet
    np.testing.assert_allclose(np.asarray(hold["hold_pose"]), [1.0, 2.0, np.pi / 2], atol=1e-6)
    # Pushed 0.04 m along +x (the robot's right side when facing +y) and turned by +0.02 rad:
    ctrl, hold2 = drive.setpoints(zero, zero, _qpos(1.04, 2.0, np.pi / 2 + 0.02), hold["holding"], hold["hold_pose"])
    g, yaw = drive.HOLD_GAIN, np.pi / 2 + 0.02
    body = [np.cos(yaw) * -0.04, -np.sin(yaw) * -0.04]  # world error (-0.04, 0) in the robot frame
    np.testing.assert_allclose(np.asarray(ctrl), [g * body[0], g * body[1], -g * 0.02], atol=1e-5)
    assert float(ctrl[1]) == pytest.approx(g * 0.04, rel=1e-3)  # mostly sideways: back to its left
    np.testing.assert_allclose(np.asarray(hold2["hold_pose"]), np.asarray(hold["hold_pose"]))


def test_hold_setpoints_are_clipped_and_the_yaw_error_wrapped():
    zero = jnp.asarray(0.0)
    anchor = jnp.array([0.0, 0.0, np.pi - 0.01])
    ctrl, _ = drive.setpoints(zero, zero, _qpos(-5.0, 0.0, -np.pi + 0.01), 1.0, anchor)
    assert float(ctrl[0]) == pytest.approx(-drive.HOLD_MAX_SPEED)  # the anchor 5 m behind it: clipped
    assert float(ctrl[2]) == pytest.approx(-drive.HOLD_GAIN * 0.02, abs=1e-4)  # -0.02 rad, not 2 pi - 0.02


def test_resting_pose_on_a_planar_ramp():
    """On z = tan(20 deg) x, facing +x: pitched nose-up by 20 deg, level in roll, and the lowest
    wheel point 2 cm above the plane."""
    grid, half = 64, 10.0
    x = np.linspace(-half, half, grid)
    heights = jnp.asarray(np.repeat((np.tan(np.radians(20.0)) * (x + half))[None, :], grid, 0), jnp.float32)
    q = layout.resting_pose(heights, half, half, jnp.array([1.0, -2.0]), jnp.asarray(0.0))
    roll, pitch, yaw = (float(a) for a in roll_pitch_yaw(q[3:]))
    assert pitch == pytest.approx(-np.radians(20.0), abs=1e-4) and roll == pytest.approx(0.0, abs=1e-4)
    assert yaw == pytest.approx(0.0, abs=1e-5)
    # Each wheel centre is WHEEL_RADIUS + (~2 cm) from the ramp's plane along its normal: no
    # wheel buried, none dropped from high.
    axle = np.array([[robot.WHEELBASE / 2, 0, -robot.CHASSIS_Z], [-robot.WHEELBASE / 2, 0, -robot.CHASSIS_Z]])
    c, s = np.cos(-np.radians(20.0)), np.sin(-np.radians(20.0))
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    centres = np.asarray(q[:3]) + axle @ rot.T
    normal_gap = (centres[:, 2] - np.tan(np.radians(20.0)) * (centres[:, 0] + half)) * np.cos(np.radians(20.0))
    assert np.all(normal_gap - robot.WHEEL_RADIUS > 0.01) and np.all(normal_gap - robot.WHEEL_RADIUS < 0.03), normal_gap
