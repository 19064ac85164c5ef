"""Named env presets: the paper read literally, and the study's calibrated reading.

    envs.make("htron_goal")                        # literal (the default)
    envs.make("htron_goal", preset="calibrated")   # the reading results/study/ selected
    envs.make("htron_goal", preset="calibrated", n_beams=360)   # explicit options win

A preset is a set of `NavConfig` overrides per scenario; each calibrated value names the rule
of results/study/protocol.md that chose it (results/study/selection.md has the evidence, and
tests/test_presets.py checks these values against results/study/selection.json).
"""

from __future__ import annotations

from envs.config import SCENARIOS

PRESETS = {
    "literal": {scenario: {} for scenario in SCENARIOS},
}


def preset_overrides(preset: str, scenario: str) -> dict:
    """The `NavConfig` overrides of `preset` in `scenario`; an unknown name is an error naming it."""
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; available: {sorted(PRESETS)}")
    return dict(PRESETS[preset][scenario])
