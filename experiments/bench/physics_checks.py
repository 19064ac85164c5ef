"""Robot physics checks shared by tests/test_physics.py and `make bench-physics`: synthetic
terrains (ramps written as user elevation maps), rollouts through the public env API, and the
measurements (unwrapped yaw, end-point and yaw-change gaps, parking creep).

Everything here goes through `envs.make`, `reset`, `step`, `env.velocity_to_action` and
`env.rest_action`, so a check measures the robot a user gets.
"""

from __future__ import annotations

import os
import tempfile

import jax
import jax.numpy as jnp
import numpy as np

import envs

SIZE_M = 40.0  # small maps: 0.31 m cells at 128 x 128
GRID = 128
YAW_FLOOR_RAD = 1.0  # yaw-change gaps are relative to max(|reference yaw change|, this)


def xs(grid=GRID, size=SIZE_M):
    return np.linspace(-size / 2, size / 2, grid)


def ramp(angle_deg, start_x=-8.0, max_h=6.0, axis="x"):
    """A planar ramp rising along +x (or +y) from `start_x`, flat before it."""
    h = np.clip(np.tan(np.radians(angle_deg)) * (xs() - start_x), 0.0, max_h)
    grid = np.repeat(h[None, :], GRID, axis=0)
    return grid if axis == "x" else grid.T


def env_on(folder, heights, name="htron_terrain", **overrides):
    """An env on `heights` (saved as an elevation map in `folder`), C backend unless overridden."""
    path = os.path.join(str(folder), f"map_{abs(hash(heights.tobytes())) % 10**8}.npy")
    np.save(path, heights)
    cfg = dict(elevation_map=path, terrain_size_m=SIZE_M, start_xy=(-10.0, 0.0), goal_xy=(10.0, 0.0),
               start_yaw=0.0, backend="c")
    cfg.update(overrides)
    return envs.make(name, **cfg)


def scratch_folder():
    return tempfile.mkdtemp(prefix="htron_physics_")


def yaw_of(qpos):
    """Unwrapped yaw (rad) along the time axis of (..., T, nq) free-joint positions."""
    qpos = np.asarray(qpos)
    w, x, y, z = qpos[..., 3], qpos[..., 4], qpos[..., 5], qpos[..., 6]
    return np.unwrap(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)), axis=-1)


def drive(env, v, w, steps, key=0):
    """Constant normalised action (v, w) for `steps` control steps from reset(PRNGKey(key)):
    (final state, (qpos, flips, done) per step)."""
    state = env.reset(jax.random.PRNGKey(key))

    def body(s, _):
        s = env.step(s, jnp.array([v, w]))
        return s, (s.pipeline_state.qpos, s.metrics["flips"], s.done)

    return jax.jit(lambda s: jax.lax.scan(body, s, None, steps))(state)


def command_actions(env, segments):
    """[(v m/s, omega rad/s, seconds), ...] -> (T, 2) normalised actions for `env`."""
    rows = []
    for v, omega, seconds in segments:
        n = int(round(seconds / env.dt))
        rows.append(jnp.tile(env.velocity_to_action(jnp.asarray(v, jnp.float32), jnp.asarray(omega, jnp.float32)),
                             (n, 1)))
    return jnp.concatenate(rows)


def make_rollout(env):
    """jit(keys (B,), actions (B, T, 2)) -> (qpos (B, T + 1, nq) with the reset pose first,
    physics errors (B,): steps where the engine gave a non-finite state and the env kept the old
    one; a frozen robot must not pass for a parked one)."""

    def one(key, actions):
        s = env.reset(key)

        def body(s, a):
            s = env.step(s, a)
            return s, (s.pipeline_state.qpos, s.metrics["physics_error"])

        q, err = jax.lax.scan(body, s, actions)[1]
        return jnp.concatenate([s.pipeline_state.qpos[None], q]), jnp.sum(err)

    return jax.jit(jax.vmap(one))


def end_point_gap(qa, qb):
    """Distance (m) between the final xy of two (..., T, nq) trajectories."""
    return np.linalg.norm(np.asarray(qa)[..., -1, :2] - np.asarray(qb)[..., -1, :2], axis=-1)


def yaw_change(qpos):
    y = yaw_of(qpos)
    return y[..., -1] - y[..., 0]


def yaw_change_gap_pct(qa, qb, floor=YAW_FLOOR_RAD):
    """100 |dyaw_a - dyaw_b| / max(|dyaw_b|, floor): b is the reference; the floor keeps a straight
    drive (dyaw ~ 0) from turning a 0.01 rad difference into a huge percentage."""
    da, db = yaw_change(qa), yaw_change(qb)
    return 100.0 * np.abs(da - db) / np.maximum(np.abs(db), floor)


def path_length(qpos):
    return np.sum(np.linalg.norm(np.diff(np.asarray(qpos)[..., :2], axis=-2), axis=-1), axis=-1)


def relative_error_pct(value, reference, floor):
    return 100.0 * np.abs(np.asarray(value) - reference) / np.maximum(np.abs(reference), floor)


def creep(qpos, settle_steps):
    """xyz displacement (m) from step `settle_steps` (after the reset drop settles) to the end."""
    q = np.asarray(qpos)
    return np.linalg.norm(q[..., -1, :3] - q[..., settle_steps, :3], axis=-1)


def tilt_deg(qpos):
    """Angle (deg) between the body z axis and world up, per pose."""
    q = np.asarray(qpos)
    x, y = q[..., 4], q[..., 5]
    return np.degrees(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1.0, 1.0)))
