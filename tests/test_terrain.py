"""Terrain generation and user elevation maps, including every bad-input error."""

from __future__ import annotations

import jax
import numpy as np
import pytest
from PIL import Image

import envs
from envs import terrain
from envs.layout import level_ground_mask


def test_procedural_terrain_is_seeded_and_bounded():
    a = np.asarray(terrain.procedural_terrain(jax.random.PRNGKey(0), "terrain", 64, 64, 50.0, (-10, -5), (8, 4)))
    b = np.asarray(terrain.procedural_terrain(jax.random.PRNGKey(0), "terrain", 64, 64, 50.0, (-10, -5), (8, 4)))
    c = np.asarray(terrain.procedural_terrain(jax.random.PRNGKey(1), "terrain", 64, 64, 50.0, (-10, -5), (8, 4)))
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    assert a.min() == 0.0 and a.max() < 6.0
    goal = np.asarray(terrain.procedural_terrain(jax.random.PRNGKey(0), "goal", 128, 128, 50.0, (-10, -5), (8, 4)))
    slope = np.degrees(np.arctan(np.max(np.abs(np.gradient(goal, 100 / 127)))))
    assert slope < 15.0, f"goal scenario must be gently rolling, max slope {slope:.1f} deg"
    steep = np.degrees(np.arctan(np.max(np.abs(np.gradient(a, 100 / 63)))))
    assert steep > 30.0, "terrain scenario must have steep regions"


def test_height_at_matches_grid_vertices():
    h = np.random.default_rng(0).uniform(0, 3, (16, 16))
    xs = np.linspace(-5, 5, 16)
    got = terrain.height_at(h, 5.0, 5.0, xs[3], xs[7])  # x = col 3, y = row 7
    assert abs(float(got) - h[7, 3]) < 1e-5
    mid = terrain.height_at(h, 5.0, 5.0, (xs[3] + xs[4]) / 2, xs[7])
    assert abs(float(mid) - (h[7, 3] + h[7, 4]) / 2) < 1e-5


def test_load_npy_and_16bit_png(tmp_path):
    h = np.random.default_rng(0).uniform(0, 2, (32, 32))
    np.save(tmp_path / "m.npy", h)
    np.testing.assert_allclose(terrain.load_elevation_map(str(tmp_path / "m.npy"), 50.0), h - h.min())
    img = (h / 2 * 65535).astype(np.uint16)
    Image.fromarray(img).save(tmp_path / "m.png")
    loaded = terrain.load_elevation_map(str(tmp_path / "m.png"), 50.0, max_height_m=2.0)
    np.testing.assert_allclose(loaded, img / 65535 * 2.0 - (img / 65535 * 2.0).min(), atol=1e-4)
    env = envs.make("htron_goal", backend="c", elevation_map=str(tmp_path / "m.npy"), terrain_size_m=50.0)
    assert env.heights.shape == (32, 32)


def test_bad_elevation_maps_raise_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="elevation map not found: '.*nope.npy'"):
        terrain.load_elevation_map(str(tmp_path / "nope.npy"), 50.0)
    np.save(tmp_path / "1d.npy", np.zeros(10))
    with pytest.raises(ValueError, match="must be 2-D.*shape \\(10,\\)"):
        terrain.load_elevation_map(str(tmp_path / "1d.npy"), 50.0)
    nan = np.zeros((16, 16))
    nan[3, 4] = np.nan
    np.save(tmp_path / "nan.npy", nan)
    with pytest.raises(ValueError, match="1 NaN or infinite cells"):
        terrain.load_elevation_map(str(tmp_path / "nan.npy"), 50.0)
    np.save(tmp_path / "str.npy", np.full((16, 16), "a"))
    with pytest.raises(ValueError, match="must hold real numbers, got dtype <U1"):
        terrain.load_elevation_map(str(tmp_path / "str.npy"), 50.0)
    np.save(tmp_path / "ok.npy", np.zeros((16, 16)))
    with pytest.raises(ValueError, match="extent must be a positive number of metres, got -5"):
        terrain.load_elevation_map(str(tmp_path / "ok.npy"), -5)
    Image.fromarray(np.zeros((16, 16), np.uint8)).save(tmp_path / "8bit.png")
    with pytest.raises(ValueError, match="must be 16-bit greyscale, got mode 'L'"):
        terrain.load_elevation_map(str(tmp_path / "8bit.png"), 50.0, max_height_m=1.0)
    (tmp_path / "m.tif").write_bytes(b"II*\x00")
    with pytest.raises(ValueError, match="must be .npy or .png"):
        terrain.load_elevation_map(str(tmp_path / "m.tif"), 50.0)
    with pytest.raises(ValueError, match="terrain_size_m must be a positive finite number, got -1"):
        envs.make("htron_goal", backend="c", elevation_map=str(tmp_path / "ok.npy"), terrain_size_m=-1.0)


