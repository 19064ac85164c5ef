"""The networks: one MLP, which the paper's six methods share (paper Sec. 4: identical networks for
all methods) and SAC builds its own networks from (relu, Brax's init; htron_jax/sac.py).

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

`network_init="pytorch"` instead reproduces PyTorch's `nn.Linear` default (the paper trained in
PyTorch): kernels and biases U(-1/sqrt(fan_in), 1/sqrt(fan_in)) on every layer, output layer
included, so the initial action mean is clearly non-zero and differs from state to state.
`network_init="lecun_uniform"` (zero biases) with `activation="relu"` is Brax's SAC network
(SAC's default, htron_jax/sac.py), so our SAC and Brax's start from the same kind of network.
"""

from typing import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

DEFAULT_HIDDEN_SIZES = (64, 64)


def scaled_init(gain: float):
    """Uniform kernels with variance gain^2 / mean(fan_in, fan_out): no QR, safe under vmap."""
    return nn.initializers.variance_scaling(gain**2, "fan_avg", "uniform")


INITS = ("scaled", "pytorch", "lecun_uniform")
ACTIVATIONS = {"tanh": jnp.tanh, "relu": nn.relu}


def pytorch_uniform(fan_in: int):
    """PyTorch nn.Linear's default for kernels and biases: U(-1/sqrt(fan_in), 1/sqrt(fan_in))."""
    bound = 1.0 / np.sqrt(fan_in)
    return lambda key, shape, dtype=jnp.float32: jax.random.uniform(key, shape, dtype, -bound, bound)


class MLP(nn.Module):
    """An MLP (tanh or relu hidden layers); layers are named hidden_0, hidden_1, ..., out (mlp_layers
    reads them). `out_gain` and the hidden layers' sqrt(2) scale the "scaled" init only."""

    hidden_sizes: Sequence[int]
    out_size: int
    out_gain: float
    network_init: str = "scaled"  # not `init`: that is flax.linen.Module.init
    activation: str = "tanh"  # or 'relu' (SAC, as Brax's SAC networks)

    def dense(self, x, width, gain, name):
        if self.network_init == "pytorch":
            u = pytorch_uniform(x.shape[-1])
            return nn.Dense(width, kernel_init=u, bias_init=u, name=name)(x)
        if self.network_init == "lecun_uniform":
            return nn.Dense(width, kernel_init=nn.initializers.lecun_uniform(), name=name)(x)
        return nn.Dense(width, kernel_init=scaled_init(gain), name=name)(x)

    @nn.compact
    def __call__(self, x):
        activation = ACTIVATIONS[self.activation]
        for i, width in enumerate(self.hidden_sizes):
            x = activation(self.dense(x, width, np.sqrt(2.0), f"hidden_{i}"))
        return self.dense(x, self.out_size, self.out_gain, "out")


def make_policy_network(action_size: int, hidden_sizes: Sequence[int] = DEFAULT_HIDDEN_SIZES, network_init="scaled") -> MLP:
    """obs [..., obs_size] -> action mean [..., action_size]."""
    return MLP(hidden_sizes=tuple(hidden_sizes), out_size=action_size, out_gain=0.01, network_init=network_init)


def make_value_network(hidden_sizes: Sequence[int] = DEFAULT_HIDDEN_SIZES, network_init="scaled") -> MLP:
    """obs [..., obs_size] -> value [..., 1] (squeeze the last axis at the call site)."""
    return MLP(hidden_sizes=tuple(hidden_sizes), out_size=1, out_gain=1.0, network_init=network_init)


def mlp_layers(params) -> list:
    """[(kernel, bias), ...] of an MLP's params, input layer first (what export.NumpyPolicy evaluates)."""
    p = params["params"] if "params" in params else params
    hidden = sorted((k for k in p if k.startswith("hidden_")), key=lambda k: int(k.split("_")[1]))
    return [(np.asarray(p[k]["kernel"]), np.asarray(p[k]["bias"])) for k in hidden + ["out"]]
