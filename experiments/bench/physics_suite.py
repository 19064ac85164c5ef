"""The physics benchmark's measurements for one robot model (`make bench-physics`, points 1-5).

Every start runs the same command suite, one vmapped rollout per env and backend (an MJX
compile costs ~45 s on 2 CPU cores, so each env compiles once): 12 s per sequence, so every
sequence ends with the robot commanded to rest and the parking sequence doubles as point 3's
"creep at every start". The reference (point 2) is the C engine at dt 0.002 and 50/50 Newton
iterations (`physics_model.REFERENCE`) from the same starts.
"""

from __future__ import annotations

import time

import jax
import numpy as np

import envs
from envs import robot
from experiments.bench import physics_checks as pc
from experiments.bench.physics_model import Candidate, applied, reference_of

SEQ_S = 12.0
FLIP_DEG = 60.0  # the env's flip_angle
SETTLE_STEPS = 20  # creep is measured from 2 s (the reset drop has settled) to 12 s
SUITE = {  # name -> [(v m/s, omega rad/s, seconds)]; each command lasts >= 6.5 s, then rest
    "spin_left": [(0.0, 0.8, 6.5), (0.0, 0.0, 5.5)],
    "spin_right": [(0.0, -0.8, 6.5), (0.0, 0.0, 5.5)],
    "straight": [(1.0, 0.0, 6.5), (0.0, 0.0, 5.5)],
    "arc": [(0.6, 0.5, 6.5), (0.0, 0.0, 5.5)],
    "stop": [(1.0, 0.0, 3.0), (0.0, 0.0, 9.0)],
    "park": [(0.0, 0.0, SEQ_S)],
}
RAMP_DEG = 25.0
RAMP_SUITE = {  # terrain scene on a 25 deg ramp: (start yaw, {command: segments})
    "ramp_up": (0.0, {"climb": [(1.0, 0.0, 6.5), (0.0, 0.0, 5.5)], "park": SUITE["park"]}),
    "ramp_side": (np.pi / 2, {"traverse": [(1.0, 0.0, 6.5), (0.0, 0.0, 5.5)], "park": SUITE["park"]}),
}
SCENARIOS = ("goal", "obstacles", "terrain")
TARGETS = {"end_gap_m": 0.15, "yaw_gap_pct": 5.0, "convergence_pct": 10.0, "creep_m": 0.02,
           "flat_v_pct": 5.0, "flat_omega_pct": 15.0, "cost_ratio_vs_legacy": 0.7}


def start_sets(scenarios, n_layouts, folder):
    """[(label, env factory(backend), keys, suite)]: each scenario's default start (literal
    preset, key 0), `n_layouts` random layouts of the calibrated preset, and the two ramps."""
    sets = []
    for s in scenarios:
        sets.append((f"{s}/default", lambda b, s=s: envs.make(f"htron_{s}", backend=b, episode_length=10000),
                     [0], SUITE))
        sets.append((f"{s}/calibrated", lambda b, s=s: envs.make(f"htron_{s}", preset="calibrated", backend=b,
                                                                 episode_length=10000),
                     list(range(1, n_layouts + 1)), SUITE))
    for label, (yaw, suite) in RAMP_SUITE.items():
        sets.append((f"terrain/{label}", lambda b, yaw=yaw: pc.env_on(
            folder, pc.ramp(RAMP_DEG, start_x=-14.0), episode_length=10000, start_yaw=yaw, backend=b), [0], suite))
    return sets


def run_set(factory, keys, suite, backend, timed=False):
    """qpos (n_keys, n_commands, T + 1, nq), physics-error steps (n_keys, n_commands), and the
    steps/s of a second (timed) call if asked."""
    env = factory(backend)
    acts = np.stack([np.asarray(pc.command_actions(env, segs)) for segs in suite.values()])
    kk = np.repeat(np.stack([np.asarray(jax.random.PRNGKey(k)) for k in keys]), len(suite), axis=0)
    aa = np.tile(acts, (len(keys), 1, 1))
    roll = pc.make_rollout(env)
    q, err = (np.asarray(x) for x in jax.block_until_ready(roll(kk, aa)))
    rate = None
    if timed:
        t = time.perf_counter()
        jax.block_until_ready(roll(kk, aa))
        rate = aa.shape[0] * aa.shape[1] / (time.perf_counter() - t)
    shape = (len(keys), len(suite))
    return q.reshape(*shape, *q.shape[1:]), err.reshape(shape), rate


