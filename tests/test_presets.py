"""Env presets (envs/presets.py) and how the reproduction uses them (experiments/paper/settings.py)."""

from __future__ import annotations

import os

import brax.envs
import pytest

import envs
from envs.config import NavConfig
from experiments.paper import settings as paper
from experiments.study.protocol import READINGS
from experiments.sweeps import grid
from htron_jax.train import make_config


def test_unknown_preset_is_an_error_naming_it():
    with pytest.raises(ValueError, match="unknown preset 'calibrate'"):
        envs.make("htron_goal", backend="c", preset="calibrate")
    with pytest.raises(ValueError, match="unknown preset 'nope'"):
        paper.run_spec("htron", "goal", 0.25, quick=True, preset="nope")


@pytest.mark.parametrize("preset", sorted(envs.PRESETS))
def test_presets_build_every_scenario_and_explicit_options_win(preset):
    for scenario in envs.SCENARIOS:
        env = envs.make(f"htron_{scenario}", backend="c", preset=preset, n_beams=72, episode_length=17)
        expected = envs.NavConfig(scenario=scenario, backend="c", n_beams=72, episode_length=17,
                                  **envs.preset_overrides(preset, scenario)).validate()
        assert env.preset == preset and env.config == expected, (preset, scenario)
        # an explicit option beats the preset's value for the same field
        other = "symmetric" if env.config.linear_command == "forward" else "forward"
        assert envs.make(f"htron_{scenario}", backend="c", preset=preset, linear_command=other).config.linear_command == other
    via_brax = brax.envs.get_environment("htron_goal", backend="c", preset=preset)
    assert via_brax.config == envs.make("htron_goal", backend="c", preset=preset).config


def test_literal_preset_is_the_default_and_changes_nothing():
    assert all(envs.preset_overrides("literal", sc) == {} for sc in envs.SCENARIOS)
    assert any(envs.preset_overrides("calibrated", sc) for sc in envs.SCENARIOS)
    assert envs.make("htron_goal", backend="c").config == envs.NavConfig(scenario="goal", backend="c").validate()
    spec = paper.run_spec("ppo", "terrain", 0.25, quick=False)
    assert spec.env_overrides == (("backend", "c"),) and spec.algo_overrides == ()
    assert paper.out_dir("fig2", False) == os.path.join("results", "fig2")
    assert paper.out_dir("fig2", True, "literal") == os.path.join("results", "quick", "fig2")


def test_budget_figure_is_fig2_goal_reaching_at_ten_times_the_episodes():
    spec = paper.run_spec("htron", "goal", 0.25, False, "calibrated", paper.FIGURES["budget"][1])
    fig2 = paper.run_spec("htron", "goal", 0.25, False, "calibrated")
    assert (spec.num_updates, spec.chunk_updates) == (10 * fig2.num_updates, 10 * fig2.chunk_updates)
    assert spec.env_overrides == fig2.env_overrides and spec.algo_overrides == fig2.algo_overrides
    assert paper.FIGURES["budget"][0] == ("goal",)


def test_non_literal_results_go_to_their_own_folder():
    assert paper.out_dir("table1", False, "calibrated") == os.path.join("results", "calibrated", "table1")
    assert paper.out_dir("fig2", True, "calibrated") == os.path.join("results", "quick", "calibrated", "fig2")


def test_fig2_trains_the_paper_six_and_the_switch_adds_sac_in_its_own_folder(capsys):
    assert paper.figure_methods("fig2") == paper.METHODS and "sac" not in paper.figure_methods("fig2")
    assert paper.figure_methods("fig2", with_added=True) == paper.COMPARED == paper.METHODS + ("sac",)
    assert paper.figure_methods("fig3", with_added=False) == paper.METHODS
    assert paper.out_dir(paper.target_name("fig2", True), False, "calibrated") == \
        os.path.join("results", "calibrated", "fig2_with_sac")
    assert paper.target_name("table1", True) == "table1_with_sac" and paper.target_name("table1") == "table1"
    with pytest.raises(ValueError, match="not 'fig3'"):
        paper.target_name("fig3", True)
    from experiments.paper.cli import main

    with pytest.raises(SystemExit) as stop:  # refused before anything trains or any folder is written
        main(["fig3", "--with-added"])
    assert stop.value.code == 2 and "--with-added applies to fig2, table1, not fig3" in capsys.readouterr().err


def test_calibrated_preset_is_what_the_study_selected():
    """envs/calibrated.json and paper.ALGO_PRESETS hold exactly what results/study/ chose: the
    planner axes per scenario with the chosen learning reading on top, and each method's tuned
    learning rate with the reading's algorithm fields. A study stage still pending its re-make
    (results/pending.txt) is checked once it is re-made (experiments/study/tune.py)."""
    import json

    from experiments.study import tune

    with open(os.path.join("results", "study", "selection.json")) as f:
        selection = json.load(f)
    if selection["reading"] is None:
        assert "calibrated" not in envs.PRESETS
        return
    reading, env, algo = tune.calibrated_choices()
    assert reading == selection["reading"] and set(env) == set(envs.SCENARIOS)
    for scenario in envs.SCENARIOS:
        assert envs.preset_overrides("calibrated", scenario) == env[scenario], scenario
    assert set(paper.ALGO_PRESETS["calibrated"]) == set(paper.COMPARED)
    for method in paper.COMPARED:
        assert paper.ALGO_PRESETS["calibrated"][method] == algo[method], method
    assert tune.choices_taken()
