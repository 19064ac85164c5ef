"""What `make bench-env` (env.py) measures, one kernel per kind; runs inside a worker subprocess.

  c_rollout   MuJoCo's C engine alone: `mujoco.rollout.Rollout(nthread=os.cpu_count())` on the
              env's own `env.mj_model`, open-loop constant controls, one call of
              nstep = SUBSTEPS x control steps per trajectory.
  mjx_raw     MJX physics alone: a jitted loop of vmapped `MjxPhysics.step`, no obs / reward / lidar.
  env         the env's jitted loop of vmapped `env.step` (backend "mjx" or "c").

Each kernel is a `call(steps)` that runs `steps` control steps for the whole batch; `measure`
picks the number of steps from the rate it measures (no table of expected rates), so one
timed call lasts about `call_s` on whatever machine runs it. The step count is a traced loop
bound, so the jitted kernels compile once whatever it is.
"""

from __future__ import annotations

import os
import statistics
import time

# numpy, JAX and envs are imported inside the functions, not here: the parent of `make bench-env`
# (env.py) imports this module, and JAX runs in the workers only (the parent must not hold a GPU).

CHUNK = 128  # MJX batches above this run as lax.map over chunks of CHUNK vmapped envs
SUBSTEPS = 5  # == envs.robot.SUBSTEPS (checked in the worker)
MIN_STEPS, MAX_STEPS = 2, 40000


def _cpu_s():
    t = os.times()
    return t.user + t.system


def actions(batch):
    """Per-env constant commands: v in [0.3, 0.7], |omega| in [0.3, 0.8], alternating sign."""
    import numpy as np

    i = np.arange(batch)
    u = (i * 0.6180339887) % 1.0
    v = 0.3 + 0.4 * u
    w = (0.3 + 0.5 * ((i * 0.4142135623) % 1.0)) * np.where(i % 2 == 0, 1.0, -1.0)
    return np.stack([v, w], -1).astype(np.float32)


def _timed(call, steps):
    t0, c0 = time.perf_counter(), _cpu_s()
    result = call(steps)
    return time.perf_counter() - t0, _cpu_s() - c0, result


def measure(call, batch, call_s, repeats):
    """First call at MIN_STEPS (compile + run) and a second (run: compile = the difference); then
    4x the steps until a call lasts call_s / 4; from that rate, the steps for a call of ~call_s;
    then `repeats` steady calls of it, wall and process-CPU time each."""
    first_s, first_cpu, _ = _timed(call, MIN_STEPS)
    warm_s, _, _ = _timed(call, MIN_STEPS)
    probe, probe_s = MIN_STEPS, warm_s
    while probe_s < call_s / 4 and probe < MAX_STEPS:
        probe = min(4 * probe, MAX_STEPS)
        probe_s, _, _ = _timed(call, probe)
    steps = max(MIN_STEPS, min(MAX_STEPS, int(round(call_s * probe / max(probe_s, 1e-9)))))
    walls, cpus, result = [], [], None
    for _ in range(repeats):
        wall, cpu, result = _timed(call, steps)
        walls.append(wall)
        cpus.append(cpu)
    return {
        "steps": steps, "probe_steps": probe, "probe_call_s": probe_s,
        "first_call_s": first_s, "first_call_cpu_s": first_cpu, "min_steps_call_s": warm_s,
        "compile_s": max(first_s - warm_s, 0.0),
        "steady_calls_s": walls, "steady_calls_cpu_s": cpus, "steady_median_s": statistics.median(walls),
        # process CPU time / wall: ~os.cpu_count() when we had the cores, less under contention
        "cpu_util": sum(cpus) / max(sum(walls), 1e-9),
    }, result


def _bmap(f, chunked, *xs):
    """vmap(f)(*xs), or, when `chunked`, `lax.map` over chunks of CHUNK envs with vmap inside
    (explicit reshapes: `lax.map(batch_size=...)` reshapes with -1 and fails on the zero-size
    leaves of mjx.Data); a remainder that is not a whole chunk is vmapped on its own."""
    import jax
    import jax.numpy as jnp

    vf = jax.vmap(f)
    if not chunked:
        return vf(*xs)
    batch = jax.tree.leaves(xs)[0].shape[0]
    n, rem = divmod(batch, CHUNK)
    head = jax.tree.map(lambda x: x[: n * CHUNK].reshape((n, CHUNK) + x.shape[1:]), xs)
    out = jax.lax.map(lambda a: vf(*a), head)
    out = jax.tree.map(lambda x: x.reshape((n * CHUNK,) + x.shape[2:]), out)
    if rem:
        tail = vf(*jax.tree.map(lambda x: x[n * CHUNK :], xs))
        out = jax.tree.map(lambda a, b: jnp.concatenate([a, b]), out, tail)
    return out


def _looped(step, chunked, x0, arg):
    """call(steps): a jitted loop of `steps` batched `step(x, arg)` from x0 (steps traced)."""
    import jax

    f = jax.jit(lambda x, a, n: jax.lax.fori_loop(0, n, lambda _, s: _bmap(step, chunked, s, a), x))
    return lambda steps: jax.block_until_ready(f(x0, arg, steps))


_ENVS = {}  # per worker: (env name, backend) -> env, jitted single-env reset, reset states so far


