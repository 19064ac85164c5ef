"""Collect the wall times of the reproduction runs into results/bench/reproduce.json.

    python -m experiments.bench.reproduce        (`make bench-reproduce`, part of `make bench`)

It does not re-run anything: each `make reproduce-*` records its wall time in its own
manifest (results/<target>/manifest.json, results/quick/<target>/ for QUICK=1); this gathers
them beside the project's speed targets (full Fig. 2 <= 20 min, aimed at 300 s; QUICK=1 <= 60 s;
the study <= 60 min, QUICK=1 <= 5 min; the positive control <= 10 min, the mechanism <= 15 min,
the 20-seed verdict <= 60 min; the learning ablation is listed with no target of its own),
with each run's git commit, date, device and whether it started from scratch. A run that
resumed from checkpoints is listed but not compared with the targets: its time is partial.
Targets whose manifest is absent here (e.g. results/quick/ is not committed) keep the entry
of the previous collection.
"""

from __future__ import annotations

import argparse
import json
import os

from experiments.common.provenance import add_allow_dirty_argument, atomic_write_json, manifest, refuse_dirty_tree

TARGETS = {  # name -> (manifest path, seconds allowed, seconds aimed at)
    "fig2": ("results/fig2/manifest.json", 1200, 300),
    "fig3": ("results/fig3/manifest.json", None, None),
    "quick/fig2": ("results/quick/fig2/manifest.json", None, 60),
    # the study's calibrated preset (the default of `make reproduce-fig2`), same targets
    "calibrated/fig2": ("results/calibrated/fig2/manifest.json", 1200, 300),
    "calibrated/fig3": ("results/calibrated/fig3/manifest.json", None, None),
    "quick/calibrated/fig2": ("results/quick/calibrated/fig2/manifest.json", None, 60),
    # the verdict's parts (control, mechanism, ablation, verdict), each from one make target
    "control": ("results/control/manifest.json", 600, None),
    "mechanism": ("results/mechanism/mechanism.json", 900, None),
    "ablation": ("results/ablation/manifest.json", None, None),  # the learning ablation (amendment 9)
    "verdict": ("results/verdict/manifest.json", 3600, None),
}
OUT = "results/bench/reproduce.json"
# The interpretation study (full <= 60 min, QUICK=1 <= 5 min): `make study`'s end-to-end
# time (manifest_all.json) when one invocation made every stage, else the sum of its stage runs.
STUDY = {"study": ("results/study", 3600), "quick/study": ("results/quick/study", 300)}


def scenario_seconds(m):
    """Training seconds per scenario: keyed by scenario (one joint program per scenario and
    sigma), or by method/scenario in manifests of separate programs (summed)."""
    out = {}
    for run, seconds in m.get("train_wall_time_s", {}).items():
        scenario = run.split("/")[-1]
        out[scenario] = round(out.get(scenario, 0.0) + seconds, 1)
    return out


def entry(m, allowed, aimed):
    resumed = {k: v for k, v in m.get("resumed_updates", {}).items() if v}
    e = {
        "wall_time_s": m["wall_time_s"],
        "wall_time_min": round(m["wall_time_s"] / 60, 1),
        "from_scratch": not resumed,
        "command": m["command"],
        "git_commit": m["git_commit"],
        "date_utc": m["date_utc"],
        "device": m["device"],
        "jobs": m["config"].get("jobs", 1),
        "seeds": m["seeds"],
        "num_updates": m["config"].get("num_updates"),
        "train_seconds_per_scenario (summed over methods)": scenario_seconds(m),
    }
    if resumed:
        e["resumed_updates"] = resumed
    if e["from_scratch"]:
        if allowed is not None:
            e[f"meets_limit_{allowed}s"] = m["wall_time_s"] <= allowed
        if aimed is not None:
            e[f"meets_goal_{aimed}s"] = m["wall_time_s"] <= aimed
    return e


