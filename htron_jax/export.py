"""Export a trained policy to plain numpy: `act(obs) -> action`, no JAX at call time.

For deployment (e.g. on the robot) the policy acts deterministically: the action is the
network's mean, projected onto ||a||_inf <= delta exactly as during training
(rollout.project_inf_norm: clip, NaN -> 0). Weights can be saved to / loaded from .npz.
"""

import numpy as np


class NumpyPolicy:
    """The tanh MLP of networks.MLP evaluated with numpy."""

    def __init__(self, layers, action_bound):
        self.layers = [(np.asarray(w, np.float32), np.asarray(b, np.float32)) for w, b in layers]
        self.action_bound = float(action_bound)

    def mean(self, obs):
        x = np.asarray(obs, np.float32)
        for w, b in self.layers[:-1]:
            x = np.tanh(x @ w + b)
        w, b = self.layers[-1]
        return x @ w + b

    def act(self, obs):
        """obs [..., obs_size] -> action [..., action_size] in [-action_bound, action_bound]."""
        action = self.mean(obs)
        action = np.where(np.isnan(action), 0.0, action)
        return np.clip(action, -self.action_bound, self.action_bound).astype(np.float32)

    __call__ = act

    def save(self, path):
        arrays = {f"w{i}": w for i, (w, _) in enumerate(self.layers)}
        arrays.update({f"b{i}": b for i, (_, b) in enumerate(self.layers)})
        np.savez(path, action_bound=np.float32(self.action_bound), **arrays)

    @classmethod
    def load(cls, path):
        with np.load(path) as data:
            num_layers = sum(1 for k in data.files if k.startswith("w"))
            layers = [(data[f"w{i}"], data[f"b{i}"]) for i in range(num_layers)]
            return cls(layers, float(data["action_bound"]))


def export_policy(policy_params, action_bound=1.0) -> NumpyPolicy:
    """policy_params: the flax params of networks.MLP (train_state.params['policy'])."""
    p = policy_params["params"] if "params" in policy_params else policy_params
    hidden = sorted((k for k in p if k.startswith("hidden_")), key=lambda k: int(k.split("_")[1]))
    layers = [(np.asarray(p[k]["kernel"]), np.asarray(p[k]["bias"])) for k in hidden + ["out"]]
    return NumpyPolicy(layers, action_bound)
