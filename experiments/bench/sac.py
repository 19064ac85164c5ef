"""Our SAC (htron_jax/sac.py) against Brax's SAC on the same env: learning curves and speed (`make bench-sac`).

    python -m experiments.bench.sac                 # goal, calibrated preset, seeds 0-5, 120 x 300 env steps
    python -m experiments.bench.sac --smoke --out /tmp/sac.json   # tiny sizes: runs end to end in about a minute

Both train on the preset's `htron_<scenario>` env (C physics) with the same env-step budget (the
paper's 120 episodes x 300 steps), seeds and hyperparameters: htron_jax.sac.SACConfig's defaults,
which are Brax's SAC as a user calls it (num_envs 16 and grad_updates_per_step 4 for Brax).
Ours runs on the sweep engine's trainer, vmapped over seeds; Brax's runs one seed at a time.
Every policy is scored by one evaluator (htron_jax.train.evaluate_action_fn: deterministic
action, fresh resets, eval rng 10000 + seed): ours after every `--eval-every` updates, Brax's at
each of its evaluations, from the checkpoint its own `checkpoint_logdir` writes.
Brax's curve is interpolated onto our grid of env steps. At each point the Welch 95 % interval
of the difference of the seed means (ours - Brax) is reported; the curves agree where it
covers 0. Speed: env steps/s and gradient steps/s of each trainer (compile apart for ours).
Writes results/bench/sac.json (atomically) with the run's provenance.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import os
import tempfile
import time

import jax
import jax.numpy as jnp
import numpy as np

from envs.brax_training import wrap_fresh_layouts
from experiments.brax_ppo.train import has_random_layouts
from experiments.common.provenance import add_allow_dirty_argument, atomic_write_json, manifest, refuse_dirty_tree
from experiments.common.stats import mean_ci95, welch_diff_ci95
from experiments.paper.settings import run_spec
from experiments.sweeps.runner import build
from htron_jax.sac import gradient_steps_per_update
from htron_jax.train import evaluate_action_fn

SMOKE = dict(seeds=(0, 1), episodes=4, eval_every=2, eval_episodes=2, episode_length=32,
             algo=(("batch_size", 32), ("hidden_sizes", (32, 32)), ("min_replay", 32)))
BRAX_NUM_ENVS = 16  # the Brax run SACConfig's defaults stand for


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="goal", choices=("goal", "obstacles", "terrain"))
    p.add_argument("--preset", default="calibrated", choices=("calibrated", "literal"))
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4, 5])
    p.add_argument("--episodes", type=int, default=120, help="training episodes (= our updates; default 120)")
    p.add_argument("--eval-every", type=int, default=12, help="our updates between evaluations (default 12)")
    p.add_argument("--eval-episodes", type=int, default=16, help="evaluation episodes per seed and point (default 16)")
    p.add_argument("--ours-only", action="store_true", help="skip Brax's SAC (our curve and speed only)")
    p.add_argument("--smoke", action="store_true", help="tiny sizes (2 seeds, 4 episodes of 32 steps, small networks)")
    p.add_argument("--out", default=os.path.join("results", "bench", "sac.json"))
    args = add_allow_dirty_argument(p).parse_args(argv)
    args.episode_length, args.algo = None, ()
    if args.smoke:
        for k, v in SMOKE.items():
            setattr(args, k, v)
    for name in ("episodes", "eval_every", "eval_episodes"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.episodes % args.eval_every or len(args.seeds) < 2 or len(set(args.seeds)) != len(args.seeds):
        p.error(f"--eval-every must divide --episodes ({args.eval_every}, {args.episodes}); --seeds needs >= 2 "
                f"distinct seeds for an interval, got {args.seeds}")
    return args


def spec_of(args):
    """The engine's RunSpec of our SAC: the figures' spec (experiments.paper.settings.run_spec)
    at this bench's seeds, budget and (with --smoke) sizes."""
    spec = run_spec("sac", args.scenario, 0.25, quick=False, preset=args.preset)
    env = spec.env_overrides + ((("episode_length", args.episode_length),) if args.episode_length else ())
    return dataclasses.replace(spec, seeds=tuple(args.seeds), num_updates=args.episodes, chunk_updates=args.eval_every,
                               env_overrides=env, algo_overrides=spec.algo_overrides + tuple(args.algo)).validate()


def make_scorer(env, action_bound, args, episode_length):
    """score(apply, params, rng) -> metrics [eval_episodes] of the action apply(params, obs)."""
    def score(apply, params, rng):
        return evaluate_action_fn(env, lambda obs: apply(params, obs), rng, args.eval_episodes, episode_length,
                                  action_bound)

    return score


