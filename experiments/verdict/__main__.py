"""CLI of the verdict at 20 seeds: `python -m experiments.verdict [--quick] [--jobs N] [--readout-only]
[--without-added]` (make reproduce-verdict).

Trains every cell of protocol amendment 8 (experiments/verdict/cells.py), one joint program
each, checkpointed under results/checkpoints (rerun the same command to resume), then writes
per_seed.csv, differences.csv, differences.md, verdict.png and manifest.json to results/verdict/
(results/quick/verdict/ with --quick, a smoke test, not evidence). --readout-only trains
nothing: it recomputes differences.csv, differences.md and verdict.png from the folder's
per_seed.csv (and the prefix check from its manifest.json) and records that in
readout_manifest.json. --without-added trains and reads the paper's six only: SAC's cells
(amendment 14 (e), about 11 h on 2 cores) are then pending, and its read-outs are left out.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import time

from experiments.common.backend import on_backend
from experiments.common.cli import compile_for_a_smoke_test, experiment_parser, output_folder, write_readout_manifest
from experiments.common.provenance import (atomic_write_csv, atomic_write_json, atomic_write_text, manifest,
                                           refuse_dirty_tree)
from experiments.common.reproduced import report
from experiments.paper.settings import checkpoint_dir
from experiments.sweeps.programs import run_joint_programs
from experiments.verdict import cells as c
from experiments.common.rows import load_rows
from experiments.verdict import readout, rl, slices
from experiments.verdict.scales import cell_scales

OUTPUTS = ["differences.csv", "differences.md", "words.csv", "verdict.png", "which_method.csv", "rl_report.csv", "rl_report.md",
           "profiles.png"]
SCALE_TYPES = dict(random_return=float, dwa_return=float, ego_graph_return=float, planner_return=float, episodes=int)


def parse_args(argv=None):
    p = experiment_parser("python -m experiments.verdict", __doc__, "verdict",
                          "2 seeds, 4-episode cells (budget 40): a smoke test")
    p.add_argument("--readout-only", action="store_true",
                   help="train nothing: recompute the tables from the folder's per_seed.csv")
    p.add_argument("--without-added", action="store_true",
                   help="the paper's six only: the methods added by amendments (SAC) are left out, pending")
    p.add_argument("--slice", choices=slices.GROUPS, default=None,
                   help="train one slice (experiments/verdict/slices.py): this group of methods, --cells, --seeds")
    p.add_argument("--cells", choices=slices.CELL_SETS, default="all", help="a slice's cells (default all)")
    p.add_argument("--seeds", default=None, help="a slice's seeds, first-last (default: every verdict seed)")
    p.add_argument("--assemble", action="store_true", help="write the verdict from the folder's slices")
    args = p.parse_args(argv)
    if sum([args.readout_only, args.assemble, args.slice is not None]) > 1:
        p.error("--readout-only, --assemble and --slice are three ways to run: give one")
    if args.seeds is not None:
        first, _, last = args.seeds.partition("-")
        size = c.QUICK if args.quick else c.FULL
        try:
            args.seeds = tuple(range(int(first), int(last or first) + 1))
        except ValueError:
            p.error(f"--seeds must be first-last, got {args.seeds!r}")
        if not args.seeds or not set(args.seeds) <= set(size["seeds"]):
            p.error(f"--seeds must lie in the verdict's seeds {size['seeds'][0]}-{size['seeds'][-1]}, got {args.seeds}")
    if args.slice is None and (args.seeds is not None or args.cells != "all"):
        p.error("--seeds and --cells choose a slice: give --slice too")
    return args


def load_scales(path) -> dict:
    """{cell: its scales.csv row} (the row's `scale` None where the planners do no better than random);
    {} when the folder has none (a verdict made before amendment 14: no return equivalence to show)."""
    if not os.path.exists(path):
        return {}
    rows = load_rows(path, SCALE_TYPES)
    return {r["cell"]: {**r, "scale": float(r["scale"]) if r["scale"] not in ("", "None") else None} for r in rows}


def write_tables(folder, rows, check, last, scales):
    """differences.csv/.md, the verdict in words (words.csv), verdict.png, the user's table (which_method.csv) and the RL report
    (rl_report.csv/.md, profiles.png) from the per-seed rows and the cells' scales; returns the markdown."""
    diffs = readout.differences(rows, readout.load_ranking(), {c: s["scale"] for c, s in scales.items()})
    for d in diffs:
        d["prefix_check"] = ("passed" if check["identical"] else "FAILED") if d["cell"] == "budget" else ""
    usable = {c: s for c, s in scales.items() if s["scale"] is not None}
    report = rl.report_rows(rows, usable)
    diffs_md, report_md = readout.markdown(diffs), rl.markdown(report)  # every read-out computed before the first file is written
    which = readout.which_method_rows(rows, last)
    os.makedirs(folder, exist_ok=True)
    atomic_write_csv(os.path.join(folder, "rl_report.csv"), report or [dict(statistic="none")])
    atomic_write_text(os.path.join(folder, "rl_report.md"), report_md)
    rl.plot_profiles(rows, usable, os.path.join(folder, "profiles.png"))
    atomic_write_csv(os.path.join(folder, "which_method.csv"), which)
    atomic_write_csv(os.path.join(folder, "differences.csv"), diffs)
    atomic_write_csv(os.path.join(folder, "words.csv"), readout.word_counts(diffs))
    atomic_write_text(os.path.join(folder, "differences.md"), diffs_md)
    readout.plot(diffs, os.path.join(folder, "verdict.png"))
    return diffs_md + "\n" + report_md


def readout_only(folder):
    t0 = time.time()
    rows = readout.load_per_seed(os.path.join(folder, "per_seed.csv"))
    with open(os.path.join(folder, "manifest.json")) as f:
        run = json.load(f)
    scales = load_scales(os.path.join(folder, "scales.csv"))
    md = write_tables(folder, rows, run["prefix_check"], run["config"]["last_episodes"], scales)
    write_readout_manifest(folder, "results/study/protocol.md (amendments 8, 10, 13 and 14)",
                           [os.path.join(folder, f) for f in ("per_seed.csv", "manifest.json", "scales.csv")
                            if os.path.exists(os.path.join(folder, f))] + [readout.TUNING],
                           rows, t0, OUTPUTS, best_gaussian_ranking=list(readout.load_ranking()),
                           scales="scales.csv" if scales else "none: no return margin, no RL report")
    print(md)


def main(argv=None):
    args = parse_args(argv)
    if args.quick:  # a smoke test compiles as `make test` does (before anything computes)
        compile_for_a_smoke_test()
    folder = output_folder(args, "verdict")
    refuse_dirty_tree(args.allow_dirty, folder)
    if args.readout_only:
        return readout_only(folder)
    t0 = time.time()
    try:
        cells = [dataclasses.replace(cell, specs=tuple(on_backend(s, args.backend) for s in cell.specs))
                 for cell in c.make_cells(args.quick, with_added=not args.without_added)]
    except (ValueError, OSError) as e:
        sys.exit(f"python -m experiments.verdict: {e}")
    size = c.QUICK if args.quick else c.FULL
    config = {"protocol": "results/study/protocol.md (amendments 8, 10, 13 and 14)", "quick": args.quick,
              "jobs": args.jobs, "backend": args.backend, "last_episodes": size["last"], "sigma": c.SIGMA,
              "preset": c.PRESET}
    if args.assemble:
        return finish(folder, size, slices.assemble(folder, cells, size, write_outputs(args.quick, size), config))
    if args.slice is not None:
        cells = slices.slice_cells(cells, args.slice, args.cells, args.seeds or size["seeds"])
    engine = []  # how its programs ran, for the manifest
    by_program = run_joint_programs(c.programs_of(cells), checkpoint_dir(), args.jobs, engine_fn=engine.append)
    results = c.cell_results(cells, by_program)
    if args.slice is not None:
        out = slices.write_slice(folder, slices.name_of(args.slice, args.cells, args.seeds or size["seeds"]), cells,
                                 results, size, engine, by_program, t0, config)
        print(f"wrote {out}/ in {time.time() - t0:.0f} s")
        return None
    check = readout.prefix_check(results["budget"], results["fig2/goal"], size["updates"])
    rows = [row for cell in cells for row in readout.per_seed_rows(cell, results[cell.name], size["last"])]
    md = write_outputs(args.quick, size)(folder, cells, rows, check, t0, {**config, "with_added": not args.without_added},
                                         engine=engine,
                                         train_wall_time_s={n: round(r[0].wall_time_s, 2) for n, r in by_program.items()},
                                         resumed_updates={n: r[0].resumed_from for n, r in by_program.items()})
    return finish(folder, size, md)


def write_outputs(quick, size):
    """The writer of a verdict folder from its per-seed rows, for an uncut run and an assembled one:
    the cells' scales (amendment 14 (f)), the tables, per_seed.csv, scales.csv and manifest.json."""
    def write(folder, cells, rows, check, t0, config, **record):
        scale_rows = cell_scales(cells, quick)  # a random policy and the planners per cell
        md = write_tables(folder, rows, check, size["last"], {r["cell"]: r for r in scale_rows})
        atomic_write_csv(os.path.join(folder, "per_seed.csv"), rows)
        atomic_write_csv(os.path.join(folder, "scales.csv"), scale_rows)
        atomic_write_json(os.path.join(folder, "manifest.json"), manifest(
            config={**config, "methods": list(dict.fromkeys(s.method for cell in cells for s in cell.specs)),
                    "cells": {cell.name: {"reading": cell.reading, "scenario": cell.scenario, "reads": dict(cell.reads),
                                          "run_keys": {s.method: s.key() for s in cell.specs},
                                          "env_overrides": dict(cell.specs[0].env_overrides),
                                          "algo_overrides": {s.method: dict(s.algo_overrides) for s in cell.specs}}
                              for cell in cells}},
            seeds=size["seeds"], wall_time_s=time.time() - t0, prefix_check=check,
            outputs=["per_seed.csv", "scales.csv", *OUTPUTS], **record))
        return md, check

    return write


def finish(folder, size, written):
    md, check = written
    print(md)
    if not check["identical"]:
        print(f"WARNING: the 10x runs' first {size['updates']} episodes differ from the 1x cell: {check}; "
              "the budget cell's 1x/3x reads are flagged FAILED in differences.csv", file=sys.stderr)
    print(f"wrote {folder}/")
    report(folder)


if __name__ == "__main__":
    main()
