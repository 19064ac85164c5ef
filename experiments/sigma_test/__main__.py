"""CLI of the sigma test: `python -m experiments.sigma_test [--quick] [--jobs N] [--readout-only]`
(make reproduce-sigma).

Trains HTRON, Reinforce and PPO on the goal scene (calibrated preset, tuned learning rates), seeds
0-19, sigma in {0.02, 0.05, 0.1, 0.25} (vmapped in each method's sweep), 120 episodes, as ONE joint
program checkpointed under results/checkpoints (rerun to resume). Writes per_seed.csv,
differences.csv, differences.md, decision.json, sigma.png and manifest.json to results/sigma/
(results/quick/sigma/ with --quick, a smoke test, not evidence). The rule: protocol amendment 13.
--readout-only trains nothing: it recomputes the tables, the decision and the plot from the
folder's per_seed.csv and records that in readout_manifest.json.
"""

from __future__ import annotations

import dataclasses
import os
import time

from experiments.common.backend import on_backend
from experiments.common.cli import compile_for_a_smoke_test, experiment_cli, output_folder, write_readout_manifest
from experiments.common.provenance import (atomic_write_csv, atomic_write_json, atomic_write_text, manifest,
                                           refuse_dirty_tree)
from experiments.common.rows import load_rows
from experiments.paper.settings import checkpoint_dir, run_spec
from experiments.sigma_test import readout
from experiments.sigma_test.readout import METHODS, SIGMAS
from experiments.sweeps.programs import run_joint_programs

FULL = dict(seeds=tuple(range(20)), updates=120, chunk=10, last=20)
QUICK = dict(seeds=(0, 1), updates=4, chunk=2, last=2)
PRESET = "calibrated"
OUTPUTS = ["per_seed.csv", "differences.csv", "differences.md", "decision.json", "sigma.png"]

parse_args = experiment_cli("python -m experiments.sigma_test", __doc__, "sigma",
                            "2 seeds, 4 episodes: a smoke test",
                            "train nothing: recompute the tables from the folder's per_seed.csv")


def write_readout(folder, rows):
    """differences.csv/.md, decision.json and sigma.png from per-seed rows; returns the markdown."""
    diffs = readout.differences(rows)
    verdict = readout.decision(diffs)
    md = readout.markdown(diffs, verdict)  # every read-out computed before the first file is written
    atomic_write_csv(os.path.join(folder, "differences.csv"), diffs)
    atomic_write_text(os.path.join(folder, "differences.md"), md)
    atomic_write_json(os.path.join(folder, "decision.json"), verdict)
    readout.plot(rows, os.path.join(folder, "sigma.png"))
    return md


def readout_only(folder):
    t0 = time.time()
    rows = load_rows(os.path.join(folder, "per_seed.csv"), readout.PER_SEED_TYPES)
    md = write_readout(folder, rows)
    write_readout_manifest(folder, "results/study/protocol.md (amendment 13, the sigma test)",
                           [os.path.join(folder, "per_seed.csv")], rows, t0, OUTPUTS[1:])
    print(md)


def make_specs(quick: bool, backend: str = "c") -> tuple:
    """One spec per method: the figures' run spec at every sigma of the test."""
    size = QUICK if quick else FULL
    specs = []
    for method in METHODS:
        spec = run_spec(method, "goal", SIGMAS[0], False, PRESET)
        spec = dataclasses.replace(spec, seeds=size["seeds"], sigmas=SIGMAS, num_updates=size["updates"],
                                   chunk_updates=size["chunk"])
        specs.append(on_backend(spec, backend))
    return tuple(specs)


def main(argv=None):
    args = parse_args(argv)
    if args.quick:  # a smoke test compiles as `make test` does (before anything computes)
        compile_for_a_smoke_test()
    refuse_dirty_tree(args.allow_dirty, output_folder(args, "sigma"))
    if args.readout_only:
        return readout_only(output_folder(args, "sigma"))
    t0, folder = time.time(), output_folder(args, "sigma")
    size = QUICK if args.quick else FULL
    specs = make_specs(args.quick, args.backend)
    engine = []  # how its program ran, for the manifest
    results = run_joint_programs({"sigma": specs}, checkpoint_dir(), args.jobs, engine_fn=engine.append)["sigma"]
    rows = readout.per_seed_rows(results, size["last"])
    md = write_readout(folder, rows)
    atomic_write_csv(os.path.join(folder, "per_seed.csv"), rows)
    atomic_write_json(os.path.join(folder, "manifest.json"), manifest(
        config={"protocol": "results/study/protocol.md (amendment 13, the sigma test)", "quick": args.quick,
                "jobs": args.jobs, "backend": args.backend, "preset": PRESET, "scenario": "goal",
                "sigmas": list(readout.SIGMAS), "last_episodes": size["last"], "updates": size["updates"],
                "run_keys": {s.method: s.key() for s in specs},
                "algo_overrides": {s.method: dict(s.algo_overrides) for s in specs}},
        seeds=size["seeds"], wall_time_s=time.time() - t0, train_wall_time_s=round(results[0].wall_time_s, 2),
        engine=engine, resumed_updates=results[0].resumed_from, outputs=OUTPUTS))
    print(md)
    print(f"wrote {folder}/ in {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
