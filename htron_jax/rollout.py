"""The one environment rollout: learned methods, planners, evaluation and Fig. 4 all use it.

A batch of episodes runs for a fixed `episode_length` steps in a `lax.scan` (Algorithm 1,
step 2: "collect the trajectory"). The acting function sees the whole batched env state:

    act(rng, state [n, ...]) -> (raw_action [n, a], log_prob [n], value [n])

(`from_obs` lifts a policy of the observation, `from_planner` a deterministic per-state
planner). The raw action is projected onto ||a||_inf <= action_bound before `env.step`.
The rollout owns the time limit, as Brax's EpisodeWrapper does: an episode still running after
the last step ends there (`done = 1`, `truncated = 1`: a time-out, bootstrapped), and an env's
own `done` is a terminal unless its `info['truncation']` says otherwise.
Episodes that end early (`state.done == 1`) are frozen: the env state is kept as it was at the
end and every later step is marked invalid (`valid = 0`). Masking is a select, never a product,
so a NaN from stepping an ended episode never reaches a reward, metric or record.

Episode metrics follow Brax's convention (its wrappers sum `state.metrics` over steps):
  * every key of `state.metrics` is a per-step value, summed over the valid steps of an episode
    (the HTRON envs define theirs so that the sum is the episode's number: see
    `envs.HtronNavEnv.metric_names`);
  * `return` (sum of rewards over valid steps) and `length` (number of valid steps) are added.
"""

import itertools
import numbers
from typing import Any, Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp


class Transition(NamedTuple):
    """One time step of a batch of episodes; arrays are time-major [T, num_episodes, ...]."""

    obs: jax.Array  # observation the action was chosen from
    action: jax.Array  # raw policy sample, BEFORE projection (log_prob is of this)
    reward: jax.Array  # env reward, 0 where not valid
    done: jax.Array  # 1 where the episode ended at this step (0 where not valid)
    truncated: jax.Array  # 1 where it ended by an env time limit (info['truncation']), not a terminal state
    valid: jax.Array  # 1 while the episode is running, 0 after it ended
    log_prob: jax.Array  # log pi(action | obs) under the policy that acted
    value: jax.Array  # V(obs) from the value network, 0 for methods without one
    metrics: dict  # state.metrics of this step, 0 where not valid
    record: Any = None  # record(state after the step; the frozen final state once ended); None without a hook


ActFn = Callable[[jax.Array, Any], tuple]  # act(rng, batched state) -> (raw_action, log_prob, value)
RecordFn = Callable[[Any], Any]  # record(batched state) -> pytree of [n, ...] arrays


# Algorithm 1, step 2
def project_inf_norm(action, action_bound):
    """Euclidean projection onto the ball ||a||_inf <= action_bound.

    For the inf-norm ball the projection is an elementwise clip. A NaN coordinate has no nearest
    point, so it is mapped to 0 (the ball's centre) rather than propagated into the simulator;
    +-inf clip to +-action_bound. The policy's log-prob is always taken on the raw sample, before
    this projection: the projection belongs to the environment side.
    """
    action = jnp.where(jnp.isnan(action), 0.0, action)
    return jnp.clip(action, -action_bound, action_bound)


def where_valid(valid, tree):
    """`tree` where the episode is running, 0 elsewhere (valid: [n]; a select: NaN-safe)."""

    def select(x):
        x = jnp.asarray(x)
        mask = jnp.reshape(valid > 0, valid.shape + (1,) * (x.ndim - 1))
        return jnp.where(mask, x, jnp.zeros((), x.dtype))

    return jax.tree_util.tree_map(select, tree)


def freeze_ended(ended, new_state, old_state):
    """old_state where the episode had already ended (ended: [n] bool), new_state elsewhere."""

    def select(new, old):
        mask = jnp.reshape(ended, ended.shape + (1,) * (jnp.ndim(new) - 1))
        return jnp.where(mask, old, new)

    return jax.tree_util.tree_map(select, new_state, old_state)


def _float_reward_done(state, num_episodes: int):
    return state.replace(
        reward=jnp.broadcast_to(jnp.asarray(state.reward, jnp.float32), (num_episodes,)),
        done=jnp.broadcast_to(jnp.asarray(state.done, jnp.float32), (num_episodes,)),
    )