def test_meaningless_and_corrupt_elevation_maps_name_the_option(tmp_path):
    huge = np.zeros((16, 16))
    huge[5, 5] = 1e9  # a unit mistake: no ground robot meets a 1e9 m relief
    np.save(tmp_path / "huge.npy", huge)
    with pytest.raises(ValueError, match="elevation_map '.*huge.npy': relief 1e\\+09 m exceeds the map's side"):
        envs.make("htron_goal", backend="c", elevation_map=str(tmp_path / "huge.npy"), terrain_size_m=50.0)
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"garbage" * 10)
    with pytest.raises(ValueError, match="elevation_map '.*bad.png' is not a readable PNG image"):
        envs.make("htron_goal", backend="c", elevation_map=str(tmp_path / "bad.png"), elevation_max_m=2.0)
    (tmp_path / "bad.npy").write_bytes(b"not numpy at all")
    with pytest.raises(ValueError, match="elevation_map '.*bad.npy' is not a readable .npy array"):
        envs.make("htron_goal", backend="c", elevation_map=str(tmp_path / "bad.npy"))
    np.save(tmp_path / "ok.npy", np.zeros((16, 16)))
    for bad in (0.0, -1.0, float("nan"), 1e9):
        with pytest.raises(ValueError, match="elevation_max_m must be in \\(0, terrain_size_m"):
            envs.make("htron_goal", backend="c", elevation_map=str(tmp_path / "ok.npy"), elevation_max_m=bad)


def test_degenerate_layouts_are_rejected():
    with pytest.raises(ValueError, match="start \\(0.0, 0.0\\) and goal \\(0.0, 0.0\\) are 0 m apart, within goal_radius"):
        envs.make("htron_goal", backend="c", start_xy=(0.0, 0.0), goal_xy=(0.0, 0.0))
    with pytest.raises(ValueError, match="are 0.5 m apart, within goal_radius \\(1.0\\)"):
        envs.make("htron_goal", backend="c", start_xy=(0.0, 0.0), goal_xy=(0.5, 0.0))
    with pytest.raises(ValueError, match="goal_distance_range \\(0.5, 5.0\\) must start beyond goal_radius"):
        envs.make("htron_goal", backend="c", randomize_start_goal=True, goal_distance_range=(0.5, 5.0))
    with pytest.raises(ValueError, match="goal_distance_range \\(10.0, 45.0\\) does not fit"):
        envs.make("htron_goal", backend="c", randomize_start_goal=True, goal_distance_range=(10.0, 45.0))


def test_level_ground_mask_matches_a_ramp():
    x = np.linspace(-20, 20, 81)  # 0.5 m cells
    heights = np.repeat(np.clip(np.tan(np.radians(30)) * (x - 5.0), 0, None)[None, :], 81, axis=0)
    mask = level_ground_mask(heights, 20.0, max_slope_deg=12.0, radius_m=1.5)
    cols_level = mask.all(axis=0)
    assert cols_level[x < 5.0 - 2.0].all()  # flat ground 1.5 m (+ a cell) clear of the ramp's foot
    assert not cols_level[x > 5.0 - 1.0].any()  # the 30 degree ramp, and its margin


def test_random_layouts_on_the_terrain_scenario_stand_on_level_ground():
    """The fixed terrain is flattened only around the default start and goal: random layouts
    must be drawn where the robot can stand (drawn anywhere, they tip over within 5 steps)."""
    import jax
    import jax.numpy as jnp

    env = envs.make("htron_terrain", backend="c", randomize_start_goal=True, episode_length=20)
    level = level_ground_mask(np.asarray(env.heights), env.hfield.half_x, 20.0, 1.0)
    assert 0.02 < level.mean() < 0.98  # the scene has both level and steep ground
    keys = jax.random.split(jax.random.PRNGKey(0), 16)
    states = jax.jit(jax.vmap(env.reset))(keys)
    half, n = env.hfield.half_x, level.shape[0]
    for xy in (np.asarray(states.pipeline_state.qpos[:, :2]), np.asarray(states.info["goal"])):
        idx = np.round((xy + half) / (2 * half) * (n - 1)).astype(int)
        assert level[idx[:, 1], idx[:, 0]].all()

    def park(s):
        return jax.lax.scan(lambda s, _: (env.step(s, jnp.zeros(2)),) * 2, s, None, 20)[1]

    traj = jax.jit(jax.vmap(park))(states)
    assert float(np.asarray(traj.metrics["flips"]).sum()) == 0
