"""The re-make of every committed result, as pieces in dependency order (issue "every number from
today's code", point 4): each piece is one committed command, the manifests that say it is done,
and the folders whose files it commits.

A piece is done when each of its manifests exists and is fresh in the results index (clean tree,
portable compile, today's training-code digest: experiments/common/results_index.py). So a stopped
campaign resumes at its first piece that is not done, on any machine; a piece stopped part-way
resumes from its checkpoints where they survive, and re-runs where they do not.

`estimate_s` is what the piece's command took when it last ran on the 2-core machine: its committed
manifest's `wall_time_s` at the previous code (results/pending.txt's results), or for a command
that changed since, its measured cost (Fig. 2 of the six: 602 s from scratch; SAC's three Fig. 2
programs: 6,631 program-seconds on 2 cores; SAC's verdict cells: amendment 14 (e), about 11 h).
A done piece reports its own manifest's wall time. A piece whose estimate was measured at today's
code on a quiet 2-core machine says so (`measured_today`) and is not scaled by what the done
pieces took against their older estimates (experiments/campaign/__main__.py's `estimates`).
"""

from __future__ import annotations

import dataclasses
import json
import os

PY = ("python", "-m")


@dataclasses.dataclass(frozen=True)
class Piece:
    name: str
    step: int  # the order: 1 study, 2 Fig. 2 + Table 1, ..., 9 SAC's verdict cells
    argv: tuple  # after `python -m`
    manifests: tuple  # repo-relative; all fresh = done
    commits: tuple = ()  # folders/files committed when it lands (default: the manifests' folders)
    estimate_s: float = 600.0
    prune: tuple = ()  # folders whose sub-folders holding a stale manifest are removed when it lands
    retire: tuple = ()  # committed results that no command re-makes any more: removed when it lands
    takes_choices: bool = False  # done when envs/calibrated.json and htron_jax/tuned.json hold the study's choices
    config_has: tuple = ()  # (key, value) pairs its manifest's config must hold
    measured_today: bool = False  # estimate_s measured at today's code: not scaled
    # trains with checkpoints of its own (results/checkpoints/fresh/<slug>/), so that its manifest's
    # wall is a from-scratch time the README can quote, rather than loading what earlier pieces trained
    fresh_checkpoints: bool = False

    def paths(self) -> tuple:
        return self.commits or tuple(sorted({os.path.dirname(m) for m in self.manifests}))


def _study(stage, manifests, estimate_s, **kw):
    return Piece(f"study {stage}", 1, ("experiments.study", stage), manifests, ("results/study",), estimate_s, **kw)


def _take_choices(what, manifests):
    """The calibrated preset takes what the study's re-made stages chose (experiments/study/tune.py)."""
    return Piece(f"the calibrated preset takes {what}", 1, ("experiments.study", "take-choices"), manifests,
                 ("envs/calibrated.json", "htron_jax/tuned.json"), 5, takes_choices=True)


def _paper(target, preset, manifests, step, estimate_s, *extra):
    name = f"{target} {preset}" + (" + SAC" if "--with-added" in extra else "")
    return Piece(name, step, ("experiments.paper", target, "--preset", preset, *extra), manifests, estimate_s=estimate_s)


def _bench(module, out, estimate_s, *extra):
    """`module`: experiments.bench.<name>."""
    return Piece(f"bench {module.rsplit('.', 1)[-1]}", 7, (module, *extra), (out,), estimate_s=estimate_s)


