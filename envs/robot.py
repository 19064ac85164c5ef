"""Robot v2: body-level drive. A Husky-class skid-steer robot on a heightfield, as MJCF.

The robot models (CHANGELOG.md has their history):
- robot v1: wheel friction. Four wheels skid-steer through their friction against the ground
  (experiments/bench/physics_legacy.py keeps it as a `make bench-physics` candidate only). MJX
  and MuJoCo C made it two different robots on hills, unconverged in dt, with chattering wheels
  (results/physics/physics.json, `legacy_wheels`: end points 1.07 m and yaw change 22 % apart).
- robot v2: body-level drive, this module. Three velocity servos act at the ground point under
  the chassis in the chassis frame (forward, lateral with set-point 0, yaw rate), with force
  limits standing in for traction; the wheels are frictionless capsule supports (condim 1)
  fixed to the chassis. In results/physics/physics.json (`current`) the engines' end points
  are 0.12 m and their yaw changes 5.6 % apart, within 7.0 % (C) and 9.2 % (MJX) of a dt
  0.002 reference.

Why its settings (measured with `make bench-physics`):
- DRIVE_MAX_FORCE 330 N (0.67 m g, the motors): climbs 35 deg, cannot wheelie from rest on
  25 deg. LATERAL_MAX_FORCE 490 N (tyre grip, friction 1.0): standing sideways on a slope it
  tips before it slides, as a rubber-tyred robot does.
- CHASSIS_COM_Z: the chassis box (42 of the 50 kg) sits 6 cm above the body origin, putting the
  centre of mass 0.30 m above the ground: the robot tips backwards beyond
  ~40.6 deg and sideways beyond ~43.7 deg, as the paper's terrain scenario needs.
- Kv 2000 N s/m (yaw 200 N m s/rad): a 25 ms time constant; much stiffer servos saturate
  every step and the engines part ways again (measured at 3e5). Parking is `envs/drive.py`'s
  position hold, not a stiffer servo.
- Wheels are *capsules*: MJX has no cylinder-heightfield pair, and its sphere-heightfield
  contact produced false 0.5 m deep contacts on slopes >= 35 deg.
- The chassis does not collide: obstacles are analytic shapes seen by the lidar and the
  episode ends on collision or tilt.
- dt 0.02 x 5 substeps (control period 0.1 s, paper), Newton 4 / 4 line-search iterations,
  implicitfast.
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
CHASSIS_COM_Z = 0.06  # chassis box (and its mass) above the body origin
DRIVE_KV = 2000.0  # forward and lateral servo gain, N s / m
DRIVE_KV_YAW = 200.0  # yaw-rate servo gain, N m s / rad
DRIVE_MAX_FORCE = 330.0  # N, forward (the motors' limit)
LATERAL_MAX_FORCE = 490.0  # N, sideways (tyre grip, friction 1.0 x m g)
DRIVE_MAX_TORQUE = 100.0  # N m about the chassis z axis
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


def mjcf(hfield: HfieldSpec, chassis_children: str, actuators: str, ground_condim: int = 1) -> str:
    """The model around the chassis: options, terrain, the chassis body with its lidar and drive
    sites; `chassis_children` (the wheels) and `actuators` are MJCF fragments."""
    hx, hy, hz = CHASSIS_HALF_SIZE
    friction = ' friction="1.0 0.01 0.001"' if ground_condim > 1 else ""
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
          contype="0" conaffinity="1"{friction} condim="{ground_condim}"/>
    <body name="chassis" pos="0 0 1">
      <freejoint name="root"/>
      <geom name="chassis" type="box" size="{hx} {hy} {hz}" mass="{CHASSIS_MASS}" pos="0 0 {CHASSIS_COM_Z}"
            contype="0" conaffinity="0" material="body"/>
      <site name="lidar" pos="0.2 0 {hz + 0.2}" size="0.05"/>
      <site name="drive" pos="0 0 {-CHASSIS_Z - WHEEL_RADIUS}" size="0.02"/>{chassis_children}
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>
</mujoco>
"""


def wheel_position(name: str) -> tuple:
    return (WHEELBASE / 2 if name.startswith("front") else -WHEELBASE / 2,
            TRACK / 2 if name.endswith("left") else -TRACK / 2, -CHASSIS_Z)


def robot_xml(hfield: HfieldSpec) -> str:
    """The MJCF string; heights are written into `model.hfield_data` afterwards.

    Wheels are frictionless supports fixed to the chassis (condim 1: normal force only); the
    three drive servos act at the `drive` site (the ground point under the chassis, so traction
    pitches and rolls the robot as tyre forces do), in the chassis frame: forward speed, lateral
    speed (set-point 0: no sideways slip below the force limit) and yaw rate."""
    wheels = "".join(
        f"""
      <geom name="{n}" type="capsule" size="{WHEEL_RADIUS} {WHEEL_HALF_WIDTH}" pos="{x} {y} {z}"
            zaxis="0 1 0" mass="{WHEEL_MASS}" condim="1" contype="1" conaffinity="0" rgba="0.1 0.1 0.1 1"/>"""
        for n in WHEEL_NAMES for x, y, z in [wheel_position(n)])
    f, lat, t = DRIVE_MAX_FORCE, LATERAL_MAX_FORCE, DRIVE_MAX_TORQUE
    servo = '    <velocity name="{0}" site="drive" gear="{1}" kv="{2}" forcelimited="true" forcerange="{3} {4}"/>'
    actuators = "\n".join([servo.format("forward", "1 0 0 0 0 0", DRIVE_KV, -f, f),
                           servo.format("lateral", "0 1 0 0 0 0", DRIVE_KV, -lat, lat),
                           servo.format("yaw", "0 0 0 0 0 1", DRIVE_KV_YAW, -t, t)])
    return mjcf(hfield, wheels, actuators)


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
