"""Where an obstacle-scene env step spends its time (`make bench-lidar`): physics, lidar (trees/walls, terrain
march), observation, rewards, whole step; each jitted and vmapped at Fig. 2's joint batch (36 =
6 methods x 6 seeds) on states reached by a short random rollout.

    python -m experiments.bench.lidar [--batch 36] [--repeats 15] [--baseline-rev main]
                                      [--option lidar_samples=16 --option n_beams=360 ...]

`--baseline-rev REV` also times `envs/lidar.py` as it is at git revision REV, loaded as a
module, so before/after ratios are measured side by side in one run (the machine is shared:
compare only within a run). Each `--option NAME=VALUE` also times a whole `env.step` of the
obstacle env built with that `NavConfig` override (these change the numbers: what they would
save, not what is free). `htron_goal`'s step is timed as the no-lidar reference. Prints
microseconds per env step (`rewards` keeps only the trees/walls cast: XLA drops the terrain
march, which no reward reads): median wall, median and minimum process CPU (the minimum is the
steadiest number on a shared machine).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import resource
import statistics
import sys
import tempfile
import time

import envs
from envs import lidar
from envs.geometry import quat_to_mat
from envs.rewards import reward_terms
from experiments.common import revisions
from experiments.common.provenance import add_allow_dirty_argument, atomic_write_json, manifest, refuse_dirty_tree


def _cpu_s():
    r = resource.getrusage(resource.RUSAGE_SELF)  # microsecond resolution (os.times: 10 ms)
    return r.ru_utime + r.ru_stime


def load_lidar_at(rev: str):
    """`envs/lidar.py` as it is at git revision `rev`, as a fresh module."""
    src = revisions.file_at(rev, "envs/lidar.py")
    if src is None:
        raise SystemExit(f"--baseline-rev {rev!r}: git has no envs/lidar.py at that revision")
    path = os.path.join(tempfile.mkdtemp(prefix="bench_lidar_"), "lidar_baseline.py")
    with open(path, "wb") as f:
        f.write(src)
    spec = importlib.util.spec_from_file_location("lidar_baseline", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def rollout_states(env, batch, steps, seed=0):
    """Batched states after `steps` random-action steps from vmapped resets (varied poses)."""
    import jax

    keys = jax.random.split(jax.random.PRNGKey(seed), batch)
    state = jax.jit(jax.vmap(env.reset))(keys)
    step = jax.jit(jax.vmap(env.step))
    akey = jax.random.PRNGKey(seed + 1)
    for i in range(steps):
        action = jax.random.uniform(jax.random.fold_in(akey, i), (batch, 2), minval=-1.0, maxval=1.0)
        state = step(state, action)
    return jax.block_until_ready(state)


def kernels(env, lidar_module):
    """name -> f(state) for one env (vmapped by the caller): the pieces of `env.step`."""
    import jax.numpy as jnp
    import numpy as np

    cfg = env.config
    hx, hy = env.hfield.half_x, env.hfield.half_y

    def sensor(state):
        q = state.pipeline_state.qpos
        rot = quat_to_mat(q[3:7])
        return q[:3] + rot @ jnp.array([0.0, 0.0, cfg.lidar_height]), rot

    def dirs(rot):
        ang = lidar_module.beam_angles(cfg.n_beams)
        cos_a, sin_a = np.cos(ang).astype(np.float32)[:, None], np.sin(ang).astype(np.float32)[:, None]
        dirs3 = cos_a * rot[:, 0] + sin_a * rot[:, 1]
        horiz = jnp.sqrt(dirs3[:, 0] * dirs3[:, 0] + dirs3[:, 1] * dirs3[:, 1])
        return dirs3, dirs3[:, :2] / jnp.maximum(horiz, 1e-6)[:, None]

    def trees_walls(state):
        pos, rot = sensor(state)
        _, dirs2 = dirs(rot)
        ob = state.info["obstacles"]
        return jnp.minimum(
            lidar_module.circle_hits(pos[:2], dirs2, ob["tree_xy"], ob["tree_r"], cfg.lidar_range),
            lidar_module.segment_hits(pos[:2], dirs2, ob["wall_a"], ob["wall_b"], cfg.lidar_range))

    def terrain_march(state):
        pos, rot = sensor(state)
        dirs3, _ = dirs(rot)
        return lidar_module.terrain_hits(pos, dirs3[::cfg.lidar_terrain_stride], env.lidar_heights, hx, hy,
                                         cfg.lidar_range, cfg.lidar_samples, lidar_module.nearest_height)

    def scan(state):
        pos, rot = sensor(state)
        return lidar_module.scan_components(pos, rot, state.info["obstacles"], env.lidar_heights, hx, hy,
                                            cfg.n_beams, cfg.lidar_range, cfg.lidar_samples,
                                            cfg.lidar_terrain_stride, lidar_module.nearest_height)

    def rewards(state):
        obs, sense = env._observe(state.pipeline_state, state.info)
        return reward_terms(cfg, sense["d_goal"], state.info["d0"], sense["alpha"], sense["min_obstacle"],
                            sense["roll"], sense["pitch"])

    return {"trees_walls": trees_walls, "terrain_march": terrain_march, "scan_components": scan,
            "observe": lambda s: env._observe(s.pipeline_state, s.info)[0], "rewards (needs trees/walls only)": rewards}


def _option(text):
    """'lidar_samples=16' -> ('lidar_samples', 16): ints, then floats, else the string."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise SystemExit(f"--option must be NAME=VALUE, got {text!r}")
    for cast in (int, float):
        try:
            return name, cast(value)
        except ValueError:
            pass
    return name, value


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batch", type=int, default=36)
    p.add_argument("--repeats", type=int, default=15)
    p.add_argument("--inner", type=int, default=10, help="env steps per timed call (a jitted fori_loop)")
    p.add_argument("--baseline-rev", default=None)
    p.add_argument("--option", action="append", default=[], help="NAME=VALUE NavConfig override (repeatable)")
    p.add_argument("--out", default=os.path.join("results", "bench", "lidar.json"),
                   help="where the table and its manifest go (default results/bench/lidar.json)")
    args = add_allow_dirty_argument(p).parse_args(argv)
    refuse_dirty_tree(args.allow_dirty, args.out)
    t_start = time.time()

    import jax
    import jax.numpy as jnp

    env = envs.make("htron_obstacles", preset="calibrated", backend="c")
    states = rollout_states(env, args.batch, 20)
    action = jnp.tile(jnp.array([[0.4, 0.2]], jnp.float32), (args.batch, 1))
    modules = {"": lidar}
    if args.baseline_rev:
        modules = {f"{args.baseline_rev}:": load_lidar_at(args.baseline_rev), "": lidar}

    def looped(f, states=states):
        """`inner` applications of vmapped f, each on a state nudged by the previous output
        (so XLA cannot hoist the work out of the loop); output reduced to a scalar."""
        vf = jax.vmap(f)

        def body(_, acc):
            s = states.replace(pipeline_state=states.pipeline_state.replace(
                qpos=states.pipeline_state.qpos + 1e-12 * acc))
            out = vf(s)
            return acc + sum(jnp.sum(x) for x in jax.tree.leaves(out)) * 0.0

        return jax.jit(lambda: jax.lax.fori_loop(0, args.inner, body, jnp.zeros((), jnp.float32)))

    fns = {}
    for tag, module in modules.items():
        for name, f in kernels(env, module).items():
            if not name.startswith(("trees", "terrain", "scan")) and tag:
                continue
            fns[tag + name] = looped(f)
    fns["physics"] = looped(lambda s: env.physics.step(s.pipeline_state, env._drive_setpoints(jnp.array([0.4, 0.2]))))
    fns["env.step"] = looped(lambda s: env.step(s, jnp.array([0.4, 0.2])))
    others = [("htron_goal", {})] + [("htron_obstacles", dict([_option(o)])) for o in args.option]
    for name, override in others:
        other = envs.make(name, preset="calibrated", backend="c", **override)
        fns[f"{name} env.step {override or ''}".strip()] = looped(
            lambda s, other=other: other.step(s, jnp.array([0.4, 0.2])), rollout_states(other, args.batch, 20))
    for f in fns.values():
        jax.block_until_ready(f())
    walls = {k: [] for k in fns}
    cpus = {k: [] for k in fns}
    for _ in range(args.repeats):
        for k, f in fns.items():
            t0, c0 = time.perf_counter(), _cpu_s()
            jax.block_until_ready(f())
            walls[k].append(time.perf_counter() - t0)
            cpus[k].append(_cpu_s() - c0)
    per = args.batch * args.inner
    print(f"batch {args.batch}, {args.inner} steps/call, {args.repeats} calls, cpu_count {os.cpu_count()}, "
          f"loadavg {os.getloadavg()[0]:.2f}; us per env step (median)")
    print(f"{'kernel':48s} {'wall_us':>9s} {'cpu_us':>9s} {'min_cpu_us':>10s}")
    table = {}
    for k in fns:
        w, c = statistics.median(walls[k]), statistics.median(cpus[k])
        table[k] = {"wall_us": round(1e6 * w / per, 2), "cpu_us": round(1e6 * c / per, 2),
                    "min_cpu_us": round(1e6 * min(cpus[k]) / per, 2)}
        print(f"{k:48s} {table[k]['wall_us']:9.1f} {table[k]['cpu_us']:9.1f} {table[k]['min_cpu_us']:10.1f}")
    sys.stdout.flush()

    atomic_write_json(args.out, manifest(
        config={"batch": args.batch, "repeats": args.repeats, "inner": args.inner, "baseline_rev": args.baseline_rev,
                "options": args.option, "unit": "us per env step: median wall, median and minimum process CPU over "
                                                 "the repeats (each a jitted fori_loop of `inner` vmapped steps)"},
        seeds=[0], wall_time_s=time.time() - t_start, loadavg=list(os.getloadavg()), kernels=table))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
