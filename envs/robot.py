"""Husky-class skid-steer robot on a heightfield, as MJCF.

Why the odd choices (measured on a prototype, see README "Physics"):
- Wheels are *capsules*: MJX's JAX backend has no cylinder-heightfield pair, and its
  sphere-heightfield contact produced false 0.5 m deep contacts on slopes >= 35 deg.
- The chassis does not collide. Obstacles are analytic shapes seen by the lidar and the
  episode ends on collision or tilt, so no chassis contact is ever needed.
- dt 0.02 x 5 substeps (control period 0.1 s, paper), Newton with 4 iterations / 4 line
  search steps, implicitfast: the cheapest settings that were stable (1 iteration gave NaN,
  dt 0.05 with 2 iterations gave false tip-overs).
- Wheel armature 0.5 and an effective track ~2x the geometric one in the (v, omega) -> wheel
  mapping (Husky's own controller uses ~1.9x) make skid-steer turning follow the command.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

# Clearpath Husky A200 dimensions (datasheet): 990 x 670 mm footprint, 50 kg, 330 mm wheels.
CHASSIS_HALF_SIZE = (0.495, 0.335, 0.12)
CHASSIS_MASS = 42.0
WHEEL_MASS = 2.0
WHEEL_RADIUS = 0.165
WHEEL_HALF_WIDTH = 0.05
WHEELBASE = 0.512  # front-rear axle distance
TRACK = 0.5708  # left-right wheel distance
CHASSIS_Z = 0.10  # chassis centre above the axle plane
WHEEL_ARMATURE = 0.5
WHEEL_KV = 25.0  # velocity-servo gain, N m s / rad
WHEEL_MAX_TORQUE = 25.0  # N m per wheel
TIMESTEP = 0.02
SUBSTEPS = 5  # control period 0.1 s
SOLVER_ITERATIONS = 4
LS_ITERATIONS = 4
MAX_CONTACT_POINTS = 8
WHEEL_NAMES = ("front_left", "rear_left", "front_right", "rear_right")


@dataclasses.dataclass(frozen=True)
class HfieldSpec:
    """Static heightfield geometry: grid size and metric extent are compile-time in MJX."""

    nrow: int
    ncol: int
    half_x: float  # metres: the field spans [-half_x, half_x]
    half_y: float
    z_scale: float  # metres: normalised data in [0, 1] maps to [0, z_scale]
    base: float = 1.0  # thickness below zero, only matters for rendering


def robot_xml(hfield: HfieldSpec) -> str:
    """The MJCF string; heights are written into `model.hfield_data` afterwards."""
    hx, hy, hz = CHASSIS_HALF_SIZE
    wheels = []
    for name in WHEEL_NAMES:
        x = WHEELBASE / 2 if name.startswith("front") else -WHEELBASE / 2
        y = TRACK / 2 if name.endswith("left") else -TRACK / 2
        wheels.append(
            f"""
      <body name="{name}" pos="{x} {y} {-CHASSIS_Z}">
        <joint name="{name}" type="hinge" axis="0 1 0" armature="{WHEEL_ARMATURE}" damping="0.1"/>
        <geom name="{name}" type="capsule" size="{WHEEL_RADIUS} {WHEEL_HALF_WIDTH}"
              zaxis="0 1 0" mass="{WHEEL_MASS}" friction="1.0 0.01 0.001" condim="3"
              contype="1" conaffinity="0" rgba="0.1 0.1 0.1 1"/>
      </body>"""
        )
    actuators = "\n".join(
        f'    <velocity name="{n}" joint="{n}" kv="{WHEEL_KV}" forcelimited="true" '
        f'forcerange="{-WHEEL_MAX_TORQUE} {WHEEL_MAX_TORQUE}"/>'
        for n in WHEEL_NAMES
    )
    return f"""
<mujoco model="husky_skid_steer">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{TIMESTEP}" iterations="{SOLVER_ITERATIONS}" ls_iterations="{LS_ITERATIONS}"
          solver="Newton" integrator="implicitfast" cone="pyramidal">
    <flag eulerdamp="disable"/>
  </option>
  <custom>
    <numeric name="max_contact_points" data="{MAX_CONTACT_POINTS}"/>
  </custom>
  <asset>
    <hfield name="terrain" nrow="{hfield.nrow}" ncol="{hfield.ncol}"
            size="{hfield.half_x} {hfield.half_y} {hfield.z_scale} {hfield.base}"/>
    <material name="ground" rgba="0.45 0.55 0.35 1"/>
    <material name="body" rgba="0.9 0.75 0.1 1"/>
  </asset>
  <worldbody>
    <light pos="0 0 40" dir="0 0 -1" directional="true"/>
    <geom name="terrain" type="hfield" hfield="terrain" material="ground"
          contype="0" conaffinity="1" friction="1.0 0.01 0.001" condim="3"/>
    <body name="chassis" pos="0 0 1">
      <freejoint name="root"/>
      <geom name="chassis" type="box" size="{hx} {hy} {hz}" mass="{CHASSIS_MASS}"
            contype="0" conaffinity="0" material="body"/>
      <site name="lidar" pos="0.2 0 {hz + 0.2}" size="0.05"/>{''.join(wheels)}
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>
</mujoco>
"""


def build_model(hfield: HfieldSpec, heights: np.ndarray) -> mujoco.MjModel:
    """Compile the robot on a terrain. `heights` is (nrow, ncol) metres, row = y, col = x."""
    heights = np.asarray(heights, dtype=np.float64)
    if heights.shape != (hfield.nrow, hfield.ncol):
        raise ValueError(f"heights shape {heights.shape} != hfield grid {(hfield.nrow, hfield.ncol)}")
    model = mujoco.MjModel.from_xml_string(robot_xml(hfield))
    model.hfield_data[:] = normalised_heights(heights, hfield.z_scale).ravel()
    return model


def normalised_heights(heights: np.ndarray, z_scale: float) -> np.ndarray:
    """MuJoCo stores heightfields as data in [0, 1] times size[2]."""
    return np.clip(np.asarray(heights) / z_scale, 0.0, 1.0).astype(np.float32)


def normalised_heights_jnp(heights, z_scale: float):
    """Traced version of `normalised_heights` for per-episode terrain under MJX."""
    import jax.numpy as jnp

    return jnp.clip(heights / z_scale, 0.0, 1.0).ravel()
