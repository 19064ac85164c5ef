"""The interpretation study of `results/study/protocol.md`: `python -m experiments.study STAGE`.

    python -m experiments.study planners      # R1/R2: DWA and Ego-graph on the planner-only axes
    python -m experiments.study learning      # one-axis-at-a-time readings, all six methods (goal)
    python -m experiments.study learnability  # R3: PPO at 10x budget on the first reading passing R4
    python -m experiments.study select        # apply the rules; writes selection.json and .md
    python -m experiments.study tune          # every method's learning rate in the chosen reading (amendment 14 (a))
    python -m experiments.study tune-added    # the same for the methods that are not the paper's (SAC)
    python -m experiments.study take-choices  # the calibrated preset takes the reading and the learning rates
    python -m experiments.study all           # the five in order (make study; QUICK=1 for --quick)

Every stage writes CSVs, PNGs and a manifest under `results/study/` (`results/quick/study/` with
--quick, a smoke test, not evidence). Training goes through the sweep CLI (`experiments.sweeps`),
one output folder per reading, so every number keeps the command that made it and resumes
after a kill. The selection rules read planner and Gaussian-baseline rows only, never HTRON's.
In experiments/study/: the readings, axes and sizes in protocol.py, the rules in rules.py, the
planner stage in planners.py, the tuning in tune.py and the figures in plot.py.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from experiments.common.backend import add_backend_argument, backend_argv
from experiments.common.provenance import (add_allow_dirty_argument, atomic_write_json, atomic_write_text,
                                           refuse_dirty_tree)
from experiments.common.stats import mean_ci95
from experiments.study import tune
from experiments.study.planners import stage_planners
from experiments.study.plot import plot_learnability, plot_learning, plot_planners
from experiments.study.protocol import (made_by_todays_code, planner_axes, read_csv, readings, settings, slug, write_csv,
                                       write_manifest)
from experiments.study.rules import choose_planner_value, choose_reading, r3_learnable, r4_gaussian_as_described
from experiments.sweeps.many import run_commands

# ---- learning readings -----------------------------------------------------------------------
def reading_folder(root, label):
    return os.path.join(root, "learning", slug(label))


def stage_learning(quick, jobs=None, backend="c"):
    """Every reading not yet complete, trained together (experiments.sweeps.many): readings that
    share an env share joint programs; each still gets its own sweep folder and command."""
    s, trained, argvs = settings(quick, backend), [], []
    for label, env_args, algo_args, methods in readings(quick):
        done = reading_folder(s["root"], label)
        if made_by_todays_code(done, ("episodes.csv",)):
            print(f"== reading: {label} (complete, by today's code; its manifest names the commit)", flush=True)
            continue
        trained.append(label)
        argv = ["--methods", *methods, "--scenarios", "goal", "--preset", "literal", "--seeds", s["seeds"],
                "--sigmas", "0.25", "--updates", str(s["updates"]), "--out", reading_folder(s["root"], label)]
        argvs.append(argv + (["--env", *env_args] if env_args else []) + (["--algo", *algo_args] if algo_args else [])
                     + backend_argv(backend))
    if argvs:
        print(f"== readings: {', '.join(trained)}", flush=True)
        run_commands(argvs, os.path.join(s["root"], "learning", "checkpoints"), jobs)
    rows = learning_table(s["root"], readings(quick))
    write_csv(rows, os.path.join(s["root"], "learning.csv"))
    plot_learning(rows, readings(quick), os.path.join(s["root"], "learning.png"))
    return trained


def per_seed(episodes_csv):
    """{method: {seed: (frac halfway, frac goal, last-20 return)}} from a sweep's episodes.csv."""
    by = {}
    for r in read_csv(episodes_csv):
        by.setdefault(r["method"], {}).setdefault(int(r["seed"]), []).append(
            (float(r["reached_halfway"]) > 0, float(r["reached_goal"]) > 0, float(r["return"])))
    return {m: {sd: (np.mean([e[0] for e in ep]), np.mean([e[1] for e in ep]), np.mean([e[2] for e in ep[-20:]]))
                for sd, ep in seeds.items()} for m, seeds in by.items()}


def learning_table(root, chosen):
    rows = []
    for label, *_ in chosen:
        for method, seeds in per_seed(os.path.join(reading_folder(root, label), "episodes.csv")).items():
            x = np.array(list(seeds.values()))  # [seeds, 3]
            mean, half = mean_ci95(x)
            rows.append(dict(reading=label, method=method, n_seeds=len(x),
                             frac_halfway=round(float(mean[0]), 4), frac_halfway_ci95=round(float(half[0]), 4),
                             frac_goal=round(float(mean[1]), 4), frac_goal_ci95=round(float(half[1]), 4),
                             final_return=round(float(mean[2]), 2), final_return_ci95=round(float(half[2]), 2),
                             seeds_reaching_halfway=int(np.sum(x[:, 0] > 0))))
    return rows


