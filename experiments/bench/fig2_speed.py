"""`make reproduce-fig2` (the paper's six methods) from a fresh clone, today's code beside an
earlier commit, on one machine in one run (results/bench/fig2_speed.json; `make bench-fig2-speed`).

    python -m experiments.bench.fig2_speed [--baseline REV] [--arms baseline threads processes ...]

Each arm is a fresh `git worktree` (no venv, no checkpoints, no results but the committed ones)
in which `make venv` and then `make reproduce-fig2` run, each timed, one arm after the other:
exactly what a newcomer runs, split into its set-up and its figure. The arms:

    baseline          the --baseline commit, as it ran then (default: fig2_speed_baseline.json's,
                      the code before the portable compile and the obstacle split; threads)
    threads           HEAD, programs as threads of one process (HTRON_ENGINE=threads)
    processes         HEAD, programs in local worker processes sharing the CPUs (the default)
    pinned-processes  HEAD, worker processes each confined to its own CPU

The default engine's arm then times `QUICK=1 make reproduce-fig2` in the same clone (its own
checkpoints and outputs: nothing of the full run is reused but the venv). It records each arm's walls, its manifest's per-program train times and compile seconds,
the load average before and after, and whether HEAD's outputs reproduce the committed
results/calibrated/fig2 (experiments/common/reproduced.py). The ratio of each HEAD arm's figure
wall to the baseline's is read against the goal of 0.8. Run it on a quiet machine: the ratios
are only as good as the quiet, which the load averages show.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import shutil
import subprocess
import tempfile
import time
from contextlib import redirect_stdout

from experiments.common import revisions
from experiments.common.provenance import add_allow_dirty_argument, atomic_write_json, manifest, refuse_dirty_tree

OUT = "results/bench/fig2_speed.json"
FIGURE = "results/calibrated/fig2"
QUICK_FIGURE = os.path.join("results/quick", os.path.relpath(FIGURE, "results"))  # QUICK=1 writes here
GOAL = 0.8  # HEAD's wall at most 0.8x the baseline's
with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "fig2_speed_baseline.json")) as _f:
    BASELINE = json.load(_f)["baseline"]
ARMS = {"baseline": None, "threads": "threads", "processes": "processes",
        "pinned-processes": "pinned-processes"}  # arm -> HTRON_ENGINE
TIMEOUT_S = 3600
DEFAULT_ENGINE = "threads"  # what `make reproduce-fig2` runs (experiments/sweeps/cluster.py): its arm also times QUICK=1


def timed(argv, cwd, env, timeout_s, what):
    t0 = time.perf_counter()
    done = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout_s)
    if done.returncode:
        raise RuntimeError(f"{what} failed (exit {done.returncode}): {done.stderr[-2000:]}")
    return round(time.perf_counter() - t0, 1)


def newcomer_env(*also_drop) -> dict:
    """This process's environment less what would steer a fresh clone's `make` away from what a
    newcomer runs: our venv and paths, a parent make's flags, a scheduler or engine choice."""
    drop = ("DASK_SCHEDULER_ADDRESS", "HTRON_ENGINE", "VIRTUAL_ENV", "PYTHONPATH", "MAKEFLAGS", "MAKELEVEL", *also_drop)
    return {k: v for k, v in os.environ.items() if k not in drop}


