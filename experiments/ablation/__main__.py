"""CLI of the learning ablation: `python -m experiments.ablation [--quick] [--jobs N] [--readout-only]`
(make reproduce-ablation).

Trains amendment 9's runs (experiments/ablation/cells.py: HTRON and Reinforce, each as the paper
writes it, with a per-episode return normalisation, with 10 episodes per update, and with both;
1200 episodes each on the calibrated goal scene), checkpointed under results/checkpoints (rerun
to resume), then writes per_seed.csv, summary.csv, summary.md, curves.png and manifest.json to
results/ablation/ (results/quick/ablation/ with --quick: a smoke test, not evidence).
These are ablations, not the paper's method. --readout-only trains nothing: it recomputes
summary.csv and summary.md from the folder's per_seed.csv and records that in
readout_manifest.json (curves.png needs the per-episode runs and is left as it is).
"""

from __future__ import annotations

import os
import sys
import time

from experiments.ablation import cells as c
from experiments.ablation import readout
from experiments.common.backend import DEFAULT_BACKEND, on_backend
from experiments.common.cli import compile_for_a_smoke_test, experiment_cli, output_folder, write_readout_manifest
from experiments.common.provenance import (atomic_write_csv, atomic_write_json, atomic_write_text, manifest,
                                           refuse_dirty_tree)
from experiments.common.reproduced import report
from experiments.paper.settings import checkpoint_dir
from experiments.sweeps.programs import run_joint_programs

TITLE = ("ABLATION, not the paper's method (protocol amendment 9): HTRON and Reinforce on the calibrated goal scene,\n"
         "paper variant vs per-episode return normalisation vs 10 episodes per update, equal total episodes")


parse_args = experiment_cli("python -m experiments.ablation", __doc__, "ablation",
                            "2 seeds, 100 episodes read at 10/30/100: a smoke test",
                            "train nothing: recompute summary.csv and summary.md from the folder's per_seed.csv")


def readout_only(folder):
    t0 = time.time()
    rows = readout.load_per_seed(os.path.join(folder, "per_seed.csv"))
    table = readout.summary(rows)
    md = readout.markdown(table)
    atomic_write_csv(os.path.join(folder, "summary.csv"), table)
    atomic_write_text(os.path.join(folder, "summary.md"), md)
    write_readout_manifest(folder, "results/study/protocol.md (amendments 9 and 10)", [os.path.join(folder, "per_seed.csv")],
                           rows, t0, ["summary.csv", "summary.md"], what="ablation, not the paper's method")
    print(md)


def main(argv=None):
    args = parse_args(argv)
    if args.quick:  # a smoke test compiles as `make test` does (before anything computes)
        compile_for_a_smoke_test()
    refuse_dirty_tree(args.allow_dirty, output_folder(args, "ablation"))
    if args.readout_only:
        return readout_only(output_folder(args, "ablation"))
    t0 = time.time()
    size = c.QUICK if args.quick else c.FULL
    programs = {name: [c.Run(r.method, r.variant, on_backend(r.spec, args.backend)) for r in runs]
                for name, runs in c.make_programs(args.quick).items()}
    folder = output_folder(args, "ablation")
    engine = []  # how its programs ran, for the manifest
    results = run_joint_programs({name: [run.spec for run in runs] for name, runs in programs.items()},
                                 checkpoint_dir(), args.jobs, engine_fn=engine.append)
    runs = [run for name in programs for run in programs[name]]
    flat = [r for name in programs for r in results[name]]

    reads = c.reads(size)
    rows = readout.per_seed_rows(runs, flat, reads, size["last"])
    table = readout.summary(rows)
    md = readout.markdown(table)  # every read-out computed before the first file is written
    if args.quick:
        check = {"identical": None, "note": "--quick"}
    elif args.backend != DEFAULT_BACKEND:  # the committed budget curves were trained on C
        check = {"identical": None, "note": f"backend {args.backend}: the reference run is C's"}
    else:
        check = readout.reference_check(runs, flat)
    os.makedirs(folder, exist_ok=True)
    atomic_write_csv(os.path.join(folder, "per_seed.csv"), rows)
    atomic_write_csv(os.path.join(folder, "summary.csv"), table)
    atomic_write_text(os.path.join(folder, "summary.md"), md)
    readout.plot(runs, flat, size["last"], os.path.join(folder, "curves.png"), TITLE)
    atomic_write_json(os.path.join(folder, "manifest.json"), manifest(
        config={"protocol": "results/study/protocol.md (amendments 9 and 10)", "what": "ablation, not the paper's method",
                "quick": args.quick, "jobs": args.jobs, "backend": args.backend, "last_episodes": size["last"], "sigma": c.SIGMA,
                "preset": c.PRESET, "scenario": c.SCENARIO, "reads": dict(reads),
                "variants": {v: {"episodes_per_update": k, "return_normalisation": n} for v, (k, n) in c.VARIANTS.items()},
                "runs": [{"method": run.method, "variant": run.variant, "program": name, "run_key": run.spec.key(),
                          "num_updates": run.spec.num_updates, "algo_overrides": dict(run.spec.algo_overrides),
                          "env_overrides": dict(run.spec.env_overrides)}
                         for name in programs for run in programs[name]]},
        seeds=size["seeds"], wall_time_s=time.time() - t0, engine=engine, reference_check=check,
        train_wall_time_s={name: round(r[0].wall_time_s, 2) for name, r in results.items()},
        resumed_updates={name: r[0].resumed_from for name, r in results.items()},
        outputs=["per_seed.csv", "summary.csv", "summary.md", "curves.png"]))
    print(md)
    if check["identical"] is False:
        print(f"WARNING: the paper variant differs from {check['path']}: {check}", file=sys.stderr)
    print(f"wrote {folder}/ in {time.time() - t0:.0f} s", file=sys.stderr)
    report(folder)


if __name__ == "__main__":
    main()
