"""Roll planners over env episodes with the learned methods' episode-metric convention.

`htron_jax.rollout.collect_episodes` feeds policies the observation vector; a planner reads
the whole (real-robot) state instead, so this is a thin state-based twin of it: the same
freeze-after-done `lax.scan` and the same `Transition`, fed into the same `episode_metrics`.
"""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp

from htron_jax.rollout import Transition, episode_metrics
from htron_jax.rollout import _freeze as freeze_ended  # noqa: the rollout's own freeze rule, shared on purpose

ActFn = Callable  # act(state) -> action [2] for one unbatched env state


def run_episodes(env, act: ActFn, states, episode_length: int):
    """Step a batch of env states [num_episodes, ...] for `episode_length` steps under `act`.

    Episodes that end are frozen (state kept, later steps invalid with zero reward), exactly
    as in `htron_jax.rollout.collect_episodes`. Returns (final_state, transitions
    [T, num_episodes], poses: dict of `env.pose` after each step [T, num_episodes]).
    """
    num_episodes = states.done.shape[0]
    states = states.replace(reward=jnp.asarray(states.reward, jnp.float32),
                            done=jnp.asarray(states.done, jnp.float32))

    def step(state, _):
        valid = 1.0 - state.done
        action = jax.vmap(act)(state)
        next_state = jax.vmap(env.step)(state, action)
        next_state = next_state.replace(
            reward=jnp.broadcast_to(jnp.asarray(next_state.reward, jnp.float32), (num_episodes,)),
            done=jnp.broadcast_to(jnp.asarray(next_state.done, jnp.float32), (num_episodes,)),
        )
        truncation = next_state.info.get("truncation", jnp.zeros((num_episodes,)))
        transition = Transition(
            obs=state.obs,
            action=action,
            reward=next_state.reward * valid,
            done=next_state.done * valid,
            truncated=jnp.asarray(truncation, jnp.float32) * next_state.done * valid,
            valid=valid,
            log_prob=jnp.zeros((num_episodes,)),  # a deterministic planner has no log-prob
            value=jnp.zeros((num_episodes,)),
            metrics={k: jnp.where(valid > 0, jnp.asarray(v, jnp.float32), 0.0) for k, v in next_state.metrics.items()},
        )
        next_state = freeze_ended(state.done > 0, next_state, state)
        return next_state, (transition, jax.vmap(env.pose)(next_state))

    final_state, (transitions, poses) = jax.lax.scan(step, states, None, episode_length)
    return final_state, transitions, poses


def evaluate_planner(env, act: ActFn, rng, num_episodes: int, episode_length: int) -> dict:
    """Episode metrics [num_episodes] of `act` over episodes started by `env.reset`.

    Same keys and convention as the learned methods (`htron_jax.rollout.episode_metrics`):
    `reward/*` summed over valid steps, the other env metrics (success, steps_to_goal,
    elevation_cost, ...) at the last valid step, plus `return` and `length`. Pure: wrap it in
    `jax.jit` (num_episodes and episode_length static) to reuse the compiled rollout. The
    episodes are drawn from `rng` as `collect_episodes` draws them, so a planner and a learned
    policy evaluated with the same rng face the same layouts and obstacles.
    """
    reset_rng, _ = jax.random.split(rng)  # as collect_episodes: (reset_rng, step_rng)
    states = jax.vmap(env.reset)(jax.random.split(reset_rng, num_episodes))
    final_state, transitions, _ = run_episodes(env, act, states, episode_length)
    return episode_metrics(transitions, final_state)