def summary_of(metrics):
    """Per seed: mean eval return and goal / halfway fractions of one evaluation."""
    out = {"return": np.asarray(metrics["return"]).mean(-1)}
    for k in ("reached_goal", "reached_halfway"):
        if k in metrics:
            out[k] = (np.asarray(metrics[k]) > 0).mean(-1)
    return out


def run_ours(args, spec):
    env, config, trainer = build(spec)
    length = trainer.episode_length
    rngs = jnp.stack([jax.random.PRNGKey(s) for s in spec.seeds])
    eval_rngs = jnp.stack([jax.random.PRNGKey(10_000 + s) for s in spec.seeds])
    state = jax.jit(jax.vmap(trainer.init))(rngs, jnp.full(len(spec.seeds), 0.25))
    chunk = jax.jit(jax.vmap(functools.partial(trainer.run, num_updates=args.eval_every)))
    score = make_scorer(env, config.action_bound, args, length)
    evaluate = jax.jit(jax.vmap(lambda p, r: score(trainer.policy_network.apply, p, r)))
    points, chunk_s, grad_steps = [], [], []
    points.append({"env_steps": 0, **summary_of(evaluate(state.params["policy"], eval_rngs))})
    for done in range(args.eval_every, args.episodes + 1, args.eval_every):
        t0 = time.perf_counter()
        state, metrics = jax.block_until_ready(chunk(state))
        chunk_s.append(time.perf_counter() - t0)
        grad_steps.append(np.asarray(state.grad_steps).copy())
        points.append({"env_steps": done * length, **summary_of(evaluate(state.params["policy"], eval_rngs))})
        print(f"ours  {done * length:7d} steps  {chunk_s[-1]:7.1f} s  eval return {points[-1]['return'].mean():8.1f}",
              flush=True)
    first = 1 if len(chunk_s) > 1 else 0  # the first chunk compiles: timed apart when there are others
    steady_s = sum(chunk_s[first:])
    steady_grads = float(np.sum(grad_steps[-1] - (grad_steps[0] if first else 0)))
    steady_steps = (len(chunk_s) - first) * args.eval_every * length * len(spec.seeds)
    speed = {"env_steps_per_s": steady_steps / steady_s, "grad_steps_per_s": steady_grads / steady_s,
             "first_chunk_s": chunk_s[0], "timed_chunks": len(chunk_s) - first, "seeds_vmapped": len(spec.seeds)}
    record = {"config": {k: v for k, v in dataclasses.asdict(config).items()},
              "grad_steps_per_update": gradient_steps_per_update(config, length),
              "grad_steps_per_seed": np.asarray(grad_steps[-1]).tolist(), "train_wall_s": sum(chunk_s)}
    return points, speed, record, env, config


