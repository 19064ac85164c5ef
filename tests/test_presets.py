"""Env presets (envs/presets.py) and how the reproduction uses them (experiments/paper.py)."""

from __future__ import annotations

import os

import brax.envs
import pytest

import envs
from experiments import paper


def test_unknown_preset_is_an_error_naming_it():
    with pytest.raises(ValueError, match="unknown preset 'calibrate'"):
        envs.make("htron_goal", backend="c", preset="calibrate")
    with pytest.raises(ValueError, match="unknown preset 'nope'"):
        paper.run_spec("htron", "goal", 0.25, quick=True, preset="nope")


@pytest.mark.parametrize("preset", sorted(envs.PRESETS))
def test_presets_build_every_scenario_and_explicit_options_win(preset):
    for scenario in envs.SCENARIOS:
        env = envs.make(f"htron_{scenario}", backend="c", preset=preset, n_beams=72, episode_length=17)
        assert env.preset == preset and env.config.episode_length == 17
        for field, value in envs.preset_overrides(preset, scenario).items():
            assert getattr(env.config, field) == value, (preset, scenario, field)
    via_brax = brax.envs.get_environment("htron_goal", backend="c", preset=preset)
    assert via_brax.config == envs.make("htron_goal", backend="c", preset=preset).config


def test_literal_preset_is_the_default_and_changes_nothing():
    assert envs.make("htron_goal", backend="c").config == envs.NavConfig(scenario="goal", backend="c").validate()
    spec = paper.run_spec("ppo", "terrain", 0.25, quick=False)
    assert spec.env_overrides == (("backend", "c"),) and spec.algo_overrides == ()
    assert paper.out_dir("fig2", False) == os.path.join("results", "fig2")
    assert paper.out_dir("fig2", True, "literal") == os.path.join("results", "quick", "fig2")


def test_non_literal_results_go_to_their_own_folder():
    assert paper.out_dir("table1", False, "calibrated") == os.path.join("results", "calibrated", "table1")
    assert paper.out_dir("fig2", True, "calibrated") == os.path.join("results", "quick", "calibrated", "fig2")
