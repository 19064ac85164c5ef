"""Physics benchmark (`make bench-physics`): does the robot drive the same on MJX and MuJoCo C,
is either converged, does a parked robot stay parked, does what the paper needs still hold, and
at what cost; robot v2 (envs/robot.py) and robot v1 (wheel friction) side by side in one run.

    python -m experiments.bench.physics                    # full: robot v2 and robot v1
    python -m experiments.bench.physics --quick            # goal scene, 2 layouts, ~1/4 the time
    python -m experiments.bench.physics --candidates current         # robot v2 only

Points: 1 agreement (end-point gap, yaw-change gap of MJX against C), 2 convergence
(each backend against C at dt 0.002 and 50/50 iterations), 3 parking creep (zero command,
2 s..12 s), 4 paper checks (flat tracking, 35 deg climb, tipping, bad actions; C backend
and MJX by default), 5 cost (C env steps/s at batch 36 on htron_goal/calibrated, against robot
v1, measured in the same run).
Writes results/physics/physics.json (a manifest with every number) and physics.png.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from experiments.bench import physics_suite as suite
from experiments.bench.physics_model import CANDIDATES, DEFAULT_CANDIDATES, LEGACY
from experiments.bench.physics_plot import plot
from experiments.bench.physics_checks import scratch_folder
from experiments.common.provenance import add_allow_dirty_argument, atomic_write_json, manifest, refuse_dirty_tree

OUT_DIR = os.path.join("results", "physics")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="goal scene only, 2 calibrated layouts")
    p.add_argument("--candidates", default=",".join(DEFAULT_CANDIDATES),
                   help=f"comma-separated, from {list(CANDIDATES)} (default: {','.join(DEFAULT_CANDIDATES)}); "
                        "'current' is always run, first")
    p.add_argument("--scenarios", default=None, help="comma-separated subset of goal,obstacles,terrain")
    p.add_argument("--layouts", type=int, default=None, help="random calibrated layouts per scenario (default 6)")
    p.add_argument("--paper-backends", default="c,mjx", help="backends for the point-4 checks: c, mjx or c,mjx")
    p.add_argument("--out", default=None, help=f"output folder (default {OUT_DIR}, or results/quick/physics with --quick)")
    args = add_allow_dirty_argument(p).parse_args(argv)
    names = [n for n in args.candidates.split(",") if n]
    bad = [n for n in names if n not in CANDIDATES]
    if bad:
        p.error(f"unknown candidate(s) {bad}; available: {list(CANDIDATES)}")
    args.candidates = ["current"] + [n for n in names if n != "current"]
    scen = args.scenarios.split(",") if args.scenarios else (["goal"] if args.quick else list(suite.SCENARIOS))
    bad = [s for s in scen if s not in suite.SCENARIOS]
    if bad:
        p.error(f"unknown scenario(s) {bad}; available: {list(suite.SCENARIOS)}")
    args.scenarios = scen
    args.layouts = args.layouts if args.layouts is not None else (2 if args.quick else 6)
    if args.layouts < 1:
        p.error(f"--layouts must be >= 1, got {args.layouts}")
    args.paper_backends = args.paper_backends.split(",")
    bad = [b for b in args.paper_backends if b not in ("c", "mjx")]
    if bad:
        p.error(f"unknown backend(s) {bad} in --paper-backends; expected c and/or mjx")
    args.out = args.out or (os.path.join("results", "quick", "physics") if args.quick else OUT_DIR)
    return args


def _flat(values):
    """Numbers in nested lists of any (ragged) shape: start sets have different numbers of keys."""
    if isinstance(values, (list, tuple, np.ndarray)):
        for v in values:
            yield from _flat(v)
    elif values is not None:
        yield float(values)


def _worst(values):
    flat = list(_flat(values))
    return round(max(flat), 4) if flat else None


def _within(value, target):
    return value is not None and value <= target


def summarise(motion, paper, rates):
    """Worst case of each criterion over every start and command, and whether it meets its target."""
    t = suite.TARGETS
    ag = [m["agreement_mjx_vs_c"][c] for m in motion.values() for c in m["agreement_mjx_vs_c"]]
    conv = {b: [m["convergence"][b][c] for m in motion.values() for c in m["convergence"][b]] for b in ("c", "mjx")}
    out = {
        "end_gap_m": _worst([a["end_gap_m"] for a in ag]),
        "yaw_gap_pct": _worst([a["yaw_gap_pct"] for a in ag]),
        **{f"convergence_{b}_pct": _worst([[c["yaw_gap_pct"], c["path_err_pct"]] for c in conv[b]]) for b in conv},
        **{f"convergence_{b}_yaw_pct": _worst([c["yaw_gap_pct"] for c in conv[b]]) for b in conv},
        **{f"convergence_{b}_path_pct": _worst([c["path_err_pct"] for c in conv[b]]) for b in conv},
        **{f"creep_{b}_m": _worst([m["creep_m"][b] for m in motion.values()]) for b in ("c", "mjx")},
        "any_nan": any(v for m in motion.values() for v in m["nan"].values()),
        "flip_disagreements_mjx_vs_c": sum(sum(a["flip_disagrees"]) for a in ag),
        "flips_in_both_engines": sum(sum(all(f) for f in a["flipped"]) for a in ag),
        **{f"flip_disagreements_{b}_vs_reference": sum(sum(c["flip_disagrees"]) for c in conv[b]) for b in conv},
    }
    for b, p in paper.items():
        out[f"flat_v_pct_{b}"] = _worst([f["v_err_pct"] for f in p["flat"]])
        out[f"flat_omega_pct_{b}"] = _worst([f["omega_err_pct"] for f in p["flat"]])
        out[f"paper_checks_{b}"] = all(p[k]["ok"] for k in ("climbs_35", "tips_driving_40", "tips_sideways_50",
                                                            "bad_actions")) and not p["physics_error_steps"]
    out["cost_batch"] = rates.get("batch")
    out["c_steps_per_s"] = round(rates.get("c", float("nan")), 1)
    out["mjx_over_c"] = round(rates.get("mjx", float("nan")) / rates.get("c", float("nan")), 3)
    meets = {
        "1_agreement": (out["end_gap_m"] <= t["end_gap_m"] and out["yaw_gap_pct"] <= t["yaw_gap_pct"]
                        and not out["flip_disagreements_mjx_vs_c"]),
        "2_convergence": (max(out["convergence_c_pct"], out["convergence_mjx_pct"]) <= t["convergence_pct"]
                          and not any(out[f"flip_disagreements_{b}_vs_reference"] for b in conv)),
        "3_parking": max(out["creep_c_m"], out["creep_mjx_m"]) <= t["creep_m"],
        "4_paper": bool(paper) and all(out[f"paper_checks_{b}"] and _within(out[f"flat_v_pct_{b}"], t["flat_v_pct"])
                                       and _within(out[f"flat_omega_pct_{b}"], t["flat_omega_pct"]) for b in paper)
                   and not out["any_nan"],
        "5_cost": None,  # set in main once robot v1's rate is known
    }
    return {**out, "meets": meets}


def main(argv=None):
    args = parse_args(argv)
    refuse_dirty_tree(args.allow_dirty, args.out)
    t0 = time.perf_counter()
    folder = scratch_folder()
    config = {"mode": "quick" if args.quick else "full", "candidates": {n: CANDIDATES[n].describe() for n in args.candidates},
              "scenarios": args.scenarios, "calibrated_layouts": args.layouts, "layout_keys": list(range(1, args.layouts + 1)),
              "suite": suite.SUITE, "ramp_suite": {k: {"start_yaw": y, "commands": c} for k, (y, c) in suite.RAMP_SUITE.items()},
              "ramp_deg": suite.RAMP_DEG, "targets": suite.TARGETS, "settle_steps": suite.SETTLE_STEPS,
              "paper_backends": args.paper_backends,
              "definitions": {"end_gap_m": "|xy_mjx(t) - xy_c(t)|, t = 12 s or the first step either tips past 60 deg",
                              "yaw_gap_pct": "100 |dyaw_a - dyaw_b| / max(|dyaw_b|, 1 rad), b = C (point 1) or the reference (point 2)",
                              "path_err_pct": "100 |path_a - path_b| / max(path_b, 1 m)",
                              "creep_m": "|xyz(12 s) - xyz(2 s)| under env.rest_action()",
                              "steps_per_s": f"htron_goal/calibrated: {args.layouts * len(suite.SUITE)} envs ({args.layouts} layouts x "
                                             f"{len(suite.SUITE)} commands) x 120 control steps / wall time of a second "
                                             "jitted rollout call (batch 36 at the default 6 layouts)"}}
    results = {}
    for name in args.candidates:
        cand = CANDIDATES[name]
        print(f"[{name}] {cand.note}", flush=True)
        motion, rates = suite.measure_motion(cand, args.scenarios, args.layouts, folder)
        paper = {b: suite.measure_paper(cand, folder, b) for b in args.paper_backends}
        results[name] = {"summary": summarise(motion, paper, rates), "rates": rates,
                         "motion": motion, "paper": paper}
        print(f"  {name}: {results[name]['summary']}", flush=True)
        out = manifest(config=config, seeds=config["layout_keys"], wall_time_s=time.perf_counter() - t0,
                       complete=False, load=list(os.getloadavg()), results=results)
        atomic_write_json(os.path.join(args.out, "physics.json"), out)
    legacy = results.get(LEGACY.name, {}).get("rates", {}).get("c")
    for r in results.values():  # point 5: each model against robot v1, same run
        ratio = round(r["rates"]["c"] / legacy, 3) if legacy and "c" in r["rates"] else None
        r["summary"]["c_cost_ratio_vs_legacy"] = ratio
        r["summary"]["meets"]["5_cost"] = ratio is not None and ratio >= suite.TARGETS["cost_ratio_vs_legacy"]
    out = manifest(config=config, seeds=config["layout_keys"], wall_time_s=time.perf_counter() - t0,
                   complete=True, load=list(os.getloadavg()), results=results)
    atomic_write_json(os.path.join(args.out, "physics.json"), out)
    plot(results, suite.TARGETS, os.path.join(args.out, "physics.png"))
    print(f"wrote {args.out}/physics.json, physics.png in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
