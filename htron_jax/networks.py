"""The one network architecture every algorithm uses (paper Sec. 4: identical networks for all methods).

An MLP with `hidden_sizes` tanh layers (default two of 64, a common choice for small
continuous-control policies; the paper gives no sizes). The policy network outputs the action
MEAN only: the scale sigma is fixed and lives in the train state as a traced float, not in the
parameters, so one compiled program can be vmapped over sigma. PPO and TRPO add a value network
with the same torso and a scalar head.

Initialisation: variance-scaled uniform kernels with gain sqrt(2) on hidden layers (the scale of
PPO's usual orthogonal init); the policy's output layer has gain 0.01 so the initial mean is ~0
(the centre of the action box) for every state; the value head has gain 1.
Not orthogonal init: under `vmap` over seeds it becomes a batched QR (LAPACK), whose parallel
batch loop deadlocked XLA's 2-thread CPU pool here (two QRs each waiting for a free worker).
Plain random kernels need no linear algebra.
"""

from typing import Sequence

import flax.linen as nn
import jax.numpy as jnp
import numpy as np

DEFAULT_HIDDEN_SIZES = (64, 64)


def scaled_init(gain: float):
    """Uniform kernels with variance gain^2 / mean(fan_in, fan_out): no QR, safe under vmap."""
    return nn.initializers.variance_scaling(gain**2, "fan_avg", "uniform")


class MLP(nn.Module):
    """tanh MLP; layers are named hidden_0, hidden_1, ..., out (export.py relies on the names)."""

    hidden_sizes: Sequence[int]
    out_size: int
    out_gain: float

    @nn.compact
    def __call__(self, x):
        for i, width in enumerate(self.hidden_sizes):
            x = nn.Dense(width, kernel_init=scaled_init(np.sqrt(2.0)), name=f"hidden_{i}")(x)
            x = jnp.tanh(x)
        return nn.Dense(self.out_size, kernel_init=scaled_init(self.out_gain), name="out")(x)


def make_policy_network(action_size: int, hidden_sizes: Sequence[int] = DEFAULT_HIDDEN_SIZES) -> MLP:
    """obs [..., obs_size] -> action mean [..., action_size]."""
    return MLP(hidden_sizes=tuple(hidden_sizes), out_size=action_size, out_gain=0.01)


def make_value_network(hidden_sizes: Sequence[int] = DEFAULT_HIDDEN_SIZES) -> MLP:
    """obs [..., obs_size] -> value [..., 1] (squeeze the last axis at the call site)."""
    return MLP(hidden_sizes=tuple(hidden_sizes), out_size=1, out_gain=1.0)