# ---- R4 then R3: which reading is learnable ------------------------------------------------
def r4_results(root, chosen):
    rows = read_csv(os.path.join(root, "learning.csv"))
    out = {}
    for label, _, _, methods in chosen:  # a reading that applies to some methods leaves the others literal
        mine = [r for r in rows if r["reading"] == label]
        mine += [r for r in rows if r["reading"] == "literal" and r["method"] not in methods]
        out[label] = r4_gaussian_as_described(mine)
    return out


def learnability_folder(root, label):
    return os.path.join(root, "learnability", slug(label))


R3_AT_ONCE = 2  # R3 candidates trained together (amendment 6)


def stage_learnability(quick, jobs=None, backend="c"):
    """R3 for the first reading (protocol order) that passes R4; the next one if it fails. Then
    on the literal reading, as evidence only (amendment 3): it fails R4, so it is never chosen.
    Amendment 6 (speed only): candidates train R3_AT_ONCE at a time, the literal run beside the
    first batch; results are read in protocol order, so a candidate trained beside one that
    passed is kept as evidence and cannot change the choice. learnability.json is rewritten
    after each batch, so a finished batch is kept if a later one dies. Returns the readings
    whose R3 run was already complete (loaded, not trained)."""
    s = settings(quick, backend)
    r4, results, loaded = r4_results(s["root"], readings(quick)), {}, []
    complete = lambda label: made_by_todays_code(learnability_folder(s["root"], label), ("eval.csv",))  # noqa: E731

    def train(chosen):
        argvs = []
        for label, env_args, algo_args, _ in chosen:
            if complete(label):
                print(f"== R3 on reading: {label} (complete, by today's code; its manifest names the commit)")
                loaded.append(label)
                continue
            argvs.append(["--methods", "ppo", "--scenarios", "goal", "--preset", "literal", "--seeds", s["learn_seeds"],
                          "--sigmas", "0.25",
                          "--updates", str(s["learn_updates"]), "--algo", "learning_rate=3e-4,1e-3,3e-3", *algo_args,
                          "--eval-episodes", str(s["eval_episodes"]), "--out", learnability_folder(s["root"], label)]
                         + (["--env", *env_args] if env_args else []) + backend_argv(backend))
            print(f"== R3 on reading: {label}{' (evidence only)' if label == 'literal' else ''}", flush=True)
        if argvs:
            run_commands(argvs, os.path.join(s["root"], "learnability", "checkpoints"), jobs)

    def record(label):
        results[label] = r3_learnable(eval_rows(os.path.join(learnability_folder(s["root"], label), "eval.csv")))
        print(f"   {label}: {results[label]}", flush=True)
        return results[label]["pass"]

    candidates = [r for r in readings(quick) if r[0] != "literal" and r4[r[0]]["pass"]
                  and not any(a.startswith("learning_rate") for a in r[2])]
    literal = next(r for r in readings(quick) if r[0] == "literal")
    batches = [candidates[i:i + R3_AT_ONCE] for i in range(0, len(candidates), R3_AT_ONCE)] or [[]]
    for k, batch in enumerate(batches):
        train(batch + ([literal] if k == 0 else []))
        passed = [record(r[0]) for r in batch]
        atomic_write_json(os.path.join(s["root"], "learnability.json"), results)
        if any(passed):
            break
    record(literal[0])
    atomic_write_json(os.path.join(s["root"], "learnability.json"), results)
    plot_learnability(results, os.path.join(s["root"], "learnability.png"))
    return loaded


def eval_rows(path):
    """Per (seed, learning rate): the fraction of evaluation episodes that reached the goal."""
    groups = {}
    for r in read_csv(path):
        groups.setdefault((r["seed"], r["learning_rate"]), []).append(float(r["reached_goal"]) > 0)
    return [{"seed": sd, "learning_rate": lr, "eval_frac_goal": float(np.mean(v))} for (sd, lr), v in groups.items()]


