"""The algorithm half of each preset; envs/presets.py holds the env half. One place, so every
entry point that takes `--preset` (make reproduce-*, the sweep CLI) means the same two halves.

calibrated: the chosen learning reading (results/study/selection.md) with its algorithm fields
(network_init for "forward + random + init pytorch"), and each method's learning rate from the study's tuning
(lr x {1/3, 1, 3} of its default, goal scenario, seeds 100-105; results/study/tuning.md, and for
SAC results/study/tuning_added.md). The values are each method's `tuned` (htron_jax/registry.py reads them from htron_jax/tuned.json).
tests/test_presets.py checks both halves against results/study/.
"""

from __future__ import annotations

import envs
from htron_jax import registry


def algo_presets() -> dict:
    """{preset: {method: config fields}} of every method the preset tunes, in registry order."""
    out = {}
    for method in registry.methods():
        for preset, fields in method.tuned.items():
            out.setdefault(preset, {})
            if fields:
                out[preset][method.name] = dict(fields)
    return out


PRESETS = tuple(p for p in envs.PRESETS if p in algo_presets())  # both halves defined
DEFAULT_PRESET = "calibrated"  # the reading results/study/ selected; --preset literal reads the paper literally


def check_preset(preset):
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; available: {sorted(PRESETS)}")
    return preset


def algo_overrides(preset: str, method: str) -> dict:
    """The config fields `preset` sets for `method` (none for a method it does not tune)."""
    return dict(registry.get(method).tuned.get(check_preset(preset), {}))