def until_terminal(q, ref, flip_deg=FLIP_DEG):
    """Both trajectories cut at the last step before either tips past `flip_deg` (the env's
    terminal: an episode never goes on after a flip, and a falling body is chaotic in any
    engine), and whether each flipped. q, ref: (n, T + 1, nq)."""
    flipped = [pc.tilt_deg(x) >= flip_deg for x in (q, ref)]
    first = [np.where(f.any(-1), f.argmax(-1) - 1, f.shape[-1] - 1) for f in flipped]
    end = np.maximum(np.minimum(*first), 0)
    cut = [np.stack([x[i, : end[i] + 1][-1] for i in range(len(x))]) for x in (q, ref)]  # pose at the cut
    yaw = [np.array([pc.yaw_change(x[i : i + 1, : end[i] + 1])[0] for i in range(len(x))]) for x in (q, ref)]
    path = [np.array([pc.path_length(x[i : i + 1, : end[i] + 1])[0] for i in range(len(x))]) for x in (q, ref)]
    return cut, yaw, path, [f.any(-1) for f in flipped]


def compare(q, ref, suite):
    """Per (start, command), up to the first flip of either (`until_terminal`): end-point gap
    (m), yaw-change gap (%), path-length error (%), and whether each trajectory flipped (a flip
    in one and not the other is a disagreement of its own)."""
    out = {}
    for i, cmd in enumerate(suite):
        (end_q, end_r), (yaw_q, yaw_r), (path_q, path_r), (flip_q, flip_r) = until_terminal(q[:, i], ref[:, i])
        yaw_gap = 100.0 * np.abs(yaw_q - yaw_r) / np.maximum(np.abs(yaw_r), pc.YAW_FLOOR_RAD)
        out[cmd] = {"end_gap_m": np.linalg.norm(end_q[:, :2] - end_r[:, :2], axis=-1).round(4).tolist(),
                    "yaw_gap_pct": yaw_gap.round(2).tolist(),
                    "path_err_pct": pc.relative_error_pct(path_q, path_r, 1.0).round(2).tolist(),
                    "flipped": [[bool(a), bool(b)] for a, b in zip(flip_q, flip_r)],
                    "flip_disagrees": [bool(a != b) for a, b in zip(flip_q, flip_r)]}
    return out


def measure_motion(candidate: Candidate, scenarios, n_layouts, folder, log=print):
    """Points 1-3 and the cost of point 5 for `candidate`."""
    out, rates = {}, {}
    for label, factory, keys, suite in start_sets(scenarios, n_layouts, folder):
        t = time.perf_counter()
        q, err = {}, {}
        for backend in ("c", "mjx"):
            with applied(candidate):
                timed = label == "goal/calibrated"
                q[backend], err[backend], rate = run_set(factory, keys, suite, backend, timed)
            if rate is not None:
                rates[backend], rates["batch"] = rate, len(keys) * len(suite)
        with applied(reference_of(candidate)):
            q["reference"], err["reference"], _ = run_set(factory, keys, suite, "c")
        park = list(suite).index("park")
        out[label] = {
            "keys": keys, "commands": list(suite),
            "agreement_mjx_vs_c": compare(q["mjx"], q["c"], suite),
            "convergence": {b: compare(q[b], q["reference"], suite) for b in ("c", "mjx")},
            "creep_m": {b: pc.creep(q[b][:, park], SETTLE_STEPS).round(4).tolist() for b in ("c", "mjx", "reference")},
            "yaw_change_rad": {b: pc.yaw_change(q[b]).round(3).tolist() for b in q},
            "nan": {b: bool(~np.isfinite(q[b]).all() or err[b].any()) for b in q},
            "physics_error_steps": {b: int(err[b].sum()) for b in err},
        }
        log(f"  {candidate.name} {label}: {time.perf_counter() - t:.0f} s")
    return out, rates


def _steady_rates(q, dt, steady=30):
    xy, yaw = q[:, steady:, :2], pc.yaw_of(q[:, steady:])
    n = q.shape[1] - steady - 1
    return pc.path_length(q[:, steady:]) / (dt * n), (yaw[:, -1] - yaw[:, 0]) / (dt * n)