def run_episodes(env, act: ActFn, rng, states, episode_length: int, action_bound=1.0,
                 record: Optional[RecordFn] = None):
    """Step a batch of env states [n, ...] for `episode_length` steps under `act`.

    Returns (Transition [episode_length, n, ...], final env state [n, ...]); with a `record` hook,
    `transitions.record` holds record(state after each step) stacked [episode_length, n, ...].
    """
    (transitions,), (final_state,) = run_episodes_together(env, (act,), (rng,), (states,), episode_length,
                                                           (action_bound,), record)
    return transitions, final_state


def run_episodes_together(env, acts, rngs, states, episode_length: int, action_bounds, record=None):
    """Several groups of episodes (one per acting function) stepped in lockstep: `run_episodes`
    of each group, but each step is ONE `jax.vmap(env.step)` over every group's envs.

    Why: with a host-callback physics (the C backend) one call for all groups costs about what
    one group's call costs. Group g acts on its own states with its own rng exactly as
    `run_episodes(env, acts[g], rngs[g], states[g], ...)` would. Returns (tuple of Transition,
    tuple of final states), one per group.
    """
    sizes = [s.done.shape[0] for s in states]
    cuts = list(itertools.accumulate(sizes))[:-1]
    states = tuple(_float_reward_done(s, n) for s, n in zip(states, sizes))

    def join(trees):
        return jax.tree_util.tree_map(lambda *xs: jnp.concatenate(xs), *trees) if len(trees) > 1 else trees[0]

    def split(tree):
        if not cuts:
            return [tree]
        leaves, treedef = jax.tree_util.tree_flatten(tree)
        parts = [jnp.split(x, cuts) for x in leaves]
        return [treedef.unflatten([p[g] for p in parts]) for g in range(len(sizes))]

    def step(states, xs):
        rngs, is_last = xs
        valid = [1.0 - s.done for s in states]
        acted = [act(rng, s) for act, rng, s in zip(acts, rngs, states)]  # (raw_action, log_prob, value) each
        actions = [project_inf_norm(a[0], bound) for a, bound in zip(acted, action_bounds)]
        next_states = split(jax.vmap(env.step)(join(states), join(actions)))
        out = [_transition(s, _float_reward_done(ns, n), v, a, record, is_last)
               for s, ns, n, v, a in zip(states, next_states, sizes, valid, acted)]
        return tuple(o[0] for o in out), tuple(o[1] for o in out)

    keys = tuple(jax.random.split(rng, episode_length) for rng in rngs)
    is_last = jnp.arange(episode_length) == episode_length - 1
    final_states, transitions = jax.lax.scan(step, states, (keys, is_last))
    return transitions, final_states


def _transition(state, next_state, valid, acted, record, is_last):
    """(frozen next state, Transition) of one step of a group of episodes; `is_last`: the
    rollout's final step, where every running episode ends by the time limit."""
    raw_action, log_prob, value = acted
    num_episodes = state.done.shape[0]
    truncation = jnp.asarray(next_state.info.get("truncation", jnp.zeros((num_episodes,))), jnp.float32)
    env_done = next_state.done
    truncated = jnp.where(is_last, jnp.maximum(truncation * env_done, 1.0 - env_done), truncation * env_done)
    next_state = next_state.replace(done=jnp.where(is_last, 1.0, env_done))
    masked = lambda x: where_valid(valid, jnp.asarray(x, jnp.float32))  # noqa: E731
    frozen = freeze_ended(state.done > 0, next_state, state)
    transition = Transition(
        obs=state.obs,
        action=raw_action,
        reward=masked(next_state.reward),
        done=masked(next_state.done),
        truncated=masked(truncated),
        valid=valid,
        log_prob=log_prob,
        value=value,
        metrics={k: masked(v) for k, v in next_state.metrics.items()},
        record=None if record is None else record(frozen),  # frozen: the last state, NaN-free
    )
    return frozen, transition


def reset_episodes(env, rng, num_episodes: int):
    """`num_episodes` fresh env states [n, ...], the i-th from `env.reset(split(rng, n)[i])`."""
    return jax.vmap(env.reset)(jax.random.split(rng, num_episodes))


def collect_episodes(env, act: ActFn, rng, num_episodes: int, episode_length: int, action_bound=1.0,
                     record: Optional[RecordFn] = None):
    """`num_episodes` episodes from `env.reset`, `episode_length` steps each (see run_episodes).

    The rng is split (reset_rng, step_rng): the same rng gives every caller (any policy or
    planner) the same layouts and obstacles. Returns (Transition, final env state).
    """
    (transitions,), (final_state,) = collect_episodes_together(env, (act,), (rng,), (num_episodes,), episode_length,
                                                               (action_bound,), record)
    return transitions, final_state


