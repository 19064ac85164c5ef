"""Two physics backends behind one tiny interface: MJX (default, GPU path) and MuJoCo C.

Both step the *same* MJCF with the same settings. `init(qpos, qvel) -> pipeline_state`,
`step(pipeline_state, ctrl) -> pipeline_state` (one control period = SUBSTEPS physics steps),
and every pipeline state has `.qpos` and `.qvel`.

Why a C backend: on a 2-core CPU, vmapped MJX runs ~0.15x the speed of MuJoCo's C engine
(MJX always runs all solver iterations under vmap). The C backend runs `mujoco.rollout`
from inside `jit` through a batched `jax.pure_callback`, so whole training runs stay one
jitted function; it cannot be differentiated through (nothing here needs that) and does not
support per-episode terrain (the hfield lives in one C model).

The two engines drive the same robot: robot v2's drive is three velocity servos on a rigid body
(see `envs/robot.py`, `envs/drive.py`), so wheel-friction stick-slip, whose contact sets the
engines compute differently, does not decide where the robot goes. `make bench-physics`
measures the agreement, convergence and parking (results/physics/physics.json).
"""

from __future__ import annotations

import os
import threading

import jax
import jax.numpy as jnp
import mujoco
import mujoco.rollout
import numpy as np
from flax import struct

from envs import robot


@struct.dataclass
class CPhysicsState:
    """What the C backend carries between control steps (MuJoCo's mjSTATE_PHYSICS)."""

    qpos: jax.Array
    qvel: jax.Array
    time: jax.Array


class MjxPhysics:
    """MJX on any JAX device; `hfield_data` may be passed per episode (traced)."""

    name = "mjx"

    def __init__(self, model: mujoco.MjModel):
        from mujoco import mjx

        self._mjx = mjx
        self.model = mjx.put_model(model)
        self._template = mjx.make_data(model)

    def init(self, qpos, qvel):
        data = self._template.replace(qpos=qpos, qvel=qvel)
        return self._mjx.forward(self.model, data)

    def step(self, data, ctrl, hfield_data=None):
        model = self.model if hfield_data is None else self.model.replace(hfield_data=hfield_data)
        data = data.replace(ctrl=ctrl)
        return jax.lax.fori_loop(0, robot.SUBSTEPS, lambda _, d: self._mjx.step(model, d), data)


class CPhysics:
    """MuJoCo's C engine through `mujoco.rollout`, called from `jit` as a batched callback."""

    name = "c"

    def __init__(self, model: mujoco.MjModel, nthread: int | None = None):
        self.model = model
        self.nq, self.nv = model.nq, model.nv
        if mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS) != 1 + self.nq + self.nv:
            raise RuntimeError("unexpected MuJoCo state layout; the C backend assumes time|qpos|qvel")
        self.nthread = nthread or os.cpu_count() or 1
        self._lock = threading.Lock()
        self._pool = None

    def set_threads(self, nthread: int):
        """Threads of the rollout pool. Results do not depend on it (each env is stepped by
        one thread); fewer threads per env help when several training programs run at once."""
        if not isinstance(nthread, int) or isinstance(nthread, bool) or nthread < 1:
            raise ValueError(f"nthread must be a positive integer, got {nthread!r}")
        with self._lock:
            self.nthread, self._pool = nthread, None

    def _rollout(self, state, control):
        # One persistent thread pool per backend; the lock guards it if XLA calls concurrently.
        with self._lock:
            if self._pool is None:
                self._pool = mujoco.rollout.Rollout(nthread=self.nthread)
                self._datas = [mujoco.MjData(self.model) for _ in range(max(self.nthread, 1))]
            out, _ = self._pool.rollout(self.model, self._datas, state, control)
        return out

    def _host_step(self, packed):
        """packed (..., time | qpos | qvel | ctrl) -> (..., time | qpos | qvel) after SUBSTEPS steps.

        One array in and one out: each callback argument costs ~25 us of JAX overhead."""
        packed = np.asarray(packed)
        batch_shape = packed.shape[:-1]
        flat = packed.reshape(-1, packed.shape[-1]).astype(np.float64)
        nstate = 1 + self.nq + self.nv
        state = np.ascontiguousarray(flat[:, :nstate])
        control = np.ascontiguousarray(np.broadcast_to(flat[:, None, nstate:], (flat.shape[0], robot.SUBSTEPS,
                                                                                 flat.shape[1] - nstate)))
        out = self._rollout(state, control)
        return out[:, -1].reshape(*batch_shape, nstate).astype(np.float32)

    def init(self, qpos, qvel):
        return CPhysicsState(qpos=qpos, qvel=qvel, time=jnp.zeros((), jnp.float32))

    def step(self, state: CPhysicsState, ctrl, hfield_data=None):
        if hfield_data is not None:
            raise ValueError("the C physics backend does not support per-episode terrain; use backend='mjx'")
        packed = jnp.concatenate([state.time[..., None], state.qpos, state.qvel, ctrl.astype(jnp.float32)], -1)
        out = jax.pure_callback(
            self._host_step, jax.ShapeDtypeStruct(packed.shape[:-1] + (1 + self.nq + self.nv,), jnp.float32),
            packed, vmap_method="broadcast_all",
        )
        time, qpos, qvel = out[..., 0], out[..., 1 : 1 + self.nq], out[..., 1 + self.nq :]
        return CPhysicsState(qpos=qpos, qvel=qvel, time=time)


def make_physics(backend: str, model: mujoco.MjModel):
    if backend == "mjx":
        return MjxPhysics(model)
    if backend == "c":
        return CPhysics(model)
    raise ValueError(f"unknown physics backend {backend!r}; expected 'mjx' or 'c'")
