"""Robot v1: wheel friction, the model robot v2 (envs/robot.py) replaced, kept as a candidate of
`make bench-physics` only: skid-steering through wheel friction. Four hinged capsule wheels (armature 0.5) driven by velocity servos
(kv 25 N m s/rad, 25 N m), condim-3 friction 1.0 against the terrain, and the (v, omega) ->
wheel-speed map with an effective track 3x the geometric one. The benchmark runs it beside
robot v2 so that the cost (point 5) and robot v1's MJX/C disagreement are measured in one run.
"""

from __future__ import annotations

import jax.numpy as jnp

from envs import robot

WHEEL_ARMATURE = 0.5
WHEEL_KV = 25.0
WHEEL_MAX_TORQUE = 25.0
TRACK_FACTOR = 3.0


def wheel_xml(hfield: robot.HfieldSpec) -> str:
    wheels = "".join(
        f"""
      <body name="{n}" pos="{x} {y} {z}">
        <joint name="{n}" type="hinge" axis="0 1 0" armature="{WHEEL_ARMATURE}" damping="0.1"/>
        <geom name="{n}" type="capsule" size="{robot.WHEEL_RADIUS} {robot.WHEEL_HALF_WIDTH}"
              zaxis="0 1 0" mass="{robot.WHEEL_MASS}" friction="1.0 0.01 0.001" condim="3"
              contype="1" conaffinity="0" rgba="0.1 0.1 0.1 1"/>
      </body>"""
        for n in robot.WHEEL_NAMES for x, y, z in [robot.wheel_position(n)])
    actuators = "\n".join(
        f'    <velocity name="{n}" joint="{n}" kv="{WHEEL_KV}" forcelimited="true" '
        f'forcerange="{-WHEEL_MAX_TORQUE} {WHEEL_MAX_TORQUE}"/>' for n in robot.WHEEL_NAMES)
    return robot.mjcf(hfield, wheels, actuators, ground_condim=3)


def wheel_setpoints(v, omega, qpos, holding, hold_pose):
    """Skid-steer kinematics, no hold: (v, omega) -> wheel speeds (FL, RL, FR, RR)."""
    half_track = TRACK_FACTOR * robot.TRACK / 2
    left, right = (v - omega * half_track) / robot.WHEEL_RADIUS, (v + omega * half_track) / robot.WHEEL_RADIUS
    return jnp.stack([left, left, right, right]), {"holding": holding, "hold_pose": hold_pose}