STUDY = "results/study"
SCAN = "results/bench/obstacle_scan"
VERDICT = ("experiments.verdict",)
SLICES = "results/verdict/slices"
SIX = ("--methods", "htron", "reinforce", "ppo", "trpo", "ppo_cauchy", "trpo_cauchy")
PIECES = (
    # 1. the study, its tuning under amendment 14 (a), and the calibrated preset taking the choices
    _study("planners", (f"{STUDY}/manifest_planners.json",), 645),
    _study("learning", (f"{STUDY}/manifest_learning.json",), 2904, prune=(f"{STUDY}/learning",)),
    _study("learnability", (f"{STUDY}/learnability/forward___random_layouts/manifest.json",), 1420,
           prune=(f"{STUDY}/learnability",)),
    _study("select", (f"{STUDY}/manifest_select.json",), 5, retire=(f"{STUDY}/manifest_all.json",)),
    _study("tune", (f"{STUDY}/manifest_tune.json",), 600, prune=(f"{STUDY}/tuning",)),
    _take_choices("the reading and the six's rates", (f"{STUDY}/manifest_select.json", f"{STUDY}/manifest_tune.json")),
    _study("tune-added", (f"{STUDY}/manifest_tuning_added.json",), 4815, prune=(f"{STUDY}/tuning_added",)),
    _take_choices("SAC's rate", (f"{STUDY}/manifest_select.json", f"{STUDY}/manifest_tune.json",
                                 f"{STUDY}/manifest_tuning_added.json")),
    # 2. Fig. 2 and Table 1, both presets (Table 1 evaluates Fig. 2's checkpointed policies)
    _paper("fig2", "calibrated", ("results/calibrated/fig2/manifest.json",), 2, 620),
    _paper("table1", "calibrated", ("results/calibrated/table1/manifest.json",), 2, 480),
    Piece("fig2 calibrated, QUICK", 2, ("experiments.paper", "fig2", "--quick"),
          ("results/quick/calibrated/fig2/manifest.json",), estimate_s=290),  # the smoke run a newcomer checks
    _paper("fig2", "literal", ("results/fig2/manifest.json",), 2, 620),
    _paper("table1", "literal", ("results/table1/manifest.json",), 2, 360),
    # 3. Fig. 3 and Fig. 4 (Fig. 1: reward surfaces, no training)
    _paper("fig3", "calibrated", ("results/calibrated/fig3/manifest.json",), 3, 960),
    _paper("fig3", "literal", ("results/fig3/manifest.json",), 3, 820),
    _paper("fig4", "calibrated", ("results/calibrated/fig4/manifest.json",), 3, 420),
    _paper("fig4", "literal", ("results/fig4/manifest.json",), 3, 110),
    Piece("fig1", 3, ("experiments.paper", "fig1"), ("results/fig1/manifest.json",), estimate_s=5),
    # 4. the 10x cells and the verdict of the six (SAC's cells: step 9)
    _paper("budget", "calibrated", ("results/calibrated/budget/manifest.json",), 4, 1320),
    _paper("budget", "literal", ("results/budget/manifest.json",), 4, 1270),
    # The six's cells in four slices: all 20 seeds of them trained as threads took about 95 min on
    # 2 cores (tqdm's rate 10 min in, 2026-12-25), about half in the five 120-episode cells (the
    # obstacle cell ~2.4x a goal cell) and half in the budget cell (4 methods x 1,200 updates).
    *(Piece(f"verdict slice: the six, {what}, seeds {a}-{b}", 4,
            VERDICT + ("--slice", "paper", "--cells", cells, "--seeds", f"{a}-{b}"),
            (f"{SLICES}/paper_{cells}_seeds_{a}-{b}/manifest.json",), estimate_s=1450, measured_today=True)
      for cells, what in (("120", "120-episode cells"), ("budget", "budget cell")) for a, b in ((0, 9), (10, 19))),
    Piece("verdict of the six (SAC pending)", 4, VERDICT + ("--assemble",), ("results/verdict/manifest.json",),
          ("results/verdict",), estimate_s=300, retire=("results/verdict/readout_manifest.json",)),
    # 5. the ablation, the mechanism and the positive control
    Piece("ablation", 5, ("experiments.ablation",), ("results/ablation/manifest.json",), estimate_s=815,
          retire=("results/ablation/readout_manifest.json",)),
    Piece("mechanism", 5, ("experiments.mechanism",), ("results/mechanism/mechanism.json",), estimate_s=250),
    Piece("control", 5, ("experiments.control",), ("results/control/manifest.json",), estimate_s=155),
    Piece("control from (2, 2)", 5, ("experiments.control", "--start", "2", "2"),
          ("results/control/start_2_2/manifest.json",), estimate_s=165),
    Piece("control diagnosis", 5, ("experiments.control.diagnose",), ("results/control/diagnosis/manifest.json",),
          estimate_s=45),
    # 6. the sigma test
    Piece("sigma test", 6, ("experiments.sigma_test",), ("results/sigma/manifest.json",), estimate_s=1815,
          retire=("results/sigma/readout_manifest.json",)),
    # 7. engines, physics, Brax PPO, and every bench the docs quote
    _bench("experiments.bench.engines", "results/engines/engines.json", 345),
    _bench("experiments.bench.physics", "results/physics/physics.json", 690),
    # make reproduce-fig2 from fresh clones, the baseline beside today's engines (the README's times; first of the
    # benches: the longest, and independent of them): 2,664 s measured on 2026-12-25, quiet
    dataclasses.replace(_bench("experiments.bench.fig2_speed", "results/bench/fig2_speed.json", 2780),
                        measured_today=True),
    Piece("brax ppo (literal)", 7, ("experiments.brax_ppo.train", "--env", "htron_goal", "--steps", "300000"),
          ("results/brax_ppo/htron_goal/manifest.json",), estimate_s=110),
    Piece("brax ppo (calibrated)", 7, ("experiments.brax_ppo.train", "--env", "htron_goal", "--preset", "calibrated",
                                       "--steps", "1000000"),
          ("results/brax_ppo/htron_goal_calibrated/manifest.json",), estimate_s=200),
    Piece("brax ppo comparison", 7, ("experiments.brax_ppo.compare",), ("results/compare_brax_ppo/manifest.json",),
          estimate_s=235),
    _bench("experiments.bench.env", "results/bench/env.json", 580),
    _bench("experiments.bench.train", "results/bench/train.json", 180),
    _bench("experiments.bench.compile", "results/bench/compile.json", 550, "--repeats", "2"),
    _bench("experiments.bench.joint", "results/bench/joint.json", 440),
    _bench("experiments.bench.lidar", "results/bench/lidar.json", 35),
    _bench("experiments.bench.cluster", "results/bench/cluster.json", 900),
    Piece("obstacle scan, 720 beams", 7, ("experiments.sweeps", *SIX, "--scenarios", "obstacles", "--preset", "calibrated",
                                          "--updates", "120", "--jobs", "1", "--out", f"{SCAN}/720_beams"),
          (f"{SCAN}/720_beams/manifest.json",), estimate_s=240),
    Piece("obstacle scan, 360 beams", 7, ("experiments.sweeps", *SIX, "--scenarios", "obstacles", "--preset", "calibrated",
                                          "--updates", "120", "--jobs", "1", "--env", "n_beams=360",
                                          "lidar_terrain_stride=8", "--out", f"{SCAN}/360_beams_terrain_stride_8"),
          (f"{SCAN}/360_beams_terrain_stride_8/manifest.json",), estimate_s=175),
    _bench("experiments.bench.make_test", "results/bench/make_test.json", 1200),  # `make test`, baseline beside today
    _bench("experiments.bench.reproduce", "results/bench/reproduce.json", 5),  # the wall times of the re-made targets
    # 8. SAC beside the six in Fig. 2 and Table 1, both presets
    dataclasses.replace(_paper("fig2", "calibrated", ("results/calibrated/fig2_with_sac/manifest.json",), 8, 4000,
                               "--with-added"), fresh_checkpoints=True),  # `make reproduce-fig2 WITH_ADDED=1`'s time
    _paper("table1", "calibrated", ("results/calibrated/table1_with_sac/manifest.json",), 8, 600, "--with-added"),
    _paper("fig2", "literal", ("results/fig2_with_sac/manifest.json",), 8, 4000, "--with-added"),
    _paper("table1", "literal", ("results/table1_with_sac/manifest.json",), 8, 450, "--with-added"),
    dataclasses.replace(_bench("experiments.bench.sac", "results/bench/sac.json", 1255, "--seeds", "0", "1", "2", "3"), step=8),
    # 9. SAC's verdict cells, last (amendment 14 (e): about 11 h on 2 cores), in slices of at most ~45 min:
    # 3 seeds of the five 120-episode cells (4 goal-like cells at ~1.9 s and obstacles at ~5.5 s per
    # seed-update, two programs at a time), 2 seeds of the 1,200-episode budget cell (one program)
    *(Piece(f"verdict slice: SAC, 120-episode cells, seeds {a}-{b}", 9,
            VERDICT + ("--slice", "added", "--cells", "120", "--seeds", f"{a}-{b}"),
            (f"{SLICES}/added_120_seeds_{a}-{b}/manifest.json",), estimate_s=2400)
      for a, b in ((0, 2), (3, 5), (6, 8), (9, 11), (12, 14), (15, 17), (18, 19))),
    *(Piece(f"verdict slice: SAC, budget cell, seeds {a}-{a + 1}", 9,
            VERDICT + ("--slice", "added", "--cells", "budget", "--seeds", f"{a}-{a + 1}"),
            (f"{SLICES}/added_budget_seeds_{a}-{a + 1}/manifest.json",), estimate_s=2700)
      for a in range(0, 20, 2)),
    Piece("verdict of the six and SAC", 9, VERDICT + ("--assemble",), ("results/verdict/manifest.json",),
          ("results/verdict",), estimate_s=300, config_has=(("with_added", True),)),
)


def measured_estimate(piece: Piece, root: str, done: bool = False) -> float:
    """A done piece's wall time (its first manifest's `wall_time_s`), else its estimate."""
    for path in piece.manifests[:1] if done else ():
        try:
            with open(os.path.join(root, path)) as f:
                wall = json.load(f).get("wall_time_s")
            if isinstance(wall, (int, float)) and wall > 0:
                return float(wall)
        except (OSError, ValueError):
            pass
    return piece.estimate_s
