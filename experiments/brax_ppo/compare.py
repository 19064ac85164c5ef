"""Honest baseline: our PPO (htron_jax.ppo) vs Brax's PPO on a standard Brax env nobody here wrote.

Both get the same env-step budget on the same env (default: `inverted_pendulum`, backend
'generalized', 983,040 steps), and both are scored by the SAME evaluator
(htron_jax.train.evaluate_action_fn: deterministic action, fresh resets, 1000-step episodes,
return = sum of rewards until done). Brax's own evaluation (`eval/episode_reward`,
deterministic) is recorded beside it as a cross-check.

What differs, by design (see the manifest):
  * Brax PPO uses its published inverted_pendulum hyperparameters (brax training colab:
    reward_scaling 10, normalize_observations, unroll_length 5, 32 minibatches, 4 epochs,
    discount 0.97, lr 3e-4, entropy 1e-2, batch_size 1024) with num_envs 256 instead of 2048
    to fit 2 CPU cores; its networks, learned tanh-Gaussian std and auto-reset are its own.
  * Our PPO is the paper's setting: fixed sigma (default 0.25), the shared 64x64 tanh MLP,
    full episodes from reset (frozen after `done`, so part of the budget is simulated but
    masked), discount 0.97 to match Brax, 4 epochs, 16 minibatches, lr 3e-4.
Env steps are counted as simulated steps (num_updates * episodes_per_update * episode_length for ours);
the `env_steps_valid` column also gives the steps inside episodes.

    python -m experiments.brax_ppo.compare                 # 1 seed, ~5 min on 2 CPU cores (Brax ~3.5 of them)
    python -m experiments.brax_ppo.compare --seeds 0 1     # ~5 min per seed
    python -m experiments.brax_ppo.compare --quick         # budget 163,840 steps, 1 seed, ~2 min
"""

import argparse
import dataclasses
import json
import os
import time

import jax
import numpy as np

from experiments.common.provenance import (add_allow_dirty_argument, atomic_savefig, atomic_write_csv,
                                           atomic_write_json, manifest, refuse_dirty_tree)
from htron_jax import evaluate_action_fn, make_config, make_evaluate, make_trainer