# ---- selection ---------------------------------------------------------------------------------
def stage_select(quick, backend="c"):
    s, t0 = settings(quick, backend), time.time()
    planners = read_csv(os.path.join(s["root"], "planners.csv"))
    plot_planners(planners, os.path.join(s["root"], "planners.png"))
    chosen_env, lines = {}, ["# Study selection (rules of protocol.md; no rule reads an HTRON row)", ""]
    for scenario, axes in planner_axes(quick).items():
        chosen_env[scenario] = {}
        for axis, values in axes:
            rows_of = [(label, [r for r in planners if r["scenario"] == scenario and r["axis"] == axis
                                and r["value"] == label]) for label, _ in values]
            label, passed = choose_planner_value(scenario, rows_of)
            chosen_env[scenario].update(dict(values)[label])
            lines.append(f"- {scenario} / {axis}: **{label}** ({'passes R1' + (' and R2' if scenario == 'terrain' else '') if passed else 'NO value passes; least violation'})")
    r4 = r4_results(s["root"], readings(quick))
    path = os.path.join(s["root"], "learnability.json")
    r3 = json.load(open(path)) if os.path.exists(path) else {}
    reading = choose_reading([label for label, *_ in readings(quick)], r4, r3)
    lines += ["", "R4 (Gaussian baselines as described) per reading:"]
    lines += [f"- {k}: {'pass' if v['pass'] else 'fail'} {v}" for k, v in r4.items()]
    lines += ["", "R3 (learnable: PPO at 10x budget) where run:"] + [f"- {k}: {v}" for k, v in r3.items()]
    if not r3:
        lines.append("- not run: R3 is checked only on readings that pass R4, and none did")
    elif all(not r4.get(k, {}).get("pass") for k in r3):
        lines.append("- (run on the literal reading as evidence only, amendment 3: no reading passes R4)")
    lines += ["", f"Chosen learning reading: **{reading or 'none (no reading passes R4 and R3)'}**"]
    selection = {"planner_axes": chosen_env, "reading": reading, "r4": r4, "r3": r3}
    atomic_write_json(os.path.join(s["root"], "selection.json"), selection)
    atomic_write_text(os.path.join(s["root"], "selection.md"), "\n".join(lines) + "\n")
    write_manifest(s["root"], "select", {"inputs": ["planners.csv", "learning.csv", "learnability.json"]}, [],
                   t0, ["selection.json", "selection.md", "planners.png"])
    print("\n".join(lines))


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m experiments.study", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("stage", choices=["planners", "learning", "learnability", "select", "tune", "tune-added", "take-choices",
                                      "all"])
    p.add_argument("--quick", action="store_true", help="tiny sizes under results/quick/study: a smoke test")
    p.add_argument("--jobs", type=int, default=None, help="training programs at once (default: min(4, CPUs))")
    args = add_allow_dirty_argument(add_backend_argument(p)).parse_args(argv)
    if args.jobs is not None and args.jobs < 1:
        p.error(f"--jobs must be >= 1, got {args.jobs}")
    refuse_dirty_tree(args.allow_dirty, settings(args.quick, args.backend)["root"])
    t0 = time.time()
    if args.stage in ("planners", "all"):
        stage_planners(args.quick, args.backend)
    loaded = []  # readings and R3 runs this run found complete (so `all` was not from scratch)
    if args.stage in ("learning", "all"):
        t1 = time.time()
        trained = stage_learning(args.quick, args.jobs, args.backend)
        loaded += [r[0] for r in readings(args.quick) if r[0] not in trained]
        write_manifest(settings(args.quick, args.backend)["root"], "learning",
                       {"readings": [(r[0], r[1], r[2], list(r[3])) for r in readings(args.quick)], "scenario": "goal",
                        "trained_by_this_run": trained,
                        "note": "other readings were complete and loaded; each learning/<reading>/manifest.json "
                                "has its own training run"},
                       list(range(100, 106)), t1, ["learning.csv", "learning.png", "learning/*/"])
    if args.stage in ("learnability", "all"):
        loaded += [f"R3 {label}" for label in stage_learnability(args.quick, args.jobs, args.backend)]
    if args.stage in ("select", "all"):
        stage_select(args.quick, args.backend)
    if args.stage in ("tune", "all"):
        tune.stage_tune_chosen(args.quick, args.jobs, args.backend)
    if args.stage == "tune-added":  # not in `all`: the six's tuning is kept as selected (amendment 12)
        tune.stage_tune_chosen(args.quick, args.jobs, args.backend, added=True)
    if args.stage == "take-choices":  # the calibrated preset takes the choices (envs/calibrated.json, htron_jax/tuned.json)
        tune.take_choices(args.quick, args.backend)
    if args.stage == "all":  # the end-to-end time that bench-reproduce reports
        write_manifest(settings(args.quick, args.backend)["root"], "all", {"loaded": loaded, "from_scratch": not loaded},
                       list(range(100, 106)), t0, ["manifest_planners.json", "manifest_learning.json",
                                                   "learnability.json", "manifest_select.json", "manifest_tune.json"])
    print(f"study stage {args.stage} done in {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