def collect_episodes_together(env, acts, rngs, nums, episode_length: int, action_bounds, record=None):
    """`collect_episodes` of several (act, rng, num_episodes) groups, stepped in lockstep
    (run_episodes_together). Returns (tuple of Transition, tuple of final env states)."""
    split = [jax.random.split(rng) for rng in rngs]  # (reset_rng, step_rng) each, as collect_episodes
    states = tuple(reset_episodes(env, k[0], n) for k, n in zip(split, nums))
    return run_episodes_together(env, acts, tuple(k[1] for k in split), states, episode_length, action_bounds, record)


def episode_metrics(transitions: Transition) -> dict:
    """Per-episode metrics [num_episodes] following the contract in the module docstring: every
    metric is a sum of per-step values over the valid steps, so the final state is not needed."""
    metrics = {k: v.sum(axis=0) for k, v in transitions.metrics.items()}
    metrics["return"] = transitions.reward.sum(axis=0)
    metrics["length"] = transitions.valid.sum(axis=0)
    return metrics


# ----------------------------------------------------------------------------- acting functions


def from_obs(policy_fn) -> ActFn:
    """Lift `policy_fn(rng, obs [n, obs_size]) -> (raw_action, log_prob, value)` to an ActFn."""
    return lambda rng, state: policy_fn(rng, state.obs)


def from_planner(planner_act) -> ActFn:
    """Lift a deterministic `planner_act(state) -> action` on ONE unbatched state to an ActFn."""

    def act(rng, state):
        del rng
        no_log_prob = jnp.zeros(state.done.shape)  # a deterministic planner has no log-prob or value
        return jax.vmap(planner_act)(state), no_log_prob, no_log_prob

    return act


def from_action_fn(action_fn) -> ActFn:
    """Lift a deterministic `action_fn(obs [n, obs_size]) -> action [n, a]` to an ActFn."""

    def act(rng, state):
        del rng
        no_value = jnp.zeros(state.obs.shape[:-1])
        return action_fn(state.obs), no_value, no_value

    return act


def from_policy(policy) -> ActFn:
    """Lift a policy of the contract, `policy(obs [n, obs_size], rng) -> action [n, a]` (an
    algorithm's make_policy), to an ActFn for evaluation: no log-prob or value."""

    def act(rng, state):
        no_value = jnp.zeros(state.obs.shape[:-1])
        return policy(state.obs, rng), no_value, no_value

    return act


def make_policy_fn(policy_network, distribution, policy_params, sigma, value_network=None, value_params=None) -> ActFn:
    """The ActFn of a learned policy: sample a ~ D(mean(s), sigma), its log-prob, and V(s)."""

    def act(rng, state):
        obs = state.obs
        mean = policy_network.apply(policy_params, obs)
        action = distribution.sample(rng, mean, sigma)
        log_prob = distribution.log_prob(action, mean, sigma)
        if value_network is None:
            value = jnp.zeros(obs.shape[:-1])
        else:
            value = value_network.apply(value_params, obs)[..., 0]
        return action, log_prob, value

    return act


# ----------------------------------------------------------------------------- Fig. 4


def xy_of(state):
    """The robot's (x, y) in the HTRON envs (the first two generalised coordinates)."""
    return state.pipeline_state.qpos[..., :2]


def trajectories(env, act: ActFn, rng, num_episodes: int, episode_length: int, action_bound=1.0, states=None):
    """(xy [T, n, 2] after each step, valid [T, n]) of episodes under `act` (Fig. 4's paths).

    The path of episode i is `xy[valid[:, i] > 0, i]`. Episodes start from `states` when given
    (e.g. `jax.tree.map(lambda x: x[None], env.reset(rng))` for the episode of `env.reset(rng)`),
    else from `collect_episodes`' resets of `rng`.
    """
    reset_rng, step_rng = jax.random.split(rng)  # as collect_episodes
    if states is None:
        states = reset_episodes(env, reset_rng, num_episodes)
    transitions, _ = run_episodes(env, act, step_rng, states, episode_length, action_bound, record=xy_of)
    return transitions.record, transitions.valid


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
