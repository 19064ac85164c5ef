"""Heightfield terrains: procedural (seeded) scenes for the three scenarios, and user maps.

Convention everywhere: `heights[row, col]` in metres, rows along +y and columns along +x,
covering [-half_x, half_x] x [-half_y, half_y] (MuJoCo's hfield layout). Heights are >= 0.
"""

from __future__ import annotations

import os

import jax
import jax.numpy as jnp
import numpy as np


def grid_xy(nrow: int, ncol: int, half_x: float, half_y: float):
    """Cell-centre coordinates (x[col], y[row]) of the MuJoCo hfield vertices."""
    return jnp.linspace(-half_x, half_x, ncol), jnp.linspace(-half_y, half_y, nrow)


def gaussian_hills(x, y, centres, heights, widths):
    """Sum of isotropic Gaussian bumps: smooth, so slopes are controlled by height / width."""
    dx = x[None, None, :] - centres[:, 0, None, None]
    dy = y[None, :, None] - centres[:, 1, None, None]
    bumps = heights[:, None, None] * jnp.exp(-(dx**2 + dy**2) / (2 * widths[:, None, None] ** 2))
    return bumps.sum(0)


def _random_hills(rng, n, half, height_range, width_range):
    k1, k2, k3 = jax.random.split(rng, 3)
    centres = jax.random.uniform(k1, (n, 2), minval=-half, maxval=half)
    heights = jax.random.uniform(k2, (n,), minval=height_range[0], maxval=height_range[1])
    widths = jax.random.uniform(k3, (n,), minval=width_range[0], maxval=width_range[1])
    return centres, heights, widths


def _keep_clear(x, y, heights, points, radius):
    """Flatten the terrain to the local level within `radius` of each point (start, goal)."""
    mask = jnp.ones_like(heights)
    for p in points:
        d2 = (x[None, :] - p[0]) ** 2 + (y[:, None] - p[1]) ** 2
        mask = mask * (1 - jnp.exp(-d2 / (2 * radius**2)))
    return heights * mask


def _corridor_mask(x, y, a, b, half_width):
    """~0 inside a straight flat corridor from a to b, 1 far from it (smooth edges)."""
    a, b = jnp.asarray(a), jnp.asarray(b)
    ab = b - a
    px, py = x[None, :] - a[0], y[:, None] - a[1]
    t = jnp.clip((px * ab[0] + py * ab[1]) / jnp.dot(ab, ab), 0.0, 1.0)
    d = jnp.sqrt((px - t * ab[0]) ** 2 + (py - t * ab[1]) ** 2)
    return jax.nn.sigmoid((d - half_width) / 0.5)


def procedural_terrain(rng, scenario: str, nrow: int, ncol: int, half: float, start, goal, terrain_bumps: int = 40):
    """Seeded terrain for a scenario (pure JAX, so it can also run inside `reset`).

    - goal: gently rolling (24 hills, 0.3-1.5 m high, 6-14 m wide: slopes <= ~8 deg).
    - obstacles: the same rolling base plus 6 steep hills (3-4 m high, 1.5-2.5 m wide, slopes
      ~45-60 deg: unreachable, and seen by the lidar), kept 4 m clear of start and goal.
    - terrain: highly uneven (`terrain_bumps` bumps, 40 by default, 0.5-3.5 m high, 2-5 m wide,
      slopes up to ~50 deg; overlaps capped at 3.5 m, so more bumps make it rougher, not higher) with
      two flat corridors (1.5 m half-width): one from start to a point beside the goal line and
      one crossing it, so flat routes exist but the straight line is not always one.
    Relief stays below ~4 m.
    """
    x, y = grid_xy(nrow, ncol, half, half)
    k_base, k_steep, k_rough = jax.random.split(rng, 3)
    base = gaussian_hills(x, y, *_random_hills(k_base, 24, half, (0.3, 1.5), (6.0, 14.0)))
    if scenario == "goal":
        h = base
    elif scenario == "obstacles":
        steep = gaussian_hills(x, y, *_random_hills(k_steep, 6, 0.4 * half, (3.0, 4.0), (1.5, 2.5)))
        h = base + _keep_clear(x, y, steep, (start, goal), 4.0)
    elif scenario == "terrain":
        bumps = gaussian_hills(x, y, *_random_hills(k_rough, terrain_bumps, 0.5 * half, (0.5, 3.5), (2.0, 5.0)))
        start, goal = jnp.asarray(start), jnp.asarray(goal)
        mid = 0.5 * (start + goal)
        normal = jnp.array([-(goal - start)[1], (goal - start)[0]]) / jnp.linalg.norm(goal - start)
        detour = mid + 6.0 * normal
        mask = (
            _corridor_mask(x, y, start, detour, 1.5)
            * _corridor_mask(x, y, detour, goal, 1.5)
            * _corridor_mask(x, y, mid - 12.0 * normal, mid + 12.0 * normal, 1.5)
        )
        h = 0.3 * base + _keep_clear(x, y, jnp.minimum(bumps, 3.5) * mask, (start, goal), 2.0)
    else:
        raise ValueError(f"unknown scenario {scenario!r}; expected 'goal', 'obstacles' or 'terrain'")
    return jnp.clip(h - h.min(), 0.0, None)


