"""The one environment rollout every algorithm shares.

Each policy update collects `num_envs` full episodes, each started from `env.reset` and run
for a fixed `episode_length` steps in a `lax.scan` (Algorithm 1, step 2: "collect the
trajectory"). Episodes that end early (`state.done == 1`) are frozen: the env state is kept as
it was at the end (a `jnp.where` select) and every later step is marked invalid (`valid = 0`)
with zero reward, so losses must weight steps by `valid`.

Episode metrics follow Brax's convention (its wrappers sum `state.metrics` over steps):
  * every key of `state.metrics` is a per-step value, summed over the valid steps of an episode
    (the HTRON envs define theirs so that the sum is the episode's number: see
    `envs.HtronNavEnv.metric_names`);
  * `return` (sum of rewards over valid steps) and `length` (number of valid steps) are added.
"""

import numbers
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp

from htron_jax.distributions import project_inf_norm



class Transition(NamedTuple):
    """One time step of a batch of episodes; arrays are time-major [T, num_envs, ...]."""

    obs: jax.Array  # observation the action was chosen from
    action: jax.Array  # raw policy sample, BEFORE projection (log_prob is of this)
    reward: jax.Array  # env reward, 0 where not valid
    done: jax.Array  # 1 where the episode ended at this step (0 where not valid)
    truncated: jax.Array  # 1 where it ended by an env time limit (info['truncation']), not a terminal state
    valid: jax.Array  # 1 while the episode is running, 0 after it ended
    log_prob: jax.Array  # log pi(action | obs) under the policy that acted
    value: jax.Array  # V(obs) from the value network, 0 for methods without one
    metrics: dict  # state.metrics of this step, 0 where not valid


# policy_fn(rng, obs [num_envs, obs_size]) -> (raw_action, log_prob [num_envs], value [num_envs])
PolicyFn = Callable[[jax.Array, jax.Array], tuple]


def _freeze(ended, new_state, old_state):
    """Keep old_state where the episode had already ended (ended: [num_envs])."""

    def select(new, old):
        mask = jnp.reshape(ended, ended.shape + (1,) * (jnp.ndim(new) - 1))
        return jnp.where(mask, old, new)

    return jax.tree_util.tree_map(select, new_state, old_state)


def collect_episodes(env, policy_fn: PolicyFn, rng, num_envs: int, episode_length: int, action_bound):
    """Run `num_envs` episodes of `episode_length` steps from `env.reset`.

    The policy's raw sample is projected onto ||a||_inf <= action_bound before `env.step`.
    Returns (Transition [episode_length, num_envs, ...], final env state [num_envs, ...]).
    """
    reset_rng, step_rng = jax.random.split(rng)
    state = jax.vmap(env.reset)(jax.random.split(reset_rng, num_envs))
    state = state.replace(
        reward=jnp.asarray(state.reward, jnp.float32), done=jnp.asarray(state.done, jnp.float32)
    )

    def step(state, rng):
        valid = 1.0 - state.done
        raw_action, log_prob, value = policy_fn(rng, state.obs)
        next_state = jax.vmap(env.step)(state, project_inf_norm(raw_action, action_bound))
        next_state = next_state.replace(
            reward=jnp.broadcast_to(jnp.asarray(next_state.reward, jnp.float32), (num_envs,)),
            done=jnp.broadcast_to(jnp.asarray(next_state.done, jnp.float32), (num_envs,)),
        )
        truncation = jnp.asarray(next_state.info.get("truncation", jnp.zeros((num_envs,))), jnp.float32)

        def masked(x):  # a select, not a product: a NaN from stepping an ended episode stays out
            return jnp.where(valid > 0, jnp.asarray(x, jnp.float32), 0.0)

        transition = Transition(
            obs=state.obs,
            action=raw_action,
            reward=masked(next_state.reward),
            done=masked(next_state.done),
            truncated=masked(truncation * next_state.done),
            valid=valid,
            log_prob=log_prob,
            value=value,
            metrics={k: masked(v) for k, v in next_state.metrics.items()},
        )
        return _freeze(state.done > 0, next_state, state), transition

    final_state, transitions = jax.lax.scan(step, state, jax.random.split(step_rng, episode_length))
    return transitions, final_state


def episode_metrics(transitions: Transition, final_state) -> dict:
    """Per-episode metrics [num_envs] following the contract in the module docstring."""
    del final_state  # kept in the signature: callers pass it; every metric is a per-step sum
    metrics = {k: v.sum(axis=0) for k, v in transitions.metrics.items()}
    metrics["return"] = transitions.reward.sum(axis=0)
    metrics["length"] = transitions.valid.sum(axis=0)
    return metrics


def make_policy_fn(policy_network, distribution, policy_params, sigma, value_network=None, value_params=None):
    """The acting function the rollout calls: sample a ~ D(mean(s), sigma), its log-prob, V(s)."""

    def policy_fn(rng, obs):
        mean = policy_network.apply(policy_params, obs)
        action = distribution.sample(rng, mean, sigma)
        log_prob = distribution.log_prob(action, mean, sigma)
        if value_network is None:
            value = jnp.zeros(obs.shape[:-1])
        else:
            value = value_network.apply(value_params, obs)[..., 0]
        return action, log_prob, value

    return policy_fn


def check_env(env):
    """(observation_size, action_size); the rollout needs flat vector observations and actions.

    The observation size is read from the shape `env.reset` produces (jax.eval_shape: no
    simulation is run; Brax's `observation_size` property runs a full eager reset instead).
    """
    obs = jax.eval_shape(env.reset, jax.random.PRNGKey(0)).obs
    if not hasattr(obs, "shape") or len(obs.shape) != 1:
        raise ValueError(f"env.reset(rng).obs must be a flat vector, got {obs!r}")
    action_size = env.action_size
    if not isinstance(action_size, numbers.Integral) or isinstance(action_size, bool) or action_size < 1:
        raise ValueError(f"env.action_size must be an int >= 1, got {action_size!r}")
    return int(obs.shape[0]), int(action_size)
