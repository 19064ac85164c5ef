"""The fields every algorithm config shares, and the one place configs are validated.

Configs are flax struct dataclasses (rejax style): float hyperparameters are pytree leaves, so
they may be traced and vmapped over (one program for a learning-rate sweep); sizes and choices
are static (`pytree_node=False`). Traced floats cannot be checked and are skipped; everything
concrete is checked and a bad value raises a ValueError that names the field and the value.

The episode length is NOT a config field: it is the env's (see `resolve_episode_length`).
"""

import numbers

import jax
import numpy as np
from flax import struct

from htron_jax.networks import DEFAULT_HIDDEN_SIZES, INITS


# JAX runs with x64 off: a count past int32 overflows (update_step, grad_steps are int32) and a
# float past float32's range becomes inf inside the compiled program.
INT32_MAX = int(np.iinfo(np.int32).max)
FLOAT32_MAX = float(np.finfo(np.float32).max)


def _finite(v) -> bool:
    """Every element finite, in float32 too."""
    return bool(np.all(np.isfinite(v)) and np.all(np.abs(v) <= FLOAT32_MAX))


def _concrete(value):
    """The value as a numpy array, or None if it is a tracer."""
    if isinstance(value, jax.core.Tracer):
        return None
    return np.asarray(value)


def check_interval(name, value, low, high, low_open=True, high_open=True):
    v = _concrete(value)
    if v is None:
        return
    ok_low = np.all(v > low) if low_open else np.all(v >= low)
    ok_high = np.all(v < high) if high_open else np.all(v <= high)
    if not (_finite(v) and ok_low and ok_high):
        brackets = ("(" if low_open else "[") + f"{low}, {high}" + (")" if high_open else "]")
        raise ValueError(f"{name} must be in {brackets}, got {value}")


def check_positive(name, value):
    v = _concrete(value)
    if v is None:
        return
    if not (_finite(v) and np.all(v > 0)):
        raise ValueError(f"{name} must be a finite number > 0, got {value}")


def check_non_negative(name, value):
    v = _concrete(value)
    if v is None:
        return
    if not (_finite(v) and np.all(v >= 0)):
        raise ValueError(f"{name} must be a finite number >= 0, got {value}")


def check_positive_int(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    if value > INT32_MAX:
        raise ValueError(f"{name} must be <= {INT32_MAX} (an int32), got {value!r}")


def check_hidden_sizes(name, value):
    if not isinstance(value, tuple) or not all(
        isinstance(w, numbers.Integral) and not isinstance(w, bool) and w >= 1 for w in value
    ):
        raise ValueError(f"{name} must be a tuple of integers >= 1, got {value!r}")
    if any(w > INT32_MAX for w in value):
        raise ValueError(f"{name} must hold widths <= {INT32_MAX} (an int32), got {value!r}")


def check_choice(name, value, choices):
    if value not in choices:
        raise ValueError(f"{name} must be one of {sorted(choices)}, got {value!r}")


class AlgorithmConfig(struct.PyTreeNode):
    """Hyperparameters every method has; each method's config adds its own and its checks."""

    learning_rate: float = 1e-3  # Adam step size
    gamma: float = 0.99  # discount
    action_bound: float = 1.0  # delta: actions projected onto ||a||_inf <= delta
    episodes_per_update: int = struct.field(pytree_node=False, default=1)  # trajectories per update (paper: 1)
    num_updates: int = struct.field(pytree_node=False, default=100)  # updates in make_train's run
    hidden_sizes: tuple = struct.field(pytree_node=False, default=DEFAULT_HIDDEN_SIZES)
    distribution: str = struct.field(pytree_node=False, default="gaussian")  # or 'cauchy'
    network_init: str = struct.field(pytree_node=False, default="scaled")  # or 'pytorch', 'lecun_uniform' (networks.py)

    def validate(self, episode_length=None):
        """self if every concrete field is valid (and fits `episode_length` when given), else ValueError."""
        check_positive("learning_rate", self.learning_rate)
        check_interval("gamma", self.gamma, 0.0, 1.0)
        check_positive("action_bound", self.action_bound)
        check_positive_int("episodes_per_update", self.episodes_per_update)
        check_positive_int("num_updates", self.num_updates)
        check_hidden_sizes("hidden_sizes", self.hidden_sizes)
        check_choice("distribution", self.distribution, ("gaussian", "cauchy"))
        check_choice("network_init", self.network_init, INITS)
        if episode_length is not None:
            check_positive_int("episode_length", episode_length)
        self.check_method_fields(episode_length)
        return self

    def check_method_fields(self, episode_length):
        """The method's own checks (episode_length may be None: not known yet)."""


def check_action_bound(env, action_bound):
    """An `action_bound` (Algorithm 1's delta) above the env's own `env.action_bound` (the
    largest |a_i| the env applies; it clips larger ones) would have no effect: a ValueError
    naming both. Envs that declare no `action_bound` are not checked; traced values neither."""
    env_bound = getattr(env, "action_bound", None)
    v = _concrete(action_bound)
    if env_bound is None or v is None:
        return
    if np.any(v > env_bound):
        name = env.__name__ if isinstance(env, type) else type(env).__name__
        raise ValueError(f"action_bound={action_bound} exceeds the env's own action bound "
                         f"{name}.action_bound={env_bound}: the env clips every action "
                         "coordinate to it, so a larger projection bound would have no effect")


def resolve_episode_length(env, episode_length=None) -> int:
    """The rollout length: the env's own (`env.episode_length` or `env.config.episode_length`),
    else the explicit `episode_length`; both given must agree."""
    from_env = getattr(env, "episode_length", None)
    if from_env is None:
        from_env = getattr(getattr(env, "config", None), "episode_length", None)
    if from_env is None and episode_length is None:
        raise ValueError(
            f"the episode length is unknown: {type(env).__name__} defines no episode_length "
            "(env.episode_length or env.config.episode_length), so pass make_trainer(..., episode_length=N)"
        )
    if from_env is not None and episode_length is not None and from_env != episode_length:
        raise ValueError(
            f"episode_length={episode_length!r} disagrees with the env's episode_length={from_env!r}; "
            "leave it out (the env's is used) or build the env with the length you want"
        )
    length = from_env if episode_length is None else episode_length
    check_positive_int("episode_length", length)
    return int(length)
