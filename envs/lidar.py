"""A 360-degree planar lidar in pure JAX: analytic obstacles plus a heightfield ray-march.

Why not `mjx.ray`: it misses heightfields and cylinders, and 720 beams of it cost more than
the physics. Trees are vertical cylinders (circles in the plane), walls are vertical thin
segments; both are extruded infinitely high, so their hit distance is a 2-D closed form.
Terrain is hit where a beam (horizontal in the robot frame, so it tilts with roll/pitch)
passes below the ground: we march `samples` points along it and interpolate the crossing.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from envs.terrain import height_at


def beam_angles(n_beams: int):
    """Beam bearings in the robot frame, counter-clockwise from straight ahead."""
    return jnp.arange(n_beams) * (2 * jnp.pi / n_beams)


def circle_hits(origin, dirs, centres, radii, max_range):
    """Planar distance along each unit direction to the nearest circle (max_range if none).

    Solves |o + t u - c| = r; an origin inside a circle reads 0 (touching).
    """
    oc = centres[None, :, :] - origin[None, None, :]  # (1, K, 2)
    b = jnp.sum(dirs[:, None, :] * oc, -1)  # (B, K)
    c = jnp.sum(oc**2, -1) - radii[None, :] ** 2  # (1, K)
    disc = b**2 - c
    t = b - jnp.sqrt(jnp.maximum(disc, 0.0))
    t = jnp.where(c <= 0, 0.0, t)
    hit = (disc >= 0) & ((t >= 0) | (c <= 0))
    return jnp.min(jnp.where(hit, t, max_range), axis=-1, initial=max_range)


def segment_hits(origin, dirs, starts, ends, max_range):
    """Planar distance along each unit direction to the nearest segment (max_range if none)."""
    e = ends - starts  # (K, 2)
    w = starts[None, :, :] - origin[None, None, :]  # (1, K, 2)
    u = dirs[:, None, :]  # (B, 1, 2)

    def cross(a, b):
        return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]

    denom = cross(u, e[None])  # (B, K)
    safe = jnp.where(jnp.abs(denom) < 1e-9, 1e-9, denom)
    t = cross(w, e[None]) / safe  # along the ray
    s = cross(w, u) / safe  # along the segment, in [0, 1] on it
    hit = (jnp.abs(denom) >= 1e-9) & (t >= 0) & (s >= 0) & (s <= 1)
    return jnp.min(jnp.where(hit, t, max_range), axis=-1, initial=max_range)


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
    """3-D distance along each beam to where it first goes below the terrain (max_range if none)."""
    ts = jnp.arange(1, samples + 1) * (max_range / samples)  # (S,)
    pts = origin3[None, None, :] + ts[None, :, None] * dirs3[:, None, :]  # (B, S, 3)
    ground = lookup(heights, half_x, half_y, pts[..., 0], pts[..., 1])
    clearance = pts[..., 2] - ground  # > 0 above ground
    origin_clear = origin3[2] - lookup(heights, half_x, half_y, origin3[0], origin3[1])
    prev = jnp.concatenate([jnp.full(clearance[:, :1].shape, origin_clear), clearance[:, :-1]], axis=1)
    crossed = (clearance <= 0) & (prev > 0)
    # Linear interpolation of the zero crossing between the two samples.
    frac = prev / jnp.maximum(prev - clearance, 1e-9)
    t_prev = jnp.concatenate([jnp.zeros((1,)), ts[:-1]])
    t_cross = t_prev[None, :] + frac * (max_range / samples)
    first = jnp.argmax(crossed, axis=1)
    any_hit = jnp.any(crossed, axis=1)
    return jnp.where(any_hit, jnp.take_along_axis(t_cross, first[:, None], 1)[:, 0], max_range)


def scan(position, rotation, obstacles, heights, half_x, half_y, n_beams, max_range, samples,
         terrain_stride=1, lookup=height_at):
    """Ranges (n_beams,) in metres from a sensor at `position` (3,) with body rotation (3, 3).

    `obstacles` holds `tree_xy (K, 2)`, `tree_r (K,)`, `wall_a (W, 2)`, `wall_b (W, 2)`.
    The terrain march (the expensive part) runs on every `terrain_stride`-th beam and is
    repeated to its neighbours: hills are smooth at that angular step, trees and walls are
    always cast on every beam.
    """
    ang = beam_angles(n_beams)
    body_dirs = jnp.stack([jnp.cos(ang), jnp.sin(ang), jnp.zeros_like(ang)], -1)
    dirs3 = body_dirs @ rotation.T  # world-frame beam directions
    horiz = jnp.linalg.norm(dirs3[:, :2], axis=-1)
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
    return jnp.clip(jnp.minimum(obstacle_range, ground_range), 0.0, max_range)


def min_obstacle_distance(position_xy, obstacles):
    """Closest planar distance from the robot centre to any tree surface or wall (metres)."""
    d_trees = jnp.linalg.norm(obstacles["tree_xy"] - position_xy, axis=-1) - obstacles["tree_r"]
    a, b = obstacles["wall_a"], obstacles["wall_b"]
    ab = b - a
    t = jnp.clip(jnp.sum((position_xy - a) * ab, -1) / jnp.maximum(jnp.sum(ab * ab, -1), 1e-9), 0, 1)
    d_walls = jnp.linalg.norm(a + t[:, None] * ab - position_xy, axis=-1)
    return jnp.minimum(jnp.min(d_trees, initial=jnp.inf), jnp.min(d_walls, initial=jnp.inf))

