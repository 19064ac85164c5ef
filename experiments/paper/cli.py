"""Reproduce the paper's figures and table: `python -m experiments.paper {fig1,fig2,fig3,table1,fig4,budget}`.

`budget` is ours, not the paper's: Fig. 2's goal-reaching runs with 10x the training episodes.

Every target writes PNG/CSV/markdown plus `manifest.json` (command, git commit, config, seeds,
package versions, device, wall time) under `results/<target>/` (`results/quick/<target>/` with
--quick). Training sweeps checkpoint under `results/checkpoints/` after every chunk, so a killed
run resumes where it stopped, and targets that need the same trained policies (fig2, table1,
fig4) share them instead of training twice.

Where things are, in experiments/paper/: settings.py (methods, scenarios, labels, run sizes),
train_all.py (the sweeps), fig1.py, fig2_fig3.py, table1.py, fig4.py; smoothing and CIs in
experiments/common/stats.py.
"""

from __future__ import annotations

import argparse
import sys

from experiments.common.backend import add_backend_argument
from experiments.common.cli import compile_for_a_smoke_test
from experiments.common.provenance import add_allow_dirty_argument, refuse_dirty_tree
from experiments.common.reproduced import report

TARGETS = ("fig1", "fig2", "fig3", "table1", "fig4", "budget")


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    if "--quick" in argv:  # before experiments.paper.settings, whose import starts JAX's backend
        compile_for_a_smoke_test()
    from experiments.paper.settings import DEFAULT_PRESET, PRESETS, WITH_ADDED_TARGETS, out_dir, target_name
    from experiments.paper.train_all import default_jobs

    parser = argparse.ArgumentParser(prog="python -m experiments.paper", description=__doc__, allow_abbrev=False,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("target", choices=TARGETS)
    parser.add_argument("--quick", action="store_true",
                        help="2 seeds x 15 episodes per run, compiled as make test compiles (fig2: 71-78 s from "
                             "scratch on 2 cores): a first look, not the paper's setup")
    parser.add_argument("--jobs", type=int, default=None,
                        help=f"joint training programs (one per scenario and sigma) run at once (default {default_jobs()}); "
                             "results do not depend on it")
    parser.add_argument("--preset", default=DEFAULT_PRESET, choices=PRESETS,
                        help=f"env and algorithm preset (default {DEFAULT_PRESET!r}: the one results/study/ selected; "
                             "'literal': the paper read literally); non-literal results go to results/<preset>/")
    parser.add_argument("--with-added", action="store_true",
                        help="fig2, table1: also train the methods that joined through protocol amendments (SAC) "
                             "beside the paper's six; outputs under <target>_with_sac/ (about 1 h more on 2 cores)")
    add_backend_argument(parser)  # fig1 computes reward surfaces only: no engine, results/fig1/ always
    args = add_allow_dirty_argument(parser).parse_args(argv)
    if args.jobs is not None and args.jobs < 1:
        parser.error(f"--jobs must be >= 1, got {args.jobs}")
    if args.with_added and args.target not in WITH_ADDED_TARGETS:
        parser.error(f"--with-added applies to {', '.join(WITH_ADDED_TARGETS)}, not {args.target}")
    folder = (out_dir("fig1", False) if args.target == "fig1"  # fig1 has no --quick size: results/fig1/ always
              else out_dir(target_name(args.target, args.with_added), args.quick, args.preset, args.backend))
    refuse_dirty_tree(args.allow_dirty, folder)
    if args.target in ("fig2", "fig3", "budget"):
        from experiments.paper.fig2_fig3 import figure_curves

        figure_curves(args.target, args.quick, args.jobs, args.preset, args.backend, args.with_added)
    elif args.target == "table1":
        from experiments.paper.table1 import table1

        table1(args.quick, args.jobs, args.preset, args.backend, args.with_added)
    elif args.target == "fig1":
        from experiments.paper.fig1 import fig1

        fig1(args.quick)
    else:
        from experiments.paper.fig4 import fig4

        fig4(args.quick, args.jobs, args.preset, args.backend)
    report(folder)


if __name__ == "__main__":
    main()