def env_and_states(name, backend, batch):
    """The env and `batch` reset states: env i is reset with fold_in(PRNGKey(0), i) by a jitted
    single-env `env.reset` (compiled once per worker, not once per batch size) and the states
    are stacked: the same pytree (shapes, dtypes) as vmap(env.reset) over the keys."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    import envs

    key = (name, backend)
    if key not in _ENVS:
        env = envs.make(name, backend=backend)
        _ENVS[key] = {"env": env, "reset": jax.jit(env.reset), "states": []}
    entry = _ENVS[key]
    states, base = entry["states"], jax.random.PRNGKey(0)
    while len(states) < batch:
        states.append(jax.device_get(entry["reset"](jax.random.fold_in(base, len(states)))))
    stacked = jax.tree.map(lambda *xs: jnp.asarray(np.stack(xs)), *states[:batch])
    return entry["env"], jax.block_until_ready(stacked)


def _moved_m(q0, q1):
    import numpy as np

    return float(np.mean(np.linalg.norm(q1[:, :2] - q0[:, :2], axis=-1)))


def run_env(spec):
    import jax.numpy as jnp
    import numpy as np

    batch, backend = spec["batch"], spec["backend"]
    t_build = time.perf_counter()
    env, state0 = env_and_states(spec["env"], backend, batch)
    chunked = backend == "mjx" and batch > CHUNK
    call = _looped(env.step, chunked, state0, jnp.asarray(actions(batch)))
    setup_s = time.perf_counter() - t_build
    timing, final = measure(call, batch, spec["call_s"], spec["repeats"])
    q0, q1 = np.asarray(state0.pipeline_state.qpos), np.asarray(final.pipeline_state.qpos)
    sanity = {
        "finite": bool(np.all(np.isfinite(q1))),
        "physics_error_frac": float(np.mean(np.asarray(final.metrics["physics_error"]))),
        "done_frac": float(np.mean(np.asarray(final.done))),
        "mean_xy_moved_m": _moved_m(q0, q1),
        "mean_reward_last_step": float(np.mean(np.asarray(final.reward))),
    }
    return dict(timing, setup_s=setup_s, chunked=chunked, obs_size=int(env.observation_size),
                n_beams=int(env.config.n_beams) if spec["env"] == "htron_obstacles" else 0,
                sanity=sanity)


def run_mjx_raw(spec):
    import jax
    import jax.numpy as jnp
    import numpy as np

    batch = spec["batch"]
    t_build = time.perf_counter()
    env, state0 = env_and_states(spec["env"], "mjx", batch)
    chunked = batch > CHUNK
    ctrl = jax.vmap(env._drive_setpoints)(jnp.asarray(actions(batch)))
    data0 = state0.pipeline_state
    call = _looped(env.physics.step, chunked, data0, ctrl)
    setup_s = time.perf_counter() - t_build
    timing, final = measure(call, batch, spec["call_s"], spec["repeats"])
    q0, q1 = np.asarray(data0.qpos), np.asarray(final.qpos)
    sanity = {"finite": bool(np.all(np.isfinite(q1))), "mean_xy_moved_m": _moved_m(q0, q1)}
    return dict(timing, setup_s=setup_s, chunked=chunked, sanity=sanity)


def run_c_rollout(spec):
    import jax
    import jax.numpy as jnp
    import mujoco
    import mujoco.rollout
    import numpy as np

    batch = spec["batch"]
    t_build = time.perf_counter()
    env, state0 = env_and_states(spec["env"], "c", batch)
    model = env.mj_model
    nq, nv = model.nq, model.nv
    nstate = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    if nstate != 1 + nq + nv:
        raise RuntimeError(f"unexpected MuJoCo state layout: size {nstate}, expected time|qpos|qvel = {1 + nq + nv}")
    ps = state0.pipeline_state  # the same initial states as the env measurements
    initial = np.concatenate(
        [np.zeros((batch, 1)), np.asarray(ps.qpos, np.float64), np.asarray(ps.qvel, np.float64)], axis=1
    )
    wheel = np.asarray(jax.vmap(env._drive_setpoints)(jnp.asarray(actions(batch))), np.float64)[:, None, :]
    nthread = os.cpu_count() or 1
    datas = [mujoco.MjData(model) for _ in range(nthread)]
    pool = mujoco.rollout.Rollout(nthread=nthread)
    buffers = {}  # nstep -> (controls, output states), allocated once per size and reused
    setup_s = time.perf_counter() - t_build

    def call(steps):
        nstep = SUBSTEPS * steps
        if nstep not in buffers:
            control = np.ascontiguousarray(np.broadcast_to(wheel, (batch, nstep, model.nu)))
            buffers[nstep] = (control, np.empty((batch, nstep, nstate)))
        control, out_state = buffers[nstep]
        pool.rollout(model, datas, initial, control, nstep=nstep, state=out_state)
        return out_state

    try:
        timing, final = measure(call, batch, spec["call_s"], spec["repeats"])
    finally:
        pool.close()
    last = final[:, -1]
    sanity = {
        "finite": bool(np.all(np.isfinite(last))),
        "mean_xy_moved_m": _moved_m(initial[:, 1:], last[:, 1 : 1 + nq]),
        "sim_time_s": float(last[0, 0]),
    }
    timing["compile_s"] = None  # no JIT: first-minus-warm is thread-pool start-up and noise
    return dict(timing, setup_s=setup_s, nthread=nthread, nstep=SUBSTEPS * timing["steps"], sanity=sanity)


RUNNERS = {"env": run_env, "mjx_raw": run_mjx_raw, "c_rollout": run_c_rollout}


def check_substeps():
    from envs import robot

    if robot.SUBSTEPS != SUBSTEPS:
        raise RuntimeError(f"robot.SUBSTEPS={robot.SUBSTEPS} != bench_kernels.SUBSTEPS={SUBSTEPS}")
