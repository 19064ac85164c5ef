"""Per-episode read-outs of the initial policies: the trainers build them, the one rollout runs them.

Nothing here samples, steps or initialises by itself: the networks come from `trainer.init`,
the actions from `trainer.algorithm.act` (training's own sampling) and the episodes from
`htron_jax.rollout` (reset_episodes, run_episodes_together: every head and sigma stepped in one
physics call per time step), over init seeds through `experiments.paper.table1.per_seed`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from experiments.paper.settings import ALGO_PRESETS
from experiments.paper.table1 import per_seed
from htron_jax import make_config, make_trainer
from htron_jax.rollout import episode_metrics, reset_episodes, run_episodes_together

COORDINATES = ("linear", "angular")  # the action's coordinates in the HTRON envs: (v, omega)


def progress_from_steps(goal_progress):
    """(d0 - min_t d_goal, d0 - final d_goal) [n] from the env's per-step `goal_progress` [T, n]
    (the decrease of d_goal each step, 0 once an episode ended). The minimum includes the start,
    so the first is >= 0."""
    travelled = jnp.cumsum(goal_progress, axis=0)  # d0 - d_goal after each step
    return jnp.maximum(travelled.max(axis=0), 0.0), travelled[-1]


def bound_counts(action, valid, bound):
    """(steps at the bound, steps at +bound) [n, a] over the valid steps: |a_i| >= bound is where
    the env's clip to [-bound, bound] cuts a raw sample (a NaN is sent as 0: never at the bound)."""
    running = valid[..., None] > 0
    at = running & (jnp.abs(action) >= bound)
    return at.sum(axis=0), (at & (action > 0)).sum(axis=0)


def initial_groups(env, sigmas, heads, preset):
    """[(head, method, sigma, trainer)]: one group of episodes per head and sigma, each trainer
    built from its method's preset config, exactly as a training sweep builds it."""
    groups = []
    for head, method in heads.items():
        trainer = make_trainer(env, make_config(method, **ALGO_PRESETS[preset].get(method, {})))
        if trainer.config.distribution != head:
            raise ValueError(f"{method}'s config has a {trainer.config.distribution} head, not {head}")
        groups += [(head, method, sigma, trainer) for sigma in sigmas]
    return groups


def initial_states(groups, seeds):
    """A tuple, per group, of its TrainState stacked over `seeds`: `trainer.init(PRNGKey(s), sigma)`,
    the state a training run of seed s starts from (experiments.sweeps.runner)."""
    keys = jnp.stack([jax.random.PRNGKey(s) for s in seeds])
    inits = [jax.vmap(lambda k, t=trainer, s=sigma: t.init(k, s)) for _, _, sigma, trainer in groups]
    return jax.jit(lambda k: tuple(init(k) for init in inits))(keys)  # one program for every group


def measure(env, groups, seeds, episodes_per_seed):
    """{read-out: array [seeds, groups, episodes (, coordinate)]} of `episodes_per_seed` episodes
    per init seed and group; every group of a seed runs on the same resets and step keys."""
    trainers = [g[3] for g in groups]
    lengths = {t.episode_length for t in trainers}
    if len(lengths) != 1:
        raise ValueError(f"measure: the groups' episode lengths differ: {sorted(lengths)}")
    (episode_length,) = lengths
    bounds = tuple(t.config.action_bound for t in trainers)
    env_bound = min(min(bounds), getattr(env, "action_bound", float("inf")))

    def one_seed(train_states, rng):
        reset_rng, step_rng = jax.random.split(rng)  # as rollout.collect_episodes
        states = reset_episodes(env, reset_rng, episodes_per_seed)
        acts = tuple(t.algorithm.act(s) for t, s in zip(trainers, train_states))
        transitions, _ = run_episodes_together(env, acts, (step_rng,) * len(acts), (states,) * len(acts),
                                               episode_length, bounds)
        out = []
        for tr in transitions:
            m = episode_metrics(tr)
            best, final = progress_from_steps(tr.metrics["goal_progress"])
            at, high = bound_counts(tr.action, tr.valid, env_bound)
            out.append({"d0": states.info["d0"], "progress_best_m": best, "progress_final_m": final,
                        "reached_halfway": m["reached_halfway"] > 0, "reached_goal": m["reached_goal"] > 0,
                        "ended_early": m["length"] < episode_length, "steps": m["length"], "return": m["return"],
                        "at_bound": at, "at_high": high})
        return {k: jnp.stack([o[k] for o in out]) for k in out[0]}

    return per_seed(one_seed, seeds, initial_states(groups, seeds))
