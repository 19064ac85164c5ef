"""Where an episode starts and ends, and where its trees and walls stand (drawn in `reset`)."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from envs import robot, terrain
from envs.config import TREE_RADIUS_M, NavConfig
from envs.geometry import quat_from_roll_pitch_yaw, quat_to_mat

LAYOUT_CANDIDATES = 256  # random (start, goal) pairs tried per reset on a fixed terrain (the uneven
# scene is level on only ~20 % of its central area, so a few hundred draws are needed)
OBSTACLE_CLEARANCE = 2.5  # metres kept free of trees and walls around the start and the goal


def level_ground_mask(heights: np.ndarray, half: float, max_slope_deg: float, radius_m: float) -> np.ndarray:
    """Grid cells where every slope within `radius_m` is below `max_slope_deg`: places the
    robot can be put down and stand. A fixed terrain is flattened only around the scenario's
    default start and goal, so random layouts on it must be drawn where the ground is level."""
    from scipy import ndimage

    heights = np.asarray(heights, np.float64)
    cell = 2 * half / (heights.shape[1] - 1)
    gy, gx = np.gradient(heights, cell)
    slope = np.degrees(np.arctan(np.hypot(gx, gy)))
    size = 2 * int(math.ceil(radius_m / cell)) + 1
    return ndimage.maximum_filter(slope, size=size, mode="nearest") <= max_slope_deg


def _on_mask(mask, half, xy):
    nrow, ncol = mask.shape
    c = jnp.clip(jnp.round((xy[..., 0] + half) / (2 * half) * (ncol - 1)), 0, ncol - 1).astype(jnp.int32)
    r = jnp.clip(jnp.round((xy[..., 1] + half) / (2 * half) * (nrow - 1)), 0, nrow - 1).astype(jnp.int32)
    return mask[r, c]


def draw_layout(cfg: NavConfig, rng, half: float, level_mask=None):
    """(start, goal, start yaw). Fixed from the config unless `randomize_start_goal`; then the
    goal lies `goal_distance_range` metres from the start at a uniform bearing, and, given a
    `level_mask` (fixed terrain), the first of LAYOUT_CANDIDATES draws whose start and goal
    both stand on level ground is taken (the first draw if none does)."""
    start, goal = jnp.asarray(cfg.start, jnp.float32), jnp.asarray(cfg.goal, jnp.float32)
    if not cfg.randomize_start_goal:
        to_goal = jnp.arctan2(goal[1] - start[1], goal[0] - start[0])
        yaw = jnp.asarray(cfg.start_yaw if cfg.start_yaw is not None else to_goal - math.pi / 2)
        return start, goal, yaw
    k1, k2, k3, k4 = jax.random.split(rng, 4)
    lo, hi = cfg.goal_distance_range
    room = half - 5.0 - hi
    n = 1 if level_mask is None else LAYOUT_CANDIDATES
    dist = jax.random.uniform(k2, (n,), minval=lo, maxval=hi)
    bearing = jax.random.uniform(k3, (n,), minval=-math.pi, maxval=math.pi)
    starts = jax.random.uniform(k1, (n, 2), minval=-room, maxval=room)
    goals = starts + dist[:, None] * jnp.stack([jnp.cos(bearing), jnp.sin(bearing)], -1)
    pick = 0
    if level_mask is not None:
        ok = _on_mask(level_mask, half, starts) & _on_mask(level_mask, half, goals)
        pick = jnp.argmax(ok)  # first level candidate; 0 when none is
    yaw = jax.random.uniform(k4, (), minval=-math.pi, maxval=math.pi)
    return starts[pick], goals[pick], yaw


def place_obstacles(cfg: NavConfig, rng, start, goal):
    """Trees (circles) and walls (segments) placed uniformly around the start-goal box,
    re-drawn per reset; any that would come within OBSTACLE_CLEARANCE of the start or the goal
    is moved off the map (so the counts, and the compiled shapes, stay static). Trees keep no
    spacing between them (they may overlap); NavConfig caps their count at config.max_trees."""
    n_t = cfg.n_trees if cfg.scenario == "obstacles" else 0
    n_w = cfg.n_walls if cfg.scenario == "obstacles" else 0
    clear = OBSTACLE_CLEARANCE
    lo = jnp.minimum(start, goal) - 6.0
    hi = jnp.maximum(start, goal) + 6.0
    k1, k2, k3, k4, k5 = jax.random.split(rng, 5)
    tree_xy = jax.random.uniform(k1, (n_t, 2), minval=lo, maxval=hi)
    tree_r = jax.random.uniform(k2, (n_t,), minval=TREE_RADIUS_M[0], maxval=TREE_RADIUS_M[1])
    centre = jax.random.uniform(k3, (n_w, 2), minval=lo, maxval=hi)
    length = jax.random.uniform(k4, (n_w,), minval=3.0, maxval=8.0)
    ang = jax.random.uniform(k5, (n_w,), minval=0.0, maxval=math.pi)
    half_dir = 0.5 * length[:, None] * jnp.stack([jnp.cos(ang), jnp.sin(ang)], -1)
    wall_a, wall_b = centre - half_dir, centre + half_dir
    far = jnp.array([1e4, 1e4])

    def dist_to_segment(p, a, b):
        ab = b - a
        t = jnp.clip(jnp.sum((p - a) * ab, -1) / jnp.maximum(jnp.sum(ab * ab, -1), 1e-9), 0.0, 1.0)
        return jnp.linalg.norm(a + t[..., None] * ab - p, axis=-1)

    bad_tree = (jnp.linalg.norm(tree_xy - start, axis=-1) - tree_r < clear) | (
        jnp.linalg.norm(tree_xy - goal, axis=-1) - tree_r < clear
    )
    bad_wall = (dist_to_segment(start, wall_a, wall_b) < clear) | (dist_to_segment(goal, wall_a, wall_b) < clear)
    tree_xy = jnp.where(bad_tree[:, None], far, tree_xy)
    wall_a = jnp.where(bad_wall[:, None], far, wall_a)
    wall_b = jnp.where(bad_wall[:, None], far + 1.0, wall_b)
    return {"tree_xy": tree_xy, "tree_r": tree_r, "wall_a": wall_a, "wall_b": wall_b}


def resting_pose(heights, half_x: float, half_y: float, start, yaw, clearance: float = 0.02):
    """(x, y, z, quaternion) that puts the robot down on the terrain at `start` facing `yaw`:
    pitched and rolled to the plane of the ground under its four wheels, wheels `clearance`
    above it. A level robot dropped onto a slope would start with its uphill wheels buried."""
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    wheels = jnp.array([robot.wheel_position(n) for n in robot.WHEEL_NAMES], jnp.float32)  # FL, RL, FR, RR
    gx = start[0] + c * wheels[:, 0] - s * wheels[:, 1]
    gy = start[1] + s * wheels[:, 0] + c * wheels[:, 1]
    h = terrain.height_at(heights, half_x, half_y, gx, gy)
    pitch = -jnp.arctan2((h[0] + h[2]) - (h[1] + h[3]), 2 * robot.WHEELBASE)
    roll = jnp.arctan2((h[0] + h[1]) - (h[2] + h[3]), 2 * robot.TRACK)
    quat = quat_from_roll_pitch_yaw(roll, pitch, yaw)
    rot = quat_to_mat(quat)
    # Wheel centres' heights relative to the chassis origin, as products and sums rather than a
    # matmul: XLA's batched dot rounds a row differently by its place in the batch.
    centre_z = rot[2, 0] * wheels[:, 0] + rot[2, 1] * wheels[:, 1] + rot[2, 2] * wheels[:, 2]
    # A wheel on a plane tilted by t touches it r / cos(t) below its centre, vertically.
    z = jnp.max(h - centre_z) + robot.WHEEL_RADIUS / jnp.clip(rot[2, 2], 0.5, 1.0) + clearance
    return jnp.concatenate([jnp.stack([start[0], start[1], z]), quat])
