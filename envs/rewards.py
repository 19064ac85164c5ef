"""The sparse reward of paper section 3.2.1, Eqs. (3)-(5), one named term each."""

from __future__ import annotations

import jax.numpy as jnp

from envs.config import NavConfig


def gaussian_bump(x, sigma):
    """Peak-normalised bump: 1 at x = 0, ~0 beyond 3 sigma. Written x^2 / sigma^2, not (x / sigma)^2:
    XLA rewrites the latter for a batch of one as x^2 (1 / sigma)^2, which rounds differently."""
    return jnp.exp(-0.5 * (x * x) / (sigma * sigma))


def reward_terms(cfg: NavConfig, d_goal, d0, alpha, min_obstacle, roll, pitch):
    """Named reward terms of Eqs. (3)-(5) for one step (only the scenario's terms)."""
    scale = d0 if cfg.sigma_goal_units == "d0" else 1.0  # sigma_g in units of d0, or metres
    terms = {
        # Eq. (3): r_heading = 1{|alpha_goal| <= pi/4}
        "heading": (jnp.abs(alpha) <= cfg.heading_window).astype(jnp.float32),
        # Eq. (3): r_dist = beta_g/2 N(d0/2, sigma_g) + beta_g N(0, sigma_g), peak-normalised
        "dist": cfg.beta_goal / 2 * gaussian_bump((d_goal - d0 / 2) / scale, cfg.sigma_goal)
        + cfg.beta_goal * gaussian_bump(d_goal / scale, cfg.sigma_goal),
    }
    if cfg.scenario == "obstacles":
        # Eq. (4): r_obs = -100 if min(D_obs) <= d_collision (tree and wall returns)
        terms["obs"] = jnp.where(min_obstacle <= cfg.d_collision, cfg.collision_penalty, 0.0)
    if cfg.scenario == "terrain":
        # Eq. (5): r_stable, paid as a penalty
        unstable = (jnp.abs(roll) >= cfg.tilt_limit) | (jnp.abs(pitch) >= cfg.tilt_limit)
        terms["stable"] = jnp.where(unstable, cfg.stable_penalty, 0.0)
    return terms
