"""Table 1: success rate, steps to the goal, elevation cost (plus collision and flip rates) of
the Fig. 2 policies and of the DWA / ego-graph planners, over fresh evaluation episodes.

Every row (learned or planner) is evaluated on the SAME episodes: seed s's policy and every
planner on the resets of `eval_key(s)`, `eval_episodes_per_seed` each. Every rate carries its 95%
Wilson interval over the pooled episodes and, beside it, a 95% cluster-bootstrap interval over
seeds (one trained policy's episodes are not independent trials; the pooled interval is too
narrow when seeds differ); per_seed.csv holds the counts behind both. Steps to goal and
elevation costs are means over seeds with their 95% t-interval (stats.mean_ci95: NaN with fewer
than two seeds). Elevation cost is also given per metre travelled and over successful episodes
only, so an episode that ends early (a crash) cannot look cheap.
"""

from __future__ import annotations

import math
import os
import time

import jax
import jax.numpy as jnp
import numpy as np

from experiments.common.budget import gradient_steps
from experiments.common.outcomes import END_STATES, end_distance_frac, end_states
from experiments.common.provenance import atomic_write_csv, atomic_write_json, atomic_write_text, manifest
from experiments.common.stats import cluster_bootstrap_rate, mean_ci95, wilson_ci95
from experiments.paper.policies import fig2_runs
from experiments.paper.settings import (LABELS, PLANNERS, SCENARIOS, figure_methods, out_dir, scenario_env, settings,
                                        target_name, trainer_for)
from htron_jax.rollout import episode_metrics, from_planner, from_policy, reset_episodes, run_episodes, xy_of


def eval_key(seed):
    """The episodes of evaluation seed `seed`: one key for every row of the table."""
    return jax.random.PRNGKey(10_000 + seed)


def evaluation_metrics(env, act, rng, num_episodes, episode_length, action_bound):
    """Episode metrics [num_episodes] of `act` on the resets of `rng` (as rollout.collect_episodes),
    plus `path_length_m`: the xy distance the robot travelled, and `end_distance_frac`: where the
    episode ended, as its distance to the goal over the start's (d_end / d0)."""
    reset_rng, step_rng = jax.random.split(rng)  # the split collect_episodes makes: the same episodes
    states = reset_episodes(env, reset_rng, num_episodes)  # reset once; its xy is the path's start
    transitions, _ = run_episodes(env, act, step_rng, states, episode_length, action_bound, record=xy_of)
    xy = jnp.concatenate([xy_of(states)[None], transitions.record])  # frozen after the end: no more distance
    metrics = episode_metrics(transitions)
    metrics["path_length_m"] = jnp.linalg.norm(jnp.diff(xy, axis=0), axis=-1).sum(0)
    metrics["end_distance_frac"] = end_distance_frac(metrics["goal_progress"], states.info["d0"])
    return metrics


def per_seed(evaluate, seeds, *per_seed_args):
    """{metric: [seeds, episodes]} of `evaluate(*args_of_seed, eval_key(seed))` over `seeds`
    (jit of vmap; each of `per_seed_args` has a leading seed axis). Every row goes through here."""
    return per_seed_jitted(jax.jit(jax.vmap(evaluate)), seeds, *per_seed_args)


def per_seed_jitted(program, seeds, *per_seed_args):
    """per_seed with a program already jitted (reused across rows: one compile for them all)."""
    out = program(*per_seed_args, jnp.stack([eval_key(s) for s in seeds]))
    return {k: np.asarray(v) for k, v in out.items()}


class LearnedEvaluator:
    """The evaluation programs of learned rows on one env, one per (policy network, distribution,
    action mode, length, bound): the six paper methods share one network, so their mean-action
    rows run one compiled program and their sampled rows two (Gaussian, Cauchy). A row acts with
    its algorithm's make_policy: sampled as in training, or deterministic. Same program, same
    inputs: the numbers of a row do not depend on which rows share it."""

    def __init__(self, env, num_episodes_per_seed):
        self.env, self.num_episodes_per_seed, self.programs = env, num_episodes_per_seed, {}

    def program(self, trainer, sample):
        config = trainer.config
        key = (trainer.policy_network, config.distribution if sample else None, sample, trainer.episode_length,
               float(config.action_bound))
        if key not in self.programs:
            def one_seed(policy_params, rng):
                act = from_policy(trainer.algorithm.make_policy(policy_params, deterministic=not sample))
                return evaluation_metrics(self.env, act, rng, self.num_episodes_per_seed, trainer.episode_length,
                                          config.action_bound)

            self.programs[key] = jax.jit(jax.vmap(one_seed))
        return self.programs[key]

    def __call__(self, result, sample: bool):
        """Episode metrics [seeds, episodes] of one sweep's trained policies (its first sigma)."""
        trainer = trainer_for(result.spec, self.env)
        policy = jax.tree.map(lambda x: x[:, 0], result.policy)
        return per_seed_jitted(self.program(trainer, sample), result.spec.seeds, policy)


