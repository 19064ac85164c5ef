"""Training API shared by every algorithm; the methods by name are htron_jax/registry.py's.

    trainer = make_trainer(env, make_config('htron', num_updates=100))   # episode length: the env's
    state = trainer.init(rng, sigma)                         # pure
    state, metrics = trainer.run(state, num_updates=10)      # pure; num_updates is static
    states, metrics = run_together(env, trainers, states, 10)  # several trainers, episodes stepped together

    train = make_train(env, config)                          # train(rng, sigma) -> (params, metrics)
    params, metrics = jax.jit(jax.vmap(jax.vmap(train, (None, 0)), (0, None)))(seeds, sigmas)

`metrics` is a dict of arrays shaped [num_updates, episodes_per_update] (with any vmapped axes
in front): the episode metrics of rollout.episode_metrics, plus `train/*` diagnostics of the
update, which are per-update scalars repeated over the episodes so every array has one shape.

The rollout length has one source: the env's `episode_length` (`env.episode_length` or
`env.config.episode_length`, as the HTRON envs define it); for an env without one (e.g. a plain
Brax env) pass `make_trainer(env, config, episode_length=N)`.
"""

import dataclasses
from typing import Any, Callable, NamedTuple

import jax

from htron_jax import registry
from htron_jax.config import check_action_bound, resolve_episode_length
from htron_jax.rollout import collect_episodes, episode_metrics, from_action_fn
from htron_jax.train_state import TrainState, lockstep_update

DEFAULT_SIGMA = 0.25  # the paper trains every method with sigma = 0.25 (Fig. 2), 0.5 in Fig. 3

METHODS = registry.METHODS  # method name -> registry.Method (algorithm module, default config, ...)


def make_config(method: str, **overrides):
    """The default config of `method` with `overrides` applied, validated."""
    config = registry.get(method).config
    fields = {f.name for f in dataclasses.fields(config)}
    if "episode_length" in overrides:
        raise ValueError("episode_length is not a config field: the rollout length is the env's "
                         "(env.config.episode_length), or make_trainer(env, config, episode_length=N)")
    unknown = sorted(set(overrides) - fields)
    if unknown:
        raise ValueError(f"unknown config field(s) {unknown} for method {method!r}; valid: {sorted(fields)}")
    return config.replace(**overrides).validate()


class Trainer(NamedTuple):
    init: Callable[..., TrainState]  # (rng, sigma) -> TrainState
    run: Callable[..., tuple]  # (train_state, num_updates) -> (train_state, metrics)
    update: Callable[..., tuple]  # train_state -> (train_state, metrics of one update, [episodes_per_update])
    config: Any
    policy_network: Any  # flax module: obs -> action mean
    episode_length: int  # steps per rollout episode (the env's)
    algorithm: Any  # train_state.Algorithm: its act / rollout_rng / learn halves of `update`


def make_trainer(env, config, episode_length=None) -> Trainer:
    """Build pure `init(rng, sigma)` and `run(train_state, num_updates)` for `config`'s algorithm.

    The episode length is the env's; `episode_length` is needed only for an env that does not
    define one, and must agree with it otherwise (config.resolve_episode_length).

    `run` is a lax.scan of `num_updates` policy updates (static: use functools.partial or
    jax.jit(..., static_argnums=1)). The rng is carried in the train state, so N updates in one
    call and the same N split over several calls give bit-identical results.
    """
    module = registry.module_for(config)
    episode_length = resolve_episode_length(env, episode_length)
    config.validate(episode_length)
    check_action_bound(env, config.action_bound)
    algorithm = module.make_algorithm(env, config, episode_length)

    def run(train_state: TrainState, num_updates: int):
        return jax.lax.scan(lambda state, _: algorithm.update(state), train_state, None, length=num_updates)

    return Trainer(init=algorithm.init, run=run, update=algorithm.update, config=config,
                   policy_network=algorithm.policy_network, episode_length=episode_length, algorithm=algorithm)


def run_together(env, trainers, train_states, num_updates: int):
    """`trainer.run` of several trainers of one env at once: (tuple of TrainState, tuple of metrics).

    Every update steps all trainers' episodes in lockstep, one env.step (one physics call) per
    time step for all (train_state.lockstep_update); the numbers are each trainer's own `run`'s.
    """
    lengths = sorted({t.episode_length for t in trainers})
    if len(lengths) != 1:
        raise ValueError(f"run_together: the trainers' episode lengths differ: {lengths}")
    update = lockstep_update(env, tuple(t.algorithm for t in trainers), lengths[0])
    return jax.lax.scan(lambda states, _: update(states), tuple(train_states), None, length=num_updates)


def make_train(env, config, episode_length=None) -> Callable:
    """train(rng, sigma=DEFAULT_SIGMA) -> (final params, metrics [config.num_updates, episodes_per_update]).

    The whole run is one pure function: jax.jit(jax.vmap(train))(rngs, sigmas) trains many
    seeds (and sigmas) in one compiled program.
    """
    trainer = make_trainer(env, config, episode_length)

    def train(rng, sigma=DEFAULT_SIGMA):
        state, metrics = trainer.run(trainer.init(rng, sigma), config.num_updates)
        return state.params, metrics

    return train


def evaluate_action_fn(env, action_fn, rng, num_episodes: int, episode_length: int, action_bound=1.0):
    """Episode metrics [num_episodes] of a deterministic `action_fn(obs [n, obs_size]) -> [n, action_size]`.

    Runs the same rollout as training (actions projected onto ||a||_inf <= action_bound), so
    policies from other libraries (e.g. Brax PPO) are scored exactly like ours.
    """
    transitions, _ = collect_episodes(env, from_action_fn(action_fn), rng, num_episodes, episode_length, action_bound)
    return episode_metrics(transitions)


def make_evaluate(env, policy_network, action_bound, num_episodes: int, episode_length: int):
    """evaluate(policy_params, rng) -> episode metrics [num_episodes] of the DETERMINISTIC policy.

    The action is the projected mean, the same action `export.export_policy` computes.
    """

    def evaluate(policy_params, rng):
        action_fn = lambda obs: policy_network.apply(policy_params, obs)  # noqa: E731
        return evaluate_action_fn(env, action_fn, rng, num_episodes, episode_length, action_bound)

    return evaluate
