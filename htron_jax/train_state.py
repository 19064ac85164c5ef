"""The training state every algorithm carries from one policy update to the next."""

from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class TrainState:
    """Everything that changes during training; a pytree, so it can be vmapped and checkpointed.

    `rng` lives here (not in the config) so training split into chunks continues the same
    random stream and gives bit-identical results to one long run.
    """

    params: dict  # {'policy': ...} plus {'value': ...} for PPO/TRPO
    opt_state: Any  # optax state (policy optimiser; value optimiser for TRPO; joint for PPO)
    sigma: jax.Array  # fixed policy scale: a traced float so vmap over sigma needs no recompile
    rng: jax.Array
    update_step: jax.Array  # number of policy updates done so far (int32)


def fresh_train_state(params, optimizer, sigma, rng) -> TrainState:
    """The state before the first update: optimiser initialised on `params`, step 0."""
    return TrainState(
        params=params,
        opt_state=optimizer.init(params),
        sigma=jnp.asarray(sigma, jnp.float32),
        rng=rng,
        update_step=jnp.zeros((), jnp.int32),
    )


class Algorithm(NamedTuple):
    """What each algorithm module builds from (env, config); train.py turns it into a Trainer."""

    init: Callable  # (rng, sigma) -> TrainState
    update: Callable  # TrainState -> (TrainState, metrics dict of [num_envs] arrays)
    policy_network: Any  # flax module: obs -> action mean (for evaluation and export)
