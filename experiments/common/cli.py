"""The flags every training experiment's CLI shares (the verdict, the ablation): --quick for a
smoke test under results/quick/, --jobs for joint programs run at once, --out for the folder,
--backend for the physics engine (experiments/common/backend.py), --allow-dirty to write under
results/ from uncommitted code (experiments/common/provenance.py, refuse_dirty_tree)."""

from __future__ import annotations

import argparse
import os
import time

from experiments.common.backend import DEFAULT_BACKEND, add_backend_argument, backend_folder
from experiments.common.provenance import add_allow_dirty_argument, atomic_write_json, device_description, manifest


def positive_int(text):
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def experiment_parser(prog: str, description: str, target: str, quick_help: str) -> argparse.ArgumentParser:
    """A parser with --quick, --jobs (default 2, the longest program first: see
    experiments.sweeps.programs.run_joint_programs; no number depends on it) and --out (default results/<target>, or results/quick/<target> with --quick)."""
    p = argparse.ArgumentParser(prog=prog, description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help=quick_help)
    p.add_argument("--jobs", type=positive_int, default=2,
                   help="joint programs run at once (default 2: both cores busy; results do not depend on it)")
    p.add_argument("--out", default=None, help=f"output folder (default results/{target} or results/quick/{target})")
    add_backend_argument(p)
    return add_allow_dirty_argument(p)


def experiment_cli(prog: str, description: str, target: str, quick_help: str, readout_help: str = ""):
    """The `parse_args(argv=None)` of a training experiment's CLI (experiment_parser's flags, and
    --readout-only with `readout_help` for an experiment whose tables can be re-read from its files)."""

    def parse_args(argv=None):
        p = experiment_parser(prog, description, target, quick_help)
        if readout_help:
            p.add_argument("--readout-only", action="store_true", help=readout_help)
        return p.parse_args(argv)

    return parse_args


# A --quick run is a smoke test of the pipeline and compile-bound: it compiles as `make test`
# does (the Makefile's TEST_XLA_FLAGS, README "Tests"): XLA's backend optimisation off, one LLVM
# module per program. Its numbers are not the full run's (results/quick/ is never committed).
QUICK_XLA_FLAGS = "--xla_backend_optimization_level=0 --xla_cpu_parallel_codegen_split_count=1"


def compile_for_a_smoke_test() -> str:
    """Append QUICK_XLA_FLAGS to XLA_FLAGS, which JAX reads when it starts its backend (so this
    must run before anything computes); returns the flags in force, for the manifest."""
    from jax._src import xla_bridge

    if xla_bridge.backends_are_initialized():
        raise RuntimeError("compile_for_a_smoke_test: JAX's backend already started; XLA_FLAGS would not apply")
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {QUICK_XLA_FLAGS}".strip()
    return os.environ["XLA_FLAGS"]


def write_readout_manifest(folder, protocol: str, inputs, rows, t0: float, outputs, **config):
    """readout_manifest.json of a --readout-only run: it trained nothing and re-read `inputs`
    (the per-seed rows `rows`, from per_seed.csv; their training run is the folder's manifest.json)."""
    atomic_write_json(os.path.join(folder, "readout_manifest.json"), manifest(
        config={"readout_only": True, "trained": "nothing: read from per_seed.csv (its run: manifest.json)",
                **config, "protocol": protocol, "inputs": list(inputs)},
        seeds=sorted({r["seed"] for r in rows}), wall_time_s=time.time() - t0,
        device=device_description(with_jax=False), outputs=list(outputs)))


def output_folder(args, target: str) -> str:
    """--out, else results/[quick/]<target>, under results/[quick/]<backend>/ off the C engine."""
    default = os.path.join("results", *(["quick"] if args.quick else []), target)
    return args.out or backend_folder(default, getattr(args, "backend", DEFAULT_BACKEND))
