"""The policy contract's two kinds of policy, built once: a fixed-scale policy of the paper's
methods, a ~ D(mean(obs), sigma) with D Cauchy or Gaussian (Eq. (6)), and its deterministic action,
the mean. SAC's squashed policy is sac.py's. See train_state.Algorithm for the contract."""

from htron_jax.export import NumpyLayers
from htron_jax.networks import mlp_layers


def fixed_scale_policy(policy_network, distribution):
    """(policy_params, make_policy, numpy_layers) of a policy of fixed scale sigma."""

    def policy_params(state):
        return {"network": state.params["policy"], "sigma": state.sigma}

    def make_policy(params, deterministic: bool):
        def act(obs, rng):
            mean = policy_network.apply(params["network"], obs)
            return mean if deterministic else distribution.sample(rng, mean, params["sigma"])

        return act

    def numpy_layers(params):
        return NumpyLayers(mlp_layers(params["network"]), policy_network.activation, squash=False)

    return policy_params, make_policy, numpy_layers
