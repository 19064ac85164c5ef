"""A toy method for tests/test_registry.py: Reinforce's algorithm under a config class of its
own, so the registry maps that class to this module (and nothing else changes its numbers)."""

from htron_jax import reinforce


class ToyConfig(reinforce.ReinforceConfig):
    """Reinforce's fields; a class of its own."""


def make_algorithm(env, config: ToyConfig, episode_length: int):
    return reinforce.make_algorithm(env, config, episode_length)
