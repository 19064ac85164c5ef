"""What a classical planner reads from an env state: only what the real robot senses.

Odometry (pose, body velocities), the goal and the 2-D lidar scan. Never the global obstacle
list (`state.info["obstacles"]`) nor the global terrain grid; the local elevation grid is read
through `env.local_heightmap` (see `ego_graph.py`).
"""

from __future__ import annotations

import jax.numpy as jnp

FAR = 1e4  # metres: where a beam with no return (or an empty scan) puts its point


def scan_points(env, state, max_points: int = 180):
    """Lidar returns as points (P, 2) in the robot frame (x forward, y left), in metres.

    Beam i has bearing i * 2 pi / n_beams counter-clockwise from the heading (envs/lidar.py).
    Beams that saw nothing (range == lidar_range) become far-away points. To keep the planners'
    cost linear in a small number, consecutive beams are grouped into sectors of `stride` beams
    and only the nearest return of each sector is kept: the closest obstacle point in every
    ~2 degree sector, which is what collision checking needs. No scan (the goal and terrain
    scenarios) gives a single far point, i.e. an empty world.
    """
    ranges = state.info["scan"]
    n_beams = ranges.shape[0]
    if n_beams == 0:
        return jnp.full((1, 2), FAR)
    max_range = env.config.lidar_range
    bearings = jnp.arange(n_beams) * (2 * jnp.pi / n_beams)
    ranges = jnp.where(ranges >= max_range - 1e-3, FAR, ranges)
    stride = max(1, n_beams // max_points)
    pad = (-n_beams) % stride
    ranges = jnp.concatenate([ranges, jnp.full((pad,), FAR)]).reshape(-1, stride)
    bearings = jnp.concatenate([bearings, jnp.zeros((pad,))]).reshape(-1, stride)
    nearest = jnp.argmin(ranges, axis=1)
    r = jnp.take_along_axis(ranges, nearest[:, None], 1)[:, 0]
    b = jnp.take_along_axis(bearings, nearest[:, None], 1)[:, 0]
    return jnp.stack([r * jnp.cos(b), r * jnp.sin(b)], axis=-1)


def goal_in_robot_frame(env, state):
    """Goal (2,) in the robot's planar frame (x forward, y left), from odometry and the goal."""
    pose = env.pose(state)
    dx, dy = state.info["goal"][0] - pose["x"], state.info["goal"][1] - pose["y"]
    c, s = jnp.cos(pose["yaw"]), jnp.sin(pose["yaw"])
    return jnp.array([c * dx + s * dy, -s * dx + c * dy])


def min_distance_to_points(path_xy, points):
    """Distance (...,) from each path point (..., 2) to its nearest obstacle point (P, 2)."""
    dx = path_xy[..., 0, None] - points[:, 0]
    dy = path_xy[..., 1, None] - points[:, 1]
    return jnp.sqrt(jnp.min(dx * dx + dy * dy, axis=-1))


def more_room_on_the_left(points, max_range):
    """True when the scan sees more free space (summed ranges) left of the heading than right:
    the way to turn on the spot when every path is blocked."""
    ranges = jnp.minimum(jnp.linalg.norm(points, axis=-1), max_range)
    return jnp.sum(ranges * (points[:, 1] > 0)) >= jnp.sum(ranges * (points[:, 1] < 0))
