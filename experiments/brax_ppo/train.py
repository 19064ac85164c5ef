"""Brax's own PPO (`brax.training.agents.ppo.train`) on an `htron_*` env, unpatched.

The env goes in as a user's script would pass it (`import envs; envs.make(...)`): Brax wraps
it with its own EpisodeWrapper / EvalWrapper, and (which `fresh_layouts` in the manifest records)
with `envs.brax_training.wrap_fresh_layouts` as `wrap_env_fn` where the env draws random
layouts (random start/goal, terrain, or the obstacles scenario's trees): Brax's own
AutoResetWrapper would restore each of the `num_envs` first layouts forever. The time limit is
Brax's EpisodeWrapper's (`truncation = 1` there: PPO bootstraps). Besides Brax's own eval
metrics (`eval/episode_*`, sums of the env's per-step metrics: success, reached_goal, ...), the
final policy is scored by this project's evaluator (`htron_jax.train.evaluate_action_fn`:
deterministic action, fresh resets, the same rollout as Table 1).

    python -m experiments.brax_ppo.train                              # htron_goal, 300k steps
    python -m experiments.brax_ppo.train --env htron_terrain --steps 1000000 --learning-rate 1e-3
    python -m experiments.brax_ppo.train --set start_yaw=0 goal_xy=0,0  # any NavConfig field

Writes `results/brax_ppo/<env>/` (`<env>_<preset>/` for a preset other than the literal one, so that
one never overwrites the other): progress.csv (one row per Brax evaluation), final_eval.csv
(one row per evaluation episode), curves.png and manifest.json.
"""

from __future__ import annotations

import argparse
import ast
import csv
import dataclasses
import io
import os
import time

import jax
import numpy as np

import envs
from envs.brax_training import wrap_fresh_layouts
from experiments.common.backend import backend_folder
from experiments.common.outcomes import END_STATES, end_distance_frac, end_states
from experiments.common.provenance import (add_allow_dirty_argument, atomic_savefig, atomic_write_json,
                                           atomic_write_text, manifest, refuse_dirty_tree)
from htron_jax.rollout import reset_episodes
from htron_jax.train import evaluate_action_fn

EVAL_KEYS = ("episode_reward", "episode_success", "episode_reached_goal", "episode_reached_halfway",
             "episode_collisions", "episode_flips", "episode_goal_progress")


