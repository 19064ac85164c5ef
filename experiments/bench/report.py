"""`make bench-env`'s numbers (env.py) from its raw measurements: rates, MJX/C ratios, the project target's
verdict, the per-measurement records of the JSON, and the printed tables."""

from __future__ import annotations

import statistics

from experiments.bench.kernels import SUBSTEPS

TARGET_RATIO = 0.5  # project target: MJX >= 0.5x C on CPU
LABEL = {"c_rollout": "C-rollout", "mjx_raw": "MJX-raw", "goal_c": "goal-C", "goal_mjx": "goal-MJX",
         "obstacles_c": "obst-C", "obstacles_mjx": "obst-MJX"}
RATIOS = {  # name -> (numerator group, denominator group, column title)
    "mjx_over_c_raw_physics": ("mjx_raw", "c_rollout", "MJX/C raw"),
    "mjx_over_c_env_goal": ("goal_mjx", "goal_c", "MJX/C goal"),
    "mjx_over_c_env_obstacles": ("obstacles_mjx", "obstacles_c", "MJX/C obst"),
    "c_env_goal_over_c_rollout": ("goal_c", "c_rollout", "Cenv/Croll goal"),
    "c_env_obstacles_over_c_rollout": ("obstacles_c", "c_rollout", "Cenv/Croll obst"),
    "mjx_env_goal_over_mjx_raw": ("goal_mjx", "mjx_raw", "MJXenv/raw goal"),
}
TARGET_PAIRS = {"raw_physics": "mjx_over_c_raw_physics", "env_goal": "mjx_over_c_env_goal",
                "env_obstacles": "mjx_over_c_env_obstacles"}


def rate_of(spec, res):
    """Control steps per second of one measurement: batch x steps / steady median wall."""
    if not res or res.get("status") != "ok":
        return None
    return spec["batch"] * res["steps"] / res["steady_median_s"]


def describe(spec, res):
    if res.get("status") != "ok":
        return res.get("status", "?").upper() + (f": {res.get('error')}" if res.get("error") else "")
    compile_s = "n/a" if res.get("compile_s") is None else f"{res['compile_s']:.1f} s"
    return (f"{rate_of(spec, res):10.0f} ctrl steps/s  (T={res['steps']}, steady {res['steady_median_s']:.2f} s, "
            f"compile {compile_s}, cpu {res['cpu_util']:.2f})")


def summarise(groups, results, batches):
    """Rates per group and batch, and the ratios of RATIOS per batch."""
    rates = {name: {str(s["batch"]): rate_of(s, results.get(s["id"])) for s in specs} for name, specs in groups}

    def ratio(a, b, batch):
        x, y = rates.get(a, {}).get(str(batch)), rates.get(b, {}).get(str(batch))
        return None if x is None or y is None else x / y

    ratios = {str(b): {k: ratio(a, c, b) for k, (a, c, _) in RATIOS.items()} for b in batches}
    return rates, ratios


def target_check(rates, ratios):
    """MJX >= 0.5x C, judged on peak throughput (each backend at its best batch size: what a
    training run would pick), for raw physics and for both envs; per-batch ratios beside it.
    Per-batch ratios at batch 1 are dominated by per-call overheads (the C env pays a host
    callback per control step), so they are reported but do not decide."""

    def peak(name):
        vals = [v for v in rates.get(name, {}).values() if v is not None]
        return max(vals) if vals else None

    peak_ratios = {}
    for label, key in TARGET_PAIRS.items():
        pm, pc = peak(RATIOS[key][0]), peak(RATIOS[key][1])
        peak_ratios[label] = None if pm is None or pc is None else pm / pc
    known = [v for v in peak_ratios.values() if v is not None]
    return {
        "target": f"MJX >= {TARGET_RATIO}x MuJoCo C throughput on CPU",
        "threshold": TARGET_RATIO,
        "criterion": "met if peak MJX / peak C control steps/s (each at its best batch size) >= threshold for raw "
                     "physics and for both envs",
        "peak_ratios": peak_ratios,
        "met": None if not known else bool(all(v >= TARGET_RATIO for v in known)),
        "met_for": {k: (None if v is None else bool(v >= TARGET_RATIO)) for k, v in peak_ratios.items()},
        "per_batch": {label: {b: r[key] for b, r in ratios.items() if r[key] is not None}
                      for label, key in TARGET_PAIRS.items()},
        "expected": "not met on a 2-core CPU: vmapped MJX runs every solver iteration for every env and pays "
                    "XLA's CPU overheads; the C backend exists for that reason (MJX is the GPU path)",
    }


