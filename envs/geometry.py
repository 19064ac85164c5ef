"""Small pure-JAX helpers on poses and pytrees shared by the env and its sensors."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def quat_to_mat(q):
    w, x, y, z = q[0], q[1], q[2], q[3]
    return jnp.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def roll_pitch_yaw(q):
    """Z-Y-X Euler angles of a MuJoCo (w, x, y, z) quaternion."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    roll = jnp.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = jnp.arcsin(jnp.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = jnp.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def strong_float32(tree):
    """Floats -> strongly typed float32, so `reset` and `step` return identical pytree types
    (a weak-typed leaf in `reset` would make `jit(step)` compile twice)."""

    def cast(x):
        x = jnp.asarray(x)
        return x.astype(jnp.float32) if jnp.issubdtype(x.dtype, jnp.floating) else x

    return jax.tree.map(cast, tree)


def wrap_angle(a):
    return jnp.arctan2(jnp.sin(a), jnp.cos(a))


def quat_from_roll_pitch_yaw(roll, pitch, yaw):
    """The (w, x, y, z) quaternion of Z-Y-X Euler angles: the inverse of `roll_pitch_yaw`."""
    cr, sr = jnp.cos(roll / 2), jnp.sin(roll / 2)
    cp, sp = jnp.cos(pitch / 2), jnp.sin(pitch / 2)
    cy, sy = jnp.cos(yaw / 2), jnp.sin(yaw / 2)
    return jnp.stack([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                      cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])
