"""`make test` from a fresh clone, today's code beside an earlier commit, on one machine in one run
(results/bench/make_test.json; `make bench-test`).

    python -m experiments.bench.make_test [--baseline REV] [--arms baseline head]

Each arm is a fresh `git worktree` (no venv, no caches) in which `make venv` and then `make test`
run, each timed, one arm after the other: what `.ci/run` does. The baseline (default:
make_test_baseline.json's) is the last commit whose fast suite met the goal of 5 minutes from a
clean clone, venv included, so the ratio says whether the suite grew or the machine slowed: the
machine is shared, and its speed moves the walls by more than a change to the suite does. An arm
whose suite fails is recorded with its counts, not dropped; the run exits 1 if today's fails.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

from experiments.bench.fig2_speed import newcomer_env, timed
from experiments.common import revisions
from experiments.common.provenance import add_allow_dirty_argument, atomic_write_json, manifest, refuse_dirty_tree

OUT = "results/bench/make_test.json"
GOAL_S = 300  # `make test` from a clean clone, venv included, on the quiet 2-core machine
with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "make_test_baseline.json")) as _f:
    BASELINE = json.load(_f)["baseline"]
TIMEOUT_S = 3600
COUNTS = ("passed", "failed", "skipped", "deselected", "xfailed", "xpassed", "error", "errors")


def pytest_summary(output: str) -> dict:
    """pytest's last line ("643 passed, 8 warnings in 517.99s (0:08:37)") as counts and seconds, and
    the slowest tests it listed (--durations), slowest first."""
    final = [line.strip("= ") for line in output.splitlines()]
    final = [line for line in final if re.fullmatch(r"(\d+ \w+, )*\d+ \w+ in [\d.]+s( \(.*\))?", line)]
    last = final[-1] if final else ""
    out = {name: int(n) for n, name in re.findall(r"(\d+) (\w+)", last) if name in COUNTS}
    if "errors" in out:
        out["error"] = out.pop("errors")
    seconds = re.search(r"\bin ([\d.]+)s\b", last)
    out["pytest_s"] = float(seconds.group(1)) if seconds else None
    out["slowest"] = [[float(s), phase, test] for s, phase, test in
                      re.findall(r"^([\d.]+)s (call|setup|teardown) +(\S+)$", output, flags=re.M)]
    return out


def run_arm(name: str, rev: str, parent: str, timeout_s: int) -> dict:
    path = revisions.worktree(rev, os.path.join(parent, name))
    env = newcomer_env("XLA_FLAGS")  # `make test` sets its own
    commit = revisions.head(path)
    print(f"{name}: {commit[:10]} ...", flush=True)
    venv_s = timed(["make", "venv"], path, env, timeout_s, f"arm {name}: make venv")
    load_before = list(os.getloadavg())
    t0 = time.perf_counter()
    done = subprocess.run(["make", "test"], cwd=path, env=env, capture_output=True, text=True, timeout=timeout_s)
    test_s = round(time.perf_counter() - t0, 1)
    record = {"commit": commit, "make_venv_s": venv_s, "make_test_s": test_s, "from_scratch_s": round(venv_s + test_s, 1),
              "make_test_exit": done.returncode, "loadavg_before": load_before, "loadavg_after": list(os.getloadavg()),
              **pytest_summary(done.stdout)}
    print(f"{name}: venv {venv_s:.0f} s, make test {test_s:.0f} s, exit {done.returncode}, "
          f"{record.get('passed', 0)} passed, {record.get('failed', 0)} failed", flush=True)
    return record


def summary(arms: dict) -> dict:
    out = {"goal_from_scratch_s_max": GOAL_S}
    for name, arm in arms.items():
        out[f"{name}_meets_goal"] = arm["make_test_exit"] == 0 and arm["from_scratch_s"] <= GOAL_S
    if "baseline" in arms and "head" in arms:
        out["head_over_baseline"] = round(arms["head"]["make_test_s"] / arms["baseline"]["make_test_s"], 3)
        out["head_tests_over_baseline"] = round(arms["head"].get("passed", 0) / max(arms["baseline"].get("passed", 0), 1), 3)
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", default=BASELINE, help="the commit to compare with (default: make_test_baseline.json's)")
    parser.add_argument("--arms", nargs="+", default=["baseline", "head"], choices=["baseline", "head"],
                        help="which arms, in this order")
    parser.add_argument("--timeout", type=int, default=TIMEOUT_S, help=f"seconds per command (default {TIMEOUT_S})")
    parser.add_argument("--out", default=OUT, help=f"where to write (default {OUT})")
    args = add_allow_dirty_argument(parser).parse_args(argv)
    if args.timeout < 1:
        parser.error(f"--timeout must be >= 1, got {args.timeout}")
    if len(set(args.arms)) != len(args.arms):
        parser.error(f"--arms names an arm twice: {args.arms}")
    if "baseline" in args.arms and subprocess.run(["git", "rev-parse", "--verify", "--quiet", f"{args.baseline}^{{commit}}"],
                                                  cwd=revisions.ROOT, capture_output=True).returncode:
        parser.error(f"--baseline must name a commit of this repository, got {args.baseline!r}")
    refuse_dirty_tree(args.allow_dirty, args.out)
    head, parent, arms, t0 = revisions.head(), tempfile.mkdtemp(prefix="make_test_"), {}, time.perf_counter()
    try:
        for name in args.arms:
            arms[name] = run_arm(name, args.baseline if name == "baseline" else head, parent, args.timeout)
    finally:
        shutil.rmtree(parent, ignore_errors=True)
        revisions.prune_worktrees()
    report = manifest(config={"baseline": args.baseline, "arms": args.arms, "commands_per_arm": ["make venv", "make test"]},
                      seeds=[], wall_time_s=time.perf_counter() - t0)
    report["arms"], report["summary"] = arms, summary(arms)
    atomic_write_json(args.out, report)
    print(json.dumps(report["summary"], indent=1))
    print(f"wrote {args.out}")
    if "head" in arms and arms["head"]["make_test_exit"]:
        sys.exit(f"python -m experiments.bench.make_test: today's make test failed (exit {arms['head']['make_test_exit']})")


if __name__ == "__main__":
    main()
