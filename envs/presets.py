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

# The study's learning reading "forward + random layouts" (protocol amendment 3; it passes R4 and
# R3 on robot v2, results/study/selection.md), applied unchanged to every scenario. Each method's
# tuned learning rate is in experiments/common/presets.py (ALGO_PRESETS), not an env option.
_CALIBRATED_READING = {
    "linear_command": "forward",  # v = (a + 1) / 2 v_max: amendment 3 (R4 fails with reverse allowed)
    "randomize_start_goal": True,  # start, goal 15-25 m away and heading drawn per episode: amendment 2
}
PRESETS = {
    "literal": {scenario: {} for scenario in SCENARIOS},
    "calibrated": {
        "goal": dict(_CALIBRATED_READING),  # planner axes: literal heading and 20 m passed R1
        "obstacles": dict(_CALIBRATED_READING),  # density: none passed R1; the literal one is the least violation
        # bumps: none passed R1 + R2; 80 is the least violation (the layout axis chose random too)
        "terrain": {**_CALIBRATED_READING, "terrain_bumps": 80},
    },
}


def preset_overrides(preset: str, scenario: str) -> dict:
    """The `NavConfig` overrides of `preset` in `scenario`; an unknown preset is an error naming it
    (an unknown scenario gets none: `NavConfig.validate` rejects it with its own message)."""
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; available: {sorted(PRESETS)}")
    return dict(PRESETS[preset].get(scenario, {}))
