"""Ego-graph planner (Lacaze et al. 1998), the paper's terrain-aware classical baseline.

The ego-graph is a tree of arcs fixed in the robot frame, built once: from the robot, each of
`curvatures` (1/m) is driven for `segment_length` metres, and from each end pose again every
curvature, `levels` deep (default 5 curvatures x 3 levels of 1 m = 125 paths of 3 m). Every
control period (0.1 s) the planner
1. reads the robot-centred local elevation grid (`env.local_heightmap`, 8 m x 8 m at 0.25 m)
   and its gradient magnitude |grad z| (central differences), the slope a real robot gets
   from its elevation mapping;
2. puts every path into the world (the grid is world-aligned, rotated by the yaw) and sums
   its terrain cost: |grad z| under the robot's footprint (the worst of the centre and four
   points at the chassis' half length / half width) times the arc length of each sample,
   plus `lethal_cost` per sample steeper than `lethal_slope` (tan 35 deg: the simulated Husky
   climbs 35 deg and flips driving at >= 40 deg, README "Physics");
3. adds the goal term: distance from the path's leaf to the goal, times `w_goal`, and a small
   straightness preference `w_curvature` * sum |curvature| * length (breaks ties between
   equally flat paths towards the smoother one);
4. gives paths that pass within `collision_radius` of a lidar point (obstacles scenario)
   infinite cost;
5. drives the first segment of the cheapest path for one period at `speed`, then replans.
   If every path is blocked it turns in place towards the side with more free space;
   inside the goal radius it stops.
Cost = w_terrain * sum(|grad z| ds) + lethal + w_goal * |leaf - goal| + w_curvature * sum(|k| ds).
Weights: sum(|grad z| ds) along a path is at least the height it climbs and descends, so a
path up a 1 m ridge costs >= w_terrain * 1 m; w_terrain = 6 against w_goal = 1 per metre of
leaf-to-goal distance makes a detour of a few metres worth it. The papers give no values: these
are ours, checked on the tests' ridge-with-a-gap terrain.
"""

from __future__ import annotations

import itertools

import jax.numpy as jnp
import numpy as np
from flax import struct

from htron_jax.planners.sensing import (
    goal_in_robot_frame,
    min_distance_to_points,
    more_room_on_the_left,
    scan_points,
)


@struct.dataclass
class EgoGraphConfig:
    """Ego-graph parameters; floats are pytree leaves (vmappable), tree shape is static."""

    w_terrain: float = 6.0  # per metre of path per unit slope |grad z|
    w_goal: float = 1.0  # per metre from the leaf to the goal
    w_curvature: float = 0.05  # per metre of path per 1/m of curvature
    lethal_slope: float = 0.7  # tan(35 deg)
    lethal_cost: float = 20.0  # per path sample steeper than lethal_slope
    speed: float = 1.0  # fraction of max_speed driven along the chosen first segment
    collision_margin: float = 0.15  # metres added to the env's d_collision (0.6 m)
    footprint_half_length: float = 0.5  # Husky chassis 0.99 m x 0.67 m
    footprint_half_width: float = 0.35
    curvatures: tuple = struct.field(pytree_node=False, default=(-1.0, -0.5, 0.0, 0.5, 1.0))  # 1/m
    levels: int = struct.field(pytree_node=False, default=3)
    segment_length: float = struct.field(pytree_node=False, default=1.0)  # metres per arc
    samples_per_segment: int = struct.field(pytree_node=False, default=4)
    heightmap_size_m: float = struct.field(pytree_node=False, default=8.0)
    heightmap_cells: int = struct.field(pytree_node=False, default=33)
    max_scan_points: int = struct.field(pytree_node=False, default=180)


@struct.dataclass
class EgoGraph:
    """The precomputed tree, flattened into its root-to-leaf paths (robot frame)."""

    xy: jnp.ndarray  # [paths, samples, 2] sample points along each path
    yaw: jnp.ndarray  # [paths, samples] heading at each sample
    first_curvature: jnp.ndarray  # [paths] curvature of the segment to execute
    curvature_cost: jnp.ndarray  # [paths] sum |k| ds along the path
    sample_length: float = struct.field(pytree_node=False)  # ds, metres between samples


def build_ego_graph(cfg: EgoGraphConfig) -> EgoGraph:
    """All root-to-leaf paths of the tree: len(curvatures) ** levels paths (numpy, once)."""
    ds = cfg.segment_length / cfg.samples_per_segment
    xy, yaw, first, bend = [], [], [], []
    for sequence in itertools.product(cfg.curvatures, repeat=cfg.levels):
        x = y = th = 0.0
        pts, ths = [], []
        for k in sequence:
            for _ in range(cfg.samples_per_segment):
                # Exact arc step of length ds with curvature k (midpoint heading is exact).
                mid = th + k * ds / 2
                chord = ds * np.sinc(k * ds / (2 * np.pi))
                x, y, th = x + chord * np.cos(mid), y + chord * np.sin(mid), th + k * ds
                pts.append((x, y))
                ths.append(th)
        xy.append(pts)
        yaw.append(ths)
        first.append(sequence[0])
        bend.append(sum(abs(k) for k in sequence) * cfg.segment_length)
    f32 = lambda a: jnp.asarray(np.asarray(a), jnp.float32)  # noqa: E731
    return EgoGraph(xy=f32(xy), yaw=f32(yaw), first_curvature=f32(first), curvature_cost=f32(bend),
                    sample_length=ds)


