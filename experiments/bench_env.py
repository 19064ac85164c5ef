"""Env throughput benchmark: MJX vs MuJoCo C, raw physics vs the full env, side by side.

One run measures, for each batch size (default 1, 8, 64, 256, 1024):

  c_rollout   MuJoCo's C engine alone: `mujoco.rollout.Rollout(nthread=os.cpu_count())` on the
              env's own `env.mj_model` (htron_goal), open-loop constant controls, one call of
              nstep = 5 x control steps per trajectory.
  mjx_raw     MJX physics alone: jitted `lax.scan` of vmapped `MjxPhysics.step` (5 substeps per
              control step), no obs / reward / lidar, same model, initial states and controls.
  env         the env's jitted `lax.scan` of vmapped `env.step`, for htron_goal (no lidar) and
              htron_obstacles (720-beam lidar), backend "mjx" and backend "c".

Every number is in *control steps per second* (batch x control steps / wall time; one control
step = 0.1 s = 5 physics steps), steady state after compile, the median of 3 timed calls.
Compile time = first call - steady median. Each call starts from the same reset states with
the same per-env constant actions (v in [0.3, 0.7], |omega| in [0.3, 0.8]: the robots drive
circles and stay on the map), so every call does identical work.

Pitfalls handled:
  * a vmapped `mjx.step` at batch 1024 hung (twice) in the batched Cholesky on a 2-core CPU:
    for batches > 128 every MJX computation (reset, physics, env step) runs as `jax.lax.map`
    over chunks of 128 envs, vmapped inside. The C backend is not chunked
    (its `pure_callback` must see the whole batch to use all threads).
  * each group of measurements runs in a worker subprocess; the parent enforces a timeout per
    measurement, kills a hung worker (its own process group), records "timeout" and goes on
    with a fresh worker. A global budget marks what is left as "skipped".

The project's target is MJX >= 0.5x C on CPU. It is expected NOT to be met on a 2-core CPU
(that is why the C backend exists); the JSON says whether it is.

    python -m experiments.bench_env                       # full, ~10-15 min on 2 cores
    python -m experiments.bench_env --quick               # smoke test: batches 1, 8, few steps
    python -m experiments.bench_env --batches 1,64 --out /tmp/b.json
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import queue
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MARK = "@@BENCH "
CHUNK = 128  # MJX batches above this run as lax.map over chunks of CHUNK vmapped envs
TARGET_RATIO = 0.5  # project target: MJX >= 0.5x C on CPU
SUBSTEPS = 5  # == envs.robot.SUBSTEPS (checked in the worker)

# Rough control-steps/s on a 2-core CPU (measured once for this script), used only to pick a
# fixed number of control steps per measurement so one timed call lasts ~TARGET_CALL_S.
# The steps actually used are written to the JSON.
EST_RATE = {
    "c_rollout": {1: 13000, 8: 13000, 64: 13000, 256: 12000, 1024: 12000},
    "mjx_raw": {1: 500, 8: 1700, 64: 2000, 256: 2000, 1024: 1500},
    "env/htron_goal/c": {1: 1400, 8: 4500, 64: 10000, 256: 13000, 1024: 15000},
    "env/htron_goal/mjx": {1: 700, 8: 1400, 64: 1600, 256: 1600, 1024: 1300},
    "env/htron_obstacles/c": {1: 700, 8: 3900, 64: 5000, 256: 5000, 1024: 5000},
    "env/htron_obstacles/mjx": {1: 600, 8: 700, 64: 1500, 256: 1500, 1024: 1300},
}
TARGET_CALL_S = 2.0
QUICK_CALL_S = 0.5
MIN_STEPS, MAX_STEPS = 2, 40000


def est_rate(key, batch):
    table = EST_RATE[key]
    known = sorted(table)
    if batch in table:
        return table[batch]
    if batch <= known[0]:
        return table[known[0]] * batch / known[0]
    if batch >= known[-1]:
        return table[known[-1]]
    lo = max(b for b in known if b < batch)
    hi = min(b for b in known if b > batch)
    w = (math.log(batch) - math.log(lo)) / (math.log(hi) - math.log(lo))
    return math.exp((1 - w) * math.log(table[lo]) + w * math.log(table[hi]))


def choose_steps(key, batch, call_s):
    steps = int(round(call_s * est_rate(key, batch) / batch))
    return max(MIN_STEPS, min(MAX_STEPS, steps))


# ------------------------------------------------------------------------------------------
# Worker: runs in a subprocess, one JSON line per measurement on stdout.
# ------------------------------------------------------------------------------------------
def emit(obj):
    sys.stdout.write(MARK + json.dumps(obj) + "\n")
    sys.stdout.flush()


def _cpu_s():
    t = os.times()
    return t.user + t.system


def _actions(batch):
    """Per-env constant commands: v in [0.3, 0.7], |omega| in [0.3, 0.8], alternating sign."""
    import numpy as np

    i = np.arange(batch)
    u = (i * 0.6180339887) % 1.0
    v = 0.3 + 0.4 * u
    w = (0.3 + 0.5 * ((i * 0.4142135623) % 1.0)) * np.where(i % 2 == 0, 1.0, -1.0)
    return np.stack([v, w], -1).astype(np.float32)


def _timed_calls(call, repeats):
    """First call (compile + run), then `repeats` steady calls; wall and process-CPU per call."""
    out = {}
    t0, c0 = time.perf_counter(), _cpu_s()
    result = call()
    out["first_call_s"] = time.perf_counter() - t0
    out["first_call_cpu_s"] = _cpu_s() - c0
    walls, cpus = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), _cpu_s()
        result = call()
        walls.append(time.perf_counter() - t0)
        cpus.append(_cpu_s() - c0)
    out["steady_calls_s"] = walls
    out["steady_calls_cpu_s"] = cpus
    out["steady_median_s"] = statistics.median(walls)
    # process CPU time / wall: ~os.cpu_count() when we had the cores, less under contention
    out["cpu_util"] = sum(cpus) / max(sum(walls), 1e-9)
    return out, result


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


_ENVS = {}  # per worker: (env name, backend) -> env, jitted single-env reset, reset states so far


def _env_and_states(name, backend, batch):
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


def run_env(spec):
    import jax
    import jax.numpy as jnp
    import numpy as np


    batch, steps, backend = spec["batch"], spec["steps"], spec["backend"]
    t_build = time.perf_counter()
    env, state0 = _env_and_states(spec["env"], backend, batch)
    chunked = backend == "mjx" and batch > CHUNK
    actions = jnp.asarray(_actions(batch))
    setup_s = time.perf_counter() - t_build

    def rollout(state, act):
        def body(s, _):
            return _bmap(env.step, chunked, s, act), None

        return jax.lax.scan(body, state, None, length=steps)[0]

    f = jax.jit(rollout)

    def call():
        return jax.block_until_ready(f(state0, actions))

    timing, final = _timed_calls(call, spec["repeats"])
    q0 = np.asarray(state0.pipeline_state.qpos)
    q1 = np.asarray(final.pipeline_state.qpos)
    sanity = {
        "finite": bool(np.all(np.isfinite(q1))),
        "physics_error_frac": float(np.mean(np.asarray(final.metrics["physics_error"]))),
        "done_frac": float(np.mean(np.asarray(final.done))),
        "mean_xy_moved_m": float(np.mean(np.linalg.norm(q1[:, :2] - q0[:, :2], axis=-1))),
        "mean_reward_last_step": float(np.mean(np.asarray(final.reward))),
    }
    return dict(timing, setup_s=setup_s, chunked=chunked, obs_size=int(env.observation_size),
                n_beams=int(env.config.n_beams) if spec["env"] == "htron_obstacles" else 0,
                sanity=sanity)


def run_mjx_raw(spec):
    import jax
    import jax.numpy as jnp
    import numpy as np


    batch, steps = spec["batch"], spec["steps"]
    t_build = time.perf_counter()
    env, state0 = _env_and_states(spec["env"], "mjx", batch)
    physics = env.physics
    chunked = batch > CHUNK
    ctrl = jax.vmap(env._wheel_speeds)(jnp.asarray(_actions(batch)))
    data0 = state0.pipeline_state
    setup_s = time.perf_counter() - t_build

    def rollout(data, c):
        def body(d, _):
            return _bmap(physics.step, chunked, d, c), None

        return jax.lax.scan(body, data, None, length=steps)[0]

    f = jax.jit(rollout)

    def call():
        return jax.block_until_ready(f(data0, ctrl))

    timing, final = _timed_calls(call, spec["repeats"])
    q0, q1 = np.asarray(data0.qpos), np.asarray(final.qpos)
    sanity = {
        "finite": bool(np.all(np.isfinite(q1))),
        "mean_xy_moved_m": float(np.mean(np.linalg.norm(q1[:, :2] - q0[:, :2], axis=-1))),
    }
    return dict(timing, setup_s=setup_s, chunked=chunked, sanity=sanity)


def run_c_rollout(spec):
    import jax
    import jax.numpy as jnp
    import mujoco
    import mujoco.rollout
    import numpy as np


    batch, steps = spec["batch"], spec["steps"]
    t_build = time.perf_counter()
    env, state0 = _env_and_states(spec["env"], "c", batch)
    model = env.mj_model
    nq, nv = model.nq, model.nv
    nstate = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    if nstate != 1 + nq + nv:
        raise RuntimeError("unexpected MuJoCo state layout (expected time|qpos|qvel)")
    actions = jnp.asarray(_actions(batch))
    ps = state0.pipeline_state  # the same initial states as the env measurements
    initial = np.concatenate(
        [np.zeros((batch, 1)), np.asarray(ps.qpos, np.float64), np.asarray(ps.qvel, np.float64)], axis=1
    )
    control = np.asarray(jax.vmap(env._wheel_speeds)(actions), np.float64)[:, None, :]  # (B, 1, nu)
    control = np.ascontiguousarray(np.broadcast_to(control, (batch, SUBSTEPS * steps, model.nu)))
    nthread = os.cpu_count() or 1
    nstep = SUBSTEPS * steps
    out_state = np.empty((batch, nstep, nstate))  # preallocated, reused by every call
    datas = [mujoco.MjData(model) for _ in range(nthread)]
    pool = mujoco.rollout.Rollout(nthread=nthread)
    setup_s = time.perf_counter() - t_build

    def call():
        pool.rollout(model, datas, initial, control, nstep=nstep, state=out_state)
        return out_state

    try:
        timing, final = _timed_calls(call, spec["repeats"])
    finally:
        pool.close()
    last = final[:, -1]
    q1 = last[:, 1 : 1 + nq]
    sanity = {
        "finite": bool(np.all(np.isfinite(last))),
        "mean_xy_moved_m": float(np.mean(np.linalg.norm(q1[:, :2] - initial[:, 1:3], axis=-1))),
        "sim_time_s": float(last[0, 0]),
    }
    return dict(timing, setup_s=setup_s, nthread=nthread, nstep=nstep, sanity=sanity)


RUNNERS = {"env": run_env, "mjx_raw": run_mjx_raw, "c_rollout": run_c_rollout}


def worker_main(specs):
    import jax
    from envs import robot

    if robot.SUBSTEPS != SUBSTEPS:
        raise RuntimeError(f"robot.SUBSTEPS={robot.SUBSTEPS} != {SUBSTEPS}")
    emit({"event": "hello", "jax_devices": [str(d) for d in jax.devices()]})
    for spec in specs:
        emit({"event": "start", "id": spec["id"], "loadavg": list(os.getloadavg())})
        t0 = time.perf_counter()
        try:
            res = RUNNERS[spec["kind"]](spec)
            res["status"] = "ok"
        except Exception as e:  # record and go on with the next measurement
            import traceback

            res = {"status": "error", "error": f"{type(e).__name__}: {e}", "traceback": traceback.format_exc()[-3000:]}
        res["measurement_wall_s"] = time.perf_counter() - t0
        res["loadavg_end"] = list(os.getloadavg())
        emit({"event": "result", "id": spec["id"], "result": res})


# ------------------------------------------------------------------------------------------
# Parent: plan, spawn workers with timeouts, summarise, write JSON, print the table.
# ------------------------------------------------------------------------------------------
def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batches", default=None, help="comma-separated batch sizes (default 1,8,64,256,1024; --quick: 1,8)")
    p.add_argument("--quick", action="store_true", help="smoke mode: batches 1,8, ~0.5 s calls, shorter timeouts")
    p.add_argument("--out", default=None,
                   help="output JSON (default results/bench/env.json; --quick: results/bench/env_quick.json)")
    p.add_argument("--repeats", type=int, default=3, help="steady calls per measurement, median kept (default %(default)s)")
    p.add_argument("--call-s", type=float, default=None,
                   help=f"target seconds per timed call, sets the fixed step counts (default {TARGET_CALL_S}; quick {QUICK_CALL_S})")
    p.add_argument("--timeout", type=float, default=None,
                   help="seconds per measurement before the worker is killed and it is recorded as 'timeout' "
                        "(default 240; quick 150; the first of a worker includes its start-up)")
    p.add_argument("--budget-s", type=float, default=None,
                   help="wall budget of the whole bench; measurements not started in time are 'skipped' "
                        "(default 1380, under the Makefile's `timeout 1500`; quick 600)")
    p.add_argument("--only", default=None,
                   help="comma-separated subset of groups: c_rollout, mjx_raw, goal_c, goal_mjx, obstacles_c, obstacles_mjx")
    p.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.batches is None:
        args.batches = "1,8" if args.quick else "1,8,64,256,1024"
    try:
        args.batch_list = [int(b) for b in args.batches.split(",") if b.strip()]
    except ValueError:
        p.error(f"--batches must be comma-separated integers, got {args.batches!r}")
    if not args.batch_list or min(args.batch_list) < 1:
        p.error("--batches must list positive integers")
    if args.repeats < 1:
        p.error("--repeats must be >= 1")
    if args.out is None:
        args.out = "results/bench/env_quick.json" if args.quick else "results/bench/env.json"
    args.call_s = args.call_s or (QUICK_CALL_S if args.quick else TARGET_CALL_S)
    args.timeout = args.timeout or (150.0 if args.quick else 240.0)
    args.budget_s = args.budget_s or (600.0 if args.quick else 1380.0)
    return args


GROUPS = [  # (name, kind, env, backend, rate key)
    ("c_rollout", "c_rollout", "htron_goal", "c", "c_rollout"),
    ("mjx_raw", "mjx_raw", "htron_goal", "mjx", "mjx_raw"),
    ("goal_c", "env", "htron_goal", "c", "env/htron_goal/c"),
    ("goal_mjx", "env", "htron_goal", "mjx", "env/htron_goal/mjx"),
    ("obstacles_c", "env", "htron_obstacles", "c", "env/htron_obstacles/c"),
    ("obstacles_mjx", "env", "htron_obstacles", "mjx", "env/htron_obstacles/mjx"),
]


def plan(args):
    wanted = None if args.only is None else {g.strip() for g in args.only.split(",")}
    unknown = (wanted or set()) - {g[0] for g in GROUPS}
    if unknown:
        raise SystemExit(f"--only: unknown group(s) {sorted(unknown)}")
    groups = []
    for name, kind, env, backend, key in GROUPS:
        if wanted is not None and name not in wanted:
            continue
        specs = []
        for b in args.batch_list:
            specs.append(dict(id=f"{name}/b{b}", group=name, kind=kind, env=env, backend=backend, batch=b,
                              steps=choose_steps(key, b, args.call_s), repeats=args.repeats))
        groups.append((name, specs))
    return groups


def _reader(stream, q, tag):
    for line in iter(stream.readline, ""):
        q.put((tag, line))
    q.put((tag, None))


def _kill(proc):
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # the worker we started, in its own session
        except ProcessLookupError:
            pass
    proc.wait()


def run_group(specs, args, t_start, log, results, on_result):
    """Run specs in worker subprocesses; a fresh worker after a timeout or a crash. Results go
    into `results` (by measurement id); `on_result()` is called after each one."""
    pending = list(specs)
    by_id = {s["id"]: s for s in specs}
    while pending:
        if time.perf_counter() - t_start > args.budget_s:
            for s in pending:
                results[s["id"]] = {"status": "skipped", "reason": f"bench budget {args.budget_s:.0f} s spent"}
                log(f"  {s['id']:<24s} SKIPPED (budget)")
            on_result()
            return
        env = dict(os.environ)
        env["PYTHONPATH"] = REPO_ROOT + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        env.setdefault("PYTHONHASHSEED", "0")
        cmd = [sys.executable, "-m", "experiments.bench_env", "--worker", json.dumps(pending)]
        proc = subprocess.Popen(cmd, cwd=REPO_ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, bufsize=1, start_new_session=True)
        try:
            q = queue.Queue()
            stderr_tail, load_start = [], {}
            threading.Thread(target=_reader, args=(proc.stdout, q, "out"), daemon=True).start()
            threading.Thread(target=_reader, args=(proc.stderr, q, "err"), daemon=True).start()
            current = pending[0]["id"]
            t_current = time.perf_counter()
            deadline = t_current + args.timeout  # the first one includes the worker's start-up
            open_streams, failed = 2, None
            while open_streams:
                left = deadline - time.perf_counter()
                if left <= 0:
                    failed = "timeout"
                    break
                try:
                    tag, line = q.get(timeout=min(left, 5.0))
                except queue.Empty:
                    continue
                if line is None:
                    open_streams -= 1
                    continue
                if tag == "err":
                    stderr_tail = (stderr_tail + [line.rstrip()])[-40:]
                    continue
                if not line.startswith(MARK):
                    continue
                msg = json.loads(line[len(MARK):])
                if msg["event"] == "start":
                    current, t_current = msg["id"], time.perf_counter()
                    deadline = t_current + args.timeout
                    load_start[current] = msg["loadavg"]
                    log(f"  {current:<24s} running ...")
                elif msg["event"] == "result":
                    res = msg["result"]
                    res["loadavg_start"] = load_start.get(msg["id"])
                    results[msg["id"]] = res
                    pending = [s for s in pending if s["id"] != msg["id"]]
                    log(f"  {msg['id']:<24s} {describe(by_id[msg['id']], res)}")
                    on_result()
                    if pending and time.perf_counter() - t_start > args.budget_s:
                        failed = "budget"
                        break
                    deadline = time.perf_counter() + args.timeout
        finally:
            _kill(proc)
        if failed == "budget" or not pending:
            continue  # the loop top marks the rest skipped, or we are done
        # the current measurement hung, or the worker died before its result: record it, go on
        ids = [s["id"] for s in pending]
        bad = current if current in ids else ids[0]
        if failed == "timeout":
            results[bad] = {"status": "timeout", "timeout_s": args.timeout,
                            "elapsed_s": time.perf_counter() - t_current, "stderr_tail": stderr_tail[-15:]}
        else:
            results[bad] = {"status": "error", "error": f"worker exited with code {proc.returncode}",
                            "stderr_tail": stderr_tail[-15:]}
        log(f"  {bad:<24s} {results[bad]['status'].upper()}")
        on_result()
        pending = [s for s in pending if s["id"] != bad]


def rate_of(spec, res):
    if not res or res.get("status") != "ok":
        return None
    return spec["batch"] * spec["steps"] / res["steady_median_s"]


def describe(spec, res):
    if res.get("status") != "ok":
        return res.get("status", "?").upper() + (f": {res.get('error')}" if res.get("error") else "")
    return (f"{rate_of(spec, res):10.0f} ctrl steps/s  (T={spec['steps']}, steady {res['steady_median_s']:.2f} s, "
            f"compile {res['first_call_s'] - res['steady_median_s']:.1f} s, cpu {res['cpu_util']:.2f})")


def git_commit():
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO_ROOT, capture_output=True, text=True, timeout=10)
        commit = out.stdout.strip() or None
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=REPO_ROOT, capture_output=True, text=True,
                               timeout=10).stdout.strip()
        return commit, bool(dirty)
    except Exception:
        return None, None


def versions():
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist in ("jax", "jaxlib", "mujoco", "mujoco-mjx", "brax", "numpy"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def write_json_atomic(path, obj):
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp_" + os.path.basename(path), dir=d)
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(obj, f, indent=1)
            f.write("\n")
        os.chmod(tmp, 0o644)  # mkstemp makes 0600
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def summarise(groups, results, batches):
    """Rates per group and batch, and the ratios asked for."""
    rates = {}
    for name, specs in groups:
        rates[name] = {str(s["batch"]): rate_of(s, results.get(s["id"])) for s in specs}

    def ratio(a, b, batch):
        x, y = rates.get(a, {}).get(str(batch)), rates.get(b, {}).get(str(batch))
        return None if x is None or y is None else x / y

    ratios = {}
    for b in batches:
        ratios[str(b)] = {
            "mjx_over_c_raw_physics": ratio("mjx_raw", "c_rollout", b),
            "mjx_over_c_env_goal": ratio("goal_mjx", "goal_c", b),
            "mjx_over_c_env_obstacles": ratio("obstacles_mjx", "obstacles_c", b),
            "c_env_goal_over_c_rollout": ratio("goal_c", "c_rollout", b),
            "c_env_obstacles_over_c_rollout": ratio("obstacles_c", "c_rollout", b),
            "mjx_env_goal_over_mjx_raw": ratio("goal_mjx", "mjx_raw", b),
        }
    return rates, ratios


def target_check(rates, ratios):
    """MJX >= 0.5x C, judged on peak throughput (each backend at its best batch size: what a
    training run would pick), for raw physics and for both envs; per-batch ratios beside it.
    Per-batch ratios at batch 1 are dominated by per-call overheads (the C env pays a host
    callback per control step), so they are reported but do not decide."""

    def peak(name):
        vals = [v for v in rates.get(name, {}).values() if v is not None]
        return max(vals) if vals else None

    pairs = {"raw_physics": ("mjx_raw", "c_rollout"), "env_goal": ("goal_mjx", "goal_c"),
             "env_obstacles": ("obstacles_mjx", "obstacles_c")}
    peak_ratios = {}
    for label, (m, c) in pairs.items():
        pm, pc = peak(m), peak(c)
        peak_ratios[label] = None if pm is None or pc is None else pm / pc
    known = [v for v in peak_ratios.values() if v is not None]

    def by_batch(key):
        return {b: r[key] for b, r in ratios.items() if r[key] is not None}

    return {
        "target": f"MJX >= {TARGET_RATIO}x MuJoCo C throughput on CPU",
        "threshold": TARGET_RATIO,
        "criterion": "met if peak MJX / peak C control steps/s (each at its best batch size) >= threshold for raw "
                     "physics and for both envs",
        "peak_ratios": peak_ratios,
        "met": None if not known else bool(all(v >= TARGET_RATIO for v in known)),
        "met_for": {k: (None if v is None else bool(v >= TARGET_RATIO)) for k, v in peak_ratios.items()},
        "per_batch": {"raw_physics": by_batch("mjx_over_c_raw_physics"), "env_goal": by_batch("mjx_over_c_env_goal"),
                      "env_obstacles": by_batch("mjx_over_c_env_obstacles")},
        "expected": "not met on a 2-core CPU: vmapped MJX runs every solver iteration for every env and pays "
                    "XLA's CPU overheads; the C backend exists for that reason (MJX is the GPU path)",
    }


def fmt(x, w=9, spec=".0f"):
    return f"{'-':>{w}s}" if x is None else f"{x:{w}{spec}}"


def table(groups, results, rates, ratios, batches):
    names = [n for n, _ in groups]
    label = {"c_rollout": "C-rollout", "mjx_raw": "MJX-raw", "goal_c": "goal-C", "goal_mjx": "goal-MJX",
             "obstacles_c": "obst-C", "obstacles_mjx": "obst-MJX"}
    status = {}
    for n, specs in groups:
        for s in specs:
            r = results.get(s["id"], {})
            status[(n, str(s["batch"]))] = r.get("status", "?")
    lines = ["", "Control steps/s (batch x control steps / s; 1 control step = 5 physics steps), steady median of calls:"]
    lines.append(f"{'batch':>6s} " + " ".join(f"{label[n]:>10s}" for n in names))
    for b in batches:
        cells = []
        for n in names:
            v = rates[n].get(str(b))
            st = status.get((n, str(b)), "?")
            short = {"timeout": "TIMEOUT", "error": "ERROR", "skipped": "skipped", "interrupted": "intr"}
            cells.append(f"{v:10.0f}" if v is not None else f"{short.get(st, st)[:10]:>10s}")
        lines.append(f"{b:6d} " + " ".join(cells))
    lines.append("")
    lines.append("Compile time, s (first call - steady median):")
    lines.append(f"{'batch':>6s} " + " ".join(f"{label[n]:>10s}" for n in names))
    for b in batches:
        cells = []
        for n, specs in groups:
            s = next(s for s in specs if s["batch"] == b)
            r = results.get(s["id"], {})
            ok = r.get("status") == "ok" and s["kind"] != "c_rollout"
            cells.append(f"{r['first_call_s'] - r['steady_median_s']:10.1f}" if ok else f"{'n/a' if s['kind'] == 'c_rollout' else '-':>10s}")
        lines.append(f"{b:6d} " + " ".join(cells))
    lines.append("")
    lines.append("Ratios:")
    cols = [("mjx_over_c_raw_physics", "MJX/C raw"), ("mjx_over_c_env_goal", "MJX/C goal"),
            ("mjx_over_c_env_obstacles", "MJX/C obst"), ("c_env_goal_over_c_rollout", "Cenv/Croll goal"),
            ("c_env_obstacles_over_c_rollout", "Cenv/Croll obst"), ("mjx_env_goal_over_mjx_raw", "MJXenv/raw goal")]
    lines.append(f"{'batch':>6s} " + " ".join(f"{c[1]:>15s}" for c in cols))
    for b in batches:
        lines.append(f"{b:6d} " + " ".join(fmt(ratios[str(b)][k], 15, ".3f") for k, _ in cols))
    return "\n".join(lines)


def main(argv=None):
    args = parse_args(argv)
    if args.worker is not None:
        worker_main(json.loads(args.worker))
        return
    t_start = time.perf_counter()
    started = datetime.datetime.now(datetime.timezone.utc)
    load_before = list(os.getloadavg())
    groups = plan(args)
    commit, dirty = git_commit()
    out_path = args.out if os.path.isabs(args.out) else os.path.join(os.getcwd(), args.out)

    def log(msg):
        print(msg, flush=True)

    log(f"bench_env: batches {args.batch_list}, {sum(len(s) for _, s in groups)} measurements, "
        f"loadavg {load_before}, cpu_count {os.cpu_count()}")
    manifest = {
        "command": " ".join([os.path.basename(sys.executable), "-m", "experiments.bench_env"] + sys.argv[1:]),
        "argv": sys.argv,
        "mode": "quick" if args.quick else "full",
        "git_commit": commit,
        "git_dirty": dirty,
        "versions": versions(),
        "os_cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor(),
        "date_utc": started.isoformat(),
        "units": "control steps per second = batch x control steps / steady wall time; 1 control step = "
                 f"{SUBSTEPS} physics steps (0.1 s)",
        "settings": {
            "batches": args.batch_list, "repeats": args.repeats, "target_call_s": args.call_s,
            "timeout_per_measurement_s": args.timeout, "budget_s": args.budget_s, "mjx_chunk": CHUNK,
            "mjx_chunking": f"MJX batches > {CHUNK} run as jax.lax.map over chunks of {CHUNK} vmapped envs "
                            "(a plain vmap at 1024 hung in the batched Cholesky on this machine)",
            "c_backend_chunking": "none (one pure_callback / rollout call per control step for the whole batch)",
            "actions": "per-env constant (v, omega): v in [0.3, 0.7], |omega| in [0.3, 0.8]",
            "raw_physics_model": "htron_goal's env.mj_model (same robot/solver as htron_obstacles; terrain differs)",
            "c_rollout": "mujoco.rollout.Rollout(nthread=os.cpu_count()), one call of nstep = 5 x steps, "
                         "preallocated output, same initial states and wheel-speed controls as the env",
            "est_rate_table": EST_RATE,
        },
        "load_before": load_before,
    }
    all_results = {}

    def write_partial():
        rates, ratios = summarise(groups, all_results, args.batch_list)
        write_json_atomic(out_path, dict(manifest, complete=False, bench_wall_s=time.perf_counter() - t_start,
                                         measurements=_measurements(groups, all_results), rates=rates,
                                         ratios=ratios))

    def on_term(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    signal.signal(signal.SIGTERM, on_term)
    interrupted = None
    try:
        for name, specs in groups:
            log(f"[{name}]")
            run_group(specs, args, t_start, log, all_results, write_partial)
    except KeyboardInterrupt as e:  # Ctrl-C or an outer `timeout`: keep what was measured
        interrupted = str(e) or "KeyboardInterrupt"
        log(f"interrupted ({interrupted}): writing what was measured")
        for _, specs in groups:
            for s in specs:
                all_results.setdefault(s["id"], {"status": "interrupted"})

    wall = time.perf_counter() - t_start
    load_after = list(os.getloadavg())
    rates, ratios = summarise(groups, all_results, args.batch_list)
    measurements = _measurements(groups, all_results)
    bad = {m["id"]: m["status"] for m in measurements if m["status"] != "ok"}
    utils = [m["cpu_util"] for m in measurements if m.get("cpu_util") is not None]
    cpu = os.cpu_count() or 1
    loaded = max(load_before[0], load_after[0]) > 0.5 or (utils and min(utils) < 0.8 * cpu)
    note = [
        f"loadavg (1, 5, 15 min) before {load_before}, after {load_after}; cpu_count {cpu}.",
        f"per-measurement process CPU utilisation (CPU s / wall s in steady calls): min {min(utils):.2f}, "
        f"median {statistics.median(utils):.2f}, max {max(utils):.2f} (of {cpu})." if utils else "",
    ]
    if loaded:
        note.append("Load from other processes was present (the cores are shared): numbers are noisy and "
                    "likely pessimistic, more so for the multithreaded C rollout and big batches; compare "
                    "ratios measured close in time rather than absolute rates.")
    else:
        note.append("No significant outside load seen.")
    if bad:
        note.append(f"Not ok: {bad}.")
    if interrupted:
        note.append(f"The bench was interrupted ({interrupted}).")
    result = dict(manifest, complete=interrupted is None, bench_wall_s=wall, load_after=load_after, note=" ".join(n for n in note if n),
                  measurements=measurements, rates=rates, ratios=ratios, target=target_check(rates, ratios))
    write_json_atomic(out_path, result)
    log(table(groups, all_results, rates, ratios, args.batch_list))
    tc = result["target"]
    peaks = ", ".join(f"{k} {fmt(v, 0, '.3f')}" for k, v in tc["peak_ratios"].items())
    log(f"\nTarget {tc['target']}: peak MJX/C ratios {peaks} -> met: {tc['met']} (expected not met on a 2-core CPU)")
    log(f"Not ok: {bad}" if bad else "All measurements ok.")
    log(f"Note: {result['note']}")
    log(f"Bench wall time {wall:.0f} s; wrote {os.path.relpath(out_path)}")


def _measurements(groups, results):
    out = []
    for name, specs in groups:
        for s in specs:
            r = dict(results.get(s["id"], {"status": "not run"}))
            m = dict(s)
            m.update(r)
            if r.get("status") == "ok":
                m["control_steps_per_s"] = rate_of(s, r)
                m["physics_steps_per_s"] = SUBSTEPS * m["control_steps_per_s"]
                m["first_minus_steady_s"] = r["first_call_s"] - r["steady_median_s"]
                # no JIT in the C rollout: its first-minus-steady is thread-pool start-up and noise
                m["compile_s"] = None if s["kind"] == "c_rollout" else m["first_minus_steady_s"]
                m["steady_rates_per_call"] = [s["batch"] * s["steps"] / t for t in r["steady_calls_s"]]
            out.append(m)
    return out


if __name__ == "__main__":
    main()
