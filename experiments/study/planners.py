"""The study's planner stage (R1/R2 of `results/study/protocol.md`): DWA and Ego-graph on each
planner-only axis value, beside the paper's Table 1 rows. `python -m experiments.study planners`."""

from __future__ import annotations

import json
import math
import os
import time

import numpy as np

import envs
from experiments.study.protocol import planner_axes, settings, write_csv, write_manifest

# Paper Table 1: (success %, steps to goal) per planner and scenario.
PAPER_PLANNERS = {"dwa": {"goal": (100.0, 172), "obstacles": (100.0, 218), "terrain": (27.38, 268)},
                  "ego_graph": {"goal": (88.86, 186), "obstacles": (58.79, 238), "terrain": (65.89, 198)}}
SUCCESS_TOL, STEPS_TOL = 15.0, 0.25


# ---- R1 / R2: planners ---------------------------------------------------------------------
def planner_rows(scenario, overrides, n_episodes, backend="c"):
    import jax

    from htron_jax.planners import evaluate_planner, make_planner  # optional: imported only when a stage runs them

    env = envs.make(f"htron_{scenario}", backend=backend, **overrides)
    rows = []
    for name in ("dwa", "ego_graph"):
        m = evaluate_planner(env, make_planner(name, env), jax.random.PRNGKey(20_000), n_episodes,
                             env.config.episode_length)
        m = {k: np.asarray(v).reshape(-1) for k, v in m.items()}
        succ = m["success"] > 0.5
        unstable = (m["flips"] > 0) | (m.get("reward/stable", np.zeros_like(m["flips"])) < 0)
        paper_succ, paper_steps = PAPER_PLANNERS[name][scenario]
        steps = float(m["steps_to_goal"][succ].mean()) if succ.sum() >= 5 else float("nan")
        succ_pct = 100 * float(succ.mean())
        steps_ok = math.isnan(steps) or abs(steps / paper_steps - 1) <= STEPS_TOL
        rows.append(dict(planner=name, episodes=n_episodes, success_pct=round(succ_pct, 2),
                         steps_to_goal=round(steps, 1), paper_success_pct=paper_succ, paper_steps=paper_steps,
                         r1_pass=bool(abs(succ_pct - paper_succ) <= SUCCESS_TOL and steps_ok),
                         failed=int((~succ).sum()), failed_unstable=int((unstable & ~succ).sum()),
                         collision_pct=round(100 * float(np.mean(m["collisions"] > 0)), 2),
                         flip_pct=round(100 * float(np.mean(m["flips"] > 0)), 2),
                         elevation_cost_m=round(float(m["elevation_cost"].mean()), 3)))
    return rows


def stage_planners(quick, backend="c"):
    s, t0, rows, done = settings(quick, backend), time.time(), [], {}
    for scenario, axes in planner_axes(quick).items():
        for axis, values in axes:
            for label, overrides in values:
                key = (scenario, json.dumps(overrides, sort_keys=True))  # the literal value is on every axis
                if key not in done:  # same env, same rng: the same rows
                    done[key] = planner_rows(scenario, overrides, s["planner_episodes"], backend)
                for r in done[key]:
                    rows.append(dict(scenario=scenario, axis=axis, value=label, overrides=json.dumps(overrides), **r))
                    print(" | ".join(str(v) for v in rows[-1].values()), flush=True)
    write_csv(rows, os.path.join(s["root"], "planners.csv"))
    write_manifest(s["root"], "planners", {"axes": {k: [(a, [l for l, _ in v]) for a, v in ax]
                                                     for k, ax in planner_axes(quick).items()},
                                            "episodes": s["planner_episodes"], "rng": "PRNGKey(20000)",
                                            "backend": backend},
                   [], t0, ["planners.csv"])
