"""The paper's experimental setup, declared once: methods, scenarios, their labels and colours,
seeds and updates (full and --quick), the sigma of each figure, and where results go.

Methods come from `htron_jax.train.METHODS` and scenarios from `envs.SCENARIOS`; this module
only adds what the figures need on top (names on the plots, colours, run sizes).
"""

from __future__ import annotations

import os

import envs
from experiments.common.backend import DEFAULT_BACKEND, backend_folder, with_backend
from experiments.common.presets import ALGO_PRESETS, DEFAULT_PRESET, PRESETS, check_preset  # noqa: F401
from htron_jax.train import METHODS as _METHOD_CONFIGS
from htron_jax.train import make_config, make_trainer

# Methods of htron_jax that are not the paper's: they join the figures, Table 1, the study and
# the verdict only through a protocol amendment (results/study/protocol.md) and its runs.
NOT_IN_THE_PAPER = ("sac",)
METHODS = tuple(m for m in _METHOD_CONFIGS if m not in NOT_IN_THE_PAPER)  # the paper's six
COMPARED = METHODS + NOT_IN_THE_PAPER  # Fig. 2, Table 1 and the verdict: the six and SAC (amendment 13)
LEARNS_ITS_SCALE = ("sac",)  # its policy scale is learned: a sweep's sigma is accepted and ignored
SCENARIOS = tuple(envs.SCENARIOS)
PLANNERS = ("dwa", "ego_graph")
GAUSSIAN = tuple(m for m in METHODS if make_config(m).distribution == "gaussian")  # Fig. 3's sigma 0.5
LABELS = {"htron": "HTRON (ours)", "reinforce": "Reinforce", "ppo": "PPO", "trpo": "TRPO",
          "ppo_cauchy": "PPO (Cauchy)", "trpo_cauchy": "TRPO (Cauchy)", "sac": "SAC", "dwa": "DWA", "ego_graph": "Ego-graph"}
COLORS = {"htron": "tab:red", "reinforce": "tab:blue", "ppo": "tab:green", "trpo": "tab:purple",
          "ppo_cauchy": "tab:olive", "trpo_cauchy": "tab:brown", "sac": "tab:cyan", "dwa": "tab:gray", "ego_graph": "black"}
SCENARIO_TITLES = {"goal": "(a) Goal reaching", "obstacles": "(b) Obstacle avoidance", "terrain": "(c) Uneven terrain"}

# Paper, Fig. 2 caption: 300-step episodes, ~100-140 training episodes (30k-42k steps), 6 seeds.
FULL = dict(seeds=(0, 1, 2, 3, 4, 5), num_updates=120, chunk_updates=10, eval_episodes_per_seed=17)
QUICK = dict(seeds=(0, 1), num_updates=15, chunk_updates=5, eval_episodes_per_seed=10)
# A smoke test's runs are a few episodes long: SAC starts learning after one episode, not 2,000 steps.
QUICK_ALGO = {"sac": {"min_replay": 256}}
ROOT = "results"

# Presets: the env half per scenario (envs/presets.py) and the algorithm half per method
# (experiments/common/presets.py). `make reproduce-fig2` runs DEFAULT_PRESET ("calibrated");
# PRESET=literal (or --preset literal) runs the paper read literally.


# The curve figures: which scenarios each trains, and its budget as a multiple of the paper's.
# "budget" is not in the paper: Fig. 2's goal-reaching runs with 10x the episodes (the budget
# axis of protocol amendment 5), to see who learns the task when given the time.
FIGURES = {"fig2": (SCENARIOS, 1), "fig3": (SCENARIOS, 1), "budget": (("goal",), 10)}
FIGURE_METHODS = {"fig2": COMPARED, "fig3": METHODS, "budget": METHODS}  # Fig. 3's sigma axis is the paper's


def settings(quick: bool):
    return QUICK if quick else FULL


def out_dir(target: str, quick: bool, preset: str = "literal", backend: str = DEFAULT_BACKEND):
    """results/<target> for the literal preset, results/<preset>/<target> otherwise; --quick
    under results/quick/; a backend other than C under results/[quick/]<backend>/."""
    parts = (["quick"] if quick else []) + ([] if preset == "literal" else [preset]) + [target]
    return backend_folder(os.path.join(ROOT, *parts), backend)


def checkpoint_dir():
    return os.path.join(ROOT, "checkpoints")


def sigma_for(method: str, figure: str) -> float:
    """Fig. 2: sigma 0.25 for every method; Fig. 3: sigma 0.5 for the Gaussian baselines."""
    return 0.5 if (figure == "fig3" and method in GAUSSIAN) else 0.25


def run_spec(method, scenario, sigma, quick, preset="literal", budget_factor=1, backend=DEFAULT_BACKEND):
    """One figure sweep: the paper's seeds and sizes, the preset's env and algorithm overrides
    written out in the spec (so its key and manifest name every value), on `backend`; a --quick
    run adds QUICK_ALGO."""
    from experiments.sweeps.runner import RunSpec

    s = settings(quick)
    env = tuple(sorted(envs.preset_overrides(check_preset(preset), scenario).items()))
    algo = tuple(sorted({**ALGO_PRESETS[preset].get(method, {}), **(QUICK_ALGO.get(method, {}) if quick else {})}.items()))
    return RunSpec(method=method, scenario=scenario, seeds=s["seeds"], sigmas=(sigma,),
                   num_updates=budget_factor * s["num_updates"], chunk_updates=budget_factor * s["chunk_updates"],
                   env_overrides=with_backend((("backend", "c"),) + env, backend), algo_overrides=algo)


def env_config(spec):
    """The env config a sweep trained on (built without compiling an env)."""
    return envs.NavConfig(scenario=spec.scenario, **dict(spec.env_overrides)).validate()


def scenario_env(specs):
    """The one env that the sweeps `specs` of a scenario trained on, built once to be shared by
    every method and planner evaluated there; sweeps on different envs are an error."""
    envs_of = {(s.scenario, s.env_overrides) for s in specs}
    if len(envs_of) != 1:
        raise ValueError(f"scenario_env: the sweeps must share one scenario and env, got {sorted(envs_of)}")
    scenario, overrides = envs_of.pop()
    return envs.make(f"htron_{scenario}", **dict(overrides))


def trainer_for(spec, env):
    """A sweep's trainer (its policy network and config) on an env built by `scenario_env`;
    the same config as `runner.build`, without building a new env per method."""
    config = make_config(spec.method, num_updates=spec.num_updates, **dict(spec.algo_overrides))
    return make_trainer(env, config)
