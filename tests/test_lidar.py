"""Lidar ranges against analytic geometry: a wall, a tree, a ramp."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from envs import lidar

NO_TREES = {"tree_xy": jnp.full((1, 2), 1e4), "tree_r": jnp.ones(1)}
NO_WALLS = {"wall_a": jnp.full((1, 2), 1e4), "wall_b": jnp.full((1, 2), 1e4 + 1)}
FLAT = jnp.zeros((64, 64))


def cast(obstacles, heights=FLAT, pos=(0.0, 0.0, 0.5), n=360, half=20.0, rot=None, stride=1):
    rot = jnp.eye(3) if rot is None else rot
    return np.asarray(lidar.scan(jnp.array(pos), rot, obstacles, heights, half, half, n, 10.0, 64, stride))


def test_wall_at_known_distance():
    wall = {"wall_a": jnp.array([[3.0, -20.0]]), "wall_b": jnp.array([[3.0, 20.0]])}
    r = cast({**NO_TREES, **wall})
    ang = np.arange(360) * 2 * np.pi / 360
    facing = np.cos(ang) > 0.35  # beams that reach the wall within 10 m
    np.testing.assert_allclose(r[facing], 3.0 / np.cos(ang[facing]), rtol=1e-5)
    assert np.all(r[np.cos(ang) < 0] == 10.0)


def test_tree_at_known_distance_and_inside():
    tree = {"tree_xy": jnp.array([[0.0, 5.0]]), "tree_r": jnp.array([0.5])}
    r = cast({**tree, **NO_WALLS})
    assert abs(r[90] - 4.5) < 1e-5  # straight at the tree (beam 90 of 360 points along +y)
    half_angle = np.degrees(np.arcsin(0.5 / 5.0))
    ang = np.degrees(np.arange(360) * 2 * np.pi / 360)
    assert np.all(r[np.abs(ang - 90) > half_angle + 1] == 10.0)
    assert np.all(r[np.abs(ang - 90) < half_angle - 1] < 5.0)
    inside = cast({"tree_xy": jnp.array([[0.1, 0.0]]), "tree_r": jnp.array([0.5]), **NO_WALLS})
    assert np.all(inside == 0.0)


def test_ramp_rising_above_the_sensor():
    # Ground rises at 30 deg from x = 2 m: a level beam at 0.5 m height hits it at
    # x = 2 + 0.5 / tan(30 deg).
    x = np.linspace(-20, 20, 401)
    h = np.clip(np.tan(np.radians(30)) * (x - 2.0), 0, 10)
    heights = jnp.asarray(np.repeat(h[None, :], 401, axis=0))
    r = cast({**NO_TREES, **NO_WALLS}, heights=heights)
    expected = 2.0 + 0.5 / np.tan(np.radians(30))
    assert abs(r[0] - expected) < 0.02
    assert r[180] == 10.0  # looking away from the ramp
    # The production path (nearest lookup on a 4x finer grid, terrain on every 4th beam) agrees.
    fine = lidar.upsample_heights(heights, 4)
    r_fast = np.asarray(lidar.scan(jnp.array([0.0, 0.0, 0.5]), jnp.eye(3), {**NO_TREES, **NO_WALLS}, fine,
                                   20.0, 20.0, 360, 10.0, 32, 4, lidar.nearest_height))
    assert abs(r_fast[0] - expected) < 0.05


def test_beams_tilt_with_the_body():
    # Pitched 10 deg nose-down over flat ground at 0.5 m: the forward beam hits at 0.5 / sin(10 deg).
    p = np.radians(10)
    rot = jnp.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    r = cast({**NO_TREES, **NO_WALLS}, rot=rot)
    assert abs(r[0] - 0.5 / np.sin(p)) < 0.02
    assert r[180] == 10.0


def test_min_obstacle_distance():
    obst = {"tree_xy": jnp.array([[3.0, 4.0]]), "tree_r": jnp.array([1.0]),
            "wall_a": jnp.array([[-2.0, -1.0]]), "wall_b": jnp.array([[2.0, -1.0]])}
    assert abs(float(lidar.min_obstacle_distance(jnp.zeros(2), obst)) - 1.0) < 1e-6
    assert abs(float(lidar.min_obstacle_distance(jnp.array([3.0, 0.0]), obst)) - np.hypot(1, 1)) < 1e-6


def test_random_clutter_matches_a_brute_force_march():
    """Many trees and walls at once (the running-minimum casts) against an independent check:
    marching each beam in 2 mm steps and stopping inside a circle or on crossing a wall."""
    rng = np.random.default_rng(3)
    trees = rng.uniform(-8, 8, (12, 2))
    radii = rng.uniform(0.15, 0.6, 12)
    a = rng.uniform(-8, 8, (5, 2))
    b = a + rng.uniform(-4, 4, (5, 2))
    origin = np.array([0.3, -0.2])
    keep = np.linalg.norm(trees - origin, axis=1) > radii + 0.2  # sensor outside every tree
    trees, radii = trees[keep], radii[keep]
    obst = {"tree_xy": jnp.asarray(trees), "tree_r": jnp.asarray(radii), "wall_a": jnp.asarray(a),
            "wall_b": jnp.asarray(b)}
    n = 90
    r = cast(obst, pos=(*origin, 0.5), n=n)

    def side(p, q, x):  # sign of the cross product (q - p) x (x - p); any argument may be (N, 2)
        d, e = q - p, x - p
        return np.sign(d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0])

    t = np.arange(1, 5001) * 0.002  # 10 m in 2 mm steps
    for i, ang in enumerate(np.arange(n) * 2 * np.pi / n):
        pts = origin + t[:, None] * np.array([np.cos(ang), np.sin(ang)])
        inside = np.any(np.linalg.norm(pts[:, None] - trees[None], axis=-1) <= radii, axis=1)
        prev = np.vstack([origin, pts[:-1]])
        crossed = np.zeros(len(t), bool)
        for p, q in zip(a, b):  # segment p-q crosses the step prev->pts
            crossed |= (side(p, q, prev) != side(p, q, pts)) & (
                side(prev, pts, p) * side(prev, pts, q) <= 0)
        hit = inside | crossed
        expected = t[np.argmax(hit)] if hit.any() else 10.0
        assert abs(r[i] - expected) <= 0.004, (i, r[i], expected)