def measurements(groups, results):
    """One record per measurement: its spec, its raw result and the rates derived from them."""
    out = []
    for _, specs in groups:
        for s in specs:
            r = results.get(s["id"], {"status": "not run"})
            m = {**s, **r}
            if r.get("status") == "ok":
                m["control_steps_per_s"] = rate_of(s, r)
                m["physics_steps_per_s"] = SUBSTEPS * m["control_steps_per_s"]
                m["steady_rates_per_call"] = [s["batch"] * r["steps"] / t for t in r["steady_calls_s"]]
            out.append(m)
    return out


def load_note(load_before, load_after, records, cpu):
    """Plain words on how loaded the shared machine was, and what was not ok."""
    utils = [m["cpu_util"] for m in records if m.get("cpu_util") is not None]
    bad = {m["id"]: m["status"] for m in records if m["status"] != "ok"}
    loaded = max(load_before[0], load_after[0]) > 0.5 or (utils and min(utils) < 0.8 * cpu)
    note = [f"loadavg (1, 5, 15 min) before {load_before}, after {load_after}; cpu_count {cpu}."]
    if utils:
        note.append(f"per-measurement process CPU utilisation (CPU s / wall s in steady calls): min {min(utils):.2f}, "
                    f"median {statistics.median(utils):.2f}, max {max(utils):.2f} (of {cpu}).")
    if loaded:
        note.append("Load from other processes was present (the cores are shared): numbers are noisy and "
                    "likely pessimistic, more so for the multithreaded C rollout and big batches; compare "
                    "ratios measured close in time rather than absolute rates.")
    else:
        note.append("No significant outside load seen.")
    if bad:
        note.append(f"Not ok: {bad}.")
    return " ".join(note), bad


def fmt(x, w=9, spec=".0f"):
    return f"{'-':>{w}s}" if x is None else f"{x:{w}{spec}}"


def table(groups, results, rates, ratios, batches):
    names = [n for n, _ in groups]
    short = {"timeout": "TIMEOUT", "error": "ERROR", "skipped": "skipped", "interrupted": "intr"}
    by_batch = {(n, s["batch"]): results.get(s["id"], {}) for n, specs in groups for s in specs}
    kind = {n: specs[0]["kind"] for n, specs in groups}
    header = f"{'batch':>6s} " + " ".join(f"{LABEL[n]:>10s}" for n in names)
    lines = ["", "Control steps/s (batch x control steps / s; 1 control step = 5 physics steps), steady median of calls:",
             header]
    for b in batches:
        cells = []
        for n in names:
            v, st = rates[n].get(str(b)), by_batch[(n, b)].get("status", "?")
            cells.append(f"{v:10.0f}" if v is not None else f"{short.get(st, st)[:10]:>10s}")
        lines.append(f"{b:6d} " + " ".join(cells))
    lines += ["", "Compile time, s (first call - a warm call of the same size):", header]
    for b in batches:
        cells = []
        for n in names:
            r = by_batch[(n, b)]
            ok = r.get("status") == "ok" and kind[n] != "c_rollout"
            cells.append(f"{r['compile_s']:10.1f}" if ok else f"{'n/a' if kind[n] == 'c_rollout' else '-':>10s}")
        lines.append(f"{b:6d} " + " ".join(cells))
    lines += ["", "Ratios:", f"{'batch':>6s} " + " ".join(f"{c[2]:>15s}" for c in RATIOS.values())]
    for b in batches:
        lines.append(f"{b:6d} " + " ".join(fmt(ratios[str(b)][k], 15, ".3f") for k in RATIOS))
    return "\n".join(lines)
