"""The training state every algorithm carries, and how an update is put together from its parts.

Every update is the same two halves (Algorithm 1 steps 2 and 3, for every method):
  1. roll `episodes_per_update` episodes out with the current policy (`act(train_state)`);
  2. learn from them (`learn(train_state, transitions, final_env_state)`).
`assemble_algorithm` writes that composition, the rng discipline and the metrics contract once;
the methods supply `act` and a `learn_step`. Exposing the halves lets a caller step the
episodes of several algorithms together and hand each its own transitions.
"""

from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
from flax import struct

from htron_jax.rollout import collect_episodes, collect_episodes_together, episode_metrics


@struct.dataclass
class TrainState:
    """What every method's training state holds; a pytree, so it can be vmapped and checkpointed.
    Each method's state type adds its own fields (FixedScaleTrainState, sac.SACTrainState) and
    nothing it does not use.

    `rng` lives here (not in the config) so training split into chunks continues the same
    random stream and gives bit-identical results to one long run.
    """

    params: dict  # {'policy': ...} plus {'value': ...} for PPO/TRPO, {'q', 'log_alpha'} for SAC
    opt_state: Any  # optax state (policy optimiser; value optimiser for TRPO; joint for PPO)
    rng: jax.Array
    update_step: jax.Array  # number of policy updates done so far (int32)


@struct.dataclass
class FixedScaleTrainState(TrainState):
    """The paper's methods: a policy of fixed scale sigma (Eq. (6)), a traced float so that one
    compiled program vmaps over sigma."""

    sigma: jax.Array


def fresh_train_state(params, optimizer, sigma, rng, optimized=None) -> FixedScaleTrainState:
    """The state before the first update: the optimiser initialised on `params` (or on
    `params[optimized]` when it updates only that part, e.g. TRPO's 'value'), step 0."""
    return FixedScaleTrainState(
        params=params,
        opt_state=optimizer.init(params if optimized is None else params[optimized]),
        sigma=jnp.asarray(sigma, jnp.float32),
        rng=rng,
        update_step=jnp.zeros((), jnp.int32),
    )


# act(obs [n, obs_size], rng) -> action [n, action_size] (raw: the rollout projects it)
PolicyFn = Callable[[jax.Array, jax.Array], jax.Array]


class Algorithm(NamedTuple):
    """What each algorithm module builds from (env, config, episode_length); train.py makes it a Trainer.

    The policy contract, Brax's make_inference_fn habit: `policy_params(train_state)` is what acting
    needs (no optimiser, critic or buffer), `make_policy(policy_params, deterministic)` the policy
    it defines, and `numpy_layers(policy_params)` its deterministic action as numpy layers (export.py).
    Consumers (Table 1, Fig. 4, evaluation, export) use these and never look inside a params tree."""

    init: Callable  # (rng, sigma) -> the method's TrainState (sigma: the fixed scale, if it has one)
    update: Callable  # TrainState -> (TrainState, metrics dict of [episodes_per_update] arrays)
    policy_network: Any  # flax module of the policy
    act: Callable  # TrainState -> rollout.ActFn of the current policy
    rollout_rng: Callable  # TrainState -> the rng `update` gives collect_episodes
    learn: Callable  # (TrainState, transitions, final_env_state) -> (TrainState, metrics)
    episodes_per_update: int  # what `update` collects: episodes_per_update episodes ...
    action_bound: Any  # ... with actions projected onto ||a||_inf <= action_bound
    policy_params: Callable  # TrainState -> the policy's parameters
    make_policy: Callable  # (policy_params, deterministic: bool) -> PolicyFn
    numpy_layers: Callable  # policy_params -> export.NumpyLayers of the deterministic action


def assemble_algorithm(env, init, policy_network, act, learn_step, episodes_per_update: int, episode_length: int,
                       action_bound, learn_uses_rng: bool, policy_params, make_policy, numpy_layers) -> Algorithm:
    """An Algorithm whose update is rollout-then-learn.

    learn_step(train_state, transitions, final_env_state, rng or None) -> (train_state after
    learning, diagnostics): the method's whole new state (its params, optimiser state and any
    fields of its own); this function then advances the rng and the update count. A diagnostic
    is a per-update scalar or a per-episode [episodes_per_update] array, and is broadcast to
    [episodes_per_update] so every metric has one shape. The update's rng splits into (next rng,
    rollout rng[, learn rng]): `learn_uses_rng` is part of each method's random stream.
    """

    def keys(state):
        return jax.random.split(state.rng, 3 if learn_uses_rng else 2)

    def rollout_rng(state):
        return keys(state)[1]

    def learn(state, transitions, final_env_state):
        k = keys(state)
        learned, diagnostics = learn_step(state, transitions, final_env_state, k[2] if learn_uses_rng else None)
        metrics = episode_metrics(transitions)
        metrics.update({name: jnp.broadcast_to(v, (episodes_per_update,)) for name, v in diagnostics.items()})
        return learned.replace(rng=k[0], update_step=state.update_step + 1), metrics

    def update(state):
        transitions, final_env_state = collect_episodes(
            env, act(state), rollout_rng(state), episodes_per_update, episode_length, action_bound
        )
        return learn(state, transitions, final_env_state)

    return Algorithm(init=init, update=update, policy_network=policy_network, act=act, rollout_rng=rollout_rng,
                     learn=learn, episodes_per_update=episodes_per_update, action_bound=action_bound,
                     policy_params=policy_params, make_policy=make_policy, numpy_layers=numpy_layers)


def lockstep_update(env, algorithms, episode_length: int) -> Callable:
    """update(tuple of TrainState) -> (tuple of TrainState, tuple of metrics): each algorithm's
    `update`, with every algorithm's episodes stepped together (rollout.collect_episodes_together:
    one env.step, so one physics call, per time step for all of them). Each algorithm acts and
    learns exactly as its own `update` would."""

    def update(states):
        transitions, finals = collect_episodes_together(
            env, tuple(a.act(s) for a, s in zip(algorithms, states)),
            tuple(a.rollout_rng(s) for a, s in zip(algorithms, states)),
            tuple(a.episodes_per_update for a in algorithms), episode_length,
            tuple(a.action_bound for a in algorithms))
        out = [a.learn(s, t, f) for a, s, t, f in zip(algorithms, states, transitions, finals)]
        return tuple(o[0] for o in out), tuple(o[1] for o in out)

    return update
