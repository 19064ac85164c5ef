"""Fig. 4: one episode's path per method (seed-0 policy, mean action) and per planner, drawn
over each scenario's terrain, trees and walls."""

from __future__ import annotations

import os
import time

import jax
import numpy as np

from experiments.common.provenance import atomic_savefig, atomic_write_json, manifest
from experiments.paper.policies import fig2_runs
from experiments.paper.settings import COLORS, LABELS, METHODS, PLANNERS, SCENARIO_TITLES, SCENARIOS, out_dir, \
    scenario_env, trainer_for
from htron_jax.rollout import from_planner, from_policy, trajectories

EPISODE_RNG = 30_000


def episode_xy(env, act, rng, steps, action_bound=1.0):
    """xy of the robot after each step of the episode of `env.reset(rng)`, up to its end, under
    an ActFn: the shared rollout (`htron_jax.rollout.trajectories`), actions projected onto
    ||a||_inf <= action_bound as in training."""
    def run(key):
        first = jax.tree.map(lambda x: x[None], env.reset(key))
        return trajectories(env, act, key, 1, steps, action_bound, states=first)

    xy, valid = jax.jit(run)(rng)
    return np.asarray(xy)[np.asarray(valid)[:, 0] > 0, 0]


def mean_action_fn(trainer, policy_params):
    """The trained policy's deterministic action as an ActFn (the rollout projects it)."""
    return from_policy(trainer.algorithm.make_policy(policy_params, deterministic=True))


def draw_scenario(ax, fig, env, rng, paths):
    import matplotlib.pyplot as plt

    half = env.hfield.half_x
    first = env.reset(rng)  # the episode drawn (its own start and goal under random layouts)
    start, goal = np.asarray(first.pipeline_state.qpos[:2]), np.asarray(first.info["goal"])
    lo = np.minimum(start, goal) - 12
    hi = np.maximum(start, goal) + 12
    im = ax.imshow(np.asarray(env.heights), origin="lower", extent=(-half, half, -half, half), cmap="terrain")
    fig.colorbar(im, ax=ax, fraction=0.046, label="elevation (m)")
    obst = jax.tree.map(np.asarray, first.info["obstacles"])
    for (x, y), rad in zip(obst["tree_xy"], obst["tree_r"]):
        ax.add_patch(plt.Circle((x, y), rad, color="darkgreen"))
    for a, b in zip(obst["wall_a"], obst["wall_b"]):
        ax.plot([a[0], b[0]], [a[1], b[1]], color="saddlebrown", lw=3)
    for name, xy in paths.items():
        ax.plot(xy[:, 0], xy[:, 1], color=COLORS[name], lw=2.2 if name == "htron" else 1.3, label=LABELS[name])
    ax.plot(*start, "o", color="white", mec="k", ms=10, label="start")
    ax.plot(*goal, "*", color="gold", mec="k", ms=16, label="goal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def fig4(quick, jobs=None, preset="literal", backend="c"):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0 = time.time()
    engine = []  # how its programs ran, for the manifest
    results, policies_from = fig2_runs(quick, jobs, preset, backend, engine_fn=engine.append)
    fig, axes = plt.subplots(1, 3, figsize=(18, 6))
    rng = jax.random.PRNGKey(EPISODE_RNG)
    for ax, scenario in zip(axes, SCENARIOS):
        env = scenario_env([results[(m, scenario)].spec for m in METHODS])
        paths = {}
        for method in METHODS:
            r = results[(method, scenario)]
            trainer = trainer_for(r.spec, env)
            policy = jax.tree.map(lambda x: x[0, 0], r.policy)
            paths[method] = episode_xy(env, mean_action_fn(trainer, policy), rng, trainer.episode_length,
                                       trainer.config.action_bound)
        try:
            from htron_jax.planners import make_planner
            planners = PLANNERS
        except ImportError:  # the planners are optional
            planners = ()
        for name in planners:
            paths[name] = episode_xy(env, from_planner(make_planner(name, env)), rng, env.config.episode_length)
        draw_scenario(ax, fig, env, rng, paths)
        ax.set_title(SCENARIO_TITLES[scenario])
    axes[-1].legend(loc="upper left", fontsize=8)
    fig.suptitle(f"Fig. 4 reproduction ({preset} preset): one episode per scenario, seed-0 policies (mean action) "
                 "and the planners")
    fig.tight_layout()
    folder = out_dir("fig4", quick, preset, backend)
    atomic_savefig(fig, os.path.join(folder, "fig4.png"), dpi=110)
    plt.close(fig)
    atomic_write_json(os.path.join(folder, "manifest.json"), manifest(
        config={"target": "fig4", "quick": quick, "preset": preset, "backend": backend, "policies_from": f"{policies_from}, seed 0", "episode_rng": EPISODE_RNG,
                "actions": "policy mean, project_inf_norm onto the action bound; planners as they act"},
        seeds=[0], wall_time_s=time.time() - t0, engine=engine, outputs=["fig4.png"]))
    print(f"wrote {folder}/fig4.png")
