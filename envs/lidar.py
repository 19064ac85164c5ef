"""A 360-degree planar lidar in pure JAX: analytic obstacles plus a heightfield ray-march.

Why not `mjx.ray`: it misses heightfields and cylinders, and 720 beams of it cost more than
the physics. Trees are vertical cylinders (circles in the plane), walls are vertical thin
segments; both are extruded infinitely high, so their hit distance is a 2-D closed form.
Terrain is hit where a beam (horizontal in the robot frame, so it tilts with roll/pitch)
passes below the ground: we march `samples` points along it and interpolate the crossing.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from envs.terrain import height_at


def beam_angles(n_beams: int):
    """Beam bearings in the robot frame, counter-clockwise from straight ahead (numpy: they are
    compile-time constants of the scan)."""
    return np.arange(n_beams) * (2 * np.pi / n_beams)


def circle_hits(origin, dirs, centres, radii, max_range):
    """Planar distance along each unit direction to the nearest circle (max_range if none).

    Solves |o + t u - c| = r; an origin inside a circle reads 0 (touching). A Python loop over
    the (static, small) obstacle count keeps a running minimum over beam vectors: XLA fuses it
    into one pass, ~3x faster on CPU than a (beams x obstacles) array and a reduction.
    """
    ux, uy = dirs[:, 0], dirs[:, 1]
    nearest = jnp.full(ux.shape, max_range, ux.dtype)
    for k in range(centres.shape[0]):
        ox, oy = centres[k, 0] - origin[0], centres[k, 1] - origin[1]
        b = ux * ox + uy * oy  # distance along the beam to the point closest to the centre
        c = ox * ox + oy * oy - radii[k] ** 2  # < 0: origin inside
        disc = b * b - c
        t = jnp.where(c <= 0, 0.0, b - jnp.sqrt(jnp.maximum(disc, 0.0)))
        hit = (disc >= 0) & ((t >= 0) | (c <= 0))
        nearest = jnp.minimum(nearest, jnp.where(hit, t, max_range))
    return nearest


def segment_hits(origin, dirs, starts, ends, max_range):
    """Planar distance along each unit direction to the nearest segment (max_range if none).

    Same running-minimum loop as `circle_hits`; t and s solve o + t u = a + s (b - a).
    """
    ux, uy = dirs[:, 0], dirs[:, 1]
    nearest = jnp.full(ux.shape, max_range, ux.dtype)
    for k in range(starts.shape[0]):
        ex, ey = ends[k, 0] - starts[k, 0], ends[k, 1] - starts[k, 1]
        wx, wy = starts[k, 0] - origin[0], starts[k, 1] - origin[1]
        denom = ux * ey - uy * ex  # cross(u, e): 0 when the beam is parallel to the wall
        inv = 1.0 / jnp.where(jnp.abs(denom) < 1e-9, 1e-9, denom)
        t = (wx * ey - wy * ex) * inv  # along the ray
        s = (wx * uy - wy * ux) * inv  # along the segment, in [0, 1] on it
        hit = (jnp.abs(denom) >= 1e-9) & (t >= 0) & (s >= 0) & (s <= 1)
        nearest = jnp.minimum(nearest, jnp.where(hit, t, max_range))
    return nearest


def nearest_height(heights, half_x, half_y, x, y):
    """Nearest-vertex height: one gather per sample, the lidar's hot path (use on a finely
    resampled grid, see `upsample_heights`, so it stays within ~cm of the bilinear surface)."""
    nrow, ncol = heights.shape
    c = jnp.clip(jnp.round((x + half_x) / (2 * half_x) * (ncol - 1)), 0, ncol - 1).astype(jnp.int32)
    r = jnp.clip(jnp.round((y + half_y) / (2 * half_y) * (nrow - 1)), 0, nrow - 1).astype(jnp.int32)
    return heights.reshape(-1)[r * ncol + c]


def upsample_heights(heights, factor: int):
    """Bilinear resampling onto a grid `factor` times finer (same extent)."""
    nrow, ncol = heights.shape
    fy = jnp.linspace(0.0, nrow - 1.0, (nrow - 1) * factor + 1)
    fx = jnp.linspace(0.0, ncol - 1.0, (ncol - 1) * factor + 1)
    # height_at works in metres; use a unit half-extent in index space.
    return height_at(heights, (ncol - 1) / 2, (nrow - 1) / 2,
                     fx[None, :] - (ncol - 1) / 2, fy[:, None] - (nrow - 1) / 2)


def terrain_hits(origin3, dirs3, heights, half_x, half_y, max_range, samples, lookup=height_at):
    """3-D distance along each beam to where it first goes below the terrain (max_range if none).

    Marches `samples` equally spaced points per beam and interpolates each zero crossing of
    the clearance (height above ground) linearly between the two samples around it; the first
    crossing is the nearest, so a min-reduction finds it. (A reduction is also what keeps XLA
    from fusing the march into its consumer and redoing it for every beam it is repeated to.)
    """
    step = max_range / samples
    ts = jnp.arange(1, samples + 1, dtype=dirs3.dtype) * step  # (S,)
    pts = origin3[None, None, :] + ts[None, :, None] * dirs3[:, None, :]  # (B, S, 3)
    clearance = pts[..., 2] - lookup(heights, half_x, half_y, pts[..., 0], pts[..., 1])  # > 0 above ground
    origin_clear = origin3[2] - lookup(heights, half_x, half_y, origin3[0], origin3[1])
    prev = jnp.concatenate([jnp.broadcast_to(origin_clear, clearance[:, :1].shape), clearance[:, :-1]], axis=1)
    crossed = (clearance <= 0) & (prev > 0)
    frac = prev / jnp.maximum(prev - clearance, 1e-9)
    t_cross = (jnp.arange(samples, dtype=dirs3.dtype) + frac) * step
    return jnp.min(jnp.where(crossed, t_cross, max_range), axis=1)


def scan(position, rotation, obstacles, heights, half_x, half_y, n_beams, max_range, samples,
         terrain_stride=1, lookup=height_at):
    """Ranges (n_beams,) in metres from a sensor at `position` (3,) with body rotation (3, 3):
    the nearer of the obstacle and ground returns of `scan_components`, clipped to max_range."""
    obstacle_range, ground_range = scan_components(position, rotation, obstacles, heights, half_x, half_y,
                                                   n_beams, max_range, samples, terrain_stride, lookup)
    return combine(obstacle_range, ground_range, max_range)


def combine(obstacle_range, ground_range, max_range):
    """What the lidar reports: the first return along each beam."""
    return jnp.clip(jnp.minimum(obstacle_range, ground_range), 0.0, max_range)


def scan_components(position, rotation, obstacles, heights, half_x, half_y, n_beams, max_range, samples,
                    terrain_stride=1, lookup=height_at):
    """(obstacle ranges, ground ranges), each (n_beams,), before they are combined.

    Kept apart because only trees and walls are obstacles (Eq. 4): a beam of a robot tilted
    on a slope that hits the ground is a range reading, not a collision.

    `obstacles` holds `tree_xy (K, 2)`, `tree_r (K,)`, `wall_a (W, 2)`, `wall_b (W, 2)`.
    The terrain march (the expensive part) runs on every `terrain_stride`-th beam and is
    repeated to its neighbours: hills are smooth at that angular step, trees and walls are
    always cast on every beam.
    """
    ang = beam_angles(n_beams)
    # World-frame beam directions R @ (cos a, sin a, 0), written out: a batched (n, 3) x (3, 3)
    # matmul under vmap costs more on CPU than the whole obstacle cast.
    cos_a, sin_a = np.cos(ang).astype(np.float32)[:, None], np.sin(ang).astype(np.float32)[:, None]
    dirs3 = cos_a * rotation[:, 0] + sin_a * rotation[:, 1]
    # elementwise, not jnp.linalg.norm: XLA CPU rounds that reduction differently at different
    # batch sizes, and a scan must not depend on how many envs are stepped together
    horiz = jnp.sqrt(dirs3[:, 0] * dirs3[:, 0] + dirs3[:, 1] * dirs3[:, 1])
    dirs2 = dirs3[:, :2] / jnp.maximum(horiz, 1e-6)[:, None]
    xy = position[:2]
    planar = jnp.minimum(
        circle_hits(xy, dirs2, obstacles["tree_xy"], obstacles["tree_r"], max_range),
        segment_hits(xy, dirs2, obstacles["wall_a"], obstacles["wall_b"], max_range),
    )
    # Planar distance t corresponds to 3-D range t / |horizontal part of the beam|.
    obstacle_range = planar / jnp.maximum(horiz, 1e-6)
    if n_beams % terrain_stride:
        raise ValueError(f"n_beams ({n_beams}) must be a multiple of terrain_stride ({terrain_stride})")
    coarse = terrain_hits(position, dirs3[::terrain_stride], heights, half_x, half_y, max_range, samples, lookup)
    ground_range = jnp.repeat(coarse, terrain_stride)
    return obstacle_range, ground_range


def min_obstacle_distance(position_xy, obstacles):
    """Closest planar distance from the robot centre to any tree surface or wall (metres)."""
    d_trees = jnp.linalg.norm(obstacles["tree_xy"] - position_xy, axis=-1) - obstacles["tree_r"]
    a, b = obstacles["wall_a"], obstacles["wall_b"]
    ab = b - a
    t = jnp.clip(jnp.sum((position_xy - a) * ab, -1) / jnp.maximum(jnp.sum(ab * ab, -1), 1e-9), 0, 1)
    d_walls = jnp.linalg.norm(a + t[:, None] * ab - position_xy, axis=-1)
    return jnp.minimum(jnp.min(d_trees, initial=jnp.inf), jnp.min(d_walls, initial=jnp.inf))