def run_brax(args, env, config, episode_length):
    """Brax's SAC per seed; its checkpoints (one per evaluation) scored by our evaluator."""
    from brax.training.agents.sac import checkpoint as brax_checkpoint
    from brax.training.agents.sac import networks as sac_networks
    from brax.training.agents.sac import train as brax_sac

    factory = functools.partial(sac_networks.make_sac_networks, hidden_layer_sizes=tuple(config.hidden_sizes))
    updates_per_step = config.grad_steps_per_env_step * BRAX_NUM_ENVS
    if updates_per_step != int(updates_per_step):
        raise ValueError(f"grad_steps_per_env_step {config.grad_steps_per_env_step} x num_envs {BRAX_NUM_ENVS} "
                         "is not a whole number of Brax gradient updates per step")
    budget = args.episodes * episode_length
    kwargs = dict(num_timesteps=budget, episode_length=episode_length, num_envs=BRAX_NUM_ENVS,
                  batch_size=config.batch_size, learning_rate=config.learning_rate, discounting=config.gamma,
                  tau=config.tau, min_replay_size=config.min_replay, grad_updates_per_step=int(updates_per_step),
                  num_evals=args.episodes // args.eval_every + 1, num_eval_envs=args.eval_episodes,
                  deterministic_eval=True)
    fresh = has_random_layouts(env.config)
    make_policy = sac_networks.make_inference_fn(factory(env.observation_size, env.action_size))

    def apply(params, obs):  # one function of the params: one compile for every checkpoint
        return make_policy(params, deterministic=True)(obs, jax.random.PRNGKey(0))[0]

    score = jax.jit(functools.partial(make_scorer(env, config.action_bound, args, episode_length), apply))
    per_seed, speed = [], []
    for seed in args.seeds:
        library, start = {}, time.time()
        with tempfile.TemporaryDirectory() as logdir:
            brax_sac.train(environment=env, seed=seed, network_factory=factory, checkpoint_logdir=logdir,
                           wrap_env_fn=wrap_fresh_layouts if fresh else None,
                           progress_fn=lambda step, m: library.update({int(step): m}), **kwargs)
            wall = time.time() - start
            rows = [(int(name), summary_of(score(tuple(brax_checkpoint.load(os.path.join(logdir, name))),
                                                 jax.random.PRNGKey(10_000 + seed))))
                    for name in sorted(os.listdir(logdir))]
        per_seed.append(rows)
        sps = [float(m["training/sps"]) for m in library.values() if "training/sps" in m]
        speed.append({"seed": seed, "wall_s": wall, "env_steps_per_s": float(np.mean(sps)) if sps else float("nan"),
                      "library_eval_return": {s: float(m.get("eval/episode_reward", np.nan)) for s, m in library.items()}})
        print(f"brax  seed {seed}: {len(rows)} checkpoints, {wall:.0f} s, final eval return {rows[-1][1]['return']:.1f}",
              flush=True)
    steps = [s for s, _ in per_seed[0]]
    points = [{"env_steps": s, **{k: np.array([rows[i][1][k] for rows in per_seed]) for k in per_seed[0][i][1]}}
              for i, s in enumerate(steps)]
    sps = float(np.nanmean([s["env_steps_per_s"] for s in speed]))
    return points, {"env_steps_per_s": sps, "grad_steps_per_s": sps * updates_per_step / BRAX_NUM_ENVS,
                    "per_seed": speed}, kwargs


def compare(ours, brax):
    """At each of our points inside Brax's range: both curves' means and the Welch difference."""
    steps = np.array([p["env_steps"] for p in brax])
    rows = []
    for p in ours:
        if not steps[0] <= p["env_steps"] <= steps[-1]:
            continue
        row = {"env_steps": p["env_steps"]}
        for key in ("return", "reached_halfway", "reached_goal"):
            if key not in p:
                continue
            theirs = np.array([np.interp(p["env_steps"], steps, [b[key][i] for b in brax]) for i in range(len(brax[0][key]))])
            (m_ours,), (h_ours,) = mean_ci95(p[key][:, None])
            (m_brax,), (h_brax,) = mean_ci95(theirs[:, None])
            diff = welch_diff_ci95(p[key], theirs)
            row[key] = {"ours": [float(m_ours), float(h_ours)], "brax": [float(m_brax), float(h_brax)],
                        "diff": diff["diff"], "diff_ci95": [diff["low"], diff["high"]],
                        "interval_covers_0": bool(diff["low"] <= 0.0 <= diff["high"])}
        rows.append(row)
    return rows


def main(argv=None):
    args = parse_args(argv)
    refuse_dirty_tree(args.allow_dirty, args.out)
    t0 = time.time()
    spec = spec_of(args)
    curves, speed, configs = {}, {}, {}
    ours_points, speed["ours"], configs["ours"], env, config = run_ours(args, spec)
    curves["ours"] = ours_points
    if not args.ours_only:
        curves["brax"], speed["brax"], configs["brax"] = run_brax(args, env, config, env.config.episode_length)
    comparison = compare(curves["ours"], curves["brax"]) if "brax" in curves else []
    as_lists = {m: [{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in p.items()} for p in pts]
                for m, pts in curves.items()}
    result = manifest(
        config={"scenario": args.scenario, "preset": args.preset, "episodes": args.episodes,
                "episode_length": env.config.episode_length, "eval_every": args.eval_every,
                "eval_episodes": args.eval_episodes, "smoke": args.smoke, "ours_only": args.ours_only,
                "spec": spec.as_dict(), "trainers": configs},
        seeds=args.seeds, wall_time_s=time.time() - t0,
        evaluator="htron_jax.train.evaluate_action_fn: deterministic action, fresh resets, eval rng 10000 + seed; "
                  "Brax's policies from its own checkpoint_logdir at each of its evaluations",
        curves=as_lists, comparison=comparison,
        curves_agree_on_return=all(r["return"]["interval_covers_0"] for r in comparison) if comparison else None,
        speed=speed,
        note="shared 2-core machine: compare speeds within this run; ours is vmapped over seeds, Brax runs one "
             "seed at a time (its wall time includes its own evaluations)")
    atomic_write_json(args.out, result)
    print(f"wrote {args.out} in {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