def study_entry(root, allowed):
    """The study's wall time: manifest_all.json's when one `study all` made every stage (its
    end-to-end time), else the sum over the stage runs, each shared run counted once."""
    whole = os.path.join(root, "manifest_all.json")
    paths = [os.path.join(root, f"manifest_{stage}.json") for stage in ("planners", "select", "tune")]
    for sub in ("learning", "learnability"):  # tuning/'s sweeps are inside manifest_tune's time
        for folder, _, files in sorted(os.walk(os.path.join(root, sub))):
            paths += [os.path.join(folder, "manifest.json")] if "manifest.json" in files else []
    parts, shared = {}, {}
    for path in paths:
        if os.path.exists(path):
            with open(path) as f:
                m = json.load(f)
            run = m.get("shared_run", {}).get("id")
            parts[os.path.relpath(path, root)] = {"wall_time_s": round(m["wall_time_s"], 1), "shared_run": run,
                                                  "git_commit": m["git_commit"], "date_utc": m["date_utc"],
                                                  "resumed": any(m.get("resumed_updates", {}).values())}
            if run:
                shared[run] = max(shared.get(run, 0.0), m["wall_time_s"])
    if not parts:
        return None
    commits = {p["git_commit"] for p in parts.values()}
    summed = round(sum(p["wall_time_s"] for p in parts.values() if not p["shared_run"]) + sum(shared.values()), 1)
    e = {"command": "make study" + (" QUICK=1" if "quick" in root else ""), "runs": parts,
         "git_commit": max(parts.values(), key=lambda p: p["date_utc"])["git_commit"]}
    if os.path.exists(whole):
        with open(whole) as f:
            m = json.load(f)
        if {m["git_commit"]} == commits:  # every stage run was this invocation's
            scratch = m["config"]["from_scratch"] and not any(p["resumed"] for p in parts.values())
            total = round(m["wall_time_s"], 1)
            return {**e, "wall_time_s": total, "wall_time_min": round(total / 60, 1), "from_scratch": scratch,
                    f"meets_limit_{allowed}s": total <= allowed, "stage_runs_summed_s": summed,
                    "note": "end to end: one `study all` (manifest_all.json) made every stage",
                    "date_utc": m["date_utc"]}
    return {**e, "wall_time_s": summed, "wall_time_min": round(summed / 60, 1), "from_scratch": False,
            f"meets_limit_{allowed}s": summed <= allowed,
            "note": "sum of the stage runs' own wall times (each shared run once), made in several invocations"
                    + ("" if len(commits) == 1 else " at several commits")}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=OUT, help=f"where to write (default {OUT})")
    args = add_allow_dirty_argument(parser).parse_args(argv)
    refuse_dirty_tree(args.allow_dirty, args.out)
    previous = {}
    if os.path.exists(args.out):
        with open(args.out) as f:
            previous = json.load(f).get("runs", {})
    runs = {}
    for name, (path, allowed, aimed) in TARGETS.items():
        if os.path.exists(path):
            with open(path) as f:
                runs[name] = entry(json.load(f), allowed, aimed)
        elif name in previous:
            runs[name] = {**previous[name], "note": f"{path} absent at this collection; entry kept from the previous one"}
    for name, (root, allowed) in STUDY.items():
        e = study_entry(root, allowed)
        if e is not None:
            runs[name] = e
        elif name in previous:
            runs[name] = {**previous[name], "note": f"{root} absent at this collection; entry kept from the previous one"}
    collects = {**{k: v[0] for k, v in TARGETS.items()}, **{k: v[0] + "/**/manifest*.json" for k, v in STUDY.items()}}
    report = manifest(config={"collects": collects}, seeds=[], wall_time_s=0.0)
    report["runs"] = runs
    atomic_write_json(args.out, report)
    for name, e in runs.items():
        print(f"{name}: {e['wall_time_s']:.0f} s ({e['wall_time_min']} min), from scratch: {e['from_scratch']}, "
              f"commit {e['git_commit'][:10]}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
