"""The robot's low-level controller: a (v, omega) command -> the drive actuators' set-points.

Why a body-level drive (robot v2, envs/robot.py): the MJCF's `forward`, `lateral` and `yaw`
velocity servos act at the ground point under the chassis, in the chassis frame, with
traction-like force limits; the wheels are frictionless supports. Skid-steering through wheel
friction (robot v1) is a different robot in MJX and in MuJoCo C on every hill (contact sets and
stick-slip differ, and neither engine converges in dt); velocity servos on a rigid body are the
same robot in both.

Why a hold: a velocity servo at zero command is only damping, so on a slope it creeps at
(gravity along the slope) / kv. At a zero command the controller instead steers back to the
pose it latched when the command became zero (a P loop at the 10 Hz control rate on top of the
servos), as a real robot's brake or position hold does.
"""

from __future__ import annotations

import jax.numpy as jnp

from envs.geometry import roll_pitch_yaw, wrap_angle

HOLD_GAIN = 5.0  # 1/s: set-point per metre (and per radian) of error from the latched pose
HOLD_MAX_SPEED = 0.5  # m/s and rad/s: the hold never commands more than this
STILL = 1e-4  # |v| (m/s) and |omega| (rad/s) below this count as a zero command


def fresh_hold():
    """Per-episode hold state: nothing latched yet (latched on the first zero-command step)."""
    return {"holding": jnp.zeros(()), "hold_pose": jnp.zeros((3,))}


def pose_xy_yaw(qpos):
    return jnp.stack([qpos[0], qpos[1], roll_pitch_yaw(qpos[3:7])[2]])


def moving_setpoints(v, omega):
    """(forward, lateral, yaw) set-points of a moving command: no lateral slip wanted."""
    return jnp.stack([v, jnp.zeros_like(v), omega])


def setpoints(v, omega, qpos, holding, hold_pose):
    """(forward, lateral, yaw) servo set-points and the next (holding, hold_pose).

    A moving command passes through (moving_setpoints). A zero command latches
    the current pose if it was not holding yet and steers back to the latched pose."""
    still = (jnp.abs(v) < STILL) & (jnp.abs(omega) < STILL)
    pose = pose_xy_yaw(qpos)
    anchor = jnp.where(holding > 0, hold_pose, pose)
    dx, dy = anchor[0] - pose[0], anchor[1] - pose[1]
    c, s = jnp.cos(pose[2]), jnp.sin(pose[2])
    error = jnp.stack([c * dx + s * dy, -s * dx + c * dy, wrap_angle(anchor[2] - pose[2])])
    hold = jnp.clip(HOLD_GAIN * error, -HOLD_MAX_SPEED, HOLD_MAX_SPEED)
    ctrl = jnp.where(still, hold, moving_setpoints(v, omega))
    return ctrl, {"holding": still.astype(jnp.float32), "hold_pose": jnp.where(still, anchor, pose)}

