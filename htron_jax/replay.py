"""A fixed-size ring buffer of transitions in JAX, for the off-policy method (SAC).

The buffer is a pytree of [capacity, ...] arrays that lives in the train state, so it is vmapped
over seeds, checkpointed with the rest of the state, and a run split into chunks equals one run.
`add` writes only the valid rows of a batch (steps inside episodes, not the frozen steps after
one ended), overwriting the oldest rows once full. `sample` draws rows uniformly with
replacement from those stored, as Brax's `UniformSamplingQueue` does.
"""

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct


class ReplayBuffer(struct.PyTreeNode):
    data: Any  # pytree of [capacity, ...] arrays
    position: jax.Array  # int32: the row the next transition goes to
    size: jax.Array  # int32: rows that hold a transition (<= capacity)

    @property
    def capacity(self) -> int:
        return jax.tree_util.tree_leaves(self.data)[0].shape[0]


def init_buffer(example_row, capacity: int) -> ReplayBuffer:
    """An empty buffer of `capacity` rows shaped and typed like `example_row` (a pytree of arrays)."""
    if isinstance(capacity, bool) or not isinstance(capacity, int) or capacity < 1:
        raise ValueError(f"replay capacity must be an integer >= 1, got {capacity!r}")
    data = jax.tree_util.tree_map(lambda x: jnp.zeros((capacity,) + jnp.shape(x), jnp.result_type(x)), example_row)
    return ReplayBuffer(data=data, position=jnp.zeros((), jnp.int32), size=jnp.zeros((), jnp.int32))


def add(buffer: ReplayBuffer, rows, valid) -> ReplayBuffer:
    """The buffer with the rows where `valid > 0` appended in order (rows: pytree of [n, ...], valid: [n]).

    The valid rows are moved to the front (a stable sort), then all n slots from `position` on are
    written, each slot past the valid count with what it already held: shapes stay static and no
    stored transition is lost to a frozen step.
    """
    n, capacity = valid.shape[0], buffer.capacity
    if n > capacity:
        raise ValueError(f"replay capacity {capacity} is smaller than one batch of {n} rows")
    keep = valid > 0
    order = jnp.argsort(jnp.logical_not(keep).astype(jnp.int32), stable=True)  # valid rows first
    count = jnp.sum(keep).astype(jnp.int32)
    slots = (buffer.position + jnp.arange(n)) % capacity
    write = jnp.arange(n) < count

    def put(stored, new):
        mask = jnp.reshape(write, (n,) + (1,) * (stored.ndim - 1))
        return stored.at[slots].set(jnp.where(mask, new[order], stored[slots]))

    data = jax.tree_util.tree_map(put, buffer.data, rows)
    return ReplayBuffer(data=data, position=(buffer.position + count) % capacity,
                        size=jnp.minimum(buffer.size + count, capacity))


def sample(buffer: ReplayBuffer, rng, batch_size: int):
    """`batch_size` stored rows drawn uniformly with replacement (row 0 while the buffer is empty)."""
    index = jax.random.randint(rng, (batch_size,), 0, jnp.maximum(buffer.size, 1))
    return jax.tree_util.tree_map(lambda x: x[index], buffer.data)