def evaluate_planners(env, seeds, num_episodes_per_seed):
    """Episode metrics [seeds, episodes] of each classical planner on `env`, on the learned
    methods' episodes ({} when the planners are absent)."""
    try:
        from htron_jax.planners import make_planner
    except ImportError:
        return {}
    out = {}
    for name in PLANNERS:
        act = from_planner(make_planner(name, env))
        out[name] = per_seed(lambda rng, act=act: evaluation_metrics(
            env, act, rng, num_episodes_per_seed, env.config.episode_length, 1.0), seeds)
    return out


def rate_cells(name, hits):
    """{name_pct, name_ci95_low_pct, name_ci95_high_pct} of boolean outcomes `hits` (pooled
    Wilson), and for hits [seeds, episodes] of two or more seeds name_cluster95_low_pct /
    name_cluster95_high_pct (cluster bootstrap over seeds; NaN with one seed)."""
    hits = np.asarray(hits)
    low, high = wilson_ci95(int(np.sum(hits)), hits.size)
    out = {f"{name}_pct": round(100 * float(np.mean(hits)), 2), f"{name}_ci95_low_pct": round(100 * float(low), 2),
           f"{name}_ci95_high_pct": round(100 * float(high), 2)}
    if hits.ndim == 2:
        seeds = hits.shape[0] >= 2
        c_low, c_high = cluster_bootstrap_rate(hits.sum(1), np.full(hits.shape[0], hits.shape[1])) if seeds else (np.nan,) * 2
        out.update({f"{name}_cluster95_low_pct": round(100 * c_low, 2), f"{name}_cluster95_high_pct": round(100 * c_high, 2)})
    return out


def per_seed_counts(scenario, method, seeds, m, mean_action=None):
    """One row per seed: its episodes and how many succeeded, collided, flipped and ended in each
    end state (and succeeded with the mean action; empty for a planner): the counts behind
    every rate of the table."""
    states = end_states(m["reached_goal"], m["end_distance_frac"])
    counts = {"success": np.asarray(m["success"]) > 0.5, "collision": np.asarray(m["collisions"]) > 0,
              "flip": np.asarray(m["flips"]) > 0, **{f"end_{k}": states[k] for k in END_STATES}}
    mean_ok = None if mean_action is None else np.asarray(mean_action["success"]) > 0.5
    if counts["success"].shape[0] != len(seeds):
        raise ValueError(f"per_seed_counts: {scenario}/{method} has {counts['success'].shape[0]} seeds of episodes, "
                         f"seeds are {list(seeds)}")
    return [dict(scenario=scenario, method=method, seed=seed, episodes=int(counts["success"].shape[1]),
                 **{k: int(v[i].sum()) for k, v in counts.items()},
                 success_mean_action=None if mean_ok is None else int(mean_ok[i].sum())) for i, seed in enumerate(seeds)]


