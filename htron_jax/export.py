"""Export a trained policy to plain numpy: `act(obs) -> action`, no JAX at call time.

For deployment (e.g. on the robot) the policy acts deterministically: the action is the
network's mean, projected onto ||a||_inf <= delta exactly as during training
(rollout.project_inf_norm: clip, NaN -> 0): the action of the algorithm's
`make_policy(policy_params, deterministic=True)`, whose layers its `numpy_layers` gives (SAC: tanh
of its Gaussian's mean).
Weights can be saved to / loaded from .npz.
"""

from typing import NamedTuple

import numpy as np

ACTIVATIONS = {"tanh": np.tanh, "relu": lambda x: np.maximum(x, 0.0)}  # networks.ACTIVATIONS in numpy


class NumpyPolicy:
    """The MLP of networks.MLP evaluated with numpy; `squash`: tanh on the output (SAC)."""

    def __init__(self, layers, action_bound, activation="tanh", squash=False):
        if activation not in ACTIVATIONS:
            raise ValueError(f"NumpyPolicy: activation {activation!r} is not one of {sorted(ACTIVATIONS)}")
        self.layers = [(np.asarray(w, np.float32), np.asarray(b, np.float32)) for w, b in layers]
        self.action_bound = float(action_bound)
        self.activation = activation
        self.squash = bool(squash)

    def mean(self, obs):
        x = np.asarray(obs, np.float32)
        hidden = ACTIVATIONS[self.activation]
        for w, b in self.layers[:-1]:
            x = hidden(x @ w + b)
        w, b = self.layers[-1]
        x = x @ w + b
        return np.tanh(x) if self.squash else x

    def act(self, obs):
        """obs [..., obs_size] -> action [..., action_size] in [-action_bound, action_bound]."""
        action = self.mean(obs)
        action = np.where(np.isnan(action), 0.0, action)
        return np.clip(action, -self.action_bound, self.action_bound).astype(np.float32)

    __call__ = act

    def save(self, path):
        arrays = {f"w{i}": w for i, (w, _) in enumerate(self.layers)}
        arrays.update({f"b{i}": b for i, (_, b) in enumerate(self.layers)})
        np.savez(path, action_bound=np.float32(self.action_bound), activation=np.str_(self.activation),
                 squash=np.bool_(self.squash), **arrays)

    @classmethod
    def load(cls, path):
        with np.load(path) as data:
            num_layers = sum(1 for k in data.files if k.startswith("w"))
            layers = [(data[f"w{i}"], data[f"b{i}"]) for i in range(num_layers)]
            activation = str(data["activation"]) if "activation" in data.files else "tanh"
            squash = bool(data["squash"]) if "squash" in data.files else False
            return cls(layers, float(data["action_bound"]), activation, squash)


class NumpyLayers(NamedTuple):
    """A policy's deterministic action as numpy layers: what an algorithm's `numpy_layers` gives."""

    layers: list  # [(kernel, bias), ...], input layer first
    activation: str  # the hidden layers'
    squash: bool  # tanh on the output (SAC)


def export_policy(algorithm, policy_params, action_bound=None) -> NumpyPolicy:
    """The numpy policy of a trained run: `algorithm` is its train_state.Algorithm (trainer.algorithm),
    `policy_params` its `algorithm.policy_params(train_state)`; `action_bound` defaults to the one it
    trained with. Acts as `algorithm.make_policy(policy_params, deterministic=True)`, then projects."""
    layers = algorithm.numpy_layers(policy_params)
    bound = algorithm.action_bound if action_bound is None else action_bound
    return NumpyPolicy(layers.layers, float(bound), layers.activation, layers.squash)