def measure_paper(candidate: Candidate, folder, backend="c"):
    """Point 4 on synthetic maps: flat tracking, a 35 deg climb, tipping, bad actions."""
    flat = np.zeros((pc.GRID, pc.GRID))
    with applied(candidate):
        env = pc.env_on(folder, flat, name="htron_goal", episode_length=10000, backend=backend)
        cmds = [(1.0, 0.0), (0.5, 0.0), (0.0, 0.8), (0.5, 0.5), (0.3, -0.8)]
        acts = np.stack([np.asarray(pc.command_actions(env, [(v, w, 9.0)])) for v, w in cmds])
        roll = pc.make_rollout(env)
        q, q_err = (np.asarray(x) for x in roll(np.stack([np.asarray(jax.random.PRNGKey(0))] * len(cmds)), acts))
        speed, rate = _steady_rates(q, env.dt)
        v_cmd, w_cmd = np.array(cmds).T
        bad = np.array([[1e6, -1e6], [np.nan, np.nan], [np.inf, -np.inf], [-np.inf, np.nan]], np.float32)
        bad_acts = np.stack([np.tile(b, (100, 1)) for b in bad] + [np.tile(bad, (25, 1))])
        qb, qb_err = (np.asarray(x) for x in roll(np.stack([np.asarray(jax.random.PRNGKey(0))] * len(bad_acts)), bad_acts))
        flip = env.config.flip_angle

        def on_ramp(angle, v, steps, **kw):
            e = pc.env_on(folder, pc.ramp(angle, **kw.pop("ramp", {})), episode_length=10000, backend=backend, **kw)
            q, err = pc.make_rollout(e)(np.asarray(jax.random.PRNGKey(0))[None],
                                        np.asarray(pc.command_actions(e, [(v, 0.0, steps * e.dt)]))[None])
            errors.append(int(err.sum()))
            return np.asarray(q)[0]

        errors = []

        climb35 = on_ramp(35.0, 1.0, 150)
        drive40 = on_ramp(40.0, 1.0, 120)
        side50 = on_ramp(50.0, 0.0, 60, ramp=dict(start_x=-1.0, axis="y"))
    v_err = 100 * np.abs(speed - np.abs(v_cmd)) / np.maximum(np.abs(v_cmd), 1e-9)
    w_err = 100 * np.abs(rate - w_cmd) / np.maximum(np.abs(w_cmd), 1e-9)
    return {
        "flat": [{"v_cmd": v, "omega_cmd": w, "v": round(float(s), 4), "omega": round(float(r), 4),
                  "v_err_pct": round(float(ve), 2) if v else None, "omega_err_pct": round(float(we), 2) if w else None,
                  "omega_abs_err": round(float(abs(r - w)), 4)}
                 for (v, w), s, r, ve, we in zip(cmds, speed, rate, v_err, w_err)],
        "climbs_35": {"max_tilt_deg": round(float(pc.tilt_deg(climb35).max()), 1), "final_x": round(float(climb35[-1, 0]), 2),
                      "final_z": round(float(climb35[-1, 2]), 2),
                      "ok": bool(pc.tilt_deg(climb35).max() < np.degrees(flip) and climb35[-1, 2] > 3.0)},
        "tips_driving_40": {"max_tilt_deg": round(float(pc.tilt_deg(drive40).max()), 1),
                            "ok": bool(pc.tilt_deg(drive40).max() >= np.degrees(flip))},
        "tips_sideways_50": {"max_tilt_deg": round(float(pc.tilt_deg(side50).max()), 1),
                             "ok": bool(pc.tilt_deg(side50).max() >= np.degrees(flip))},
        "bad_actions": {"finite": bool(np.isfinite(qb).all()), "min_chassis_z": round(float(qb[..., 2].min()), 4),
                        "physics_error_steps": int(qb_err.sum()),
                        "ok": bool(np.isfinite(qb).all() and not qb_err.any() and qb[..., 2].min() > 0.5 * robot_rest_z())},
        "physics_error_steps": int(q_err.sum()) + sum(errors),
    }


def robot_rest_z():
    return robot.WHEEL_RADIUS + robot.CHASSIS_Z