def load_elevation_map(path: str, extent_m: float, max_height_m: float | None = None) -> np.ndarray:
    """Load a user's elevation map (.npy in metres, or 16-bit .png scaled to `max_height_m`).

    `extent_m` is the side length of the (square) area it covers; it is checked here so a
    wrong value fails loudly instead of producing a silently distorted scene.
    """
    if not isinstance(extent_m, (int, float)) or not np.isfinite(extent_m) or extent_m <= 0:
        raise ValueError(f"terrain extent must be a positive number of metres, got {extent_m!r}")
    if not os.path.exists(path):
        raise FileNotFoundError(f"elevation map not found: {path!r}")
    if path.endswith(".npy"):
        try:
            heights = np.load(path, allow_pickle=False)
        except (ValueError, OSError, EOFError) as e:
            raise ValueError(f"elevation_map {path!r} is not a readable .npy array ({e})") from e
    elif path.endswith(".png"):
        from PIL import Image, UnidentifiedImageError

        try:
            img = Image.open(path)
            img.load()
        except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as e:
            raise ValueError(f"elevation_map {path!r} is not a readable PNG image ({e})") from e
        if img.mode not in ("I;16", "I;16B", "I", "I;16L"):
            raise ValueError(f"elevation PNG {path!r} must be 16-bit greyscale, got mode {img.mode!r}")
        if max_height_m is None or not np.isfinite(max_height_m) or max_height_m <= 0:
            raise ValueError(f"a 16-bit PNG needs elevation_max_m > 0 to scale it, got {max_height_m!r}")
        heights = np.asarray(img, dtype=np.float64) / 65535.0 * max_height_m
    else:
        raise ValueError(f"elevation map must be .npy or .png, got {path!r}")
    return validate_heights(heights, name=f"elevation_map {path!r}", extent_m=extent_m)


def validate_heights(heights, name: str = "heights", extent_m: float | None = None) -> np.ndarray:
    """Check a user elevation grid: 2-D real numbers, no NaN/inf, and a relief a ground robot
    could meet: at most the map's side length (a mean slope of 45 degrees across the whole
    map), so a unit mistake (millimetres read as metres, 1e9) fails here, not in the physics."""
    heights = np.asarray(heights)
    if heights.ndim != 2:
        raise ValueError(f"{name}: elevation map must be 2-D (rows, cols), got shape {heights.shape}")
    if min(heights.shape) < 8:
        raise ValueError(f"{name}: elevation map needs at least 8x8 cells, got shape {heights.shape}")
    if not np.issubdtype(heights.dtype, np.number) or np.issubdtype(heights.dtype, np.complexfloating):
        raise ValueError(f"{name}: elevation map must hold real numbers, got dtype {heights.dtype}")
    if not np.all(np.isfinite(heights)):
        n_bad = int(np.sum(~np.isfinite(heights)))
        raise ValueError(f"{name}: elevation map has {n_bad} NaN or infinite cells")
    heights = heights.astype(np.float64)
    relief = float(heights.max() - heights.min())
    if extent_m is not None and relief > extent_m:
        raise ValueError(f"{name}: relief {relief:.6g} m exceeds the map's side ({extent_m:g} m); "
                         "check its units (metres) or elevation_max_m")
    return heights - heights.min()


def height_at(heights, half_x: float, half_y: float, x, y):
    """Bilinear terrain height at world (x, y), matching MuJoCo's triangulated hfield to ~cm."""
    nrow, ncol = heights.shape
    fx = jnp.clip((x + half_x) / (2 * half_x) * (ncol - 1), 0.0, ncol - 1.000001)
    fy = jnp.clip((y + half_y) / (2 * half_y) * (nrow - 1), 0.0, nrow - 1.000001)
    c0, r0 = jnp.floor(fx).astype(jnp.int32), jnp.floor(fy).astype(jnp.int32)
    tx, ty = fx - c0, fy - r0
    h00, h01 = heights[r0, c0], heights[r0, c0 + 1]
    h10, h11 = heights[r0 + 1, c0], heights[r0 + 1, c0 + 1]
    return (1 - ty) * ((1 - tx) * h00 + tx * h01) + ty * ((1 - tx) * h10 + tx * h11)