BRAX_STEPS_PER_TRAINING_STEP = 1024 * 5 * 32  # batch_size * unroll_length * num_minibatches


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="inverted_pendulum", help="Brax env name (default %(default)s)")
    parser.add_argument("--backend", default="generalized", help="Brax physics backend (default %(default)s)")
    parser.add_argument(
        "--budget", type=int, default=6 * BRAX_STEPS_PER_TRAINING_STEP,
        help="env steps per method and seed (default %(default)s; a multiple of 163840 keeps Brax exact)",
    )
    parser.add_argument("--evals", type=int, default=6, help="evaluations after the initial one (default %(default)s)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="seeds, run one after the other (default %(default)s)")
    parser.add_argument("--sigma", type=float, default=0.25, help="our fixed policy scale (default %(default)s)")
    parser.add_argument("--eval-episodes", type=int, default=16, help="episodes per evaluation (default %(default)s)")
    parser.add_argument("--eval-length", type=int, default=1000, help="steps per evaluation episode (default %(default)s)")
    parser.add_argument("--our-num-envs", type=int, default=8, help="our episodes per update (default %(default)s)")
    parser.add_argument("--our-episode-length", type=int, default=1000, help="our training episode length (default %(default)s)")
    parser.add_argument("--brax-num-envs", type=int, default=256, help="Brax parallel envs (default %(default)s)")
    parser.add_argument("--methods", nargs="+", default=["ours", "brax"], choices=["ours", "brax"])
    parser.add_argument("--out", default="results/compare_brax_ppo", help="output folder (default %(default)s)")
    parser.add_argument("--quick", action="store_true", help="budget 163840, 1 evaluation after init, seed 0")
    args = add_allow_dirty_argument(parser).parse_args(argv)
    if args.quick:
        args.budget, args.evals, args.seeds = BRAX_STEPS_PER_TRAINING_STEP, 1, [0]
    return args


def make_env(args):
    from brax import envs

    return envs.get_environment(args.env, backend=args.backend)


def our_config(args):
    steps_per_update = args.our_num_envs * args.our_episode_length
    updates_per_eval = max(args.budget // (args.evals * steps_per_update), 1)
    config = make_config(
        "ppo",
        episodes_per_update=args.our_num_envs,
        num_updates=updates_per_eval * args.evals,
        gamma=0.97,
        update_epochs=4,
        num_minibatches=16,
        learning_rate=3e-4,
    )
    return config, updates_per_eval


def run_ours(env, seed, args):
    """Train in `args.evals` chunks of equal length, evaluating after each; rows for the CSV."""
    config, updates_per_eval = our_config(args)
    trainer = make_trainer(env, config, episode_length=args.our_episode_length)  # a Brax env has no length of its own
    run = jax.jit(trainer.run, static_argnums=1)
    evaluate = jax.jit(make_evaluate(env, trainer.policy_network, config.action_bound, args.eval_episodes, args.eval_length))
    eval_rng = jax.random.PRNGKey(10_000 + seed)
    steps_per_update = config.episodes_per_update * trainer.episode_length
    start = time.time()
    state = trainer.init(jax.random.PRNGKey(seed), args.sigma)
    rows, valid_steps, train_return = [], 0.0, float("nan")
    for chunk in range(args.evals + 1):
        if chunk > 0:
            state, metrics = run(state, updates_per_eval)
            valid_steps += float(metrics["length"].sum())
            train_return = float(metrics["return"][-1].mean())
        result = evaluate(state.params["policy"], eval_rng)
        rows.append(dict(
            method="ours_ppo", seed=seed, env_steps=int(state.update_step) * steps_per_update,
            env_steps_valid=int(valid_steps), wall_s=round(time.time() - start, 2),
            eval_return_mean=float(result["return"].mean()), eval_return_std=float(result["return"].std()),
            eval_length_mean=float(result["length"].mean()), library_eval_return=float("nan"),
            train_return_last_update=train_return,
        ))
        print(_format(rows[-1]), flush=True)
    return rows, dataclasses.asdict(config)


def _restore_device_put_replicated():
    """brax 0.14.2's PPO calls jax.device_put_replicated, removed from jax's namespace in 0.10.

    The implementation still ships inside jax; put it back (only if missing) so Brax runs as written.
    """
    try:
        jax.device_put_replicated  # noqa: B018
        return False
    except AttributeError:
        import jax._src.api as jax_api

        jax.device_put_replicated = jax_api.device_put_replicated
        return True


def brax_kwargs(args, seed):
    return dict(
        num_timesteps=args.budget, num_evals=args.evals + 1, reward_scaling=10, episode_length=1000,
        normalize_observations=True, action_repeat=1, unroll_length=5, num_minibatches=32,
        num_updates_per_batch=4, discounting=0.97, learning_rate=3e-4, entropy_cost=1e-2,
        num_envs=args.brax_num_envs, batch_size=1024, seed=seed, num_eval_envs=args.eval_episodes,
        deterministic_eval=True,
    )


def run_brax(env, seed, args):
    from brax.training.agents.ppo import train as brax_ppo

    eval_rng = jax.random.PRNGKey(10_000 + seed)
    rows, evaluators, library_eval = [], {}, {}
    start = time.time()

    def on_params(step, make_policy, params):
        if id(make_policy) not in evaluators:
            def evaluate(p, rng):
                action_fn = lambda obs: make_policy(p, deterministic=True)(obs, rng)[0]  # noqa: E731
                return evaluate_action_fn(env, action_fn, rng, args.eval_episodes, args.eval_length)

            evaluators[id(make_policy)] = jax.jit(evaluate)
        result = evaluators[id(make_policy)](params, eval_rng)
        rows.append(dict(
            method="brax_ppo", seed=seed, env_steps=int(step), env_steps_valid=int(step),
            wall_s=round(time.time() - start, 2), eval_return_mean=float(result["return"].mean()),
            eval_return_std=float(result["return"].std()), eval_length_mean=float(result["length"].mean()),
            library_eval_return=float("nan"), train_return_last_update=float("nan"),
        ))

    def on_progress(step, metrics):
        library_eval[int(step)] = float(metrics.get("eval/episode_reward", np.nan))

    kwargs = brax_kwargs(args, seed)
    brax_ppo.train(environment=env, progress_fn=on_progress, policy_params_fn=on_params, **kwargs)
    for row in rows:
        row["library_eval_return"] = library_eval.get(row["env_steps"], float("nan"))
        print(_format(row), flush=True)
    return rows, kwargs


def _format(row):
    return (
        f"{row['method']:9s} seed {row['seed']} steps {row['env_steps']:8d} (valid {row['env_steps_valid']:8d}) "
        f"{row['wall_s']:7.1f}s eval {row['eval_return_mean']:7.1f} +- {row['eval_return_std']:6.1f} "
        f"library_eval {row['library_eval_return']:7.1f}"
    )


def _plot(rows, path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4))
    for method, color in (("ours_ppo", "tab:blue"), ("brax_ppo", "tab:orange")):
        by_seed = {}
        for row in rows:
            if row["method"] == method:
                by_seed.setdefault(row["seed"], []).append((row["env_steps"], row["eval_return_mean"]))
        for i, points in enumerate(by_seed.values()):
            steps, returns = zip(*sorted(points))
            ax.plot(steps, returns, "o-", color=color, alpha=0.8, label=method if i == 0 else None)
    ax.set_xlabel("env steps (simulated)")
    ax.set_ylabel("deterministic eval return (same evaluator)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)


def _summary(rows):
    summary = {}
    for method in sorted({r["method"] for r in rows}):
        method_rows = [r for r in rows if r["method"] == method]
        finals, first_solved = [], []
        for seed in sorted({r["seed"] for r in method_rows}):
            seed_rows = sorted((r for r in method_rows if r["seed"] == seed), key=lambda r: r["env_steps"])
            finals.append(seed_rows[-1]["eval_return_mean"])
            solved = [r["env_steps"] for r in seed_rows if r["eval_return_mean"] >= 950]
            first_solved.append(solved[0] if solved else None)
        summary[method] = dict(
            final_eval_return_per_seed=finals,
            final_env_steps=[max(r["env_steps"] for r in method_rows if r["seed"] == s) for s in sorted({r["seed"] for r in method_rows})],
            first_eval_steps_with_return_ge_950=first_solved,
            wall_s_per_seed=[max(r["wall_s"] for r in method_rows if r["seed"] == s) for s in sorted({r["seed"] for r in method_rows})],
        )
    return summary


def main(argv=None):
    args = parse_args(argv)
    refuse_dirty_tree(args.allow_dirty, args.out)
    started = time.time()
    env = make_env(args)
    shim_used = _restore_device_put_replicated() if "brax" in args.methods else False
    rows, configs = [], {}
    for seed in args.seeds:
        if "ours" in args.methods:
            seed_rows, configs["ours_ppo"] = run_ours(env, seed, args)
            rows += seed_rows
        if "brax" in args.methods:
            seed_rows, configs["brax_ppo"] = run_brax(env, seed, args)
            rows += seed_rows

    csv_path = os.path.join(args.out, "results.csv")
    atomic_write_csv(csv_path, rows)
    _plot(rows, os.path.join(args.out, "return_vs_env_steps.png"), f"PPO on {args.env} ({args.backend}), budget {args.budget}")
    record = manifest(
        config=vars(args), seeds=args.seeds, wall_time_s=time.time() - started,
        env=dict(name=args.env, backend=args.backend),
        budget_env_steps=args.budget,
        configs=configs,
        our_sigma=args.sigma,
        evaluator="htron_jax.train.evaluate_action_fn: deterministic action, projected to [-1, 1], "
        f"{args.eval_episodes} episodes x {args.eval_length} steps from env.reset, eval rng 10000+seed",
        notes=[
            "brax_ppo rows: library_eval_return is Brax's own deterministic eval/episode_reward at the same step.",
            "ours_ppo env_steps counts every simulated step (episodes run to episode_length, frozen after done); "
            "env_steps_valid counts the steps inside episodes.",
            "jax.device_put_replicated restored from jax._src.api for brax 0.14.2 on jax 0.10"
            if shim_used else "no compatibility shim needed",
        ],
        summary=_summary(rows),
        outputs=["results.csv", "return_vs_env_steps.png"],
    )
    atomic_write_json(os.path.join(args.out, "manifest.json"), record)
    print(json.dumps(record["summary"], indent=2))
    print(f"wrote {csv_path}, manifest.json, return_vs_env_steps.png in {record['wall_time_s']} s")


if __name__ == "__main__":
    main()
