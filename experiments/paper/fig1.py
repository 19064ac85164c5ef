"""Fig. 1: the sparse reward surfaces, computed from the env's own reward terms (no training)."""

from __future__ import annotations

import math
import os
import time

import jax
import jax.numpy as jnp
import numpy as np

from envs.config import NavConfig
from envs.nav_env import reward_terms
from experiments.common.provenance import atomic_savefig, atomic_write_json, manifest
from experiments.paper.settings import out_dir


def fig1(quick=False):
    """(a) r_heading + r_dist over goal distance x heading error; (b) with r_obs over the
    nearest obstacle distance. `quick` is accepted for the CLI; there is nothing to shorten."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0 = time.time()
    d0 = 20.0
    d = jnp.linspace(0.0, 25.0, 500)
    alpha = jnp.linspace(-math.pi, math.pi, 400)
    scan = jnp.linspace(0.0, 10.0, 400)
    cfg1 = NavConfig(scenario="goal").validate()
    cfg2 = NavConfig(scenario="obstacles").validate()
    total = lambda t: sum(t.values())  # noqa: E731
    r1 = jax.vmap(lambda a: jax.vmap(lambda dd: total(reward_terms(cfg1, dd, d0, a, 10.0, 0.0, 0.0)))(d))(alpha)
    r2 = jax.vmap(lambda s: jax.vmap(lambda dd: total(reward_terms(cfg2, dd, d0, 0.0, s, 0.0, 0.0)))(d))(scan)
    fig = plt.figure(figsize=(13, 5))
    for k, (r, y, ylabel, title) in enumerate([
        (r1, alpha, "alpha_goal (rad)", "(a) r_heading + r_dist over d_goal x alpha_goal"),
        (r2, scan, "min D_obs (m)", "(b) r_heading + r_dist + r_obs over d_goal x min D_obs (alpha = 0)"),
    ]):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        D, Y = np.meshgrid(np.asarray(d), np.asarray(y))
        ax.plot_surface(D, Y, np.asarray(r), cmap="viridis", rstride=4, cstride=4, linewidth=0)
        ax.set_xlabel("d_goal (m)")
        ax.set_ylabel(ylabel)
        ax.set_zlabel("reward")
        ax.set_title(title, fontsize=9)
    fig.suptitle(f"Fig. 1 reproduction: sparse reward surfaces (d0 = {d0:g} m, beta_g = {cfg1.beta_goal:g}, "
                 f"sigma_g = {cfg1.sigma_goal:g} d0, d_collision = {cfg2.d_collision:g} m)")
    folder = out_dir("fig1", False)
    atomic_savefig(fig, os.path.join(folder, "fig1.png"), dpi=110)
    plt.close(fig)
    atomic_write_json(os.path.join(folder, "manifest.json"), manifest(
        config={"target": "fig1", "d0": d0, "env_config": "NavConfig defaults"}, seeds=[],
        wall_time_s=time.time() - t0, outputs=["fig1.png"]))
    print(f"wrote {folder}/fig1.png")