def seed_mean_cells(name, per_seed_values, digits):
    """{name, name_ci95, name_seeds}: mean and 95% t half-width over the seeds whose value is
    defined (a seed with no successful episode has no steps to goal)."""
    x = np.asarray(per_seed_values, float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {name: float("nan"), f"{name}_ci95": float("nan"), f"{name}_seeds": 0}
    mean, half = mean_ci95(x)
    return {name: round(float(mean), digits), f"{name}_ci95": round(float(half), digits), f"{name}_seeds": int(x.size)}


def masked_seed_means(x, mask):
    """Mean of each seed's (row's) entries where `mask`, NaN for a row with none."""
    count = mask.sum(1)
    return np.where(count > 0, np.where(mask, x, 0.0).sum(1) / np.maximum(count, 1), np.nan)


def end_state_cells(m):
    """{end_<state>_pct, ...} with Wilson intervals: where the episodes ended (common.outcomes)."""
    states = end_states(m["reached_goal"], m["end_distance_frac"])
    return {k: v for name in END_STATES for k, v in rate_cells(f"end_{name}", states[name]).items()}


def table_row(scenario, method, m, **extra):
    """One row from per-episode metrics `m` [seeds, episodes] (see the module docstring)."""
    succ = np.asarray(m["success"]) > 0.5
    if succ.ndim != 2 or succ.size == 0:
        raise ValueError(f"table_row: need metrics [seeds, episodes] with episodes for {scenario}/{method}, "
                         f"got shape {succ.shape}")
    elevation, path = np.asarray(m["elevation_cost"], float), np.asarray(m["path_length_m"], float)
    travelled = path.sum(1)
    return dict(
        scenario=scenario, method=method, seeds=int(succ.shape[0]), episodes=int(succ.size),
        **rate_cells("success_rate", succ),
        **seed_mean_cells("avg_trajectory_length_steps", masked_seed_means(np.asarray(m["steps_to_goal"], float), succ), 1),
        **seed_mean_cells("elevation_cost_m", elevation.mean(1), 3),
        **seed_mean_cells("elevation_cost_per_m", np.where(travelled > 0, elevation.sum(1) / np.maximum(travelled, 1e-9),
                                                           np.nan), 4),
        **seed_mean_cells("elevation_cost_success_m", masked_seed_means(elevation, succ), 3),
        **rate_cells("collision_rate", np.asarray(m["collisions"]) > 0),
        **rate_cells("flip_rate", np.asarray(m["flips"]) > 0),
        **end_state_cells(m),
        **extra)


def _pm(r, key, fmt):
    """`mean ± half` of a seed-mean cell; n/a where undefined (no seed, or one seed's interval)."""
    if math.isnan(r[key]):
        return "–"
    half = r[f"{key}_ci95"]
    return f"{r[key]:{fmt}} ± " + ("n/a" if math.isnan(half) else f"{half:{fmt}}")


def _rate(r, key, interval="ci95"):
    if f"{key}_pct" not in r or math.isnan(r[f"{key}_pct"]):
        return "–"
    if interval != "ci95":  # the seed-clustered interval alone, beside the rate with its Wilson interval
        low, high = r.get(f"{key}_{interval}_low_pct", math.nan), r.get(f"{key}_{interval}_high_pct", math.nan)
        return "–" if math.isnan(low) else f"[{low:.1f}, {high:.1f}]"
    return f"{r[f'{key}_pct']:.1f} [{r[f'{key}_ci95_low_pct']:.1f}, {r[f'{key}_ci95_high_pct']:.1f}]"


CAPTION = ("Rates: % of all episodes [95 % Wilson interval of the pooled episodes]; \"over seeds\": the 95 % "
           "cluster-bootstrap interval over seeds (whole seeds resampled), the one to read for a learned policy "
           "(zero width when every seed scores the same: then read the Wilson bound). "
           "Steps and elevation costs: mean ± 95 % t half-width over seeds. Every learned row trained on the same "
           "36,000 env steps per run; gradient steps per run and the training seconds of its program (shared with "
           "the program's other methods) say what each result cost (experiments/common/budget.py).")


def table_markdown(rows):
    lines = [CAPTION, "", "| Scenario | Algorithm | Success rate (%) [95% CI] ↑ | Success, 95% CI over seeds | "
             "Avg. trajectory length (steps) ↓ | Elevation cost (m) ↓ | Elevation cost per m travelled | "
             "Elevation cost, successful episodes (m) | Success, mean action (%) [95% CI] | Episodes | "
             "Gradient steps per run | Training s (program) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['scenario']} | {LABELS[r['method']]} | {_rate(r, 'success_rate')} | "
                     f"{_rate(r, 'success_rate', 'cluster95')} | "
                     f"{_pm(r, 'avg_trajectory_length_steps', '.0f')} | {_pm(r, 'elevation_cost_m', '.3f')} | "
                     f"{_pm(r, 'elevation_cost_per_m', '.4f')} | {_pm(r, 'elevation_cost_success_m', '.3f')} | "
                     f"{_rate(r, 'success_rate_mean_action')} | {r['episodes']} | "
                     f"{r.get('gradient_steps_per_run') or '-'} | {r.get('program_train_s') or '-'} |")
    return "\n".join(lines) + "\n"


def end_states_markdown(rows):
    """Where the evaluation episodes of each row ended (END_STATES), % [95 % Wilson interval]
    [95 % cluster-bootstrap interval over seeds]."""
    lines = ["Where episodes ended: % of all episodes [95 % Wilson interval of the pooled episodes] "
             "[95 % cluster-bootstrap interval over seeds].", "",
             "| Scenario | Algorithm | at goal | past halfway (d < d0/4) | near halfway (d0/4..3d0/4) | "
             "short of it (d > 3d0/4) |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['scenario']} | {LABELS[r['method']]} | " + " | ".join(
            f"{_rate(r, f'end_{k}')} {_rate(r, f'end_{k}', 'cluster95')}" for k in END_STATES) + " |")
    return "\n".join(lines) + "\n"


def table1(quick, jobs=None, preset="literal", backend="c", with_added=False):
    """Table 1 of Fig. 2's policies (the paper's six; `with_added`: the added methods too)."""
    t0 = time.time()
    engine = []  # how its programs ran, for the manifest
    results, policies_from = fig2_runs(quick, jobs, preset, backend, with_added, engine.append)
    methods = figure_methods("fig2", with_added)
    s = settings(quick)
    rows, counts = [], []
    for scenario in SCENARIOS:
        env = scenario_env([results[(m, scenario)].spec for m in methods])
        evaluate = LearnedEvaluator(env, s["eval_episodes_per_seed"])
        for method in methods:
            r = results[(method, scenario)]
            if tuple(r.spec.seeds) != tuple(s["seeds"]):
                raise ValueError(f"table1: {method}/{scenario} trained seeds {r.spec.seeds}, the table's are {s['seeds']}")
            sampled, mean_act = evaluate(r, sample=True), evaluate(r, sample=False)
            rows.append(table_row(scenario, method, sampled, gradient_steps_per_run=gradient_steps(r),
                                  program_train_s=round(r.wall_time_s, 1),
                                  **rate_cells("success_rate_mean_action", mean_act["success"] > 0.5)))
            counts += per_seed_counts(scenario, method, s["seeds"], sampled, mean_act)
        for name, m in evaluate_planners(env, s["seeds"], s["eval_episodes_per_seed"]).items():
            rows.append(table_row(scenario, name, m, gradient_steps_per_run=0, program_train_s=0.0,
                                  **{f"success_rate_mean_action{k}": float("nan") for k in (
                "_pct", "_ci95_low_pct", "_ci95_high_pct", "_cluster95_low_pct", "_cluster95_high_pct")}))
            counts += per_seed_counts(scenario, name, s["seeds"], m)
    folder = out_dir(target_name("table1", with_added), quick, preset, backend)
    atomic_write_csv(os.path.join(folder, "table1.csv"), rows)
    atomic_write_csv(os.path.join(folder, "per_seed.csv"), counts)
    atomic_write_text(os.path.join(folder, "table1.md"), table_markdown(rows))
    atomic_write_text(os.path.join(folder, "end_states.md"), end_states_markdown(rows))
    atomic_write_json(os.path.join(folder, "manifest.json"), manifest(
        config={"target": "table1", "with_added": with_added, "methods": list(methods), "quick": quick, "preset": preset, "backend": backend, "policies_from": policies_from,
                "episodes_per_seed": s["eval_episodes_per_seed"],
                "eval_episodes": "every row on the same episodes: seed s's policy and every planner on the resets "
                                 "of PRNGKey(10000 + s) (table1.eval_key)",
                "success": "goal reached (d <= 1 m) with no collision and no flip",
                "rates": "*_pct over all episodes of all seeds, with the 95% Wilson interval (*_ci95_low_pct, "
                         "*_ci95_high_pct) of the pooled episodes (treats episodes as independent trials) and the "
                         "95% cluster-bootstrap interval over seeds (*_cluster95_low_pct, *_cluster95_high_pct; "
                         "10 000 resamples of whole seeds, numpy default_rng(0)); per_seed.csv: the counts per seed",
                "avg_trajectory_length": "steps to first reach the goal: each seed's mean over its successful "
                                         "episodes, then mean and 95% t half-width (*_ci95) over the seeds with a "
                                         "success (*_seeds); NaN half-width with one such seed",
                "elevation_cost": "||dz|| of the robot over the episode (paper section 5.2): elevation_cost_m over "
                                  "all episodes, elevation_cost_per_m = sum ||dz|| / sum xy path length per seed, "
                                  "elevation_cost_success_m over successful episodes; each a mean and 95% t "
                                  "half-width over seeds",
                "gradient_steps_per_run": "optimizer updates per run (experiments/common/budget.py); "
                                          "program_train_s: the training seconds of the program the run was in",
                "columns": "success_rate_pct etc. with actions sampled from the policy (as in training); "
                           "success_rate_mean_action_pct with the deterministic mean action",
                "end_states": "where each episode ended (experiments/common/outcomes.py): at the goal "
                              "(reached_goal), else by d_end / d0 < 1/4 past the halfway bump, 1/4..3/4 near it, "
                              "> 3/4 short of it; end_<state>_pct with Wilson intervals"},
        seeds=s["seeds"], wall_time_s=time.time() - t0, engine=engine, outputs=["table1.csv", "per_seed.csv", "table1.md", "end_states.md"]))
    print(table_markdown(rows))
    print(end_states_markdown(rows))
    return rows
