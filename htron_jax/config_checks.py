"""Validation helpers for the algorithm configs: each config's `validate()` calls these once.

Float hyperparameters are pytree leaves and may be tracers (e.g. a config built inside a
vmapped function); those cannot be checked and are skipped. Everything concrete is checked
and a bad value raises a ValueError that names the field and the value.
"""

import numbers

import jax
import numpy as np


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
    if not (np.all(np.isfinite(v)) and ok_low and ok_high):
        brackets = ("(" if low_open else "[") + f"{low}, {high}" + (")" if high_open else "]")
        raise ValueError(f"{name} must be in {brackets}, got {value}")


def check_positive(name, value):
    v = _concrete(value)
    if v is None:
        return
    if not (np.all(np.isfinite(v)) and np.all(v > 0)):
        raise ValueError(f"{name} must be a finite number > 0, got {value}")


def check_non_negative(name, value):
    v = _concrete(value)
    if v is None:
        return
    if not (np.all(np.isfinite(v)) and np.all(v >= 0)):
        raise ValueError(f"{name} must be a finite number >= 0, got {value}")


def check_positive_int(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")


def check_hidden_sizes(name, value):
    if not isinstance(value, tuple) or not all(
        isinstance(w, numbers.Integral) and not isinstance(w, bool) and w >= 1 for w in value
    ):
        raise ValueError(f"{name} must be a tuple of integers >= 1, got {value!r}")


def check_choice(name, value, choices):
    if value not in choices:
        raise ValueError(f"{name} must be one of {sorted(choices)}, got {value!r}")


def check_common(config):
    """Fields every algorithm config has."""
    check_positive("learning_rate", config.learning_rate)
    check_interval("gamma", config.gamma, 0.0, 1.0)
    check_positive("action_bound", config.action_bound)
    check_positive_int("num_envs", config.num_envs)
    check_positive_int("episode_length", config.episode_length)
    check_positive_int("num_updates", config.num_updates)
    check_hidden_sizes("hidden_sizes", config.hidden_sizes)
    check_choice("distribution", config.distribution, ("gaussian", "cauchy"))


def check_adam(config):
    check_interval("adam_b1", config.adam_b1, 0.0, 1.0, low_open=False)
    check_interval("adam_b2", config.adam_b2, 0.0, 1.0, low_open=False)
    check_positive("adam_eps", config.adam_eps)