def slope_map(heights, cell_m):
    """|grad z| on the local grid (dimensionless: tan of the slope angle)."""
    gy, gx = jnp.gradient(heights, cell_m)
    return jnp.sqrt(gx * gx + gy * gy)


def sample_grid(grid, size_m, x, y):
    """Bilinear lookup of a robot-centred, world-aligned grid (row = y, col = x) at world
    offsets (x, y) from the robot, clamped to the grid's edge."""
    cells = grid.shape[0]
    fx = jnp.clip((x + size_m / 2) / size_m * (cells - 1), 0.0, cells - 1.000001)
    fy = jnp.clip((y + size_m / 2) / size_m * (cells - 1), 0.0, cells - 1.000001)
    c0, r0 = jnp.floor(fx).astype(jnp.int32), jnp.floor(fy).astype(jnp.int32)
    tx, ty = fx - c0, fy - r0
    top = (1 - tx) * grid[r0, c0] + tx * grid[r0, c0 + 1]
    bottom = (1 - tx) * grid[r0 + 1, c0] + tx * grid[r0 + 1, c0 + 1]
    return (1 - ty) * top + ty * bottom


def footprint_slope(cfg: EgoGraphConfig, slopes, xy_world, yaw_world):
    """Worst |grad z| under the chassis at each pose: centre and the four side/end midpoints."""
    c, s = jnp.cos(yaw_world), jnp.sin(yaw_world)
    worst = sample_grid(slopes, cfg.heightmap_size_m, xy_world[..., 0], xy_world[..., 1])
    for along, across in ((cfg.footprint_half_length, 0.0), (-cfg.footprint_half_length, 0.0),
                          (0.0, cfg.footprint_half_width), (0.0, -cfg.footprint_half_width)):
        px = xy_world[..., 0] + c * along - s * across
        py = xy_world[..., 1] + s * along + c * across
        worst = jnp.maximum(worst, sample_grid(slopes, cfg.heightmap_size_m, px, py))
    return worst


def path_costs(cfg: EgoGraphConfig, graph: EgoGraph, slopes, yaw, goal_xy, points, collision_radius):
    """Cost [paths] of every path of the tree (see the module docstring); inf if blocked."""
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    px, py = graph.xy[..., 0], graph.xy[..., 1]
    world_xy = jnp.stack([c * px - s * py, s * px + c * py], -1)  # offsets from the robot
    slope = footprint_slope(cfg, slopes, world_xy, graph.yaw + yaw)  # [paths, samples]
    terrain = cfg.w_terrain * jnp.sum(slope, axis=1) * graph.sample_length
    lethal = cfg.lethal_cost * jnp.sum(slope > cfg.lethal_slope, axis=1)
    goal = cfg.w_goal * jnp.linalg.norm(graph.xy[:, -1] - goal_xy, axis=-1)
    bend = cfg.w_curvature * graph.curvature_cost
    blocked = jnp.any(min_distance_to_points(graph.xy, points) <= collision_radius, axis=1)
    return jnp.where(blocked, jnp.inf, terrain + lethal + goal + bend)


def make_ego_graph(env, config: EgoGraphConfig | None = None):
    """`act(state) -> action` in [-1, 1]^2 for one (unbatched) env state; jit/vmap it freely."""
    cfg = config or EgoGraphConfig()
    graph = build_ego_graph(cfg)
    env_cfg = env.config
    collision_radius = env_cfg.d_collision + cfg.collision_margin
    cell_m = cfg.heightmap_size_m / (cfg.heightmap_cells - 1)

    def act(state):
        heights = env.local_heightmap(state, cfg.heightmap_size_m, cfg.heightmap_cells)
        slopes = slope_map(heights, cell_m)
        points = scan_points(env, state, cfg.max_scan_points)
        goal_xy = goal_in_robot_frame(env, state)
        yaw = env.pose(state)["yaw"]
        cost = path_costs(cfg, graph, slopes, yaw, goal_xy, points, collision_radius)
        best = jnp.argmin(cost)
        speed = cfg.speed * env_cfg.max_speed
        omega = graph.first_curvature[best] * speed
        # Every path blocked: turn in place towards the side with more free space.
        left_open = more_room_on_the_left(points, env_cfg.lidar_range)
        blocked = ~jnp.isfinite(cost[best])
        v_cmd = jnp.where(blocked, 0.0, speed)
        w_cmd = jnp.where(blocked, jnp.where(left_open, 1.0, -1.0) * env_cfg.max_yaw_rate, omega)
        at_goal = jnp.linalg.norm(goal_xy) <= env_cfg.goal_radius
        return jnp.where(at_goal, env.rest_action(), env.velocity_to_action(v_cmd, w_cmd))

    return act
