"""Named env presets: the paper read literally, and the study's calibrated reading.

    envs.make("htron_goal")                        # literal (the default)
    envs.make("htron_goal", preset="calibrated")   # the reading results/study/ selected
    envs.make("htron_goal", preset="calibrated", n_beams=360)   # explicit options win

A preset is a set of `NavConfig` overrides per scenario. The calibrated values are the study's
choices (results/study/selection.md has the evidence and the rules that chose them), kept as
data in envs/calibrated.json; tests/test_presets.py checks them against results/study/selection.json.
"""

from __future__ import annotations

import json
import os

from envs.config import SCENARIOS

# The calibrated preset: the study's chosen reading and planner axes, as data (calibrated.json says
# where they come from; `python -m experiments.study take-choices` writes it). Each method's tuned
# learning rate is the algorithm half (htron_jax/tuned.json), not an env option.
CALIBRATED_PATH = os.path.join(os.path.dirname(__file__), "calibrated.json")


def read_calibrated(path=CALIBRATED_PATH) -> dict:
    """{scenario: NavConfig overrides} of the calibrated preset."""
    with open(path, encoding="utf-8") as f:
        return {scenario: dict(fields) for scenario, fields in json.load(f)["scenarios"].items()}


PRESETS = {
    "literal": {scenario: {} for scenario in SCENARIOS},
    "calibrated": read_calibrated(),
}


def preset_overrides(preset: str, scenario: str) -> dict:
    """The `NavConfig` overrides of `preset` in `scenario`; an unknown preset is an error naming it
    (an unknown scenario gets none: `NavConfig.validate` rejects it with its own message)."""
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; available: {sorted(PRESETS)}")
    return dict(PRESETS[preset].get(scenario, {}))