def run_arm(name: str, rev: str, engine, parent: str, timeout_s: int, quick: bool = False) -> dict:
    """One arm from a fresh clone: the walls of `make venv` and `make reproduce-fig2`, what the
    figure's manifest says of its programs, and (today's code) its reproduction of the committed files."""
    path = revisions.worktree(rev, os.path.join(parent, name, rev.replace("/", "_")))
    env = newcomer_env()
    if engine:
        env["HTRON_ENGINE"] = engine
    if quick:
        env["QUICK"] = "1"
    figure = QUICK_FIGURE if quick else FIGURE
    commit = revisions.head(path)
    print(f"{name}: {commit[:10]}, engine {engine or 'as at that commit'} ...", flush=True)
    venv_s = timed(["make", "venv"], path, env, timeout_s, f"arm {name}: make venv")
    load_before = list(os.getloadavg())
    figure_s = timed(["make", "reproduce-fig2"], path, env, timeout_s, f"arm {name}: make reproduce-fig2")
    with open(os.path.join(path, figure, "manifest.json")) as f:
        m = json.load(f)
    record = {"commit": commit, "engine_env": engine, "make_venv_s": venv_s, "make_reproduce_fig2_s": figure_s,
              "from_scratch_s": round(venv_s + figure_s, 1), "manifest_wall_s": m["wall_time_s"],
              "loadavg_before": load_before, "loadavg_after": list(os.getloadavg()),
              "train_wall_time_s": m.get("train_wall_time_s"), "engine": m.get("engine"),
              "xla_flags": m.get("xla_flags"), "training_code": m.get("training_code")}
    if engine:  # today's code: does it give the committed numbers?
        record["reproduction"] = reproduction(path, figure)
    if engine == DEFAULT_ENGINE and not quick:  # the README's smoke run, after the full one (nothing shared)
        record["quick_reproduce_fig2_s"] = timed(["make", "reproduce-fig2"], path, {**env, "QUICK": "1"}, timeout_s,
                                                 f"arm {name}: QUICK=1 make reproduce-fig2")
        record["quick_from_scratch_s"] = round(venv_s + record["quick_reproduce_fig2_s"], 1)
        record["quick_reproduction"] = reproduction(path, QUICK_FIGURE)
    print(f"{name}: venv {venv_s:.0f} s, figure {figure_s:.0f} s (load {load_before[0]:.1f} -> "
          f"{record['loadavg_after'][0]:.1f})", flush=True)
    return record


def reproduction(path: str, figure: str) -> dict:
    """What the reproduction report says of each output of `figure` in the checkout at `path`
    against that checkout's committed files ("byte-identical ...", "the same numbers ...", or what differs)."""
    from experiments.common.reproduced import report

    with redirect_stdout(io.StringIO()):
        lines = report(os.path.join(path, figure), repo=path)
    return {os.path.relpath(k, path) if os.path.isabs(k) else k: v for k, v in lines.items()}


def summary(arms: dict) -> dict:
    base = arms.get("baseline")
    out = {"goal_ratio_max": GOAL}
    for name, arm in arms.items():
        if base and name != "baseline":
            ratio = round(arm["make_reproduce_fig2_s"] / base["make_reproduce_fig2_s"], 3)
            out[f"{name}_over_baseline"] = ratio
            out[f"{name}_meets_goal"] = ratio <= GOAL
    for name in ("processes", "pinned-processes"):
        if "threads" in arms and name in arms:
            out[f"{name}_over_threads"] = round(arms[name]["make_reproduce_fig2_s"] /
                                                arms["threads"]["make_reproduce_fig2_s"], 3)
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", default=BASELINE, help="the commit to compare with (default: fig2_speed_baseline.json's)")
    parser.add_argument("--arms", nargs="+", default=list(ARMS), choices=list(ARMS), help="which arms, in this order")
    parser.add_argument("--timeout", type=int, default=TIMEOUT_S, help=f"seconds per arm (default {TIMEOUT_S})")
    parser.add_argument("--quick", action="store_true", help="QUICK=1 make reproduce-fig2 in every arm (a smoke test)")
    parser.add_argument("--out", default=OUT, help=f"where to write (default {OUT})")
    args = add_allow_dirty_argument(parser).parse_args(argv)
    if args.timeout < 1:
        parser.error(f"--timeout must be >= 1, got {args.timeout}")
    refuse_dirty_tree(args.allow_dirty, args.out)
    head = revisions.head()
    parent = tempfile.mkdtemp(prefix="fig2_speed_")
    arms, t0 = {}, time.perf_counter()
    try:
        for name in args.arms:
            rev = args.baseline if name == "baseline" else head
            arms[name] = run_arm(name, rev, ARMS[name], parent, args.timeout, args.quick)
    finally:
        shutil.rmtree(parent, ignore_errors=True)
        revisions.prune_worktrees()
    report = manifest(config={"baseline": args.baseline, "arms": args.arms, "quick": args.quick, "figure": FIGURE,
                              "commands_per_arm": ["make venv", "make reproduce-fig2"]},
                      seeds=list(range(6)), wall_time_s=time.perf_counter() - t0)
    report["arms"], report["summary"] = arms, summary(arms)
    atomic_write_json(args.out, report)
    print(json.dumps(report["summary"], indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
