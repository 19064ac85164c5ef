"""Shared helpers for env tests: synthetic terrains written as user elevation maps."""

from __future__ import annotations

import numpy as np

import envs

SIZE_M = 40.0  # small maps: 0.31 m cells at 128 x 128
GRID = 128


def xs(grid=GRID, size=SIZE_M):
    return np.linspace(-size / 2, size / 2, grid)


def ramp(angle_deg, start_x=-8.0, max_h=6.0, axis="x"):
    """A planar ramp rising along +x (or +y) from `start_x`, flat before it."""
    h = np.clip(np.tan(np.radians(angle_deg)) * (xs() - start_x), 0.0, max_h)
    grid = np.repeat(h[None, :], GRID, axis=0)
    return grid if axis == "x" else grid.T


def env_on(tmp_path, heights, name="htron_terrain", **overrides):
    path = tmp_path / f"map_{abs(hash(heights.tobytes())) % 10**8}.npy"
    np.save(path, heights)
    cfg = dict(elevation_map=str(path), terrain_size_m=SIZE_M, start_xy=(-10.0, 0.0), goal_xy=(10.0, 0.0),
               start_yaw=0.0, backend="c")
    cfg.update(overrides)
    return envs.make(name, **cfg)
