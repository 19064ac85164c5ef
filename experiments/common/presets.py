"""The algorithm half of each preset; envs/presets.py holds the env half. One place, so every
entry point that takes `--preset` (make reproduce-*, the sweep CLI) means the same two halves.

calibrated: the chosen learning reading ("forward + random layouts", results/study/selection.md)
has no algorithm fields, so the half is each method's learning rate from the study's tuning
(lr x {1/3, 1, 3} of its default, goal scenario, seeds 100-105; results/study/tuning.md, and for
SAC results/study/tuning_added.md).
tests/test_presets.py checks both halves against results/study/.
"""

from __future__ import annotations

import envs

_TUNED_LR = {"htron": 0.0003333, "reinforce": 0.0003333, "ppo": 0.0009, "trpo": 0.001, "ppo_cauchy": 0.0003,
             "trpo_cauchy": 0.0003333,
             "sac": 0.0003}  # the same rule on the same seeds (amendment 13; results/study/tuning_added.md)
ALGO_PRESETS = {
    "literal": {},
    "calibrated": {m: {"learning_rate": lr} for m, lr in _TUNED_LR.items()},
}
PRESETS = tuple(p for p in envs.PRESETS if p in ALGO_PRESETS)  # both halves defined
DEFAULT_PRESET = "calibrated"  # the reading results/study/ selected; --preset literal reads the paper literally


def check_preset(preset):
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; available: {sorted(PRESETS)}")
    return preset


def algo_overrides(preset: str, method: str) -> dict:
    """The config fields `preset` sets for `method` (none for a method it does not tune)."""
    return dict(ALGO_PRESETS[check_preset(preset)].get(method, {}))