def parse_overrides(pairs):
    """`key=value` NavConfig overrides; values are Python literals (`0`, `8,4`, `True`)."""
    fields = {f.name for f in dataclasses.fields(envs.NavConfig)}
    out = {}
    for pair in pairs:
        key, sep, raw = pair.partition("=")
        if not sep:
            raise ValueError(f"--set expects key=value, got {pair!r}")
        if key not in fields or key in ("scenario", "backend"):
            raise ValueError(f"--set: unknown NavConfig field {key!r}; valid: {sorted(fields - {'scenario', 'backend'})}")
        try:
            out[key] = ast.literal_eval(raw)
        except (ValueError, SyntaxError):
            out[key] = raw
    return out


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="htron_goal", choices=sorted(envs.ENV_NAMES))
    p.add_argument("--preset", default="literal", choices=sorted(envs.PRESETS), help="env preset (default %(default)s)")
    p.add_argument("--backend", default="c", choices=["c", "mjx"], help="physics backend (default %(default)s: fastest on CPU)")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="NavConfig overrides")
    p.add_argument("--steps", type=int, default=300_000, help="env steps (default %(default)s)")
    p.add_argument("--num-envs", type=int, default=64, help="parallel envs (default %(default)s)")
    p.add_argument("--learning-rate", type=float, default=3e-4)
    p.add_argument("--entropy-cost", type=float, default=1e-2)
    p.add_argument("--discounting", type=float, default=0.99)
    p.add_argument("--evals", type=int, default=10, help="Brax evaluations during training (default %(default)s)")
    p.add_argument("--eval-episodes", type=int, default=32, help="episodes per evaluation (default %(default)s)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="output folder (default: default_out(env, preset); "
                                              "under results/mjx/ with --backend mjx)")
    args = add_allow_dirty_argument(p).parse_args(argv)
    for name in ("steps", "num_envs", "evals", "eval_episodes"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    for name in ("learning_rate", "entropy_cost"):
        v = getattr(args, name)
        if not np.isfinite(v) or v < 0 or (name == "learning_rate" and v == 0):
            p.error(f"--{name.replace('_', '-')} must be a finite number > 0, got {v}")
    if not 0 < args.discounting < 1:
        p.error(f"--discounting must be in (0, 1), got {args.discounting}")
    try:
        args.overrides = parse_overrides(args.set)
    except ValueError as e:
        p.error(str(e))
    return args


def has_random_layouts(cfg) -> bool:
    """Whether `env.reset` draws a different layout per key (then Brax needs fresh resets)."""
    return bool(cfg.randomize_start_goal or cfg.randomize_terrain
                or (cfg.scenario == "obstacles" and (cfg.n_trees > 0 or cfg.n_walls > 0)))


def brax_settings(args, episode_length):
    """PPO settings: Brax's defaults for its locomotion envs, sized to 2 CPU cores."""
    return dict(num_timesteps=args.steps, episode_length=episode_length, num_envs=args.num_envs,
                batch_size=256, num_minibatches=4, unroll_length=20, num_updates_per_batch=4,
                learning_rate=args.learning_rate, entropy_cost=args.entropy_cost, discounting=args.discounting,
                reward_scaling=1.0, normalize_observations=True, num_evals=args.evals + 1,
                num_eval_envs=args.eval_episodes, deterministic_eval=True, seed=args.seed)


def rows_csv(rows):
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def plot(progress, path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [r["env_steps"] for r in progress]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    a.plot(steps, [r["episode_reward"] for r in progress], "o-", color="tab:orange")
    a.set_ylabel("Brax eval episode return")
    for key, color in (("episode_reached_halfway", "tab:blue"), ("episode_reached_goal", "tab:green"),
                       ("episode_success", "black")):
        b.plot(steps, [r[key] for r in progress], "o-", color=color, label=key.removeprefix("episode_"))
    b.set_ylabel("fraction of eval episodes")
    b.set_ylim(-0.05, 1.05)
    b.legend()
    for ax in (a, b):
        ax.set_xlabel("env steps")
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)


def default_out(env: str, preset: str) -> str:
    """results/brax_ppo/<env>, or <env>_<preset> for any preset but the literal one."""
    return os.path.join("results", "brax_ppo", env if preset == "literal" else f"{env}_{preset}")


def main(argv=None):
    from brax.training.agents.ppo import train as brax_ppo

    args = parse_args(argv)
    out = args.out or backend_folder(default_out(args.env, args.preset), args.backend)
    refuse_dirty_tree(args.allow_dirty, out)
    env = envs.make(args.env, preset=args.preset, backend=args.backend, **args.overrides)
    episode_length = env.config.episode_length
    settings = brax_settings(args, episode_length)
    fresh_layouts = has_random_layouts(env.config)
    t0 = time.time()
    progress = []

    def on_progress(step, metrics):
        row = {"env_steps": int(step), "wall_s": round(time.time() - t0, 1)}
        row.update({k: float(metrics.get(f"eval/{k}", np.nan)) for k in EVAL_KEYS})
        progress.append(row)
        print(f"{row['env_steps']:>9,d} steps {row['wall_s']:7.1f}s  return {row['episode_reward']:8.1f}  "
              f"halfway {row['episode_reached_halfway']:.2f}  goal {row['episode_reached_goal']:.2f}", flush=True)

    make_policy, params, _ = brax_ppo.train(environment=env, progress_fn=on_progress,
                                            wrap_env_fn=wrap_fresh_layouts if fresh_layouts else None, **settings)
    train_s = time.time() - t0
    policy = make_policy(params, deterministic=True)
    action_fn = lambda obs: policy(obs, jax.random.PRNGKey(0))[0]  # noqa: E731
    n_eval = args.eval_episodes
    eval_rng = jax.random.PRNGKey(10_000 + args.seed)
    final = jax.jit(lambda rng: evaluate_action_fn(env, action_fn, rng, n_eval, episode_length))(eval_rng)
    final = {k: np.asarray(v) for k, v in final.items()}
    # where each episode ended (experiments/common/outcomes.py): d0 of the episodes evaluate_action_fn ran, from the
    # reset key collect_episodes splits off (htron_jax.rollout: the same rng, the same layouts)
    d0 = np.asarray(reset_episodes(env, jax.random.split(eval_rng)[0], n_eval).info["d0"])
    final["end_distance_frac"] = end_distance_frac(final["goal_progress"], d0)
    ended = {k: float(v.mean()) for k, v in end_states(final["reached_goal"], final["end_distance_frac"]).items()}
    eval_rows = [{"episode": i, **{k: float(final[k][i]) for k in sorted(final)}} for i in range(n_eval)]
    atomic_write_text(os.path.join(out, "progress.csv"), rows_csv(progress))
    atomic_write_text(os.path.join(out, "final_eval.csv"), rows_csv(eval_rows))
    plot(progress, os.path.join(out, "curves.png"), f"Brax PPO on {args.env} ({args.steps:,} steps, seed {args.seed})")
    summary = {k: float(final[k].mean()) for k in ("return", "success", "reached_goal", "reached_halfway",
                                                     "collisions", "flips", "goal_progress") if k in final}
    atomic_write_json(os.path.join(out, "manifest.json"), manifest(
        config={"env": args.env, "preset": args.preset, "backend": args.backend, "env_overrides": args.overrides,
                "fresh_layouts": fresh_layouts,
                "wrap_env_fn": "envs.brax_training.wrap_fresh_layouts (a fresh env.reset on every auto-reset)"
                if fresh_layouts else "brax.envs.training.wrap (auto-reset to each env's first state: fixed layout)",
                "env_config": dataclasses.asdict(env.config), "brax_ppo": settings,
                "final_eval": "htron_jax.train.evaluate_action_fn, deterministic, PRNGKey(10000 + seed)"},
        seeds=[args.seed], wall_time_s=time.time() - t0, train_wall_time_s=round(train_s, 1),
        final_eval_mean=summary, final_eval_end_states={k: ended[k] for k in END_STATES},
        end_states="experiments/common/outcomes.py: at the goal, else d_end / d0 < 1/4 past the halfway bump, "
                   "1/4..3/4 near it, > 3/4 short of it (fractions of the final evaluation episodes)",
        outputs=["progress.csv", "final_eval.csv", "curves.png"]))
    print(f"final (our evaluator, {n_eval} episodes): " + ", ".join(f"{k} {v:.3g}" for k, v in summary.items()))
    print("ended: " + ", ".join(f"{k} {ended[k]:.2f}" for k in END_STATES))
    print(f"wrote {out}/ in {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
